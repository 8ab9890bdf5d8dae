"""A gymnasium wrapper whose actions are skills: each step runs one subword open loop.

``SkillEnv(env, skills)`` turns any environment with a Box action space into one with
``Discrete(len(skills))`` actions. Stepping skill ``k`` applies its ``L`` primitive
actions in order, stopping early if the episode ends, and reports the SMDP view in
``info``: ``rewards`` (the per-step rewards actually received, so ``len(rewards)`` is
the real length), ``primitive_steps``, ``skill``. The returned reward is their plain
sum (so gymnasium tooling sees the episode return); learners should use
``info["rewards"]`` with :func:`sas_ros.rl.smdp.smdp_return`. ``primitive_steps_total``
counts every primitive step the wrapper has executed, which is how budgets are measured.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, Protocol, SupportsFloat

import gymnasium as gym
import numpy as np
import numpy.typing as npt

from sas_ros.errors import ConfigError

FloatArray = npt.NDArray[np.float64]


class _HasActions(Protocol):
    @property
    def actions(self) -> npt.ArrayLike: ...


class _HasSkills(Protocol):
    @property
    def skills(self) -> Sequence[_HasActions]: ...


SkillsLike = Sequence[npt.ArrayLike] | _HasSkills


def skill_actions(skills: SkillsLike) -> list[FloatArray]:
    """The (L, action_dim) action arrays of a vocabulary (anything with ``.skills[i].actions``) or a list."""
    items = [s.actions for s in skills.skills] if hasattr(skills, "skills") else list(skills)
    out = [np.atleast_2d(np.asarray(a, dtype=np.float64)) for a in items]
    if not out:
        msg = "a skill set needs at least one skill"
        raise ConfigError(msg)
    dim = out[0].shape[1]
    for i, a in enumerate(out):
        if a.ndim != 2 or a.shape[0] < 1 or a.shape[1] != dim or not np.isfinite(a).all():  # noqa: PLR2004
            msg = f"skill {i}: actions must be a finite (L >= 1, {dim}) array, got shape {a.shape}"
            raise ConfigError(msg)
    return out


def primitive_skills(skills: SkillsLike) -> list[FloatArray]:
    """Length-1 skills, one per distinct primitive action used by ``skills`` (the k-means centroids).

    Uses ``skills.centroids`` when the vocabulary exposes it; otherwise the distinct rows of all
    skills' actions, which are exactly the centroids a subword vocabulary is spelled with.
    """
    centroids = getattr(skills, "centroids", None)
    rows = np.asarray(centroids, dtype=np.float64) if centroids is not None else np.unique(
        np.concatenate(skill_actions(skills), axis=0), axis=0)
    return [row.reshape(1, -1) for row in rows]


class SkillEnv(gym.Wrapper[Any, int, Any, Any]):
    """Execute skills open loop on ``env``; see the module docstring for the SMDP ``info``.

    Args:
        env: the primitive environment (Box actions; a TimeLimit inside it truncates skills too).
        skills: a vocabulary (``.skills[i].actions``) or a list of (L, action_dim) arrays.
        obs_fn: maps the inner observation to what this env returns (e.g. ``flatten_observation``).
    """

    def __init__(self, env: gym.Env[Any, Any], skills: SkillsLike,
                 obs_fn: Callable[[Any], Any] | None = None) -> None:
        super().__init__(env)
        space = env.action_space
        if not isinstance(space, gym.spaces.Box):
            msg = f"SkillEnv needs a Box action space, got {space}"
            raise ConfigError(msg)
        self.skills = skill_actions(skills)
        if self.skills[0].shape[1] != int(np.prod(space.shape)):
            msg = f"skills have action_dim {self.skills[0].shape[1]} but the env's actions are {space.shape}"
            raise ConfigError(msg)
        low, high = space.low.astype(np.float64), space.high.astype(np.float64)
        self._skills = [np.clip(a, low, high).astype(space.dtype).reshape(len(a), *space.shape) for a in self.skills]
        self.action_space = gym.spaces.Discrete(len(self.skills))  # type: ignore[assignment]  # ids come as numpy ints
        self.obs_fn = obs_fn
        if obs_fn is not None:
            sample = obs_fn(env.observation_space.sample())
            dim = np.asarray(sample).shape
            self.observation_space = gym.spaces.Box(-np.inf, np.inf, dim, dtype=np.float64)
        self.primitive_steps_total = 0
        self.episode_primitive_steps = 0

    def _obs(self, obs: Any) -> Any:  # noqa: ANN401
        return self.obs_fn(obs) if self.obs_fn is not None else obs

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        self.episode_primitive_steps = 0
        return self._obs(obs), info

    def step(self, action: int) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        k = int(action)
        if not 0 <= k < len(self._skills):
            msg = f"skill id {k} outside [0, {len(self._skills)})"
            raise ConfigError(msg)
        rewards: list[float] = []
        obs: Any = None
        terminated = truncated = False
        info: dict[str, Any] = {}
        for a in self._skills[k]:
            obs, r, terminated, truncated, info = self.env.step(a)
            rewards.append(float(r))
            if terminated or truncated:
                break
        n = len(rewards)
        self.primitive_steps_total += n
        self.episode_primitive_steps += n
        info = dict(info)
        info["rewards"] = np.asarray(rewards, dtype=np.float64)
        info["primitive_steps"] = n
        info["skill"] = k
        return self._obs(obs), float(sum(rewards)), bool(terminated), bool(truncated), info
