"""``experiments stop``: a grid's running runs checkpoint and stop, no run starts, and ``experiments run`` goes on."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest

from sas_ros.errors import TrainingStoppedError
from sas_ros.experiments.grid import TASKS, build_grid
from sas_ros.experiments.inputs import ensure_vocab
from sas_ros.experiments.layout import STOP, result_path, runs_dir
from sas_ros.experiments.runner import execute, run_grid, running_run_ids
from sas_ros.experiments.walks import kept_walks, policy_walk_name
from sas_ros.tools.experiments import main


def test_a_stopped_run_keeps_its_checkpoint_and_the_next_grid_run_finishes_it(tmp_path: Path,
                                                                              capsys: pytest.CaptureFixture[str]) -> None:
    quick = next(r for r in build_grid("quick") if r.method == "sas-freq" and r.group == "main")
    run = replace(quick, task=replace(quick.task, budget=4_000))  # a few rounds of ~21-step skills
    assert run.vocab is not None
    ensure_vocab(tmp_path, run.vocab, TASKS)
    assert main(["stop", "--out", str(tmp_path), "--wait"]) == 0  # nothing running: it returns at once
    out = capsys.readouterr().out
    assert "0 running runs checkpoint and stop" in out and "no run is running" in out
    assert (runs_dir(tmp_path) / STOP).exists()

    with pytest.raises(TrainingStoppedError, match="stopped at the checkpoint of step"):
        execute(run, tmp_path)  # stops after its first round, at a checkpoint
    assert json.loads((runs_dir(tmp_path) / run.run_id / "checkpoint.json").read_text())["step"] > 0
    assert not result_path(tmp_path, run).exists() and running_run_ids(tmp_path) == []

    summary = run_grid([run], tmp_path)  # asked to run: the request from before is dropped, the run goes on
    assert "a stop request from before" in capsys.readouterr().out and not (runs_dir(tmp_path) / STOP).exists()
    assert summary["stopped"] == [] and summary["failed"] == []
    assert json.loads(result_path(tmp_path, run).read_text())["final"]["step"] >= run.task.budget
    # finished, it was walked from the start cell while its weights were there, with no grid stop needed
    assert (run.task.name, policy_walk_name(run)) in {key[:2] for key in kept_walks(tmp_path)}


def test_a_bfloat16_run_waits_for_a_cpu_that_has_bfloat16_natively(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                                   capsys: pytest.CaptureFixture[str]) -> None:
    quick = next(r for r in build_grid("quick") if r.method == "sas-freq" and r.group == "main")
    run = replace(quick, agent=replace(quick.agent, matmul_dtype="bfloat16"))
    monkeypatch.setattr("sas_ros.rl.bfloat16_emulated", lambda device: device == "cpu")
    summary = run_grid([run], tmp_path)
    assert summary["deferred"] == [run.run_id] and summary["ran"] == 0 and summary["failed"] == []
    assert "1 bfloat16 runs deferred: this CPU emulates bfloat16" in capsys.readouterr().out
    assert not (runs_dir(tmp_path) / run.run_id).exists()
