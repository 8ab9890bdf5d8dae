"""sas_ros.files: the one write-then-rename helper."""

from __future__ import annotations

import doctest
from pathlib import Path

import pytest

import sas_ros.files
from sas_ros.files import atomic_path, atomic_write, temporary_path


def test_doctests() -> None:
    assert doctest.testmod(sas_ros.files).failed == 0


def test_text_and_bytes_replace_the_file_and_leave_no_temporary(tmp_path: Path) -> None:
    path = tmp_path / "x.json"
    atomic_write(path, "old")
    assert atomic_write(path, b"\x00new") == path
    assert path.read_bytes() == b"\x00new"
    assert [p.name for p in tmp_path.iterdir()] == ["x.json"]


def test_a_failed_write_keeps_the_old_file_and_removes_the_temporary(tmp_path: Path) -> None:
    path = tmp_path / "ckpt"
    path.write_text("old")
    with pytest.raises(RuntimeError, match="disk full"), atomic_path(path) as tmp:
        tmp.write_text("half")
        raise RuntimeError("disk full")
    assert path.read_text() == "old"
    assert not temporary_path(path).exists()


def test_the_temporary_sits_beside_the_target_with_tmp_appended(tmp_path: Path) -> None:
    with atomic_path(tmp_path / "learner.ckpt") as tmp:
        assert tmp == tmp_path / "learner.ckpt.tmp"
        tmp.write_text("x")
    assert (tmp_path / "learner.ckpt").read_text() == "x"


def test_a_missing_folder_is_an_error_not_created(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        atomic_write(tmp_path / "missing" / "x", "x")
    assert not (tmp_path / "missing").exists()
