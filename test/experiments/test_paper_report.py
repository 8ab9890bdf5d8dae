"""The paper report's verdicts: how a grid row's success is judged against the paper's claim."""

from __future__ import annotations

from pathlib import Path

import pytest

from sas_ros.experiments.grid import build_grid
from sas_ros.experiments.paper_report import TABLE1_GROUPS, PaperReport, _run_label, _verdict


def test_a_success_claim_agrees_at_or_above_the_papers_rate_and_is_partly_met_below_it() -> None:
    assert _verdict([0.98], 1, paper=0.76) == "agrees: ours 0.98 against the paper's 0.76"
    assert _verdict([0.6], 1, paper=0.76).startswith("agrees")  # within the margin below
    assert _verdict([0.2, 0.4], 2, paper=0.76).startswith("partly")
    assert _verdict([0.0, 0.0], 2, paper=0.76).startswith("disagrees")


def test_a_failure_claim_agrees_only_near_zero() -> None:
    assert _verdict([0.0, 0.1], 2, paper=0.0).startswith("agrees")
    assert _verdict([0.5], 1, paper=0.0).startswith("disagrees")


def test_a_verdict_says_how_many_runs_it_rests_on() -> None:
    assert _verdict([], 3, paper=0.76) == "pending: no run finished"
    assert _verdict([0.98], 3, paper=0.76).endswith("(so far: 1 of 3 runs)")


def test_a_verdict_of_several_runs_shows_each_so_that_a_split_is_seen() -> None:
    assert _verdict([0.98, 0.0], 3, paper=0.76) == ("partly: ours 0.49 (runs: 0.98, 0.00) against the paper's 0.76 "
                                                    "(so far: 2 of 3 runs)")
    assert _verdict([0.0] * 6, 6, paper=0.0) == "agrees: ours 0.00 against the paper's 0.00"  # no split to show


def test_an_equal_time_baselines_budget_says_when_it_ran_on_another_cpu(tmp_path: Path) -> None:
    grid = build_grid("paper")
    sas = next(r for r in grid if r.group == "d4rl-ant" and r.method == "sas-dist" and r.seed == 0)
    baselines = [r for r in grid if r.group == "d4rl-ant" and r.method == "sac-discrete" and r.takes_time_from(sas)]
    rep = PaperReport(grid, tmp_path, "paper")
    rep.results = {sas.run_id: {"cpu_model": "AMD EPYC", "final": {"step": 2_000_000}}}
    assert rep.budget(baselines) == "— (= its seed's SaS-dist CPU time)"
    rep.results[baselines[0].run_id] = {"cpu_model": "AMD EPYC", "final": {"step": 800_000}}
    assert rep.budget(baselines) == "800,000 env steps reached (= its seed's SaS-dist CPU time)"
    rep.results[baselines[0].run_id]["cpu_model"] = "AMD EPYC (family 26 model 2, AVX-512)"
    assert rep.budget(baselines) == ("800,000 env steps reached (= its seed's SaS-dist CPU time; "
                                     "1 of them on another CPU than it)")
    # on the SaS run's CPU at the end, but resumed there after a part on another one
    rep.results[baselines[0].run_id] = {"cpu_model": "AMD EPYC", "final": {"step": 800_000},
                                        "segments": [{"cpu_model": "AMD EPYC (family 26 model 2, AVX-512)"},
                                                     {"cpu_model": "AMD EPYC"}]}
    assert rep.budget(baselines).endswith("1 of them on another CPU than it)")


def test_a_figure_labels_each_run_by_method_seed_and_group_so_that_runs_of_one_figure_differ() -> None:
    grid = build_grid("paper")
    umaze_d4rl = [r for r in grid if r.task.name == "antmaze-umaze-d4rl"]
    labels = [_run_label(r) for r in umaze_d4rl]
    assert len(set(labels)) == len(labels)
    assert "SaS-dist s0" in labels  # the paper's settings go unlabelled
    assert {"SaS-dist s0 (d4rl-ant)", "SAC-discrete s2 (d4rl-ant, eq. time)"} <= set(labels)
    baselines = [_run_label(r) for r in grid if r.group == "baselines" and r.method == "sac" and r.seed == 1]
    assert sorted(baselines) == ["SAC (SB3) s1", "SAC (SB3) s1 (eq. time)"]


def test_table_1_has_a_row_per_setting_of_its_groups_and_no_other(tmp_path: Path) -> None:
    grid = build_grid("paper")
    table, finals = PaperReport(grid, tmp_path, "paper").success_table()
    rows = {(r.group, r.task.name, r.method, r.variant) for r in grid if r.group in TABLE1_GROUPS}
    assert set(finals) == {"/".join(key) for key in rows}
    assert all(values == [] for values, _ in finals.values())  # nothing finished: every row pending
    assert table.count("pending (0 of") == len(rows)
    assert "exploration" not in table and "(paper, paper settings) | antmaze-umaze-d4rl |" in table


def test_a_grid_file_that_holds_no_json_object_is_named_in_one_line(tmp_path: Path) -> None:
    from sas_ros.errors import RunFileError
    from sas_ros.experiments.layout import read_json

    path = tmp_path / "result.json"
    for content, problem in ((b'{"run_id": "x", "curve": [', "not readable JSON"), (b"\xff\xfe{", "not readable JSON"),
                             (b"[1, 2]", "a JSON list, not an object")):
        path.write_bytes(content)
        with pytest.raises(RunFileError) as err:
            read_json(path)
        assert str(err.value).startswith(f"{path}: {problem}") and "\n" not in str(err.value)
    path.write_text('{"run_id": "x"}')
    assert read_json(path) == {"run_id": "x"}


def test_a_corrupt_result_stops_the_report_with_a_line_naming_it(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A finished run is never dropped in silence: its unreadable result is an error, not a pending row."""
    from sas_ros.experiments.layout import RESULT, archive_dir
    from sas_ros.tools.experiments import main

    run = next(r for r in build_grid("paper") if r.group == "d4rl-ant" and r.method == "sas-dist")
    path = archive_dir(tmp_path) / run.run_id / RESULT
    path.parent.mkdir(parents=True)
    path.write_text('{"run_id": "%s", "curve": [{"step": 1' % run.run_id)  # cut off mid-write by a full disk
    assert main(["report", "--grid", "paper", "--out", str(tmp_path)]) == 2
    [line] = capsys.readouterr().err.splitlines()
    assert line.startswith(f"experiments: error: {path}: not readable JSON")
    path.write_text('{"run_id": "%s"}' % run.run_id)  # JSON, but no evaluations
    assert main(["report", "--grid", "paper", "--out", str(tmp_path)]) == 2
    [line] = capsys.readouterr().err.splitlines()
    assert line.startswith(f"experiments: error: {path}: not a run's result (no evaluation curve")
