"""A run that finished but cannot be archived is named in one line and left for the next try; the grid goes on."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sas_ros.experiments.grid import build_grid
from sas_ros.experiments.archive import archive_finished
from sas_ros.experiments.layout import archive_dir, result_path, runs_dir


def test_a_run_that_cannot_be_archived_is_named_and_skipped(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = next(r for r in build_grid("quick") if r.method == "sas-dist")
    folder = runs_dir(tmp_path) / run.run_id
    folder.mkdir(parents=True)
    (folder / "result.json").write_text(json.dumps({"run_id": run.run_id, "curve": []}))
    (runs_dir(tmp_path) / "vocabs").mkdir()
    (runs_dir(tmp_path) / "vocabs" / f"{run.vocab.name}.json").write_text("{not json")  # type: ignore[union-attr]
    assert archive_finished(tmp_path, [run]) == []
    out = capsys.readouterr().out
    lines = out.splitlines()  # the vocabulary, then the run that needs it
    assert len(lines) == 2 and lines[0].startswith(f"{run.vocab.name}: not archived (SkillVocabError")  # type: ignore[union-attr]
    assert lines[1].startswith(f"{run.run_id}: not archived (SkillVocabError")
    assert not (archive_dir(tmp_path) / run.run_id / "result.json").exists()
    assert result_path(tmp_path, run) == folder / "result.json"  # still finished: the grid skips it


def test_an_unfinished_runs_snapshot_outlives_its_run_folder(tmp_path: Path) -> None:
    """What a report shows of a running run (its evaluations, skill choice and visits so far) is kept in
    the archive, and read from there once the machine that ran it, and the run folder, are gone."""
    import shutil

    import numpy as np

    from sas_ros.experiments.grid import TASKS
    from sas_ros.experiments.paper_report import PaperReport
    from sas_ros.experiments.archive import archive_snapshots, load_snapshot, load_visits
    from sas_ros.experiments.inputs import ensure_vocab
    from sas_ros.experiments.layout import POSITIONS
    from sas_ros.rl import ReplayBuffer, SacConfig, SacDiscrete
    from sas_ros.skills import Vocabulary

    run = next(r for r in build_grid("quick") if r.method == "sas-dist")
    assert run.vocab is not None
    n_skills = len(Vocabulary.load(ensure_vocab(tmp_path, run.vocab, TASKS)).skills)
    folder = runs_dir(tmp_path) / run.run_id
    folder.mkdir(parents=True)
    agent = SacDiscrete(4, n_skills, SacConfig(hidden=(16, 16)), seed=0)
    replay = ReplayBuffer(4, 100, seed=0)
    rng = np.random.default_rng(0)
    for _ in range(50):
        replay.add(rng.normal(size=4), int(rng.integers(n_skills)), 0.0, 0.9, rng.normal(size=4))
    agent.save(folder / "checkpoint.pt", replay)
    (folder / "checkpoint.json").write_text(json.dumps({"step": 400, "transitions": 50}))
    (folder / "progress.csv").write_text("step,episodes,updates,success_rate,mean_return,mean_length,wall_s\n"
                                         "300,2,10,0.0,0.0,150.0,1.5\n")
    xy = rng.uniform(-1.0, 1.0, size=(400, 2)).astype(np.float32)
    np.save(folder / POSITIONS, xy)
    [kept] = archive_snapshots(tmp_path, [run])
    before = load_visits(tmp_path, run)
    shutil.rmtree(folder)

    snapshot = load_snapshot(tmp_path, run)
    assert snapshot is not None and snapshot["step"] == 400 and snapshot["curve"][0]["step"] == 300
    assert snapshot["skill_choice"]["steps_per_decision"] == 8.0
    after = load_visits(tmp_path, run)
    assert before is not None and after is not None and after.steps == before.steps == 400
    assert not result_path(tmp_path, run).exists()  # a snapshot is no finished run
    report = PaperReport([run], tmp_path, "quick")
    assert report.curves_of(run.task.name) == {run.run_id: snapshot["curve"]}
    assert "at 400 (snapshot)" in report.skill_choices()
    assert kept == archive_dir(tmp_path) / run.run_id


def test_a_curve_reads_progress_rows_written_before_and_after_the_agent_columns(tmp_path: Path) -> None:
    """A run resumed under a trainer that logs the agent's temperature and entropy keeps its older rows,
    whose cells for those columns are empty: each row has the columns it has values for."""
    from sas_ros.experiments.layout import read_curve
    from sas_ros.rl.trainer import EVAL_FIELDS, RunLogger

    old = tmp_path / "progress.csv"
    old.write_text("step,episodes,updates,success_rate,mean_return,mean_length,wall_s\n"
                   "100000,10,900,0.0,0.0,700.0,300.0\n200000,20,1900,0.0,0.0,700.0,600.0\n")
    logger = RunLogger(tmp_path, tensorboard=False, resume_step=150_000)
    logger.evaluation({"step": 200_000, "episodes": 21, "updates": 1950, "success_rate": 0.1, "mean_return": 0.1,
                       "mean_length": 650.0, "wall_s": 610.0, "alpha": 0.02, "policy_entropy": float("nan")})
    logger.close()
    assert old.read_text().splitlines()[0] == ",".join(EVAL_FIELDS)
    first, second = read_curve(old)
    assert "alpha" not in first and first["success_rate"] == 0.0
    assert second["alpha"] == 0.02 and "policy_entropy" not in second and second["episodes"] == 21


def test_an_equal_time_baseline_takes_the_wall_time_of_its_own_groups_sas_row_with_its_seed(tmp_path: Path) -> None:
    """The paper's baselines borrow the paper rows' time, D4RL's ant's borrow its own SaS-dist rows', seed by seed."""
    from sas_ros.errors import ConfigError
    from sas_ros.experiments.runner import equal_time_budget

    grid = build_grid("paper")
    for run, wall in ((r, 1000.0 * (r.seed + 1)) for r in grid
                      if r.method == "sas-dist" and r.group in ("paper", "d4rl-ant") and r.seed < 2
                      and r.task.name in ("antmaze-umaze-diverse", "antmaze-umaze-d4rl")):
        folder = archive_dir(tmp_path) / run.run_id
        folder.mkdir(parents=True)
        (folder / "result.json").write_text(json.dumps({"run_id": run.run_id, "spec": run.to_dict(),
                                                        "train_wall_s": wall + (0 if run.group == "paper" else 7)}))
    for seed in (0, 1):
        baseline = next(r for r in grid if r.group == "baselines" and r.equal_time_as and r.seed == seed)
        d4rl = next(r for r in grid if r.group == "d4rl-ant" and r.equal_time_as and r.seed == seed)
        assert equal_time_budget(tmp_path, baseline) == 1000.0 * (seed + 1)
        assert equal_time_budget(tmp_path, d4rl) == 1000.0 * (seed + 1) + 7
    unpaired = next(r for r in grid if r.group == "d4rl-ant" and r.equal_time_as and r.seed == 2)
    with pytest.raises(ConfigError, match="no finished d4rl-ant run of sas-dist on antmaze-umaze-d4rl with seed 2"):
        equal_time_budget(tmp_path, unpaired)


def test_a_run_resumed_on_other_machines_keeps_each_segments_cpu_and_wall_span(tmp_path: Path,
                                                                               monkeypatch: pytest.MonkeyPatch) -> None:
    from sas_ros.experiments import runner

    def start(cpu: str, checkpoint_wall: float | None) -> list[dict[str, object]]:
        monkeypatch.setattr(runner, "cpu_model", lambda: cpu)
        if checkpoint_wall is not None:
            (tmp_path / "checkpoint.json").write_text(json.dumps({"step": 1, "wall_s": checkpoint_wall}))
        return runner._start_segment(tmp_path, "sas-dist", "onednn" if cpu == "C" else "torch", 2)  # noqa: SLF001

    assert [(s["cpu_model"], s["from_wall_s"], s["to_wall_s"]) for s in start("A", None)] == [("A", 0.0, None)]
    start("B", 100.0)
    # killed again before its next checkpoint: B's first try was redone from the same checkpoint
    segments = start("C", 100.0)
    assert [(s["cpu_model"], s["from_wall_s"], s["to_wall_s"]) for s in segments] == [("A", 0.0, 100.0),
                                                                                     ("C", 100.0, None)]
    assert [s["matmuls"] for s in segments] == ["torch", "onednn"]  # each segment's learner kernels
    assert runner.run_cpu_models({"segments": segments}) == {"A", "C"}
    assert runner.run_cpu_models({"cpu_model": "A"}) == {"A"}  # a result from before segments
