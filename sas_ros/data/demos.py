"""The one in-memory demonstration type shared by the vocabulary builder and the learner."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from sas_ros.errors import DemonstrationError

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Episode:
    """One demonstration episode: step ``t`` applies ``actions[t]`` in state ``observations[t]``."""

    actions: FloatArray
    """(T, action_dim) commands, in the robot's action units."""
    observations: FloatArray
    """(T, obs_dim) observation in force when each action was applied."""
    timestamps_ns: npt.NDArray[np.int64] | None = None
    """(T,) time of each action (header stamp or bag time), if known."""
    rewards: FloatArray | None = None
    """(T,) reward received after each action, if recorded."""
    success: bool | None = None
    """Whether the episode reached its goal, if known."""


@dataclass(frozen=True)
class Demonstrations:
    """A set of episodes with uniform dimensions, plus where they came from."""

    episodes: tuple[Episode, ...]
    provenance: dict[str, Any] = field(default_factory=dict)
    """Free-form description of the source (bag paths, topics, env id...)."""

    def __post_init__(self) -> None:
        validate_episodes(self.episodes)

    @property
    def action_dim(self) -> int:
        return int(self.episodes[0].actions.shape[1])

    @property
    def obs_dim(self) -> int:
        return int(self.episodes[0].observations.shape[1])

    @property
    def num_transitions(self) -> int:
        return sum(len(e.actions) for e in self.episodes)

    def all_actions(self) -> FloatArray:
        return np.concatenate([e.actions for e in self.episodes], axis=0)

    def content_hash(self) -> str:
        """SHA-256 over every episode's actions and observations (provenance of vocabularies)."""
        digest = hashlib.sha256()
        for episode in self.episodes:
            digest.update(np.int64(len(episode.actions)).tobytes())
            digest.update(np.ascontiguousarray(episode.actions, dtype=np.float64).tobytes())
            digest.update(np.ascontiguousarray(episode.observations, dtype=np.float64).tobytes())
        return digest.hexdigest()

    def summary(self) -> dict[str, Any]:
        lengths = [len(e.actions) for e in self.episodes]
        known = [e.success for e in self.episodes if e.success is not None]
        return {
            "episodes": len(self.episodes),
            "transitions": self.num_transitions,
            "action_dim": self.action_dim,
            "obs_dim": self.obs_dim,
            "episode_length_mean": float(np.mean(lengths)),
            "episode_length_min": int(np.min(lengths)),
            "episode_length_max": int(np.max(lengths)),
            "success_rate": float(np.mean(known)) if known else None,
        }


def validate_episodes(episodes: tuple[Episode, ...] | list[Episode]) -> None:
    """Raise :class:`DemonstrationError` naming the first bad episode, if any."""
    if len(episodes) == 0:
        msg = "no demonstration episodes"
        raise DemonstrationError(msg)
    action_dim = obs_dim = None
    for index, episode in enumerate(episodes):
        actions, observations = episode.actions, episode.observations
        if actions.ndim != 2 or observations.ndim != 2:  # noqa: PLR2004
            msg = (
                f"episode {index}: actions and observations must be 2-D, got shapes "
                f"{actions.shape} and {observations.shape}"
            )
            raise DemonstrationError(msg)
        if len(actions) != len(observations):
            msg = f"episode {index}: {len(actions)} actions but {len(observations)} observations"
            raise DemonstrationError(msg)
        if len(actions) < 2:  # noqa: PLR2004
            msg = f"episode {index}: {len(actions)} step(s); an episode needs at least 2"
            raise DemonstrationError(msg)
        action_dim = actions.shape[1] if action_dim is None else action_dim
        obs_dim = observations.shape[1] if obs_dim is None else obs_dim
        if actions.shape[1] != action_dim or observations.shape[1] != obs_dim:
            msg = (
                f"episode {index}: action/obs dims {actions.shape[1]}/{observations.shape[1]} differ "
                f"from episode 0's {action_dim}/{obs_dim}"
            )
            raise DemonstrationError(msg)
        for name, values in (("actions", actions), ("observations", observations)):
            bad = ~np.isfinite(values).all(axis=1)
            if bad.any():
                step = int(np.argmax(bad))
                when = ""
                if episode.timestamps_ns is not None:
                    when = f" (t={episode.timestamps_ns[step] / 1e9:.6f} s)"
                msg = f"episode {index}: non-finite {name} at step {step}{when}"
                raise DemonstrationError(msg)
        if episode.timestamps_ns is not None:
            stamps = np.asarray(episode.timestamps_ns)
            if len(stamps) != len(actions):
                msg = f"episode {index}: {len(stamps)} timestamps for {len(actions)} actions"
                raise DemonstrationError(msg)
            back = np.nonzero(np.diff(stamps) < 0)[0]
            if len(back):
                step = int(back[0]) + 1
                msg = f"episode {index}: time goes backwards at step {step} (t={stamps[step] / 1e9:.6f} s)"
                raise DemonstrationError(msg)
