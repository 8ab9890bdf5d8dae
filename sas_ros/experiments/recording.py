"""Record where the agent went: the (x, y) of every primitive step of a run's first part.

The pipelined trainer reports each round's positions (:class:`PositionLog` keeps them). For SB3 SAC,
whose trainer builds its own environment, they are read back from its saved replay buffer
(:func:`positions_from_sb3_buffer`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import numpy.typing as npt

from sas_ros.files import atomic_path

FloatArray = npt.NDArray[np.float64]


def positions_from_sb3_buffer(buffer_path: Path, limit: int, achieved_slice: slice) -> FloatArray:
    """The robot positions of the first ``limit`` steps stored in an SB3 replay-buffer pickle.

    ``achieved_slice`` selects the achieved-goal entries of the flat observation (the next
    observation of each step is used, as the wrapper records the state after each action).
    """
    from stable_baselines3.common.save_util import load_from_pkl  # noqa: PLC0415 - SB3 is heavy

    buffer = load_from_pkl(buffer_path)
    n = min(limit, buffer.buffer_size if buffer.full else buffer.pos)
    return np.asarray(buffer.next_observations[:n, 0, achieved_slice], dtype=np.float64)


def recorded_positions(path: Path) -> npt.NDArray[np.float32] | None:
    """The (x, y) a :class:`PositionLog` at ``path`` holds: the finished file, else a running run's steps so
    far (whole pairs of its raw file: one being appended is left out); None if it recorded nothing."""
    if path.exists():
        return np.load(path)
    raw = path.with_suffix(".f32")
    if not raw.exists() or raw.stat().st_size < 8:  # noqa: PLR2004 - one (x, y) pair of float32
        return None
    return np.fromfile(raw, dtype=np.float32, count=raw.stat().st_size // 8 * 2).reshape(-1, 2)


class PositionLog:
    """The (x, y) of the first ``limit`` primitive steps of a pipelined run, saved as ``path`` (``.npy``).

    Each round's positions are appended to a raw float32 file beside ``path`` as they come. A resumed
    pipeline run repeats the steps after its checkpoint exactly, so the raw file is cut back to the
    checkpoint's step (``resume_step``) and those steps are appended again.
    """

    def __init__(self, path: Path, limit: int, resume_step: int = 0) -> None:
        self.path = path
        self.limit = limit
        self.raw = path.with_suffix(".f32")
        self.done = path.exists()
        self.n = 0
        if self.done:
            return
        path.parent.mkdir(parents=True, exist_ok=True)
        with self.raw.open("ab") as f:
            f.truncate(min(resume_step, limit, self.raw.stat().st_size // 8) * 8)
        self.n = self.raw.stat().st_size // 8

    def __call__(self, xy: npt.NDArray[np.float32]) -> None:
        if self.done:
            return
        take = np.ascontiguousarray(xy[: self.limit - self.n], dtype=np.float32)
        with self.raw.open("ab") as f:
            f.write(take.tobytes())
        self.n += len(take)
        if self.n >= self.limit:
            self.finish()

    def finish(self) -> None:
        """Write ``path`` from what was recorded and drop the raw file."""
        if self.done:
            return
        xy = np.fromfile(self.raw, dtype=np.float32).reshape(-1, 2)
        with atomic_path(self.path) as tmp, tmp.open("wb") as f:  # a file object: np.save adds no suffix
            np.save(f, xy)
        self.raw.unlink()
        self.done = True
