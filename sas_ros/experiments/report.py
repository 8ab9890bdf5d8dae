"""Aggregate finished runs into tables (markdown + CSV), figures (PNG) and ``results/README.md``.

:class:`~sas_ros.experiments.results.Report` makes the tables and figures, and
:func:`~sas_ros.experiments.narrative.narrative` the text around them.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

from sas_ros.errors import SasError
from sas_ros.experiments.grid import METHODS, AgentSpec, RunSpec, build_grid, unique_runs
from sas_ros.experiments.narrative import narrative
from sas_ros.experiments.results import LABELS, Report, _table
from sas_ros.experiments.layout import result_path


def _setup_text(rep: Report) -> str:
    grid = rep.grid
    agent = grid[0].agent if grid else AgentSpec()
    rows = []
    for t in rep.main_tasks():
        main = [r for r in rep.runs("main", t.name) if r.run_id in rep.results]
        per_method = ", ".join(f"{LABELS[m]} {sum(r.method == m for r in main)}" for m in METHODS)
        rows.append([t.name, t.env_id, f"{list(t.start_cell)} → {list(t.goal_cell)}", str(t.max_episode_steps),
                     f"{t.budget:,}", f"{t.eval_every:,}", str(t.eval_episodes), t.demos,
                     per_method if main else "**not run**"])
    table = _table(["task", "env", "start → goal cell", "episode limit", "budget (env steps)", "eval every",
                    "eval episodes", "demonstrations", "finished seeds (main grid)"], rows)
    return (table + "\n"
            f"Agent (all methods): hidden layers {list(agent.hidden)} for the actor and each critic, batch "
            f"{agent.batch_size}, lr 3e-4, γ 0.99, τ 0.005, replay = the whole budget, {agent.learning_starts} "
            f"uniformly random transitions before the first update. SAC-discrete (SaS and primitives): target "
            f"entropy {agent.target_entropy_scale:g} · log|V|, initial temperature {agent.initial_alpha:g}; SB3 SAC "
            "tunes its own temperature (target −dim A, initial 1). **Update ratios:** SaS-dist/SaS-freq and "
            f"SAC-discrete make {agent.updates_per_transition} gradient updates per SMDP transition (one skill "
            f"decision; a primitive for SAC-discrete, so {agent.updates_per_transition} per env step there), "
            "SB3 SAC makes one per env step (`train_freq=1, gradient_steps=1`). So for the same env-step budget "
            f"SaS makes about {agent.updates_per_transition}/L updates per env step (L = mean subword length, "
            "Table 2).\n")


def write_report(grid: list[RunSpec], out: Path, *, grid_name: str, force: bool = False) -> list[Path]:
    """Write tables, figures, runs.csv and README.md under ``out``; returns the files written.

    Raises:
        SasError: the report would drop finished runs that runs.csv lists and this machine does not
            have (``force``: drop them).
    """
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    if grid_name != "quick":  # report every finished run of the full grid (the reduced grid is a subset)
        grid = build_grid("full")
    rep = Report(grid, out, grid_name)
    lost = rep.runs_lost()
    if lost and not force:
        msg = (f"{out / 'runs.csv'} lists {len(lost)} finished runs that are neither under {out / 'runs'} nor in "
               f"{out / 'archive'} here (e.g. {lost[0]}): the report would drop them. Report where they are, or "
               "pass --force to drop them")
        raise SasError(msg)
    rep.runs_csv()
    t1, hits, cov, t2, t3 = rep.table1(), rep.hits_table(), rep.coverage_table(), rep.table2(), rep.table3()
    ablation, demos, transfer = rep.study_table("ablation"), rep.study_table("demos"), rep.study_table("transfer")
    tables = {"settings.md": rep.study_table("settings"), "table1_success.md": t1, "table1c_training_goal_hits.md": hits, "table1b_coverage.md": cov, "table2_subword_length.md": t2,
              "table3_compute.md": t3, "ablation.md": ablation, "demo_quantity.md": demos, "transfer.md": transfer,
              "budget.md": rep.budget_table()}
    for name, text in tables.items():
        rep.write(name, text)
    heat, curves, skills = rep.heatmaps(), rep.curves(), rep.skill_renders()
    full = unique_runs(build_grid("full")) if grid_name != "quick" else []
    missing: dict[tuple[str, str], int] = defaultdict(int)
    for r in full:
        if not result_path(out, r).exists():
            missing[(r.group, f"{r.task.name} / {r.method} / {r.vocab.name if r.vocab else '-'}")] += 1
    text = narrative(rep, grid_name=grid_name, tables=tables, setup=_setup_text(rep), heatmaps=heat, curves=curves,
                     skills=skills, missing=missing)
    rep.write("README.md", text)
    return rep.written

