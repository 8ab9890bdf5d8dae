"""The headless trainer CLI end to end on PointMaze-UMaze with tiny budgets (wiring, logs, resume)."""

from __future__ import annotations

import csv
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from sas_ros.data.demos import Demonstrations, Episode
from sas_ros.rl.run_files import checkpoint_wall_s
from sas_ros.skills import VocabConfig, build_vocabulary
from sas_ros.tools import train

UMAZE = ["--env-id", "PointMaze_UMaze-v3", "--start-cell", "3,1", "--goal-cell", "1,1", "--max-episode-steps", "100"]
SMALL = ["--hidden", "32,32", "--batch-size", "32", "--learning-starts", "20", "--eval-episodes", "2",
         "--no-progress", "--threads", "1"]


@pytest.fixture
def vocab_path(tmp_path: Path) -> Path:
    rng = np.random.default_rng(0)
    directions = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    episodes = []
    for _ in range(6):
        acts = np.repeat(directions[rng.integers(4, size=20)], 5, axis=0) + rng.normal(0, 0.01, (100, 2))
        episodes.append(Episode(actions=acts, observations=rng.normal(size=(100, 8))))
    vocab = build_vocabulary(Demonstrations(tuple(episodes)), VocabConfig(k=4, n_max=12, n_min=6))
    return vocab.save(tmp_path / "vocab.json")


@pytest.mark.parametrize(("method", "loop"), [("sas", "pipeline"), ("primitives", "pipeline"), ("sas", "serial")])
def test_discrete_methods_train_log_and_resume(method: str, loop: str, vocab_path: Path, tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    log_dir = tmp_path / method
    args = ["--method", method, "--loop", loop, "--vocab", str(vocab_path), *UMAZE, *SMALL, "--eval-every", "300",
            "--log-dir", str(log_dir)]
    assert train.main([*args, "--total-steps", "300"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["method"] == method and summary["step"] >= 300 and 0.0 <= summary["success_rate"] <= 1.0
    assert train.main([*args, "--total-steps", "600", "--resume"]) == 0
    with (log_dir / "progress.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 2 and float(rows[1]["step"]) >= 600 and float(rows[1]["updates"]) > float(rows[0]["updates"])


def test_sb3_sac_baseline_runs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    args = ["--method", "sac", *UMAZE, *SMALL, "--eval-every", "100", "--log-dir", str(tmp_path / "sac")]
    assert train.main([*args, "--total-steps", "200"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["method"] == "sac" and summary["step"] == 200 and summary["updates"] > 0
    assert (tmp_path / "sac" / "sb3_sac.zip").exists()
    # The checkpoint's wall time includes writing the checkpoint, which the evaluation row's precedes.
    first_wall = checkpoint_wall_s(tmp_path / "sac")
    assert summary["wall_s"] <= first_wall < summary["wall_s"] + 30.0
    # Resumed, its wall time counts on from the first run's (an equal-time budget reads it).
    assert train.main([*args, "--total-steps", "300", "--resume"]) == 0
    resumed = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert resumed["step"] == 300 and resumed["wall_s"] <= checkpoint_wall_s(tmp_path / "sac") < resumed["wall_s"] + 30.0
    assert resumed["wall_s"] > first_wall
    # a stop file: it checkpoints, says so in one line and exits 3; resumed without it, it goes on
    stop = tmp_path / "stop"
    stop.touch()
    assert train.main([*args, "--total-steps", "500", "--resume", "--stop-file", str(stop)]) == 3
    assert "train: stopped at the checkpoint of step 400" in capsys.readouterr().err
    stop.unlink()
    assert train.main([*args, "--total-steps", "500", "--resume", "--stop-file", str(stop)]) == 0
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["step"] == 500


def test_missing_vocab_is_an_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert train.main(["--method", "sas", *UMAZE, "--log-dir", str(tmp_path)]) == 2
    assert "needs --vocab" in capsys.readouterr().err


def test_cells_and_step_limit_default_to_the_mazes() -> None:
    task, _, _ = train.configs(train.build_parser().parse_args(["--env-id", "AntMaze_UMaze-v5"]))
    assert (task.start_cell, task.goal_cell, task.max_episode_steps) == ((3, 1), (1, 1), 700)
    assert not task.include_cfrc_ext_in_observation  # D4RL's observation
    task, _, _ = train.configs(train.build_parser().parse_args([]))
    assert (task.env_id, task.start_cell, task.goal_cell, task.max_episode_steps) == ("PointMaze_Medium-v3", (6, 1), (1, 6), 600)
    args = ["--env-id", "PointMaze_Large-v3", "--start-cell", "none", "--goal-cell", "default", "--max-episode-steps", "9"]
    task, _, _ = train.configs(train.build_parser().parse_args(args))
    assert (task.start_cell, task.goal_cell, task.max_episode_steps) == (None, (1, 10), 9)


def test_an_unknown_maze_is_a_one_line_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert train.main(["--method", "sac", "--env-id", "AntMaze_Huge-v5", "--log-dir", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err == "train: error: env_id 'AntMaze_Huge-v5': Environment `AntMaze_Huge` doesn't exist. Did you mean: `AntMaze_Large`?\n"


@pytest.mark.slow
def test_a_sigkilled_run_resumes_to_the_uninterrupted_result(vocab_path: Path, tmp_path: Path) -> None:
    args = ["--method", "sas", "--vocab", str(vocab_path), *UMAZE, *SMALL, "--eval-every", "500",
            "--total-steps", "2000", "--checkpoint-every", "750", "--no-tensorboard"]
    command = [sys.executable, "-m", "sas_ros.tools.train", *args]
    whole = subprocess.run([*command, "--log-dir", str(tmp_path / "whole")], capture_output=True, text=True,  # noqa: S603
                           timeout=240, check=True)
    split = tmp_path / "split"
    checkpoint = split / "checkpoint.pt"
    proc = subprocess.Popen([*command, "--log-dir", str(split)], stdout=subprocess.PIPE, stderr=subprocess.PIPE)  # noqa: S603
    deadline = time.monotonic() + 240
    while not checkpoint.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert proc.poll() is None, "the run ended before its first checkpoint"
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=30)
    resumed = subprocess.run([*command, "--log-dir", str(split), "--resume"], capture_output=True, text=True,  # noqa: S603
                             timeout=240, check=True)
    last = [json.loads(r.stdout.strip().splitlines()[-1]) for r in (whole, resumed)]
    for summary in last:
        summary.pop("wall_s")
        summary.pop("sps")
    assert last[0] == last[1]
    assert (tmp_path / "whole" / "progress.csv").read_text().splitlines()[-1].split(",")[:6] == (
        split / "progress.csv").read_text().splitlines()[-1].split(",")[:6]


@pytest.mark.parametrize("loop", ["pipeline", "serial"])
def test_resume_refuses_a_damaged_checkpoint_in_one_line(loop: str, vocab_path: Path, tmp_path: Path,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    from sas_ros.rl import SacDiscrete

    checkpoint = tmp_path / "run" / "checkpoint.pt"
    checkpoint.parent.mkdir()
    SacDiscrete(4, 6).save(checkpoint)
    data = bytearray(checkpoint.read_bytes())
    for i in np.random.default_rng(0).choice(len(data), size=20, replace=False):
        data[i] ^= 0xFF
    checkpoint.write_bytes(bytes(data))
    args = ["--method", "sas", "--loop", loop, "--vocab", str(vocab_path), *UMAZE, *SMALL, "--total-steps", "100",
            "--log-dir", str(checkpoint.parent), "--resume"]
    assert train.main(args) == 2
    assert capsys.readouterr().err == (f"train: error: {checkpoint} is damaged: its content no longer matches the "
                                       "sha256 it carries (changed or corrupted since); not loaded\n")
