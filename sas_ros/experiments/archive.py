"""The archive, for git: what a grid keeps of each run once its machine is gone.

A finished run is archived under ``<out>/archive/<run_id>/``: its result with the skill choice of its
final policy, and its visited positions binned. A grid spans more sittings than one machine keeps its run
folders, so the archive is what later sittings (and the report) start from: an archived run counts as
finished, and an archived vocabulary is used as built.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from dataclasses import asdict, replace
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from sas_ros.errors import SasError
from sas_ros.experiments.geometry import MazeGeometry, Visits
from sas_ros.experiments.grid import RunSpec, VocabSpec, unique_runs
from sas_ros.experiments.layout import (POSITIONS, RESULT, SNAPSHOT, VISITS, archive_dir, read_curve, read_json,
                                        result_path, runs_dir, vocab_path, write_json)
from sas_ros.experiments.recording import recorded_positions
from sas_ros.machine import cpu_model
from sas_ros.rl.run_files import CHECKPOINT_SUMMARY, PROGRESS


def archive_run(out: Path, run: RunSpec) -> Path:
    """Archive a finished run: its result with its final policy's skill choice (SaS), its visits binned,
    and its vocabulary. Returns the run's archive folder."""
    from sas_ros.experiments.diagnosis import skill_choice  # noqa: PLC0415 - loads torch
    from sas_ros.skills import Vocabulary  # noqa: PLC0415

    run_dir = runs_dir(out) / run.run_id
    result = read_json(run_dir / RESULT)
    folder = archive_dir(out) / run.run_id
    folder.mkdir(parents=True, exist_ok=True)
    if run.vocab is not None:
        built = Vocabulary.load(archive_vocab(out, run.vocab))
        if run.method.startswith("sas-") and "skill_choice" not in result:
            choice = skill_choice(run_dir, [s.length for s in built.skills])
            result["skill_choice"] = None if choice is None else asdict(choice)
    positions = run_dir / POSITIONS
    if positions.exists():
        _save_visits(folder, run, np.load(positions))
    write_json(folder / RESULT, result)  # last: a folder with its result is complete
    (folder / SNAPSHOT).unlink(missing_ok=True)
    return folder


def _save_visits(folder: Path, run: RunSpec, xy: np.ndarray) -> None:
    MazeGeometry(run.task).binned(Visits.of(xy)).save(folder / VISITS)


def archive_snapshot(out: Path, run: RunSpec) -> Path:
    """Archive where an unfinished run stands at its last checkpoint (:data:`SNAPSHOT`, its visits so far)."""
    from sas_ros.experiments.diagnosis import skill_choice  # noqa: PLC0415 - loads torch
    from sas_ros.skills import Vocabulary  # noqa: PLC0415

    run_dir = runs_dir(out) / run.run_id
    meta = json.loads((run_dir / CHECKPOINT_SUMMARY).read_text())
    folder = archive_dir(out) / run.run_id
    folder.mkdir(parents=True, exist_ok=True)
    snapshot: dict[str, Any] = {"run_id": run.run_id, "step": meta["step"], "cpu_model": cpu_model(),
                                "curve": read_curve(run_dir / PROGRESS) if (run_dir / PROGRESS).exists()
                                else []}
    if run.method.startswith("sas-") and run.vocab is not None:
        choice = skill_choice(run_dir, [s.length for s in Vocabulary.load(vocab_path(out, run.vocab)).skills])
        snapshot["skill_choice"] = None if choice is None else asdict(choice)
    positions = recorded_positions(run_dir / POSITIONS)
    if positions is not None:
        _save_visits(folder, run, positions)
    write_json(folder / SNAPSHOT, snapshot)
    return folder


def archive_snapshots(out: Path, runs: list[RunSpec]) -> list[Path]:
    """Snapshot every unfinished run with a checkpoint under runs/ (see :func:`archive_snapshot`)."""
    todo = [r for r in unique_runs(runs) if (runs_dir(out) / r.run_id / CHECKPOINT_SUMMARY).exists()
            and not result_path(out, r).exists()]
    return [folder for r in todo if (folder := archive_or_say(r.run_id, partial(archive_snapshot, out, r)))]


def load_snapshot(out: Path, run: RunSpec) -> dict[str, Any] | None:
    """The archived snapshot of an unfinished run, or None."""
    path = archive_dir(out) / run.run_id / SNAPSHOT
    return read_json(path) if path.exists() else None


def archive_vocab(out: Path, vocab: VocabSpec) -> Path:
    """Archive a built vocabulary (once): its skills as trained on, its provenance as a new build has
    it, its build statistics. Returns the archived file."""
    from sas_ros.skills.vocabulary import Vocabulary, provenance_summary  # noqa: PLC0415

    path = vocab_path(out, vocab)
    kept = archive_dir(out) / "vocabs" / path.name
    if path != kept and not kept.exists():
        built = Vocabulary.load(path)
        replace(built, provenance=provenance_summary(built.provenance)).save(kept)
        shutil.copyfile(path.with_suffix(".stats.json"), kept.with_suffix(".stats.json"))
    return kept


def archive_finished(out: Path, runs: list[RunSpec]) -> list[Path]:
    """Archive every vocabulary built and every run finished under runs/ that is not archived yet;
    returns the runs' folders (a run that cannot be archived is named and left for the next try)."""
    for vocab in sorted({r.vocab for r in runs if r.vocab is not None}, key=lambda v: v.name):
        if vocab_path(out, vocab).exists():
            archive_or_say(vocab.name, partial(archive_vocab, out, vocab))
    todo = [r for r in unique_runs(runs)
            if (runs_dir(out) / r.run_id / RESULT).exists() and not (archive_dir(out) / r.run_id / RESULT).exists()]
    return [folder for r in todo if (folder := archive_or_say(r.run_id, partial(archive_run, out, r)))]


def archive_or_say(name: str, archive: Callable[[], Path]) -> Path | None:
    """``archive()``, or one line saying why not: what it keeps is finished, its archive can wait."""
    try:
        return archive()
    except (OSError, ValueError, KeyError, SasError) as err:
        print(f"{name}: not archived ({type(err).__name__}: {err}); `experiments archive` retries",  # noqa: T201
              flush=True)
        return None


def load_visits(out: Path, run: RunSpec) -> Visits | None:
    """The run's visited positions: recorded under runs/ (a running run's so far), else the archive's bins;
    None if neither."""
    positions = recorded_positions(runs_dir(out) / run.run_id / POSITIONS)
    if positions is not None:
        return Visits.of(positions)
    binned = archive_dir(out) / run.run_id / VISITS
    return Visits.load(binned) if binned.exists() else None
