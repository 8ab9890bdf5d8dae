"""``make_demos``: run a scripted maze expert and write a sas_ros/v1 demonstration bag.

Example::

    make_demos --env PointMaze_Medium-v3 --episodes 300 --mode diverse --noise 0.1 --seed 0 \\
        --out bags/point_maze_medium_diverse
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from tqdm import tqdm

from sas_ros.data.collect import MODES, CollectConfig, CollectSummary, collect
from sas_ros.data.reader import load_demonstrations
from sas_ros.errors import SasError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="make_demos", description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="PointMaze_Medium-v3", help="PointMaze_*-v3 or AntMaze_*-v5 id")
    parser.add_argument("--episodes", type=int, default=50, help="number of episodes")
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
    parser.add_argument("--out", type=Path, required=True, help="rosbag2 directory to create (must not exist)")
    return parser


def main(args: list[str] | None = None) -> int:
    ns = build_parser().parse_args(args)
    try:
        config = CollectConfig(
            env_id=ns.env,
            episodes=ns.episodes,
            mode=ns.mode,
            noise=ns.noise,
            seed=ns.seed,
            max_episode_steps=ns.max_episode_steps,
            storage=ns.storage,
            contact_forces=ns.contact_forces,
            compression=None if ns.compression == "none" else ns.compression,
        )
        with tqdm(total=config.episodes, unit="ep", desc=config.env_id) as bar:

            def progress(summary: CollectSummary) -> None:
                bar.update(1)
                bar.set_postfix(success=f"{summary.success_rate:.0%}", steps=summary.transitions)

            summary = collect(config, ns.out, progress=progress)
        demos = load_demonstrations(ns.out)
    except SasError as err:
        print(f"make_demos: error: {err}", file=sys.stderr)
        return 1
    size = sum(f.stat().st_size for f in Path(ns.out).rglob("*") if f.is_file())
    print(f"wrote {ns.out} ({size / 1e6:.2f} MB)")
    print(
        f"  episodes {summary.episodes}, transitions {summary.transitions}, "
        f"success {summary.success_rate:.1%}, {summary.transitions_per_s:,.0f} transitions/s "
        f"({summary.seconds:.1f} s)",
    )
    info = demos.summary()
    print(
        f"  read back: {info['episodes']} episodes, {info['transitions']} transitions, "
        f"obs_dim {info['obs_dim']}, action_dim {info['action_dim']}",
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
