"""PositionLog: the first steps' positions of a pipelined run, across a resume, and read while it runs."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sas_ros.experiments.recording import PositionLog, recorded_positions


def test_position_log_keeps_the_first_steps_and_cuts_back_to_a_resumed_checkpoint(tmp_path: Path) -> None:
    path = tmp_path / "positions.npy"
    xy = np.arange(40, dtype=np.float32).reshape(20, 2)
    log = PositionLog(path, limit=12)
    log(xy[:5])
    log(xy[5:9])  # killed here: the run's checkpoint was at step 5
    resumed = PositionLog(path, limit=12, resume_step=5)
    assert resumed.n == 5
    resumed(xy[5:9])  # the resumed run repeats steps 5.. exactly
    resumed(xy[9:20])
    assert resumed.done and not resumed.raw.exists()
    np.testing.assert_array_equal(np.load(path), xy[:12])
    again = PositionLog(path, limit=12, resume_step=3)  # a finished log is kept as it is
    again(xy)
    np.testing.assert_array_equal(np.load(path), xy[:12])


def test_a_running_logs_positions_so_far_are_its_whole_pairs(tmp_path: Path) -> None:
    path = tmp_path / "positions.npy"
    assert recorded_positions(path) is None
    xy = np.arange(40, dtype=np.float32).reshape(20, 2)
    log = PositionLog(path, limit=12)
    log(xy[:5])
    with log.raw.open("ab") as f:
        f.write(xy[5].tobytes()[:6])  # a pair being appended
    np.testing.assert_array_equal(recorded_positions(path), xy[:5])
    log.raw.write_bytes(log.raw.read_bytes()[:40])
    log(xy[5:20])
    np.testing.assert_array_equal(recorded_positions(path), xy[:12])  # finished: the saved file
