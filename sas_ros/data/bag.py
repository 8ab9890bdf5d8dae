"""The one adapter between sas_ros and rosbag2 bags (rosbags), ROS-free.

Always an explicit typestore (ROS 2 Kilted) and writer version; rosbags errors
are re-raised as :class:`~sas_ros.errors.BagError` naming the bag.
"""

from __future__ import annotations

import json
import struct
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml
from rosbags.interfaces import MessageDefinitionFormat
from rosbags.rosbag2 import Reader, ReaderError, Writer, WriterError
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin
from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore

from sas_ros.errors import BagError

if TYPE_CHECKING:
    from rosbags.interfaces import Connection
    from rosbags.typesys.store import Typestore

BAG_VERSION = 9
METADATA_KEY = "sas_ros"
"""Key of the bag's custom data holding sas_ros metadata as JSON."""

_TYPESTORE: Typestore | None = None


def typestore() -> Typestore:
    """The ROS 2 Kilted typestore (message definitions of common_interfaces etc.)."""
    global _TYPESTORE  # noqa: PLW0603 - an immutable cache, built once
    if _TYPESTORE is None:
        _TYPESTORE = get_typestore(Stores.ROS2_KILTED)
    return _TYPESTORE


class BagWriter:
    """Write a rosbag2 directory (MCAP by default) from raw CDR bytes or rosbags messages.

    Example::

        with BagWriter(path) as bag:
            bag.add_topic("/skill_id", "std_msgs/msg/Int32")
            bag.write_raw("/skill_id", stamp_ns, cdr_bytes)
    """

    def __init__(self, path: Path | str, *, storage: str = "mcap", compression: str | None = None) -> None:
        self.path = Path(path)
        plugins = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}
        if storage not in plugins:
            msg = f"bag storage {storage!r}: use one of {sorted(plugins)}"
            raise BagError(msg)
        if compression not in (None, "", "none", "zstd"):
            msg = f"bag compression {compression!r}: use 'zstd' or none"
            raise BagError(msg)
        try:
            self._writer = Writer(self.path, version=BAG_VERSION, storage_plugin=plugins[storage])
            if compression == "zstd":
                self._writer.set_compression(CompressionMode.FILE, CompressionFormat.ZSTD)
        except WriterError as err:
            msg = f"cannot create bag {self.path}: {err}"
            raise BagError(msg) from err
        self._connections: dict[str, Connection] = {}
        self.message_counts: dict[str, int] = {}
        self._open = False

    def open(self) -> BagWriter:
        try:
            self._writer.open()
        except WriterError as err:
            msg = f"cannot open bag {self.path} for writing: {err}"
            raise BagError(msg) from err
        self._open = True
        return self

    def close(self) -> None:
        if self._open:
            self._writer.close()
            self._open = False

    def __enter__(self) -> BagWriter:
        return self.open()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    @property
    def topics(self) -> dict[str, str]:
        """Topic name -> message type of every connection added so far."""
        return {topic: conn.msgtype for topic, conn in self._connections.items()}

    def add_topic(self, topic: str, msgtype: str) -> None:
        """Add a connection for ``topic`` of ROS type ``msgtype`` (e.g. ``std_msgs/msg/Int32``)."""
        if topic in self._connections:
            return
        if msgtype not in typestore().types:
            msg = f"topic {topic}: message type {msgtype} is not in the ROS 2 Kilted typestore"
            raise BagError(msg)
        try:
            self._connections[topic] = self._writer.add_connection(topic, msgtype, typestore=typestore())
        except WriterError as err:
            msg = f"bag {self.path}: cannot add topic {topic}: {err}"
            raise BagError(msg) from err
        self.message_counts[topic] = 0

    def write_raw(self, topic: str, timestamp_ns: int, data: bytes | memoryview) -> None:
        """Append one CDR-serialized message (as received by a ``raw=True`` subscription)."""
        connection = self._connections.get(topic)
        if connection is None:
            msg = f"bag {self.path}: topic {topic} was never added"
            raise BagError(msg)
        self._writer.write(connection, int(timestamp_ns), data)
        self.message_counts[topic] += 1

    def write(self, topic: str, timestamp_ns: int, message: object) -> None:
        """Serialize a rosbags message object (see :func:`typestore`) and append it."""
        msgtype = self._connections[topic].msgtype
        self.write_raw(topic, timestamp_ns, typestore().serialize_cdr(message, msgtype))

    def set_metadata(self, metadata: dict[str, Any]) -> None:
        """Store sas_ros metadata (JSON) in the bag's ``custom_data`` (metadata.yaml)."""
        self._writer.set_custom_data(METADATA_KEY, json.dumps(metadata, sort_keys=True))


@dataclass(frozen=True)
class BagMessage:
    """One deserialized message read from a bag."""

    topic: str
    msgtype: str
    timestamp_ns: int
    message: Any
    """The decoded rosbags message, or the CDR bytes for :func:`read_raw_messages`."""


def read_metadata(path: Path | str) -> dict[str, Any]:
    """The sas_ros metadata stored by :meth:`BagWriter.set_metadata` ({} if none)."""
    yaml_path = Path(path) / "metadata.yaml"
    if not yaml_path.is_file():
        return {}  # a bare .mcap file has no rosbag2 metadata
    try:
        info = yaml.safe_load(yaml_path.read_text())["rosbag2_bagfile_information"]
    except (yaml.YAMLError, KeyError, TypeError) as err:
        msg = f"bag {path}: malformed metadata.yaml: {err}"
        raise BagError(msg) from err
    raw = (info.get("custom_data") or {}).get(METADATA_KEY)
    return json.loads(raw) if raw else {}


def bag_topics(path: Path | str) -> dict[str, tuple[str, int]]:
    """Topic -> (message type, message count) of a bag."""
    with _open_reader(path) as reader:
        return {c.topic: (c.msgtype, c.msgcount) for c in reader.connections}


def read_messages(path: Path | str, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
    """Yield the messages of ``topics`` (all if None) in bag time order, deserialized.

    Raises:
        BagError: the bag is missing or corrupt, or a requested topic is absent.
    """
    store = _typestore_for(path, topics)
    arrays = MultiArrayDecoder()
    for message in read_raw_messages(path, topics):
        try:
            decoded = None
            if message.msgtype in _MULTIARRAY_DTYPES:
                decoded = arrays.decode(message.message, message.msgtype, message.topic)
            if decoded is None:
                decoded = store.deserialize_cdr(message.message, message.msgtype)
        except (ValueError, KeyError, AssertionError, IndexError, struct.error) as err:
            msg = f"bag {path}: topic {message.topic} at t={message.timestamp_ns / 1e9:.6f}: undecodable: {err}"
            raise BagError(msg) from err
        yield BagMessage(message.topic, message.msgtype, message.timestamp_ns, decoded)


_MULTIARRAY_DTYPES = {
    f"std_msgs/msg/{name}MultiArray": dtype
    for name, dtype in (
        ("Float64", "<f8"), ("Float32", "<f4"), ("Int8", "<i1"), ("Int16", "<i2"), ("Int32", "<i4"),
        ("Int64", "<i8"), ("UInt8", "<u1"), ("UInt16", "<u2"), ("UInt32", "<u4"), ("UInt64", "<u8"),
        ("Byte", "<i1"),  # as rosbags decodes ROS 2 byte
    )
}
_U32 = struct.Struct("<I")


@dataclass(frozen=True)
class ArrayDim:
    """``std_msgs/msg/MultiArrayDimension`` as decoded by :func:`decode_multiarray`."""

    label: str
    size: int
    stride: int


@dataclass(frozen=True)
class ArrayLayout:
    """``std_msgs/msg/MultiArrayLayout`` as decoded by :func:`decode_multiarray`."""

    dim: list[ArrayDim]
    data_offset: int


@dataclass(frozen=True)
class MultiArray:
    """A decoded ``std_msgs/msg/*MultiArray``: the same ``layout``/``data`` attributes as the rosbags class."""

    layout: ArrayLayout
    data: Any


def decode_multiarray(data: bytes | memoryview, msgtype: str) -> MultiArray | None:
    """Decode a little-endian CDR ``std_msgs/msg/*MultiArray`` ~10x faster than the generic deserializer.

    Returns None (use the generic path) for big-endian data. Offsets of CDR
    alignment count from the end of the 4-byte encapsulation header.

    Raises:
        ValueError: the bytes are too short for what they announce.
    """
    result = _decode_multiarray(data, msgtype)
    return None if result is None else result[0]


def _decode_multiarray(data: bytes | memoryview, msgtype: str) -> tuple[MultiArray, int] | None:
    """:func:`decode_multiarray` and the byte offset of the data in ``data``."""
    raw = memoryview(data)
    if len(raw) < 4 or raw[1] != 1:  # noqa: PLR2004 - encapsulation kind 1: CDR little-endian
        return None
    body = raw[4:]
    pos = 0

    def u32() -> int:
        nonlocal pos
        pos = (pos + 3) & ~3
        (value,) = _U32.unpack_from(body, pos)
        pos += 4
        return int(value)

    dims: list[ArrayDim] = []
    for _ in range(u32()):
        length = u32()
        if length < 1 or pos + length > len(body):
            msg = f"{msgtype}: bad label length {length}"
            raise ValueError(msg)
        label = bytes(body[pos : pos + length - 1]).decode()
        pos += length
        size = u32()
        dims.append(ArrayDim(label, size, u32()))
    offset = u32()
    count = u32()
    dtype = np.dtype(_MULTIARRAY_DTYPES[msgtype])
    if count == 0:
        return MultiArray(ArrayLayout(dims, offset), np.zeros(0, dtype=dtype.newbyteorder("="))), 4 + pos
    pos = (pos + dtype.itemsize - 1) & ~(dtype.itemsize - 1)
    if pos + count * dtype.itemsize > len(body):
        msg = f"{msgtype}: {count} values announced but only {len(body) - pos} bytes left"
        raise ValueError(msg)
    values = np.frombuffer(body, dtype=dtype, count=count, offset=pos).copy()
    return MultiArray(ArrayLayout(dims, offset), values), 4 + pos


class MultiArrayDecoder:
    """:func:`decode_multiarray` with a cache: consecutive messages of a topic share their layout bytes.

    The bytes before the data (header, layout, data count, padding) of the last
    decoded message per topic are kept; a message starting with the same bytes
    reuses that layout and only copies its data.
    """

    def __init__(self) -> None:
        self._last: dict[tuple[str, str], tuple[bytes, ArrayLayout, np.dtype[Any], int]] = {}

    def decode(self, data: bytes | memoryview, msgtype: str, topic: str = "") -> MultiArray | None:
        """Decode one message; ``topic`` keys the cache (messages of one topic share a layout)."""
        raw = bytes(data)
        cached = self._last.get((topic, msgtype))
        if cached is not None:
            prefix, layout, dtype, count = cached
            if raw.startswith(prefix) and len(raw) >= len(prefix) + count * dtype.itemsize:
                values = np.frombuffer(raw, dtype=dtype, count=count, offset=len(prefix)).copy()
                return MultiArray(layout, values)
        result = _decode_multiarray(raw, msgtype)
        if result is None:
            return None
        decoded, start = result
        self._last[(topic, msgtype)] = (raw[:start], decoded.layout, np.dtype(_MULTIARRAY_DTYPES[msgtype]), decoded.data.size)
        return decoded


def _typestore_for(path: Path | str, topics: Iterable[str] | None) -> Typestore:
    """The Kilted typestore, extended by the bag's own definitions of types it lacks (custom messages)."""
    store = typestore()
    wanted = None if topics is None else set(topics)
    with _open_reader(path) as reader:
        unknown = [
            c for c in reader.connections
            if (wanted is None or c.topic in wanted) and c.msgtype not in store.types
        ]
        if not unknown:
            return store
        extended = get_typestore(Stores.ROS2_KILTED)
        for connection in unknown:
            definition = connection.msgdef
            try:
                if definition.format == MessageDefinitionFormat.MSG:
                    types = get_types_from_msg(definition.data, connection.msgtype)
                elif definition.format == MessageDefinitionFormat.IDL:
                    types = _types_from_idl(definition.data)
                else:
                    types = {}
                extended.register({k: v for k, v in types.items() if k not in extended.fielddefs})
            except Exception as err:  # rosbags raises several parser errors
                msg = f"bag {path}: topic {connection.topic}: cannot parse the definition of {connection.msgtype}: {err}"
                raise BagError(msg) from err
            if connection.msgtype not in extended.types:
                msg = (
                    f"bag {path}: topic {connection.topic}: type {connection.msgtype} is not a ROS 2 Kilted type "
                    "and the bag carries no definition of it"
                )
                raise BagError(msg)
    return extended


def _types_from_idl(text: str) -> dict[str, Any]:
    """Types of an IDL definition, or of rosbag2's concatenation of several (``=====...`` + ``IDL: name``)."""
    separator = "=" * 80 + "\n"
    if not text.startswith(f"{separator}IDL: "):
        return dict(get_types_from_idl(text))
    types: dict[str, Any] = {}
    for block in text.split(separator)[1:]:
        _, idl = block.split("\n", 1)
        types.update(get_types_from_idl(idl))
    return types


def read_raw_messages(path: Path | str, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
    """Like :func:`read_messages`, but ``message`` is the serialized CDR bytes (for replay)."""
    wanted = None if topics is None else set(topics)
    with _open_reader(path) as reader:
        available = {c.topic for c in reader.connections}
        if wanted is not None and wanted - available:
            msg = f"bag {path}: topic(s) {sorted(wanted - available)} not found; it has {sorted(available)}"
            raise BagError(msg)
        connections = [c for c in reader.connections if wanted is None or c.topic in wanted]
        try:
            for connection, timestamp, data in reader.messages(connections=connections):
                yield BagMessage(connection.topic, connection.msgtype, int(timestamp), bytes(data))
        except (ReaderError, ValueError, KeyError, AssertionError) as err:
            msg = f"bag {path}: corrupt or unreadable message data: {err}"
            raise BagError(msg) from err


class _open_reader:  # noqa: N801 - used like a function
    def __init__(self, path: Path | str) -> None:
        self.path = Path(path)
        if not self.path.exists():
            msg = f"bag not found: {self.path}"
            raise BagError(msg)
        try:
            self.reader = Reader(self.path)
            self.reader.open()
        except ReaderError as err:
            msg = f"cannot read bag {self.path}: {err}{_damage_hint(self.path)}"
            raise BagError(msg) from err
        except Exception as err:  # rosbags raises plain errors on some corrupt files
            msg = f"cannot read bag {self.path} (corrupt?): {type(err).__name__}: {err}{_damage_hint(self.path)}"
            raise BagError(msg) from err

    def __enter__(self) -> Reader:
        return self.reader

    def __exit__(self, *exc: object) -> None:
        self.reader.close()


def _damage_hint(path: Path) -> str:
    """Why a bag that exists may fail to open: truncated or damaged storage files, or no bag at all."""
    if path.is_dir() and not (path / "metadata.yaml").is_file():
        return " (no metadata.yaml: not a rosbag2 directory)"
    return " (the file is truncated or damaged, e.g. a recording that was not closed)"
