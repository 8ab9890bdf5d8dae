"""The README's main job, `demo`, as a user runs it: the default graph on the bundled bag, for a short while."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from sas_ros.data.run_summary import summarize_run


@pytest.mark.slow
def test_the_demo_runs_the_default_graph_on_the_bundled_bag(tmp_path: Path) -> None:
    result = subprocess.run(  # noqa: S603
        [sys.executable, "-m", "sas_ros.tools.demo", "--duration", "20", "--runs", str(tmp_path)],
        capture_output=True, text=True, timeout=240, check=False,
    )
    output = result.stdout + result.stderr
    assert result.returncode == 0, output[-4000:]
    assert "=== sas_ros demo summary ===" in result.stdout and "(missing)" not in result.stdout, output[-4000:]
    (run_dir,) = tmp_path.iterdir()
    for name in ("bag", "vocabulary.json", "learner.ckpt", "learner.policy.npz", "summary.png", "summary.json"):
        assert (run_dir / name).exists(), f"{name} missing: {output[-3000:]}"
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["env_steps"] > 0 and summary["skills_executed"] > 0 and summary["episodes"] >= 1, summary
    assert summary["skill_count"] > 0
    assert summarize_run(run_dir / "bag").env_steps == summary["env_steps"]  # the summary is the bag's
