"""``experiments``: run the Subwords-as-Skills reproduction grid (resumable) and write ``results/``.

Examples::

    experiments run --out results                    # the reduced grid that fits this machine, then the report
    experiments run --out results --grid full        # all tasks x 5 seeds; finished runs are skipped
    experiments run --out /tmp/q --quick             # smoke test: tiny budgets, one seed
    experiments run --out results --only main --only 'pointmaze-large*' --jobs 2
    experiments report --out results                 # tables, figures and README.md from finished runs
    experiments plan --grid paper                    # estimated CPU-hours per row, from rates measured here
    experiments status --grid paper                  # finished, running and remaining runs, CPU-hours left
    experiments archive --grid paper                 # keep finished runs under results/archive/ (for git)
    experiments walk --grid paper                    # where uniformly random actions go, per action space
    experiments stop --wait                          # running runs checkpoint and stop; run goes on later

Runs go under ``<out>/runs/<run_id>/`` (checkpoints, progress.csv, positions; not for git); a run
with a ``result.json`` is skipped, an interrupted one resumes from its checkpoint. A finished run is
archived under ``<out>/archive/<run_id>/`` (result, skill choice, binned visits; a few kB, for git),
and an archived run counts as finished on any machine.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from sas_ros.errors import SasError

GRID_CHOICES = ("reduced", "full", "paper")
GRID_HELP = ("reduced: PointMaze-Medium/Large x 3 seeds + studies; full: all tasks x 5 seeds; "
             "paper: AntMaze at the paper's scale with equal-compute baselines")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="experiments", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="train every unfinished run of the grid, then write the report")
    run.add_argument("--out", type=Path, default=Path("results"), help="results folder (default: results)")
    run.add_argument("--grid", choices=GRID_CHOICES, default="reduced", help=GRID_HELP)
    run.add_argument("--quick", action="store_true", help="tiny budgets, one seed (the smoke test)")
    run.add_argument("--jobs", type=int, default=None,
                     help="runs at once (default: half the cores: a pipelined run holds two)")
    run.add_argument("--pair", action="store_true",
                     help="two runs side by side, a core each, except those whose wall time is an equal-compute "
                          "budget or spends one, which run alone (1.4-1.6x the runs per hour on 2 cores)")
    run.add_argument("--only", action="append", default=None,
                     help="keep runs whose group/task/method/run id matches (fnmatch; repeatable)")
    run.add_argument("--no-report", action="store_true", help="only train")
    rep = sub.add_parser("report", help="tables, figures and README.md from the finished runs")
    rep.add_argument("--out", type=Path, default=Path("results"))
    rep.add_argument("--grid", choices=GRID_CHOICES, default="reduced")
    rep.add_argument("--quick", action="store_true")
    rep.add_argument("--force", action="store_true",
                     help="rewrite even if that drops finished runs runs.csv lists and this machine lacks")
    arc = sub.add_parser("archive", help="archive the finished runs not archived yet (run does it as they finish) "
                         "and snapshot the unfinished ones at their last checkpoint")
    arc.add_argument("--out", type=Path, default=Path("results"))
    arc.add_argument("--grid", choices=GRID_CHOICES, default="reduced", help=GRID_HELP)
    walk = sub.add_parser("walk", help="step each task with uniformly random skills, primitives and actions "
                          "(the policy every run starts from), and keep where they went under archive/walks/")
    walk.add_argument("--out", type=Path, default=Path("results"))
    walk.add_argument("--grid", choices=GRID_CHOICES, default="reduced", help=GRID_HELP)
    walk.add_argument("--only", action="append", default=None, help="as for run")
    walk.add_argument("--steps", type=int, default=200_000, help="env steps per walk (default: 200000)")
    walk.add_argument("--seed", type=int, default=0)
    stop = sub.add_parser("stop", help="running runs checkpoint and stop, and no run starts (`experiments run` "
                          "goes on from there)")
    stop.add_argument("--out", type=Path, default=Path("results"))
    stop.add_argument("--wait", action="store_true", help="return once no run is running")
    for name, text in (("plan", "each row's estimated CPU-hours on this machine (a short calibration first)"),
                       ("status", "finished, running and remaining runs, and the CPU-hours left")):
        cmd = sub.add_parser(name, help=text)
        cmd.add_argument("--out", type=Path, default=Path("results"))
        cmd.add_argument("--grid", choices=GRID_CHOICES, default="reduced", help=GRID_HELP)
        cmd.add_argument("--only", action="append", default=None, help="as for run")
        cmd.add_argument("--pair", action="store_true", help="as for run: the runs that train beside another")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from sas_ros.experiments.grid import build_grid, grid_tasks, select  # noqa: PLC0415

    if args.command == "stop":
        return _stop(args.out, wait=args.wait)
    grid_name = "quick" if getattr(args, "quick", False) else args.grid
    start = time.perf_counter()
    try:
        grid = build_grid(grid_name)
        if args.command in ("plan", "status"):
            from sas_ros.experiments.plan import calibrate, plan_text  # noqa: PLC0415
            from sas_ros.experiments.runner import timing_runs  # noqa: PLC0415

            runs = select(grid, args.only)
            alone = timing_runs(grid) if args.pair else None
            print(plan_text(runs, calibrate(runs, args.out), args.out, status=args.command == "status",  # noqa: T201
                            alone=alone))
            return 0
        if args.command == "walk":
            from sas_ros.experiments.walks import walk_grid  # noqa: PLC0415

            walk_grid(select(grid, args.only), args.out, steps=args.steps, seed=args.seed)
            return 0
        if args.command == "archive":
            from sas_ros.experiments.archive import archive_finished, archive_snapshots  # noqa: PLC0415

            for folder in archive_finished(args.out, grid):
                print(f"archived {folder}")  # noqa: T201
            for folder in archive_snapshots(args.out, grid):
                print(f"snapshot of the unfinished run in {folder}")  # noqa: T201
            return 0
        if args.command == "run":
            from sas_ros.experiments.runner import run_grid  # noqa: PLC0415

            from sas_ros.experiments.walks import walk_new_final_policies  # noqa: PLC0415

            selected = select(grid, args.only)
            summary = run_grid(selected, args.out, jobs=args.jobs, pair=args.pair, grid=grid,
                               tasks=grid_tasks(grid_name))
            walk_new_final_policies(selected, args.out)  # where each newly finished policy goes from the start
            print(f"runs: {summary['total']} in grid, {summary['skipped']} skipped, {summary['ran']} ran, "  # noqa: T201
                  f"{len(summary['failed'])} failed, {len(summary['stopped'])} stopped, {len(summary['deferred'])} "
                  "deferred; training took "
                  f"{summary['seconds']:.1f} s", flush=True)
        if args.command == "report" or not args.no_report:
            if grid_name == "paper":
                from sas_ros.experiments.paper_report import write_paper_report  # noqa: PLC0415

                written = write_paper_report(args.out)
            else:
                from sas_ros.experiments.report import write_report  # noqa: PLC0415

                written = write_report(grid, args.out, grid_name=grid_name, force=getattr(args, "force", False))
            print(f"report: {len(written)} files under {args.out}", flush=True)  # noqa: T201
    except SasError as err:
        print(f"experiments: error: {err}", file=sys.stderr)  # noqa: T201
        return 2
    except KeyboardInterrupt:
        return 130
    print(f"total runtime {time.perf_counter() - start:.1f} s")  # noqa: T201
    if args.command == "run" and summary["failed"]:
        return 1
    return 0


def _stop(out: Path, *, wait: bool) -> int:
    from sas_ros.experiments.runner import request_stop, running_run_ids  # noqa: PLC0415

    path = request_stop(out)
    running = running_run_ids(out)
    print(f"{path}: {len(running)} running runs checkpoint and stop, and no run starts; "  # noqa: T201
          "`experiments run` removes it and goes on", flush=True)
    while wait and running_run_ids(out):
        time.sleep(1.0)
    if wait:
        print("no run is running")  # noqa: T201
    return 0


if __name__ == "__main__":
    sys.exit(main())
