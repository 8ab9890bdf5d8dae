"""A paired grid: two runs side by side on a core each, except those whose wall time is a budget or spends one."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest

from sas_ros.errors import ConfigError
from sas_ros.experiments.grid import build_grid
from sas_ros.experiments.layout import SEGMENTS, result_path, runs_dir
from sas_ros.experiments.runner import next_start, run_grid, run_order, timing_runs


def test_the_runs_an_equal_compute_budget_ties_run_alone() -> None:
    paper = build_grid("paper")
    alone = timing_runs(paper)
    by_id = {r.run_id: r for r in paper}
    equal_time = [r for r in paper if r.equal_time_as is not None]
    assert equal_time and all(r.run_id in alone for r in equal_time)
    references = {o.run_id for r in equal_time for o in paper if r.takes_time_from(o)}
    assert references and references <= alone
    assert alone == references | {r.run_id for r in equal_time}  # nothing else
    assert all(by_id[i].method == "sas-dist" and by_id[i].seed < 3 for i in references)  # baselines have 3 seeds
    assert any(r.method == "sas-dist" and r.group == "paper" and r.seed == 4 and r.run_id not in alone for r in paper)


def test_two_free_runs_start_together_and_a_tied_one_waits_for_the_machine() -> None:
    paper = build_grid("paper")
    alone = timing_runs(paper)
    free = [r for r in paper if r.run_id not in alone and r.equal_time_as is None]
    tied = next(r for r in paper if r.run_id in alone and r.equal_time_as is None)  # a reference: ready at once
    a, b = free[:2]
    assert next_start([a, b], [], alone) is a
    assert next_start([b], [a], alone) is b
    assert next_start([tied, b], [a], alone) is None  # the machine drains first
    assert next_start([tied], [], alone) is tied
    assert next_start([a], [tied], alone) is None
    assert next_start([a, b], [a], set()) is a  # no pairing: the next ready run, as before


def test_a_paired_grid_starts_a_ranks_lone_runs_first_and_keeps_the_order_within_each_kind() -> None:
    paper = build_grid("paper")
    alone = timing_runs(paper)
    order = run_order(paper, alone)
    assert sorted(r.run_id for r in order) == sorted(r.run_id for r in paper)
    assert [r.rank for r in order] == sorted(r.rank for r in order)  # ranks first, as unpaired
    for rank in {r.rank for r in paper}:
        kinds = [r.run_id in alone for r in order if r.rank == rank]
        assert kinds == sorted(kinds, reverse=True)  # the lone runs, then the free ones
        for lone in (True, False):
            same = [r for r in order if r.rank == rank and (r.run_id in alone) == lone]
            assert same == [r for r in run_order(paper) if r in same]  # seed by seed, as unpaired
    assert run_order(paper) == sorted(paper, key=lambda r: r.priority)


def test_a_paired_grid_trains_its_free_runs_on_a_core_each(tmp_path: Path) -> None:
    quick = [r for r in build_grid("quick") if r.group == "main" and r.method in ("sas-freq", "sas-dist")]
    runs = [replace(r, task=replace(r.task, budget=300)) for r in quick]
    assert len(runs) == 2
    summary = run_grid(runs, tmp_path, pair=True)
    assert summary["failed"] == [] and summary["ran"] == 2
    starts, ends = [], []
    for run in runs:
        assert json.loads(result_path(tmp_path, run).read_text())["cores"] == 1
        lines = (runs_dir(tmp_path) / run.run_id / SEGMENTS).read_text().splitlines()
        assert [json.loads(line)["cores"] for line in lines] == [1]
        starts.append(json.loads(lines[0])["started"])
        ends.append(result_path(tmp_path, run).stat().st_mtime)
    assert max(starts) < min(ends)  # side by side: the second started before the first finished
    with pytest.raises(ConfigError, match="pair sets the workers itself"):
        run_grid(runs, tmp_path, pair=True, jobs=2)
