"""Where a grid keeps its files under ``<out>``, and the readers of a run's files.

``<out>/runs/`` is working data (checkpoints, logs, positions), not for git. A finished run is archived
under ``<out>/archive/<run_id>/`` for git (:mod:`sas_ros.experiments.archive`); where only the archived
copy of a result or a vocabulary exists, the paths below name that one.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

from sas_ros.errors import RunFileError
from sas_ros.experiments.grid import RunSpec, VocabSpec
from sas_ros.files import atomic_write

RESULT = "result.json"
POSITIONS = "positions.npy"
VISITS = "visits.npz"
"""In an archived run's folder: its positions binned (:meth:`MazeGeometry.binned`)."""
ARCHIVE = "archive"
SNAPSHOT = "snapshot.json"
"""In an unfinished run's archive folder: where it stood at its last checkpoint (step, evaluations, skill choice;
its visits so far beside it), so that a report still shows it once the machine holding the run is gone."""
RUNNING = "running.json"
"""In a run's folder while a worker trains it: the worker's pid and start time."""
STOP = "stop"
"""Under ``runs/``: while it exists, running runs checkpoint and stop, and no run starts (``experiments stop``)."""
SEGMENTS = "segments.jsonl"
"""In a run's folder: one line per start or resume, with the CPU model and the wall time it resumed from."""


def runs_dir(out: Path) -> Path:
    return out / "runs"


def archive_dir(out: Path) -> Path:
    return out / ARCHIVE


def _kept(working: Path, archived: Path) -> Path:
    """The working copy, else the archived one where only that exists, else where the working one goes."""
    return archived if not working.exists() and archived.exists() else working


def result_path(out: Path, run: RunSpec) -> Path:
    """The run's result file: under runs/, or the archive's where only that exists."""
    return _kept(runs_dir(out) / run.run_id / RESULT, archive_dir(out) / run.run_id / RESULT)


def vocab_path(out: Path, vocab: VocabSpec) -> Path:
    """The vocabulary's file (its build statistics beside it as ``.stats.json``): under runs/, or the archive's."""
    name = f"{vocab.name}.json"
    return _kept(runs_dir(out) / "vocabs" / name, archive_dir(out) / "vocabs" / name)


def write_json(path: Path, data: Any) -> None:  # noqa: ANN401
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, json.dumps(data, indent=1, default=float))


def read_json(path: Path) -> dict[str, Any]:
    """The JSON object in ``path`` (every file a grid keeps holds one); a file that holds none (truncated, not
    UTF-8, another JSON value) raises :class:`RunFileError` naming it and the way out: restore the archive's
    from git, or remove a working copy to have it written again."""
    try:
        data = json.loads(path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        problem = f"not readable JSON ({err})"
    else:
        if isinstance(data, dict):
            return data
        problem = f"a JSON {type(data).__name__}, not an object"
    raise RunFileError(f"{path}: {problem}; restore it from git or remove it to have it written again")


def dedupe_curve(rows: list[dict[str, float]]) -> list[dict[str, float]]:
    """One row per evaluation step, the last one written winning, in step order.

    A resumed trainer appends to progress.csv from its checkpoint, so evaluations an interrupted
    run logged after its last checkpoint appear twice; the rerun's row is the one that counts.
    """
    by_step = {row["step"]: row for row in rows}
    return [by_step[step] for step in sorted(by_step)]


def read_curve(csv_path: Path) -> list[dict[str, float]]:
    """A run's evaluations from its progress.csv (a running run's so far), one row per step; a column a
    row leaves empty (the agent's, where it has none) is left out of that row."""
    with csv_path.open() as f:
        return dedupe_curve([{k: float(v) for k, v in row.items() if v not in ("", None)}
                             for row in csv.DictReader(f)])
