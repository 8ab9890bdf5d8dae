"""Recover a recording that was not closed (killed recorder, full disk, cut copy) into a valid bag.

A recorder killed with SIGKILL leaves storage files but no metadata.yaml, and its MCAP file has no
summary: rosbags keeps the chunk being filled (~1 MiB) in memory, so every complete chunk is on
disk and only the last one is lost. :func:`recover_bag` reads every storage file sequentially
(MCAP with ``mcap.stream_reader.StreamReader``, stopping at the first incomplete record; sqlite3
from its ``topics``, ``messages`` and ``message_definitions`` tables), never modifies the original
and writes the complete messages, in storage order and bit for bit, into a new bag through
:class:`~sas_ros.data.bag.BagWriter`. Types that are not in the Kilted typestore are registered
from the definitions found in the files.
"""

from __future__ import annotations

import shutil
import sqlite3
import struct
import sys
import tempfile
from collections.abc import Iterator
from contextlib import ExitStack, closing
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, TYPE_CHECKING, BinaryIO, NamedTuple, cast

from mcap.exceptions import EndOfFile, InvalidMagic, McapError
from mcap.records import Channel, Chunk, Footer, Message, Schema
from mcap.stream_reader import CRCValidationError, StreamReader, breakup_chunk
from rosbags.interfaces import MessageDefinition, MessageDefinitionFormat

from sas_ros.data.bag import (
    STORAGE_SUFFIXES,
    BagWriter,
    custom_typestore,
    read_metadata,
    register_definition,
    storage_files,
    typestore,
)
from sas_ros.errors import BagError

if sys.version_info >= (3, 14):
    from compression import zstd
else:
    from backports import zstd

if TYPE_CHECKING:
    from rosbags.typesys.store import Typestore

_FORMATS = {"ros2msg": MessageDefinitionFormat.MSG, "ros2idl": MessageDefinitionFormat.IDL}
_SQLITE_SIDE_FILES = ("-journal", "-wal", "-shm")


@dataclass
class FileRecovery:
    """What was read from one storage file."""

    path: Path
    size: int
    """Bytes of the file (a .zstd file: after decompression)."""
    messages: int = 0
    readable_bytes: int | None = None
    """MCAP: bytes up to the end of the last complete record (None for sqlite3)."""
    complete: bool = False
    """MCAP: the footer was reached; sqlite3: no unfinished transaction had to be rolled back."""
    problem: str = ""
    """Why reading stopped before the end ('' if it did not)."""

    @property
    def unreadable_bytes(self) -> int | None:
        """Bytes after the last complete record (MCAP; None for sqlite3)."""
        return None if self.readable_bytes is None else self.size - self.readable_bytes

    def note(self, problem: str) -> None:
        self.problem = f"{self.problem}; {problem}" if self.problem else problem


@dataclass
class RecoverySummary:
    """The result of :func:`recover_bag`."""

    source: Path
    output: Path
    storage: str
    files: list[FileRecovery] = field(default_factory=list)
    topics: dict[str, tuple[str, int]] = field(default_factory=dict)
    """Topic -> (message type, messages recovered)."""
    skipped: dict[str, str] = field(default_factory=dict)
    """Topic -> why its messages were not recovered."""

    @property
    def messages(self) -> int:
        return sum(count for _, count in self.topics.values())

    def format(self) -> str:
        """A human-readable report: totals, then per file and per topic."""
        lines = [f"recovered {self.messages} messages from {self.source} into {self.output} ({self.storage})"]
        for file in self.files:
            line = f"  {file.path.name}: {file.messages} messages"
            if file.readable_bytes is not None:
                line += f", {file.unreadable_bytes} of {file.size} bytes at the end unreadable"
            line += "" if file.complete else ", not closed"
            lines.append(line + (f" ({file.problem})" if file.problem else ""))
        lines += [f"  {topic} [{msgtype}]: {count}" for topic, (msgtype, count) in self.topics.items()]
        lines += [f"  {topic}: skipped, {why}" for topic, why in self.skipped.items()]
        return "\n".join(lines)


class _Topic(NamedTuple):
    topic: str
    msgtype: str
    definition: MessageDefinition


class _Raw(NamedTuple):
    topic: str
    timestamp_ns: int
    data: bytes


def default_output(path: Path | str) -> Path:
    """``<bag>_recovered`` next to the bag (``<stem>_recovered`` for a single storage file)."""
    path = Path(path)
    if path.is_dir():
        return path.with_name(f"{path.name}_recovered")
    return path.with_name(f"{path.name.split('.')[0]}_recovered")


def recover_bag(path: Path | str, output: Path | str | None = None) -> RecoverySummary:
    """Write every complete message of the (unclosed, truncated) bag ``path`` into a new bag ``output``.

    ``path`` is a bag directory (the files of a split bag in part order, including a part still
    being written) or a single ``.mcap``/``.db3`` file, optionally ``.zstd``-compressed. ``output``
    (default :func:`default_output`) gets the same storage, uncompressed, and the sas_ros metadata
    of the original's metadata.yaml if it has a readable one.

    Raises:
        BagError: ``path`` is missing or holds no storage files, a file is not MCAP/sqlite3 at all,
            or ``output`` exists.
    """
    source = Path(path)
    if not source.exists():
        msg = f"bag not found: {source}"
        raise BagError(msg)
    files = _source_files(source)
    storages = {_storage_of(file) for file in files}
    if len(storages) > 1:
        msg = f"bag {source}: mixes storages {sorted(storages)} ({', '.join(f.name for f in files)})"
        raise BagError(msg)
    (storage,) = storages
    target = Path(output) if output is not None else default_output(source)
    if target.exists():
        msg = f"recovery output {target} exists already, not overwriting"
        raise BagError(msg)
    summary = RecoverySummary(source, target, storage)
    try:
        with ExitStack() as stack:
            tmp = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="bag_recover_")))
            output_bag = _Output(stack.enter_context(BagWriter(target, storage=storage)), summary)
            if source.is_dir() and (source / "metadata.yaml").is_file():
                try:
                    if metadata := read_metadata(source):
                        output_bag.writer.set_metadata(metadata)
                except (BagError, ValueError):
                    pass  # a damaged metadata.yaml is what recovery replaces
            for file in files:
                report = FileRecovery(file, file.stat().st_size)
                summary.files.append(report)
                accepted: set[str] = set()  # topics of this file whose messages go into the output
                for item in _read_file(file, storage, report, tmp):
                    if isinstance(item, _Topic):
                        if output_bag.add_topic(item):
                            accepted.add(item.topic)
                    elif item.topic in accepted:
                        output_bag.writer.write_raw(item.topic, item.timestamp_ns, item.data)
                        report.messages += 1
    except BaseException:
        shutil.rmtree(target, ignore_errors=True)  # created here: it did not exist before
        raise
    writer = output_bag.writer
    summary.topics = {topic: (msgtype, writer.message_counts[topic]) for topic, msgtype in writer.topics.items()}
    return summary


class _Output:
    """The recovered bag: adds each topic once, with its type registered from the files' definitions if needed."""

    def __init__(self, writer: BagWriter, summary: RecoverySummary) -> None:
        self.writer = writer
        self.summary = summary
        self.store: Typestore | None = None  # the Kilted typestore extended by the files' definitions

    def add_topic(self, item: _Topic) -> bool:
        """Whether the messages of ``item.topic`` are to be written (False: skipped, see the summary)."""
        known = self.writer.topics.get(item.topic)
        if known is not None:
            if known != item.msgtype:
                self.summary.skipped.setdefault(item.topic, f"type {item.msgtype} in a later file, {known} before (kept)")
            return known == item.msgtype
        if item.topic in self.summary.skipped:
            return False
        store = typestore()
        if item.msgtype not in store.types:
            store = self.store = self.store or custom_typestore()
            try:
                if item.msgtype not in store.types:
                    register_definition(store, item.topic, item.msgtype, item.definition, self.summary.source)
            except BagError as err:
                self.summary.skipped[item.topic] = str(err)
                return False
        self.writer.add_topic(item.topic, item.msgtype, store=store)
        return True


def _source_files(source: Path) -> list[Path]:
    if source.is_file():
        _storage_of(source)
        return [source]
    files = storage_files(source)
    if not files:
        msg = f"{source}: not a bag (no .mcap or .db3 storage files, optionally .zstd, in it)"
        raise BagError(msg)
    return files


def _storage_of(file: Path) -> str:
    suffix = file.name.removesuffix(".zstd")
    for storage, ending in STORAGE_SUFFIXES.items():
        if suffix.endswith(ending):
            return storage
    msg = f"{file}: not a bag storage file (.mcap or .db3, optionally .zstd)"
    raise BagError(msg)


def _read_file(file: Path, storage: str, report: FileRecovery, tmp: Path) -> Iterator[_Topic | _Raw]:
    plain = file
    if file.name.endswith(".zstd"):
        plain = tmp / file.name.removesuffix(".zstd")
        if problem := _decompress(file, plain):
            report.note(problem)
        report.size = plain.stat().st_size
    if storage == "mcap":
        with plain.open("rb") as stream:
            yield from _read_mcap(stream, file, report)
    else:
        yield from _read_sqlite(plain, file, report, tmp)
    if plain is not file:
        plain.unlink()


def _decompress(file: Path, into: Path) -> str:
    """Decompress a zstd file as far as it goes; returns the problem that stopped it, '' if none."""
    with file.open("rb") as raw, zstd.open(raw, "rb") as source, into.open("wb") as out:
        try:
            shutil.copyfileobj(source, out)
        except (EOFError, zstd.ZstdError) as err:
            return f"zstd data cut short: {err}"
    return ""


class _WholeReads:
    """A stream whose reads return every byte asked for or raise EndOfFile.

    The MCAP stream reader takes a short read of a truncated record as the record's data; this
    makes it stop at the truncation instead, and tracks where the last complete record ended.
    """

    def __init__(self, stream: BinaryIO) -> None:
        self.stream = stream
        self.position = 0

    def read(self, size: int) -> bytes:
        data = self.stream.read(size)
        if len(data) < size:
            raise EndOfFile
        self.position += size
        return data


def _read_mcap(stream: BinaryIO, file: Path, report: FileRecovery) -> Iterator[_Topic | _Raw]:
    source = _WholeReads(stream)
    report.readable_bytes = 0
    schemas: dict[int, Schema] = {}
    topics: dict[int, str] = {}
    try:
        for record in StreamReader(cast("IO[bytes]", source), emit_chunks=True).records:  # it only calls read()
            # A chunk is parsed whole before any of its messages is passed on: all or nothing.
            for item in breakup_chunk(record, validate_crc=True) if isinstance(record, Chunk) else [record]:
                if isinstance(item, Schema):
                    schemas[item.id] = item
                elif isinstance(item, Channel):
                    topic = _mcap_topic(item, schemas, report)
                    if topic is not None:
                        topics[item.id] = item.topic
                        yield topic
                elif isinstance(item, Message) and item.channel_id in topics:
                    yield _Raw(topics[item.channel_id], item.log_time, item.data)
                elif isinstance(item, Footer):
                    report.complete = True
            report.readable_bytes = source.position
        report.readable_bytes = source.position  # the closing magic after the footer
    except EndOfFile:
        pass  # the truncation: everything before it was passed on
    except InvalidMagic as err:
        if source.position <= len(b"\x89MCAP0\r\n"):
            msg = f"{file}: not an MCAP file ({err})"
            raise BagError(msg) from err
        report.note(f"damaged after byte {report.readable_bytes}: {err}")
    except (McapError, CRCValidationError, zstd.ZstdError, ValueError, struct.error, UnicodeDecodeError) as err:
        report.note(f"damaged after byte {report.readable_bytes}: {type(err).__name__}: {err}")


def _mcap_topic(channel: Channel, schemas: dict[int, Schema], report: FileRecovery) -> _Topic | None:
    schema = schemas.get(channel.schema_id)
    if schema is None or channel.message_encoding != "cdr":
        why = "no schema" if schema is None else f"message encoding {channel.message_encoding!r}, not cdr"
        report.note(f"channel {channel.topic} skipped: {why}")
        return None
    definition = MessageDefinition(_FORMATS.get(schema.encoding, MessageDefinitionFormat.NONE), schema.data.decode())
    return _Topic(channel.topic, schema.name, definition)


def _read_sqlite(db: Path, file: Path, report: FileRecovery, tmp: Path) -> Iterator[_Topic | _Raw]:
    """The committed rows of a rosbag2 sqlite3 file (schema of bag version 9, or older without definitions)."""
    side_files = [db.with_name(db.name + side) for side in _SQLITE_SIDE_FILES if db.with_name(db.name + side).is_file()]
    report.complete = not side_files
    if side_files:
        # sqlite3 rolls back (or replays) an unfinished transaction on opening: do it on a copy.
        copy = tmp / f"copy_{db.name}"
        for original in (db, *side_files):
            shutil.copyfile(original, copy.with_name(copy.name + original.name.removeprefix(db.name)))
        uri = f"file:{copy}"
    else:
        uri = f"file:{db}?mode=ro"
    try:
        with closing(sqlite3.connect(uri, uri=True)) as conn:
            tables = {row[0] for row in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
            if not {"topics", "messages"} <= tables:
                msg = f"{file}: not a rosbag2 sqlite3 file (tables {sorted(tables)}, no topics and messages)"
                raise BagError(msg)
            definitions: dict[str, MessageDefinition] = {}
            if "message_definitions" in tables:
                for msgtype, encoding, text in conn.execute(
                    "SELECT topic_type, encoding, encoded_message_definition FROM message_definitions",
                ):
                    definitions[msgtype] = MessageDefinition(_FORMATS.get(encoding, MessageDefinitionFormat.NONE), text)
            names: dict[int, str] = {}
            for topic_id, name, msgtype, serialization in conn.execute(
                "SELECT id, name, type, serialization_format FROM topics ORDER BY id",
            ):
                if serialization != "cdr":
                    report.note(f"topic {name} skipped: serialization {serialization!r}, not cdr")
                    continue
                names[topic_id] = name
                yield _Topic(name, msgtype, definitions.get(msgtype, MessageDefinition(MessageDefinitionFormat.NONE, "")))
            for topic_id, timestamp, data in conn.execute("SELECT topic_id, timestamp, data FROM messages ORDER BY id"):
                if topic_id in names:
                    yield _Raw(names[topic_id], int(timestamp), bytes(data))
    except sqlite3.DatabaseError as err:
        if report.messages == 0:
            msg = f"{file}: not a readable sqlite3 file: {err}"
            raise BagError(msg) from err
        report.note(f"damaged after {report.messages} messages: {err}")
