"""Smoke test of the whole experiment pipeline: ``experiments run --quick`` into tmp_path, then again."""

from __future__ import annotations

import csv
import json
import re
import shutil
from pathlib import Path

import pytest

from sas_ros.experiments.grid import build_grid, select, unique_runs
from sas_ros.experiments.walks import load_walks, policy_walk_name, walks_dir
from sas_ros.tools.experiments import main

NUMBER = re.compile(r"\d+\.\d+ ± \d+\.\d+ \(n=\d+\)")


@pytest.mark.slow
def test_quick_grid_writes_tables_figures_and_resumes(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "results"
    # Every method, one ablation/demo/transfer variant each, tiny budgets, one seed, two processes.
    assert main(["run", "--out", str(out), "--quick", "--jobs", "2"]) == 0
    first = capsys.readouterr().out
    n_runs = len(unique_runs(build_grid("quick")))
    assert f"{n_runs} runs: 0 finished (skipped), {n_runs} to run" in first
    assert "total runtime" in first

    table1 = (out / "table1_success.md").read_text()
    for label in ("SaS-dist", "SaS-freq", "SAC-discrete", "SAC (SB3)"):
        row = next(line for line in table1.splitlines() if line.startswith(f"| {label} |"))
        assert NUMBER.search(row), row
    for name in ("table1b_coverage.md", "table3_compute.md", "ablation.md", "demo_quantity.md", "transfer.md"):
        assert NUMBER.search((out / name).read_text()), name
    assert re.search(r"\d+\.\d ± \d+\.\d \(16 skills", (out / "table2_subword_length.md").read_text())
    with (out / "runs.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(build_grid("quick"))  # the studies' default variants reuse the main runs
    for r in rows:  # every run learned: a SaS run whose skills outlast the budget's decisions would not
        assert 0.0 <= float(r["final_success"]) <= 1.0 and float(r["train_wall_s"]) > 0 and int(r["updates"]) > 0, r
    assert {r["method"] for r in rows} == {"sas-dist", "sas-freq", "sac-discrete", "sac"}
    for fig in ("heatmap_pointmaze-medium.png", "heatmap_pointmaze-medium_sas-dist_seeds.png",
                "curve_pointmaze-medium.png", "skills_pointmaze-medium-dist.png", "skills_pointmaze-medium-freq.png"):
        data = (out / "figures" / fig).read_bytes()
        assert data.startswith(b"\x89PNG") and len(data) > 5_000, fig
    readme = (out / "README.md").read_text()
    assert "## Comparison with the paper" in readme and "figures/heatmap_pointmaze-medium.png" in readme

    # Every finished run is archived as it finishes: result (with its skill choice), binned visits.
    for run in unique_runs(build_grid("quick")):
        kept = json.loads((out / "archive" / run.run_id / "result.json").read_text())
        assert kept["run_id"] == run.run_id and kept["curve"]
        assert (out / "archive" / run.run_id / "visits.npz").stat().st_size > 0
        if run.method.startswith("sas-"):
            assert kept["skill_choice"]["steps_per_decision"] >= 1.0
    # and each discrete run's final policy walked from the start cell
    walked = {w.actions for w, _ in load_walks(walks_dir(out))}
    assert {policy_walk_name(r) for r in unique_runs(build_grid("quick")) if r.method != "sac"} <= walked
    assert main(["archive", "--out", str(out), "--grid", "reduced"]) == 0  # nothing left to archive

    # A new machine: the working runs are gone, the archive (in git) is there. Every run counts as
    # finished, and the report reads the same numbers back.
    coverage = (out / "table1b_coverage.md").read_text()
    shutil.rmtree(out / "runs")
    capsys.readouterr()
    assert main(["run", "--out", str(out), "--quick"]) == 0
    second = capsys.readouterr().out
    assert f"{n_runs} runs: {n_runs} finished (skipped), 0 to run" in second
    assert not (out / "runs" / "vocabs").exists()  # the archived vocabularies are used as built
    assert (out / "table1_success.md").read_text() == table1
    assert (out / "table1b_coverage.md").read_text() == coverage  # the bins keep every visited cell
    only = select(build_grid("quick"), ["sac"])
    assert {r.method for r in only} == {"sac"}


def test_run_ids_name_the_agent_settings_and_precision() -> None:
    """Runs under other SAC-discrete settings never share a run directory (resume would mix them)."""
    from sas_ros.experiments.grid import SETTINGS_VARIANTS, build_grid

    settings = [run for run in build_grid("full") if run.group == "settings"]
    ids = {run.run_id for run in settings}
    assert len(ids) == len(settings) == 3 * len(SETTINGS_VARIANTS)
    bf16 = [run for run in settings if run.agent.matmul_dtype == "bfloat16"]
    assert bf16 and all(run.run_id.endswith(f"__te0.2-a0.05-u8-bfloat16__s{run.seed}") for run in bf16)
