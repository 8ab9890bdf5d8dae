"""Headless trainer: SaS skills, SAC-discrete on primitives, or continuous SAC (SB3) on a sparse maze.

Examples::

    train --method sas --vocab vocab.json --total-steps 1000000 --log-dir runs/sas_s0 --seed 0
    train --method primitives --vocab vocab.json --log-dir runs/prim_s0      # length-1 skills = centroids
    train --method sac --log-dir runs/sac_s0                                  # SB3 SAC, same network size
    train ... --resume                                                        # continue from log-dir

Every budget is in primitive environment steps. SaS and SAC-discrete run on two cores by default:
the simulator in an actor process, the learning in this one, meeting every 64 decisions
(``--loop serial`` alternates them in one process). Evaluation runs the deterministic policy over
``--eval-episodes`` episodes every ``--eval-every`` steps and writes ``progress.csv`` (plus
TensorBoard events) in ``--log-dir``; the last line printed is a JSON summary. With ``--stop-file F``,
the run checkpoints and exits with status 3 once ``F`` exists (``--resume`` goes on from there).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from typing import Any

from sas_ros.config import SAC_PRESETS, SacConfig, TrainConfig
from sas_ros.errors import SasError, TrainingStoppedError
from sas_ros.settings import add_options, describe_presets, given_options
from sas_ros.sim.mazes import MAZE_DEFAULT, MazeTask, flatten_observation, make_env, reset_options

METHODS = ("sas", "primitives", "sac")
LOOPS = ("pipeline", "serial")


def _cell(text: str) -> tuple[int, int] | None:
    if text.lower() in ("", "none"):
        return None
    if text.lower() == "default":
        return MAZE_DEFAULT
    row, col = (int(v) for v in text.split(","))
    return row, col


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="train", description=__doc__.split("\n\n")[0])
    p.add_argument("--method", choices=METHODS, default="sas", help="what to train (default: sas)")
    p.add_argument("--vocab", help="skill vocabulary file (Vocabulary.save); needed by sas and primitives")
    p.add_argument("--env-id", default=MazeTask().env_id)
    # the cells and step limit default to the --env-id maze's own (config/maze_tasks.yaml)
    p.add_argument("--start-cell", type=_cell, default="default",
                   help="row,col; none: the env draws one; default: the maze's (config/maze_tasks.yaml)")
    p.add_argument("--goal-cell", type=_cell, default="default",
                   help="row,col; none: the env draws one; default: the maze's (config/maze_tasks.yaml)")
    p.add_argument("--max-episode-steps", type=int, default=None,
                   help="primitive steps before truncation (default: the maze's, config/maze_tasks.yaml)")
    p.add_argument("--loop", choices=LOOPS, default="pipeline",
                   help="sas and primitives: 'pipeline' overlaps simulation (an actor process) and learning on "
                        "two cores (sas_ros.rl.pipeline); 'serial' alternates them in one process")
    p.add_argument("--resume", action="store_true", help="continue from the checkpoint in --log-dir")
    p.add_argument("--no-progress", action="store_true", help="no tqdm progress bar")
    p.add_argument("--threads", type=int, default=None,
                   help="torch CPU threads (default: torch's; use 1 when other processes share the cores)")
    add_options(p, TrainConfig, exclude=("progress_bar",), title="training (TrainConfig)")
    p.add_argument("--preset", choices=sorted(SAC_PRESETS), default=None,
                   help=f"SAC-discrete settings under the options given ({describe_presets(SAC_PRESETS)})")
    add_options(p, SacConfig, title="SAC-discrete (SacConfig)")
    return p


def configs(args: argparse.Namespace) -> tuple[MazeTask, SacConfig, TrainConfig]:
    task = MazeTask(env_id=args.env_id, start_cell=args.start_cell, goal_cell=args.goal_cell,
                    max_episode_steps=args.max_episode_steps)
    sac = SacConfig.from_preset(args.preset, **given_options(args, SacConfig))
    train = TrainConfig(**given_options(args, TrainConfig), progress_bar=not args.no_progress)
    return task, sac, train


def run(args: argparse.Namespace) -> dict[str, Any]:
    """Train as ``args`` say; returns the final evaluation row plus the method."""
    import torch  # noqa: PLC0415 - here, not at the top: `train --help` needs no torch

    from sas_ros.rl.actor import MazeSkillEnv  # noqa: PLC0415
    from sas_ros.rl.pipeline import PipelineTrainer  # noqa: PLC0415
    from sas_ros.rl.skill_env import SkillEnv, primitive_skills  # noqa: PLC0415
    from sas_ros.rl.trainer import DiscreteTrainer  # noqa: PLC0415

    task, sac, train = configs(args)
    if args.threads is not None:
        torch.set_num_threads(args.threads)
    if args.method == "sac":
        from sas_ros.rl.baselines import train_sb3_sac  # noqa: PLC0415

        rows = train_sb3_sac(task, sac, train, resume=args.resume)
    else:
        if not args.vocab:
            msg = f"--method {args.method} needs --vocab"
            raise SasError(msg)
        from sas_ros.skills import Vocabulary  # noqa: PLC0415

        vocab = Vocabulary.load(args.vocab)
        skills = primitive_skills(vocab) if args.method == "primitives" else vocab
        trainer: DiscreteTrainer | PipelineTrainer
        if args.loop == "pipeline":
            trainer = PipelineTrainer(MazeSkillEnv.of(task, skills), sac, train, reset_options=reset_options(task),
                                      resume=args.resume)
        else:
            trainer = DiscreteTrainer(lambda: SkillEnv(make_env(task), skills, obs_fn=flatten_observation), sac,
                                      train, reset_options=reset_options(task), resume=args.resume)
        try:
            rows = trainer.run()
        finally:
            trainer.close()
    last = rows[-1] if rows else {}
    return {"method": args.method, **last}


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        summary = run(args)
    except TrainingStoppedError as err:
        print(f"train: {err}", file=sys.stderr)  # noqa: T201
        return 3
    except SasError as err:
        print(f"train: error: {err}", file=sys.stderr)  # noqa: T201
        return 2
    except KeyboardInterrupt:
        return 130
    print(json.dumps(summary))  # noqa: T201
    return 0


if __name__ == "__main__":
    sys.exit(main())
