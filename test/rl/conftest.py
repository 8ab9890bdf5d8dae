"""A small sparse chain task for the learning tests (pure gymnasium, no MuJoCo)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch


class ChainEnv(gym.Env[np.ndarray, np.ndarray]):
    """Walk a line of ``n`` cells from cell 0; reward 1 and termination on reaching cell ``n - 1``.

    The action is a 1-D command: > 0.5 moves right, < -0.5 moves left, anything else stays.
    The observation is (position / (n - 1), steps / max_steps). Random primitive actions
    almost never reach the end within ``max_steps``; repeated-action skills often do.
    """

    def __init__(self, n: int = 16, max_steps: int = 40) -> None:
        self.n, self.max_steps = n, max_steps
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)
        self.observation_space = gym.spaces.Box(0.0, 1.0, (2,), dtype=np.float64)
        self.pos, self.t = 0, 0

    def _obs(self) -> np.ndarray:
        return np.array([self.pos / (self.n - 1), self.t / self.max_steps])

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:  # noqa: ARG002 - gymnasium's signature
        super().reset(seed=seed)
        self.pos, self.t = 0, 0
        return self._obs(), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = float(np.asarray(action).ravel()[0])
        self.pos = int(np.clip(self.pos + (a > 0.5) - (a < -0.5), 0, self.n - 1))
        self.t += 1
        terminated = self.pos == self.n - 1
        truncated = not terminated and self.t >= self.max_steps
        return self._obs(), float(terminated), terminated, truncated, {"success": terminated}


CHAIN_SKILLS = [np.full((4, 1), 1.0), np.full((4, 1), -1.0), np.full((1, 1), 1.0), np.full((1, 1), -1.0),
                np.zeros((2, 1))]
"""Skills for the chain: right ×4, left ×4, right, left, wait ×2."""


@pytest.fixture
def chain_env() -> type[ChainEnv]:
    return ChainEnv


@pytest.fixture
def chain_skills() -> list[np.ndarray]:
    return [s.copy() for s in CHAIN_SKILLS]


@pytest.fixture(autouse=True)
def one_torch_thread() -> object:
    """Tiny test networks gain nothing from threads, and a busy second core makes a 2-thread pool
    stall for ~100 ms per op; run the RL tests single-threaded."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
