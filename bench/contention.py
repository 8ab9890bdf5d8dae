"""Contention benchmark: the pipelined AntMaze learner with another process keeping one core busy.

Run: ``.venv/bin/python bench/contention.py [--window S]`` (about 2 minutes on 2 cores). Headless SaS
training on sparse AntMaze-UMaze with the authors' 4 × 256 at the paper's ratio (one update per decision,
batch 256, replay 1M; bench/learning.py's section 4), in two loops side by side: the learner's thread
count chosen from the update times it measures (``sas_ros.rl.threads.ThreadTuner``, the default), and
fixed at two threads (the anchor, what the learner did before). Each runs once on idle cores and once
beside a busy process, one window after another. Then MuJoCo alone (bench/learning.py's physics-only
loop) in one process, and in one process per core at once, each pinned to its core: what the second core
adds to the first (``physics_two_over_one``, 2.0 for two independent cores) bounds any loop that runs
more than one simulator. The last line printed is one JSON object.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import sys
import tempfile
import time

import torch

from host import cpu_model, machine, print_result  # bench/host.py, next to this file

from learning import antmaze_loop_rates, antmaze_skills, physics_only_env_steps  # bench/learning.py, next to this file
from sas_ros.sim.mazes import MazeTask  # importable once bench/learning.py has put the repository on sys.path

HIDDEN = (256, 256, 256, 256)
LOOPS = {"tuned": None, "fixed2": (2,)}


def _spin() -> None:
    while True:
        pass


def _physics(cpu: int, window_s: float, ready: mp.queues.Queue, start: mp.synchronize.Event,
             out: mp.queues.Queue) -> None:
    """One physics-only window on ``cpu``, started with the others once every worker has built its model."""
    os.sched_setaffinity(0, {cpu})

    def ready_then_wait() -> None:
        ready.put(cpu)
        start.wait()

    task = MazeTask(env_id="AntMaze_UMaze-v5")  # bench/learning.py's AntMaze task
    out.put(physics_only_env_steps(task, window_s, before=ready_then_wait))


def physics_on_cores(cpus: list[int], window_s: float) -> list[float]:
    """MuJoCo-alone env steps/s of one process per entry of ``cpus``, all timed over the same window."""
    ctx = mp.get_context("spawn")
    ready, out, start = ctx.Queue(), ctx.Queue(), ctx.Event()
    workers = [ctx.Process(target=_physics, args=(cpu, window_s, ready, start, out), daemon=True) for cpu in cpus]
    for w in workers:
        w.start()
    for _ in workers:
        ready.get(timeout=120)
    start.set()
    rates = [out.get(timeout=120 + window_s) for _ in workers]
    for w in workers:
        w.join()
    return rates


def _learner_rates(window_s: float) -> dict[str, float]:
    """The tuned and the two-thread learner, each on idle cores and beside a busy process."""
    result: dict[str, float] = {}
    task, vocab = antmaze_skills()
    with tempfile.TemporaryDirectory() as tmp:
        for load in ("idle", "busy"):
            for name, choices in LOOPS.items():
                print(f"{name}, {load} ...", file=sys.stderr)  # noqa: T201
                spinner = mp.get_context("spawn").Process(target=_spin, daemon=True) if load == "busy" else None
                if spinner is not None:
                    spinner.start()
                try:
                    steps, updates = antmaze_loop_rates(task, vocab, "pipeline", HIDDEN, "float32", window_s,
                                                        f"{tmp}/{name}_{load}", thread_choices=choices)
                finally:
                    if spinner is not None:
                        spinner.terminate()
                        spinner.join()
                result[f"env_steps_per_s_{name}_{load}"] = steps
                result[f"updates_per_s_{name}_{load}"] = updates
    for load in ("idle", "busy"):
        result[f"ratio_{load}"] = result[f"updates_per_s_tuned_{load}"] / result[f"updates_per_s_fixed2_{load}"]
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--window", type=float, default=25.0, help="seconds of training per loop and load")
    parser.add_argument("--physics-window", type=float, default=5.0, help="seconds of each physics-only window")
    parser.add_argument("--physics-only", action="store_true", help="run the physics-only windows alone")
    args = parser.parse_args()
    torch.set_num_threads(2)
    t_start = time.perf_counter()
    result: dict[str, object] = {"date": time.strftime("%Y-%m-%d %H:%M", time.gmtime()), "machine": machine(),
                                 "cpu_model": cpu_model(), "loadavg_1m_at_start": os.getloadavg()[0]}
    if not args.physics_only:
        result.update(_learner_rates(args.window))
    print("physics alone, on one core, then on each core at once ...", file=sys.stderr)  # noqa: T201
    cpus = sorted(os.sched_getaffinity(0))
    one = physics_on_cores(cpus[:1], args.physics_window)[0]
    both = physics_on_cores(cpus[:2], args.physics_window)
    result["physics_env_steps_per_s_one"] = one
    result["physics_env_steps_per_s_each_of_two"] = both
    result["physics_two_over_one"] = sum(both) / one
    result["loadavg_1m_at_end"] = os.getloadavg()[0]
    result["wall_s"] = time.perf_counter() - t_start
    print_result(result)


if __name__ == "__main__":
    main()
