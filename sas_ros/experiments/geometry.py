"""Where a grid run went: its maze's walls and cells, and the positions it visited (:class:`Visits`).

A run records its positions (``positions.npy``, one row per env step of the first part of its budget);
the archive keeps them as the centres of the occupied bins of a fixed grid, with their counts, which
gives the same coverage and the same heatmap at a few kilobytes.
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sas_ros.experiments.grid import TaskSpec
from sas_ros.files import atomic_write
from sas_ros.sim.mazes import MazeTask, make_env

BINS_PER_CELL = 8
"""Heatmap resolution, and the archive's: bins along each side of a maze cell."""


def maze_task(task: TaskSpec) -> MazeTask:
    """The grid task as a MazeTask, with MazeTask's default observation (AntMaze: D4RL's, no contact forces)."""
    return MazeTask(env_id=task.env_id, start_cell=task.start_cell, goal_cell=task.goal_cell,
                    max_episode_steps=task.max_episode_steps)


@dataclass(frozen=True)
class Visits:
    """Visited positions as weighted points: every recorded position (weight 1) or binned (weight = count)."""

    xy: np.ndarray
    """(n, 2) positions."""
    weight: np.ndarray
    """(n,) how many recorded env steps each point stands for."""

    @classmethod
    def of(cls, xy: np.ndarray) -> Visits:
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        return cls(xy, np.ones(len(xy)))

    @classmethod
    def pooled(cls, parts: list[Visits]) -> Visits | None:
        if not parts:
            return None
        return cls(np.concatenate([p.xy for p in parts]), np.concatenate([p.weight for p in parts]))

    @property
    def steps(self) -> int:
        return int(self.weight.sum())

    def save(self, path: Path) -> Path:
        """Write ``path`` (npz: float32 positions, whole-number weights) atomically; returns it."""
        buffer = io.BytesIO()
        np.savez_compressed(buffer, xy=self.xy.astype(np.float32), weight=self.weight.astype(np.int64))
        return atomic_write(path, buffer.getvalue())

    @classmethod
    def load(cls, path: Path) -> Visits:
        with np.load(path) as data:
            return cls(data["xy"].astype(np.float64), data["weight"].astype(np.float64))


class MazeGeometry:
    """Walls, start and goal positions of a task, for drawing."""

    def __init__(self, task: TaskSpec) -> None:
        env = make_env(maze_task(task))
        maze = env.unwrapped.maze  # type: ignore[attr-defined]
        self.scale = float(maze.maze_size_scaling)
        self.grid = np.asarray(maze.maze_map)
        self.walls = [maze.cell_rowcol_to_xy(np.array([r, c])) for r, c in zip(*np.nonzero(self.grid == 1))]
        self.free = [(int(r), int(c)) for r, c in zip(*np.nonzero(self.grid != 1))]
        self.start = maze.cell_rowcol_to_xy(np.array(task.start_cell))
        self.goal = maze.cell_rowcol_to_xy(np.array(task.goal_cell))
        self.goal_cell = (int(task.goal_cell[0]), int(task.goal_cell[1]))
        self.x_half = maze.map_width * self.scale / 2
        self.y_half = maze.map_length * self.scale / 2
        env.close()

    @property
    def extent(self) -> tuple[float, float, float, float]:
        return (-self.x_half, self.x_half, -self.y_half, self.y_half)

    def histogram(self, visits: Visits, bins_per_cell: int = BINS_PER_CELL) -> np.ndarray:
        """Counts on a grid aligned with the cells, indexed [x bin, y bin]."""
        x0, x1, y0, y1 = self.extent
        nx, ny = self.grid.shape[1] * bins_per_cell, self.grid.shape[0] * bins_per_cell
        hist, _, _ = np.histogram2d(visits.xy[:, 0], visits.xy[:, 1], bins=(nx, ny), range=((x0, x1), (y0, y1)),
                                    weights=visits.weight)
        return hist

    def binned(self, visits: Visits) -> Visits:
        """The occupied bins' centres with their counts: the same coverage and heatmap, a few kB to keep."""
        hist = self.histogram(visits)
        ix, iy = np.nonzero(hist)
        x0, _, y0, _ = self.extent
        size = self.scale / BINS_PER_CELL
        xy = np.stack([x0 + (ix + 0.5) * size, y0 + (iy + 0.5) * size], axis=1)
        return Visits(xy, hist[ix, iy])

    def cells(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The (row, column) of the maze cell of each position."""
        rows = np.clip(np.floor((self.y_half - xy[:, 1]) / self.scale), 0, self.grid.shape[0] - 1).astype(int)
        cols = np.clip(np.floor((xy[:, 0] + self.x_half) / self.scale), 0, self.grid.shape[1] - 1).astype(int)
        return rows, cols

    def coverage(self, visits: Visits) -> float:
        """Fraction of the free cells visited at least once."""
        xy = visits.xy[visits.weight > 0]
        if len(xy) == 0:
            return 0.0
        visited = {(r, c) for r, c in zip(*self.cells(xy)) if self.grid[r, c] != 1}
        return len(visited) / len(self.free)

    def steps_in_goal_cell(self, visits: Visits) -> int:
        """How many of the recorded env steps were spent in the goal's cell: one step there counts as a
        visited cell, while the sparse reward needs the goal itself (within 0.45 m)."""
        rows, cols = self.cells(visits.xy)
        goal_row, goal_col = self.goal_cell
        return int(visits.weight[(rows == goal_row) & (cols == goal_col)].sum())

    def draw(self, ax: Any, visits: Visits | None, title: str) -> Any:  # noqa: ANN401
        from matplotlib.colors import LogNorm  # noqa: PLC0415
        from matplotlib.patches import Rectangle  # noqa: PLC0415

        image = None
        if visits is not None and visits.steps:
            hist = self.histogram(visits)
            hist = hist.T / hist.sum()
            image = ax.imshow(np.where(hist > 0, hist, np.nan), origin="lower", extent=self.extent, cmap="viridis",
                              norm=LogNorm(vmin=max(hist[hist > 0].min(), 1e-6), vmax=hist.max()))
        for wx, wy in self.walls:
            ax.add_patch(Rectangle((wx - self.scale / 2, wy - self.scale / 2), self.scale, self.scale,
                                   color="0.35", zorder=2))
        ax.plot(*self.start, marker="o", ms=9, color="white", mec="black", zorder=3, label="start")
        ax.plot(*self.goal, marker="*", ms=14, color="gold", mec="black", zorder=3, label="goal")
        ax.set_xlim(self.extent[0], self.extent[1])
        ax.set_ylim(self.extent[2], self.extent[3])
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title(title, fontsize=9)
        return image
