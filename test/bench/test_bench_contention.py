"""bench/contention.py --physics-only: MuJoCo alone on one core, then on each core at once."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "bench"


def test_physics_only_times_one_simulator_then_one_per_core() -> None:
    command = [sys.executable, str(BENCH / "contention.py"), "--physics-only", "--physics-window", "0.3"]
    done = subprocess.run(command, capture_output=True, text=True, timeout=300, check=True)  # noqa: S603
    result = json.loads(done.stdout.strip().splitlines()[-1])
    cores = min(len(os.sched_getaffinity(0)), 2)
    assert result["physics_env_steps_per_s_one"] > 0
    assert len(result["physics_env_steps_per_s_each_of_two"]) == cores
    assert all(rate > 0 for rate in result["physics_env_steps_per_s_each_of_two"])
    ratio = sum(result["physics_env_steps_per_s_each_of_two"]) / result["physics_env_steps_per_s_one"]
    assert result["physics_two_over_one"] == pytest.approx(ratio, rel=1e-3)
    assert "env_steps_per_s_tuned_idle" not in result  # the learner windows are skipped
