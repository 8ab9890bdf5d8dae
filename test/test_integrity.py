"""The sha256 seal of checkpoints and weight blobs (sas_ros.integrity)."""

from __future__ import annotations

import doctest
from pathlib import Path

import sas_ros.integrity
from sas_ros.integrity import MISMATCH, OK, TRAILER_BYTES, UNSEALED, file_seal_status, seal, seal_file, seal_status


def test_doctests() -> None:
    assert doctest.testmod(sas_ros.integrity).failed == 0


def test_a_file_sealed_in_chunks_reads_as_the_blob_seal(tmp_path: Path) -> None:
    payload = bytes(range(256)) * 9000  # over two 1 MiB chunks
    path = tmp_path / "f"
    path.write_bytes(payload)
    assert file_seal_status(path) == UNSEALED
    seal_file(path)
    assert path.read_bytes() == seal(payload) and file_seal_status(path) == OK == seal_status(path.read_bytes())
    damaged = bytearray(path.read_bytes())
    damaged[len(payload) // 2] ^= 1
    path.write_bytes(bytes(damaged))
    assert file_seal_status(path) == MISMATCH == seal_status(bytes(damaged))
    path.write_bytes(b"x" * (TRAILER_BYTES - 1))
    assert file_seal_status(path) == UNSEALED == seal_status(b"")
