"""Contention benchmark: the pipelined AntMaze learner with another process keeping one core busy.

Run: ``.venv/bin/python bench/contention.py [--window S]`` (about 2 minutes on 2 cores). Headless SaS
training on sparse AntMaze-UMaze with the authors' 4 × 256 at the paper's ratio (one update per decision,
batch 256, replay 1M; bench/learning.py's section 4), in two loops side by side: the learner's thread
count chosen from the update times it measures (``sas_ros.rl.threads.ThreadTuner``, the default), and
fixed at two threads (the anchor, what the learner did before). Each runs once on idle cores and once
beside a busy process, one window after another. The last line printed is one JSON object.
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

from learning import antmaze_loop_rates, antmaze_skills  # bench/learning.py, next to this file

HIDDEN = (256, 256, 256, 256)
LOOPS = {"tuned": None, "fixed2": (2,)}


def _spin() -> None:
    while True:
        pass


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--window", type=float, default=25.0, help="seconds of training per loop and load")
    args = parser.parse_args()
    torch.set_num_threads(2)
    t_start = time.perf_counter()
    result: dict[str, object] = {"date": time.strftime("%Y-%m-%d %H:%M", time.gmtime()), "machine": machine(),
                                 "cpu_model": cpu_model(), "loadavg_1m_at_start": os.getloadavg()[0]}
    task, vocab = antmaze_skills()
    with tempfile.TemporaryDirectory() as tmp:
        for load in ("idle", "busy"):
            for name, choices in LOOPS.items():
                print(f"{name}, {load} ...", file=sys.stderr)  # noqa: T201
                spinner = mp.get_context("spawn").Process(target=_spin, daemon=True) if load == "busy" else None
                if spinner is not None:
                    spinner.start()
                try:
                    steps, updates = antmaze_loop_rates(task, vocab, "pipeline", HIDDEN, "float32", args.window,
                                                        f"{tmp}/{name}_{load}", thread_choices=choices)
                finally:
                    if spinner is not None:
                        spinner.terminate()
                        spinner.join()
                result[f"env_steps_per_s_{name}_{load}"] = steps
                result[f"updates_per_s_{name}_{load}"] = updates
    for load in ("idle", "busy"):
        result[f"ratio_{load}"] = result[f"updates_per_s_tuned_{load}"] / result[f"updates_per_s_fixed2_{load}"]  # type: ignore[operator]
    result["loadavg_1m_at_end"] = os.getloadavg()[0]
    result["wall_s"] = time.perf_counter() - t_start
    print_result(result)


if __name__ == "__main__":
    main()
