"""The files a training run leaves in its folder, named once, and the readers that need no trainer.

Both SAC-discrete trainers write :data:`CHECKPOINT` (agent and replay) and :data:`PROGRESS`; the
pipelined loop writes :data:`CHECKPOINT_SUMMARY` beside its checkpoint, and SB3 SAC writes
:data:`SB3_CHECKPOINT`, :data:`SB3_REPLAY` and :data:`SB3_WALL`. Standard library only, so
``experiments status`` and the reports read where a run stands without importing torch or SB3.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

CHECKPOINT = "checkpoint.pt"
CHECKPOINT_SUMMARY = "checkpoint.json"
"""The pipelined loop's step, episodes, wall time, updates and transitions as of :data:`CHECKPOINT`."""
PROGRESS = "progress.csv"
SB3_CHECKPOINT = "sb3_sac.zip"
SB3_REPLAY = "sb3_sac.replay.pkl"
SB3_WALL = "sb3_wall.json"
"""SB3 SAC's training wall time and steps as of its last checkpoint (SB3's files keep no wall time)."""


def checkpoint_summary(run_dir: str | Path) -> dict[str, Any] | None:
    """Where the run in ``run_dir`` stands at its last checkpoint (at least ``step`` and ``wall_s``): the
    pipelined loop's summary, else SB3 SAC's wall file; None before its first checkpoint."""
    for name in (CHECKPOINT_SUMMARY, SB3_WALL):
        path = Path(run_dir) / name
        if path.exists():
            summary: dict[str, Any] = json.loads(path.read_text())
            return summary
    return None


def checkpoint_wall_s(run_dir: str | Path) -> float:
    """The training wall time the run in ``run_dir`` resumes from, resumed runs' time included (0 before its
    first checkpoint)."""
    summary = checkpoint_summary(run_dir)
    return float(summary["wall_s"]) if summary is not None else 0.0
