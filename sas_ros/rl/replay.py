"""Uniform replay of SMDP transitions ``(obs, action, reward, discount, next_obs)``.

The bootstrap factor is stored per transition (``γ^L``, or 0 on termination), so
the update needs no knowledge of skill lengths: see :func:`sas_ros.rl.smdp.smdp_return`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import numpy.typing as npt
import torch

from sas_ros.errors import CheckpointError, ConfigError
from sas_ros.rl.smdp import smdp_return

if TYPE_CHECKING:
    from sas_ros.interfaces import SkillTransition


class Batch(NamedTuple):
    """A sampled minibatch as tensors: obs (B, D), action (B,), reward (B,), discount (B,), next_obs (B, D)."""

    obs: torch.Tensor
    action: torch.Tensor
    reward: torch.Tensor
    discount: torch.Tensor
    next_obs: torch.Tensor


_ARRAYS = ("obs", "action", "reward", "discount", "next_obs")


class ReplayBuffer:
    """A ring buffer of SMDP transitions with seeded uniform sampling.

    Args:
        obs_dim: length of the flat observation.
        capacity: transitions kept; the oldest is overwritten when full.
        seed: seed of the sampling generator (or a ``np.random.Generator``).
        device: torch device the sampled batches are put on.
    """

    def __init__(
        self,
        obs_dim: int,
        capacity: int,
        seed: int | np.random.Generator = 0,
        *,
        device: str | torch.device = "cpu",
    ) -> None:
        if obs_dim < 1 or capacity < 1:
            msg = f"obs_dim and capacity must be >= 1, got {obs_dim} and {capacity}"
            raise ConfigError(msg)
        self.obs_dim = int(obs_dim)
        self.capacity = int(capacity)
        self.device = torch.device(device)
        self.rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
        # np.zeros maps pages lazily, so a 1M buffer costs only what is filled.
        self.obs = np.zeros((capacity, obs_dim), dtype=np.float32)
        self.next_obs = np.zeros((capacity, obs_dim), dtype=np.float32)
        self.action = np.zeros(capacity, dtype=np.int64)
        self.reward = np.zeros(capacity, dtype=np.float32)
        self.discount = np.zeros(capacity, dtype=np.float32)
        self.pos = 0
        self.size = 0
        self.added = 0
        """Transitions added over the buffer's life (also counts overwritten ones)."""

    def __len__(self) -> int:
        return self.size

    def rewarded(self) -> int:
        """Stored transitions with a positive reward: on a sparse task, the episodes that reached the goal."""
        return int((self.reward[: self.size] > 0).sum())

    def add(
        self,
        obs: npt.ArrayLike,
        action: int,
        reward: float,
        discount: float,
        next_obs: npt.ArrayLike,
    ) -> None:
        """Store one transition; ``discount`` is the bootstrap factor (γ^L, or 0 if terminated)."""
        o = np.asarray(obs, dtype=np.float32).ravel()
        n = np.asarray(next_obs, dtype=np.float32).ravel()
        if o.size != self.obs_dim or n.size != self.obs_dim:
            msg = f"obs/next_obs must have {self.obs_dim} values, got {o.size} and {n.size}"
            raise ConfigError(msg)
        if not (np.isfinite(o).all() and np.isfinite(n).all() and np.isfinite(reward) and np.isfinite(discount)):
            msg = "transition holds non-finite values"
            raise ConfigError(msg)
        if not 0.0 <= discount <= 1.0:
            msg = f"discount must be in [0, 1], got {discount}"
            raise ConfigError(msg)
        if int(action) < 0:
            msg = f"action must be >= 0, got {action}"
            raise ConfigError(msg)
        i = self.pos
        self.obs[i] = o
        self.next_obs[i] = n
        self.action[i] = int(action)
        self.reward[i] = reward
        self.discount[i] = discount
        self.pos = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)
        self.added += 1

    def add_transition(self, t: SkillTransition, gamma: float, *, authors_release: bool = False) -> None:
        """Store a live :class:`~sas_ros.interfaces.SkillTransition`, computing its SMDP return with ``gamma``."""
        reward, discount = smdp_return(t.rewards, gamma, t.terminated, authors_release=authors_release)
        self.add(t.obs, t.skill, reward, discount, t.next_obs)

    def sample(self, batch_size: int) -> Batch:
        """Draw ``batch_size`` transitions uniformly with replacement."""
        if self.size == 0:
            msg = "cannot sample from an empty replay buffer"
            raise ConfigError(msg)
        idx = self.rng.integers(0, self.size, size=batch_size)
        dev = self.device
        return Batch(
            torch.from_numpy(self.obs[idx]).to(dev),
            torch.from_numpy(self.action[idx]).to(dev),
            torch.from_numpy(self.reward[idx]).to(dev),
            torch.from_numpy(self.discount[idx]).to(dev),
            torch.from_numpy(self.next_obs[idx]).to(dev),
        )

    # -- persistence (tensors and plain values only, so torch.load(weights_only=True) reads it) --

    def state_dict(self) -> dict[str, object]:
        """The filled part of the buffer plus the sampler state, as tensors and plain values."""
        n = self.size
        state: dict[str, object] = {
            "obs_dim": self.obs_dim,
            "capacity": self.capacity,
            "pos": self.pos,
            "size": n,
            "added": self.added,
            "rng": _rng_state(self.rng),
        }
        for name in _ARRAYS:
            state[name] = torch.from_numpy(getattr(self, name)[:n].copy())
        return state

    @classmethod
    def from_state_dict(cls, state: dict[str, object], *, device: str | torch.device = "cpu") -> ReplayBuffer:
        """Rebuild a buffer saved by :meth:`state_dict`; malformed state raises CheckpointError."""
        try:
            obs_dim = int(state["obs_dim"])  # type: ignore[call-overload]
            capacity = int(state["capacity"])  # type: ignore[call-overload]
            pos, size, added = (int(state[k]) for k in ("pos", "size", "added"))  # type: ignore[call-overload]
            buf = cls(obs_dim, capacity, device=device)
            if not (0 <= size <= capacity and 0 <= pos < capacity and added >= size):
                msg = f"replay state out of range: pos {pos}, size {size}, capacity {capacity}"
                raise CheckpointError(msg)
            for name in _ARRAYS:
                arr = state[name]
                if not isinstance(arr, torch.Tensor):
                    msg = f"replay field {name!r} is not a tensor"
                    raise CheckpointError(msg)
                dst = getattr(buf, name)
                values = arr.numpy()
                if values.shape != (size, *dst.shape[1:]) or values.dtype != dst.dtype:
                    msg = f"replay field {name!r} has shape {values.shape} {values.dtype}, expected {(size, *dst.shape[1:])} {dst.dtype}"
                    raise CheckpointError(msg)
                dst[:size] = values
            buf.pos, buf.size, buf.added = pos, size, added
            buf.rng = _rng_from_state(state["rng"])
        except CheckpointError:
            raise
        except (KeyError, TypeError, ValueError, AttributeError) as err:
            msg = f"malformed replay buffer state: {err!r}"
            raise CheckpointError(msg) from err
        return buf


def _rng_state(rng: np.random.Generator) -> dict[str, object]:
    return dict(rng.bit_generator.state)


def _rng_from_state(state: object) -> np.random.Generator:
    if not isinstance(state, dict) or state.get("bit_generator") != "PCG64":
        msg = "replay sampler state must be a PCG64 generator state"
        raise CheckpointError(msg)
    rng = np.random.default_rng()
    rng.bit_generator.state = state
    return rng
