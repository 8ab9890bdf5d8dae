"""Files that a reader never sees half written: write beside the target, then rename over it (ROS-free).

A rename within one folder is atomic: a reader, or a run resumed after a kill, finds the old file
or the new one, never a mix. The temporary file is the target's name plus ``.tmp``.

Example::

    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     path = atomic_write(Path(folder) / "state.json", '{"step": 1}')
    ...     path.read_text(), sorted(p.name for p in path.parent.iterdir())
    ('{"step": 1}', ['state.json'])
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

__all__ = ["atomic_path", "atomic_write", "temporary_path"]


def temporary_path(path: str | os.PathLike[str]) -> Path:
    """Where :func:`atomic_path` writes before the rename: ``path`` with ``.tmp`` appended."""
    path = Path(path)
    return path.with_name(path.name + ".tmp")


@contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """A temporary path beside ``path`` to write to, for writers that take a path (``torch.save``).

    When the block ends, the temporary file replaces ``path``; when it raises, the temporary file is
    removed and ``path`` is left as it was. The folder must exist.
    """
    target = Path(path)
    tmp = temporary_path(target)
    try:
        yield tmp
        tmp.replace(target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def atomic_write(path: str | os.PathLike[str], data: str | bytes, *, encoding: str = "utf-8") -> Path:
    """Write ``data`` (text or bytes) to ``path`` through :func:`atomic_path`; returns the path."""
    with atomic_path(path) as tmp:
        if isinstance(data, bytes):
            tmp.write_bytes(data)
        else:
            tmp.write_text(data, encoding=encoding)
    return Path(path)
