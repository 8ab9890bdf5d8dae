"""Record where the agent went: a gymnasium wrapper that keeps the (x, y) of every primitive step.

The trainers in ``sas_ros.rl`` have no visitation hook, so the experiment runner wraps the
primitive environment it hands them. For SB3 SAC, whose trainer builds its own environment, the
positions are read back from its saved replay buffer instead (:func:`positions_from_sb3_buffer`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


class PositionRecorder(gym.Wrapper[Any, Any, Any, Any]):
    """Keep ``achieved_goal`` (the robot's x, y) of the first ``limit`` primitive steps; save them once.

    Args:
        env: a maze env with goal-dict observations.
        limit: primitive steps to record (the "first part of training").
        path: where the ``(limit, 2)`` positions go (``.npy``) when the limit is reached (or on ``flush``).
    """

    def __init__(self, env: gym.Env[Any, Any], limit: int, path: Path) -> None:
        super().__init__(env)
        self.limit = limit
        self.path = path
        self.positions: list[FloatArray] = []
        self.done = path.exists()  # a resumed run keeps what it recorded before

    def _keep(self, obs: dict[str, Any]) -> None:
        if self.done:
            return
        self.positions.append(np.asarray(obs["achieved_goal"], dtype=np.float64)[:2].copy())
        if len(self.positions) >= self.limit:
            self.flush()

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        return obs, info

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict[str, Any]]:  # noqa: ANN401
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._keep(obs)
        return obs, reward, terminated, truncated, info

    def flush(self) -> None:
        """Write what was recorded (at most ``limit`` steps) and stop recording."""
        if self.done:
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_suffix(".tmp.npy")
        np.save(tmp, np.asarray(self.positions[: self.limit], dtype=np.float32).reshape(-1, 2))
        tmp.replace(self.path)
        self.done = True
        self.positions = []


def positions_from_sb3_buffer(buffer_path: Path, limit: int, achieved_slice: slice) -> FloatArray:
    """The robot positions of the first ``limit`` steps stored in an SB3 replay-buffer pickle.

    ``achieved_slice`` selects the achieved-goal entries of the flat observation (the next
    observation of each step is used, as the wrapper records the state after each action).
    """
    from stable_baselines3.common.save_util import load_from_pkl  # noqa: PLC0415 - SB3 is heavy

    buffer = load_from_pkl(buffer_path)
    n = min(limit, buffer.buffer_size if buffer.full else buffer.pos)
    return np.asarray(buffer.next_observations[:n, 0, achieved_slice], dtype=np.float64)
