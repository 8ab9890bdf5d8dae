"""The trained actor for the policy node: its weights file and numpy inference (no torch, so a node that only
acts starts without importing it).

:meth:`sas_ros.rl.sac_discrete.SacDiscrete.policy_weights` writes the blob :meth:`SkillPolicy.from_weights` reads.
"""

from __future__ import annotations

import io
import logging
import os
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from sas_ros.errors import CheckpointError, ConfigError
from sas_ros.integrity import MISMATCH, OK, seal_status

WEIGHTS_FORMAT = 2
"""Version of the :meth:`SacDiscrete.policy_weights` blob, checked by :meth:`SkillPolicy.from_weights`.
2: the npz sealed with a sha256 trailer (:mod:`sas_ros.integrity`); 1, unsealed, is still read with a warning."""
UNSEALED_WEIGHTS_FORMAT = 1

log = logging.getLogger(__name__)


def policy_weights_path(checkpoint: str | os.PathLike[str]) -> Path:
    """Where the learner writes the policy's weights beside its ``checkpoint``: ``learner.ckpt`` ->
    ``learner.policy.npz``, the file the policy node's ``checkpoint`` parameter takes."""
    return Path(checkpoint).with_suffix(".policy.npz")


def _scalar_int(arrays: dict[str, npt.NDArray[Any]], key: str) -> int:
    """The integer a weights blob holds under ``key`` (a 0-d integer array)."""
    value = arrays[key]
    if value.shape != () or value.dtype.kind not in "iu":
        msg = f"policy weights: {key} must be one integer, got {value.dtype} of shape {value.shape}"
        raise CheckpointError(msg)
    return int(value)


class SkillPolicy:
    """Fast numpy inference of a trained actor (no torch, no autograd), for the policy node.

    Build with :meth:`from_weights` from a :meth:`SacDiscrete.policy_weights` blob.
    """

    def __init__(self, weights: list[npt.NDArray[np.float32]], biases: list[npt.NDArray[np.float32]],
                 version: int, seed: int = 0, *, checksummed: bool = True) -> None:
        self.weights = weights
        self.biases = biases
        self.version = int(version)
        self.checksummed = checksummed
        """False for weights of format 1, written before they carried a checksum (read unchecked)."""
        self.obs_dim = int(weights[0].shape[0])
        self.n_actions = int(weights[-1].shape[1])
        self.rng = np.random.default_rng(seed)

    @classmethod
    def from_file(cls, path: str | os.PathLike[str], seed: int = 0) -> SkillPolicy:
        """Read a weights file (:func:`policy_weights_path`); a learner checkpoint given instead is
        named as such, with the weights file beside it."""
        path = Path(path)
        if not path.is_file():
            msg = f"policy weights file not found: {path}"
            raise CheckpointError(msg)
        try:
            with zipfile.ZipFile(path) as archive:
                torch_checkpoint = any(name.endswith("/data.pkl") for name in archive.namelist())
        except (zipfile.BadZipFile, OSError, ValueError, EOFError):
            torch_checkpoint = False  # not a zip, or a damaged one: from_weights says which
        if torch_checkpoint:
            msg = (f"{path} is a learner checkpoint (agent and replay buffer), not policy weights: "
                   f"give the weights the learner writes beside it, {policy_weights_path(path)}")
            raise CheckpointError(msg)
        try:
            policy = cls.from_weights(path.read_bytes(), seed=seed)
        except CheckpointError as err:
            msg = f"{path}: {err}"
            raise CheckpointError(msg) from None
        if not policy.checksummed:
            log.warning("%s: policy weights of format %d, written before weights carried a checksum: loaded "
                        "unchecked", path, UNSEALED_WEIGHTS_FORMAT)
        return policy

    @classmethod
    def from_weights(cls, blob: bytes, seed: int = 0) -> SkillPolicy:
        """Parse a weights blob; anything malformed, or a checksum that does not match, raises CheckpointError."""
        sealed = seal_status(blob)
        if sealed == MISMATCH:
            msg = "policy weights are damaged: their content no longer matches the sha256 they carry; not loaded"
            raise CheckpointError(msg)
        try:
            loaded = np.load(io.BytesIO(blob), allow_pickle=False)
            if not isinstance(loaded, np.lib.npyio.NpzFile):
                msg = f"policy weights are a single {type(loaded).__name__}, not an npz archive"
                raise CheckpointError(msg)
            with loaded as z:
                arrays = {k: z[k] for k in z.files}
        except CheckpointError:
            raise
        except (ValueError, OSError, zipfile.BadZipFile, EOFError, KeyError, NotImplementedError, RuntimeError,
                MemoryError) as err:
            msg = f"policy weights are not a readable npz blob: {type(err).__name__}: {' '.join(str(err).split())[:200]}"
            raise CheckpointError(msg) from err
        bad = sorted(k for k, v in arrays.items() if not isinstance(v, np.ndarray))
        if bad:
            msg = f"policy weights: {', '.join(map(repr, bad[:5]))} not .npy arrays"
            raise CheckpointError(msg)
        for key in ("format", "obs_dim", "n_actions", "version", "w0", "b0"):
            if key not in arrays:
                msg = f"policy weights lack {key!r}"
                raise CheckpointError(msg)
        fmt, obs_dim, n_actions, version = (_scalar_int(arrays, k) for k in ("format", "obs_dim", "n_actions", "version"))
        if obs_dim < 1 or n_actions < 1:
            msg = f"policy weights: obs_dim and n_actions must be >= 1, got {obs_dim} and {n_actions}"
            raise CheckpointError(msg)
        if fmt not in (WEIGHTS_FORMAT, UNSEALED_WEIGHTS_FORMAT):
            msg = f"policy weights format {fmt}, expected {WEIGHTS_FORMAT}"
            raise CheckpointError(msg)
        if fmt == WEIGHTS_FORMAT and sealed != OK:
            msg = "policy weights are damaged: the sha256 they end in is missing or unreadable (cut short?); not loaded"
            raise CheckpointError(msg)
        n_layers = sum(1 for k in arrays if k.startswith("w"))
        weights, biases = [], []
        prev = obs_dim
        for i in range(n_layers):
            w, b = arrays.get(f"w{i}"), arrays.get(f"b{i}")
            if (w is None or b is None or w.ndim != 2 or w.shape[0] != prev or b.shape != (w.shape[1],)  # noqa: PLR2004
                    or w.dtype.kind != "f" or b.dtype.kind != "f"):
                msg = f"policy weights: layer {i} missing, not floats or of inconsistent shape"
                raise CheckpointError(msg)
            with np.errstate(over="ignore"):
                w, b = np.ascontiguousarray(w, dtype=np.float32), np.ascontiguousarray(b, dtype=np.float32)
            if not (np.isfinite(w).all() and np.isfinite(b).all()):  # after the cast: 1e300 is inf in float32
                msg = f"policy weights: layer {i} holds non-finite values (in float32)"
                raise CheckpointError(msg)
            weights.append(w)
            biases.append(b)
            prev = w.shape[1]
        if prev != n_actions:
            msg = f"policy weights: output width {prev} != n_actions {n_actions}"
            raise CheckpointError(msg)
        return cls(weights, biases, version, seed=seed, checksummed=sealed == OK)

    def logits(self, obs: npt.ArrayLike) -> npt.NDArray[np.float32]:
        """Actor logits for (obs_dim,) or (B, obs_dim)."""
        x = np.asarray(obs, dtype=np.float32)
        if x.shape[-1] != self.obs_dim:
            msg = f"obs must have {self.obs_dim} values, got shape {x.shape}"
            raise ConfigError(msg)
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            x = x @ w
            x += b
            if i < last:
                np.maximum(x, 0.0, out=x)
        return x

    def act(self, obs: npt.ArrayLike, deterministic: bool = True) -> int:  # noqa: FBT001, FBT002
        """Skill id for one observation: the most probable one, or a sample from π(·|obs)."""
        return self.act_on_logits(self.logits(obs), deterministic=deterministic)

    def act_on_logits(self, logits: npt.NDArray[np.float32], *, deterministic: bool = True) -> int:
        """:meth:`act` for logits already computed (finite ones: NaN has no probability)."""
        z = logits.ravel().astype(np.float64)
        if deterministic:
            return int(np.argmax(z))
        p = np.exp(z - z.max())
        p /= p.sum()
        return int(self.rng.choice(len(p), p=p))
