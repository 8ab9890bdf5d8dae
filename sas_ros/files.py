"""Files that a reader never sees half written: write beside the target, then rename over it; and where
the package's config/ files are (ROS-free).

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
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

__all__ = ["atomic_path", "atomic_write", "config_file", "temporary_path"]


def config_file(name: str) -> Path:
    """``config/<name>`` of the source tree, of an installed package (``<prefix>/share/sas_ros/config``) or
    of a colcon install found through AMENT_PREFIX_PATH; FileNotFoundError names every place looked in."""
    here = Path(__file__).resolve()  # <root>/sas_ros/files.py
    candidates = [here.parents[1] / "config", Path(sys.prefix) / "share" / "sas_ros" / "config"]
    # installed as <prefix>/lib/pythonX.Y/site-packages/sas_ros/files.py: data_files went to <prefix>/share
    if len(here.parents) > 4:  # noqa: PLR2004
        candidates.insert(1, here.parents[4] / "share" / "sas_ros" / "config")
    try:
        from ament_index_python.packages import get_package_share_directory  # noqa: PLC0415

        candidates.append(Path(get_package_share_directory("sas_ros")) / "config")
    except (ImportError, LookupError, OSError):  # no ament index, or sas_ros not in it
        pass
    for folder in candidates:
        if (folder / name).is_file():
            return folder / name
    msg = f"{name} not found in {[str(c) for c in candidates]}"
    raise FileNotFoundError(msg)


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
