"""``make_demos``: run a scripted maze expert and write a sas_ros/v1 demonstration bag, resumably.

The bag is collected in shards (whole episodes each, simulated on ``--workers`` processes) and is
one rosbag2 bag; running the same command again after an interruption adds only the missing
shards. Default output folder: ``$SAS_ROS_DATA`` (else ``data/``) / a name from the settings.

Examples::

    make_demos --env AntMaze_UMaze-v5 --transitions 1000000 --noise 0.1 --seed 0
    make_demos --env PointMaze_Medium-v3 --episodes 300 --mode diverse --noise 0.1 --seed 0 \\
        --out bags/point_maze_medium_diverse
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import time
from pathlib import Path
from types import FrameType

from tqdm import tqdm

from sas_ros.collection.collect import MODES, CollectConfig
from sas_ros.collection.dataset import DatasetSummary, collect_dataset, dataset_name, default_data_dir
from sas_ros.data.reader import load_demonstrations
from sas_ros.errors import SasError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="make_demos", description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="PointMaze_Medium-v3", help="PointMaze_*-v3 or AntMaze_*-v5 id")
    amount = parser.add_mutually_exclusive_group()
    amount.add_argument("--episodes", type=int, default=None, help="number of episodes (default 50)")
    amount.add_argument("--transitions", type=int, default=None,
                        help="collect whole episodes until at least this many transitions")
    parser.add_argument("--mode", choices=MODES, default="diverse", help="random cells per episode, or the task's")
    parser.add_argument("--noise", type=float, default=0.0, help="Gaussian action noise sigma")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--max-episode-steps", type=int, default=None, help="default: the env's own limit")
    parser.add_argument(
        "--contact-forces", action="store_true",
        help="AntMaze: add the 78 contact forces to the observation (default: D4RL's, without them)",
    )
    parser.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap")
    parser.add_argument("--compression", choices=("zstd", "none"), default="zstd")
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1),
                        help="processes simulating shards in parallel (default: 2, or 1 on one core)")
    parser.add_argument("--shard-size", type=int, default=None,
                        help="episodes (or, with --transitions, transitions) per shard; default 100 or 50000")
    parser.add_argument("--data-dir", type=Path, default=None,
                        help="folder of the default output (default: $SAS_ROS_DATA, else data)")
    parser.add_argument("--out", type=Path, default=None,
                        help="the bag folder (default: DATA_DIR/<env>_<mode>_noise<σ>_seed<seed>); "
                             "an interrupted collection there is resumed")
    return parser


def _terminate(signum: int, _frame: FrameType | None) -> None:
    sys.exit(128 + signum)  # unwinds, so the workers are stopped and the shards written stay listed


def main(args: list[str] | None = None) -> int:
    ns = build_parser().parse_args(args)
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        return _run(ns)
    finally:
        signal.signal(signal.SIGTERM, previous)


def _run(ns: argparse.Namespace) -> int:
    try:
        config = CollectConfig(
            env_id=ns.env,
            episodes=ns.episodes if ns.episodes is not None else 50,
            transitions=ns.transitions,
            mode=ns.mode,
            noise=ns.noise,
            seed=ns.seed,
            max_episode_steps=ns.max_episode_steps,
            storage=ns.storage,
            contact_forces=ns.contact_forces,
            compression=None if ns.compression == "none" else ns.compression,
        )
        out = ns.out if ns.out is not None else (ns.data_dir or default_data_dir()) / dataset_name(config)
        total = config.transitions
        with tqdm(total=total, unit="tr", unit_scale=True, desc=config.env_id, smoothing=0.05) as bar:

            def progress(summary: DatasetSummary) -> None:
                if bar.total is not None and summary.transitions > bar.total:
                    bar.total = summary.transitions  # the last episodes of each shard run past the target
                bar.update(summary.transitions - bar.n)
                goal = f"/{config.episodes}" if config.transitions is None else ""
                bar.set_postfix(episodes=f"{summary.episodes}{goal}", success=f"{summary.success_rate:.0%}",
                                shards=f"{summary.shards}/{summary.shards_total}", refresh=False)

            summary = collect_dataset(config, out, workers=ns.workers, shard_size=ns.shard_size, progress=progress)
        started = time.perf_counter()
        demos = load_demonstrations(out)
        read_s = time.perf_counter() - started
    except SasError as err:
        print(f"make_demos: error: {err}", file=sys.stderr)  # noqa: T201
        return 1
    size = sum(f.stat().st_size for f in Path(out).rglob("*") if f.is_file())
    print(f"wrote {out} ({size / 1e6:.2f} MB, {summary.shards} shards, {summary.collected_shards} this run)")  # noqa: T201
    print(  # noqa: T201
        f"  episodes {summary.episodes}, transitions {summary.transitions}, "
        f"success {summary.success_rate:.1%}, {summary.transitions_per_s:,.0f} transitions/s "
        f"({summary.seconds:.1f} s)",
    )
    info = demos.summary()
    print(  # noqa: T201
        f"  read back: {info['episodes']} episodes, {info['transitions']} transitions, "
        f"obs_dim {info['obs_dim']}, action_dim {info['action_dim']} ({read_s:.1f} s)",
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
