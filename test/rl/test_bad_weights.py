"""Policy weight blobs a /policy_weights message may carry: each refused with a CheckpointError,
never another exception (it ended the policy node) and never a policy that cannot act."""

from __future__ import annotations

import io
import zipfile

import numpy as np
import pytest

from sas_ros.errors import CheckpointError
from sas_ros.integrity import seal
from sas_ros.rl import SkillPolicy


def _npz(**arrays: np.ndarray) -> bytes:
    out = io.BytesIO()
    np.savez(out, **arrays)
    return seal(out.getvalue())


def _int(value: int) -> np.ndarray:
    return np.array(value, dtype=np.int64)


def _weights(dims: int, n_actions: int, **extra: np.ndarray) -> bytes:
    obs_dim = dims
    arrays = {"format": _int(2), "obs_dim": _int(obs_dim), "n_actions": _int(n_actions), "version": _int(1),
              "w0": np.zeros((max(obs_dim, 0), max(n_actions, 0)), np.float32), "b0": np.zeros(max(n_actions, 0), np.float32)}
    return _npz(**{**arrays, **extra})


def _zip(members: dict[str, bytes]) -> bytes:
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as archive:
        for name, data in members.items():
            archive.writestr(name, data)
    return seal(out.getvalue())


def _npy(array: np.ndarray) -> bytes:
    out = io.BytesIO()
    np.save(out, array)
    return out.getvalue()


@pytest.mark.parametrize(("blob", "message"), [
    (_npy(np.zeros(3)), "a single ndarray, not an npz archive"),  # a TypeError before
    (seal(_npy(np.zeros(3))), "a single ndarray, not an npz archive"),
    (_zip({"format.npy": b"not a .npy file", "obs_dim.npy": _npy(_int(4))}), "'format' not .npy arrays"),
    (_zip({"format": b"x", "obs_dim": b"y"}), "'format', 'obs_dim' not .npy arrays"),
    (_weights(4, 0), "obs_dim and n_actions must be >= 1, got 4 and 0"),  # a policy of no skills before
    (_weights(0, 3), "obs_dim and n_actions must be >= 1, got 0 and 3"),
    (_weights(4, 3, w0=np.zeros((4, 3), np.complex64)), "layer 0 missing, not floats"),
    (_weights(4, 3, w0=np.full((4, 3), np.nan, np.float32)), "layer 0 holds non-finite values"),
    (_weights(4, 3, obs_dim=np.array([4, 4])), "obs_dim must be one integer"),
    (_weights(4, 3, version=np.array(1.5)), "version must be one integer"),
    (b"", "not a readable npz blob"),
    (b"{\"format\": 2}", "not a readable npz blob"),
])
def test_a_bad_blob_is_refused_in_one_line(blob: bytes, message: str) -> None:
    with pytest.raises(CheckpointError, match=message) as caught:
        SkillPolicy.from_weights(blob)
    assert "\n" not in str(caught.value) and len(str(caught.value)) < 400
