"""A content checksum sealed onto the end of a file or blob: the sha256 of every byte before it.

The trailer is :data:`MAGIC` followed by the 32-byte digest. Zip readers (``torch.load``, ``np.load``)
find a zip's directory from its end and ignore bytes after it, so a sealed checkpoint or npz still
loads as one. A damaged byte in the payload or the digest fails the check; one in the magic makes
the seal unrecognisable (:data:`UNSEALED`), which a reader tells from a file written before seals
by the format version inside.

Example::

    >>> blob = seal(b"payload")
    >>> seal_status(blob), blob[: -TRAILER_BYTES]
    ('ok', b'payload')
    >>> seal_status(b"payload"), seal_status(b"Payload" + blob[7:])
    ('unsealed', 'mismatch')
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import BinaryIO, Literal

MAGIC = b"\nsas_ros.sha256\n"
TRAILER_BYTES = len(MAGIC) + hashlib.sha256().digest_size
OK: Literal["ok"] = "ok"
UNSEALED: Literal["unsealed"] = "unsealed"
MISMATCH: Literal["mismatch"] = "mismatch"
SealStatus = Literal["ok", "unsealed", "mismatch"]
_CHUNK = 1 << 20


def seal(payload: bytes) -> bytes:
    """``payload`` followed by its trailer."""
    return payload + MAGIC + hashlib.sha256(payload).digest()


def seal_status(blob: bytes | memoryview) -> SealStatus:
    """``ok`` (the digest matches), ``unsealed`` (no trailer) or ``mismatch`` (the content changed)."""
    view = memoryview(blob)
    if len(view) < TRAILER_BYTES or view[-TRAILER_BYTES : -TRAILER_BYTES + len(MAGIC)] != MAGIC:
        return UNSEALED
    digest = hashlib.sha256(view[:-TRAILER_BYTES]).digest()
    return OK if view[-len(digest) :] == digest else MISMATCH


def seal_file(path: str | os.PathLike[str]) -> None:
    """Append the trailer to the file at ``path`` (hashed in chunks: a checkpoint can be GBs)."""
    with Path(path).open("r+b") as f:
        digest = _sha256(f, os.fstat(f.fileno()).st_size)
        f.write(MAGIC + digest)


def file_seal_status(path: str | os.PathLike[str]) -> SealStatus:
    """:func:`seal_status` of the file at ``path``, read in chunks."""
    with Path(path).open("rb") as f:
        size = os.fstat(f.fileno()).st_size
        if size < TRAILER_BYTES:
            return UNSEALED
        f.seek(size - TRAILER_BYTES)
        trailer = f.read(TRAILER_BYTES)
        if trailer[: len(MAGIC)] != MAGIC:
            return UNSEALED
        f.seek(0)
        return OK if _sha256(f, size - TRAILER_BYTES) == trailer[len(MAGIC) :] else MISMATCH


def _sha256(f: BinaryIO, size: int) -> bytes:
    """The sha256 of the next ``size`` bytes of the binary file ``f``; leaves it after them."""
    digest = hashlib.sha256()
    left = size
    while left > 0:
        chunk = f.read(min(_CHUNK, left))
        if not chunk:
            break
        digest.update(chunk)
        left -= len(chunk)
    return digest.digest()
