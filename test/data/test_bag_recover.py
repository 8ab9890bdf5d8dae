"""recover_bag / bag_recover: unclosed and truncated recordings become valid bags with every complete message."""

from __future__ import annotations

import hashlib
import shutil
import sqlite3
import subprocess
import sys
import textwrap
from contextlib import closing
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from rosbags.rosbag2 import Reader
from rosbags.typesys import get_types_from_msg

from sas_ros.data.bag import BagWriter, bag_topics, custom_typestore, read_messages, read_raw_messages, typestore
from sas_ros.data.recover import recover_bag
from sas_ros.errors import BagError
from sas_ros.tools.bag_recover import main as bag_recover

T = typestore().types
CUSTOM = "float64[] torques\nstring note\n"
Message = tuple[str, int, bytes]


def write_chunky_bag(path: Path, big: int = 600) -> list[Message]:
    """~8 KB Float64MultiArray messages (enough for several 1 MiB MCAP chunks), a custom type, a String.

    Every message has a time stamp of its own, increasing, so a chunk's time range picks its messages.
    """
    store = custom_typestore()
    store.register(get_types_from_msg(CUSTOM, "my_robot/msg/Torque"))
    layout = T["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)
    written: list[Message] = []
    with BagWriter(path) as bag:
        bag.add_topic("/big", "std_msgs/msg/Float64MultiArray")
        bag.add_topic("/torque", "my_robot/msg/Torque", store=store)
        bag.add_topic("/note", "std_msgs/msg/String")
        t = 1_000_000_000
        for i in range(big):
            items = [("/big", typestore().serialize_cdr(
                T["std_msgs/msg/Float64MultiArray"](layout=layout, data=np.full(1000, float(i))), "std_msgs/msg/Float64MultiArray"))]
            if i % 10 == 0:
                torque = store.types["my_robot/msg/Torque"](torques=np.array([i, -i], dtype=np.float64), note=f"t{i}")
                items.append(("/torque", store.serialize_cdr(torque, "my_robot/msg/Torque")))
                items.append(("/note", typestore().serialize_cdr(T["std_msgs/msg/String"](data=f"n{i}"), "std_msgs/msg/String")))
            for topic, raw in items:
                t += 1_000_000
                bag.write_raw(topic, t, raw)
                written.append((topic, t, bytes(raw)))
    return written


def recovered_messages(path: Path) -> list[Message]:
    with Reader(path) as reader:
        return [(c.topic, t, bytes(d)) for c, t, d in reader.messages()]


def digest(directory: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(directory.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def chunky(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[Message]]:
    path = tmp_path_factory.mktemp("chunky") / "bag"
    return path, write_chunky_bag(path)


def test_truncated_mcap_keeps_every_message_of_its_complete_chunks(tmp_path: Path, chunky: tuple[Path, list[Message]]) -> None:
    original, written = chunky
    data = (original / "bag.mcap").read_bytes()
    with (original / "bag.mcap").open("rb") as stream:
        chunks = sorted(make_reader(stream).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
    assert len(chunks) >= 4
    ends = [c.chunk_start_offset + c.chunk_length for c in chunks]
    cuts = {
        "in the first chunk": (chunks[0].chunk_start_offset + chunks[0].chunk_length // 2, 0),
        "right after chunk 1": (ends[1], 2),
        "in chunk 2": (chunks[2].chunk_start_offset + 1000, 2),
        "in chunk 2's message index": (ends[2] + 5, 3),
        "after chunk 2's message index": (chunks[3].chunk_start_offset, 3),
        "in the summary (no footer)": (len(data) - 40, len(chunks)),
    }
    for what, (cut, complete_chunks) in cuts.items():
        bag = tmp_path / what.replace(" ", "_").replace("'", "")
        bag.mkdir()
        (bag / f"{bag.name}.mcap").write_bytes(data[:cut])  # an unclosed recording: no metadata.yaml
        before = digest(bag)
        summary = recover_bag(bag)
        assert digest(bag) == before, f"{what}: the original was modified"
        end_time = chunks[complete_chunks - 1].message_end_time if complete_chunks else 0
        expected = [m for m in written if m[1] <= end_time]
        assert recovered_messages(summary.output) == expected, what
        assert [(m.topic, m.timestamp_ns, m.message) for m in read_raw_messages(summary.output)] == expected, what
        assert summary.messages == len(expected)
        (report,) = summary.files
        assert report.size == cut and not report.complete
        assert report.readable_bytes is not None and report.readable_bytes <= cut
        if what == "right after chunk 1":
            assert report.unreadable_bytes == 0
        if what == "in chunk 2":
            assert report.unreadable_bytes == cut - chunks[2].chunk_start_offset
        if expected:
            counts = {topic: sum(1 for m in expected if m[0] == topic) for topic in ("/big", "/torque", "/note")}
            assert {t: n for t, (_, n) in summary.topics.items()} == counts
            assert {t: n for t, (_, n) in bag_topics(summary.output).items()} == counts
            assert summary.topics["/torque"][0] == "my_robot/msg/Torque"
            first = next(read_messages(summary.output, ["/torque"]))
            assert first.message.note == "t0"  # the custom type came from the schema in the file


def test_a_closed_bag_without_metadata_is_recovered_whole(tmp_path: Path, chunky: tuple[Path, list[Message]]) -> None:
    original, written = chunky
    bag = tmp_path / "bag"
    shutil.copytree(original, bag)
    (bag / "metadata.yaml").unlink()
    with pytest.raises(BagError, match=f"run `bag_recover {bag}`"):
        next(read_messages(bag))
    summary = recover_bag(bag, tmp_path / "fixed")
    assert summary.output == tmp_path / "fixed"
    assert summary.files[0].complete and summary.files[0].unreadable_bytes == 0
    assert recovered_messages(tmp_path / "fixed") == written


def test_a_truncated_file_names_bag_recover(tmp_path: Path, chunky: tuple[Path, list[Message]]) -> None:
    original, _ = chunky
    bag = tmp_path / "bag"
    shutil.copytree(original, bag)
    data = (bag / "bag.mcap").read_bytes()
    (bag / "bag.mcap").write_bytes(data[: len(data) // 2])
    with pytest.raises(BagError, match="run `bag_recover"):
        list(read_messages(bag))


def test_sqlite3_bag_without_metadata(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    with BagWriter(bag, storage="sqlite3") as writer:
        writer.add_topic("/counter", "std_msgs/msg/Int32")
        for i in range(50):
            writer.write("/counter", (i + 1) * 1000, T["std_msgs/msg/Int32"](data=i))
    written = recovered_messages(bag)
    (bag / "metadata.yaml").unlink()
    summary = recover_bag(bag)
    assert summary.storage == "sqlite3" and summary.output == tmp_path / "bag_recovered"
    assert (summary.output / "bag_recovered.db3").is_file()
    assert recovered_messages(summary.output) == written
    assert summary.files[0].complete


def test_old_sqlite3_schema_and_a_type_without_definition(tmp_path: Path) -> None:
    """A rosbag2 sqlite3 file of the older schema (no message_definitions): Kilted types are recovered,
    a custom type that nothing defines is skipped and named."""
    bag = tmp_path / "old"
    bag.mkdir()
    int32 = typestore().serialize_cdr(T["std_msgs/msg/Int32"](data=7), "std_msgs/msg/Int32")
    with closing(sqlite3.connect(bag / "old_0.db3")) as conn:
        conn.executescript(
            "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT, type TEXT, serialization_format TEXT,"
            " offered_qos_profiles TEXT);"
            "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER, timestamp INTEGER, data BLOB);",
        )
        conn.executemany("INSERT INTO topics VALUES(?, ?, ?, 'cdr', '')", [(1, "/a", "std_msgs/msg/Int32"), (2, "/b", "my/msg/Unknown")])
        conn.executemany("INSERT INTO messages(topic_id, timestamp, data) VALUES(?, ?, ?)",
                         [(1, 10, int32), (2, 11, b"\x00\x01\x00\x00"), (1, 12, int32)])
        conn.commit()
    summary = recover_bag(bag)
    assert recovered_messages(summary.output) == [("/a", 10, int32), ("/a", 12, int32)]
    assert summary.topics == {"/a": ("std_msgs/msg/Int32", 2)}
    assert "my/msg/Unknown is not a ROS 2 Kilted type and the bag carries no definition" in summary.skipped["/b"]
    assert "/b: skipped" in summary.format()


def run_and_kill(code: str) -> None:
    """Run ``code`` in a Python process that SIGKILLs itself at the end (no close, no metadata.yaml)."""
    script = textwrap.dedent(code) + "\nimport os, signal\nos.kill(os.getpid(), signal.SIGKILL)\n"
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120, check=False)  # noqa: S603
    assert result.returncode == -9, result.stderr


def test_killed_sqlite3_recording_keeps_what_was_committed(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    run_and_kill(f"""
        import sas_ros.data.bag as bag_module
        from sas_ros.data.bag import BagWriter, typestore
        Int32 = typestore().types["std_msgs/msg/Int32"]
        bag_module.SQLITE_COMMIT_PERIOD_S = 0.0  # commit after every message
        writer = BagWriter({str(bag)!r}, storage="sqlite3").open()
        writer.add_topic("/counter", "std_msgs/msg/Int32")
        for i in range(100):
            writer.write("/counter", i + 1, Int32(data=i))
        bag_module.SQLITE_COMMIT_PERIOD_S = 1e9  # the last 100 stay in the open transaction
        for i in range(100, 200):
            writer.write("/counter", i + 1, Int32(data=i))
    """)
    assert not (bag / "metadata.yaml").exists()
    before = digest(bag)
    summary = recover_bag(bag)
    assert digest(bag) == before  # the hot journal was rolled back on a copy
    assert [m.message.data for m in read_messages(summary.output)] == list(range(100))
    assert not summary.files[0].complete


def test_killed_split_recording(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    run_and_kill(f"""
        import numpy as np
        from sas_ros.data.bag import BagWriter, typestore
        T = typestore().types
        layout = T["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)
        writer = BagWriter({str(bag)!r}, split_max_bytes=100_000).open()
        writer.add_topic("/big", "std_msgs/msg/Float64MultiArray")
        for i in range(100):
            writer.write("/big", i + 1, T["std_msgs/msg/Float64MultiArray"](layout=layout, data=np.full(1000, float(i))))
    """)
    closed = [m.message.data[0] for m in read_messages(bag)]  # metadata.yaml lists the closed parts
    assert len(closed) == 96  # 12 messages (8 KB each) per part, 8 parts closed
    summary = recover_bag(bag)
    assert [f.path.name for f in summary.files] == [f"bag_{i}.mcap" for i in range(9)]
    assert summary.files[-1].path.parent.name == "bag_8" and not summary.files[-1].complete
    values = [m.message.data[0] for m in read_messages(summary.output)]
    assert values == list(range(len(values))) and len(values) >= len(closed)


def test_zstd_split_bag_without_metadata(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    with BagWriter(bag, compression="zstd", split_max_bytes=80) as writer:
        writer.add_topic("/counter", "std_msgs/msg/Int32")
        for i in range(35):
            writer.write("/counter", (i + 1) * 1000, T["std_msgs/msg/Int32"](data=i))
    (bag / "metadata.yaml").unlink()
    summary = recover_bag(bag)
    assert [f.path.name for f in summary.files] == [f"bag_{i}.mcap.zstd" for i in range(4)]
    assert [m.message.data for m in read_messages(summary.output)] == list(range(35))


def test_what_is_not_a_bag_is_named(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagError, match="not a bag"):
        recover_bag(tmp_path / "empty")
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "junk.mcap").write_bytes(b"hello, this is not MCAP")
    with pytest.raises(BagError, match="junk.mcap: not an MCAP file"):
        recover_bag(tmp_path / "junk")
    assert not (tmp_path / "junk_recovered").exists()  # no half-made output is left behind
    (tmp_path / "junk_db").mkdir()
    (tmp_path / "junk_db" / "junk_db.db3").write_bytes(b"not sqlite either" * 100)
    with pytest.raises(BagError, match="junk_db.db3: not a readable sqlite3 file"):
        recover_bag(tmp_path / "junk_db")
    (tmp_path / "notes.txt").write_text("hi")
    with pytest.raises(BagError, match="not a bag storage file"):
        recover_bag(tmp_path / "notes.txt")
    with pytest.raises(BagError, match="bag not found"):
        recover_bag(tmp_path / "missing")

    assert bag_recover([str(tmp_path / "empty")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("bag_recover: error: ") and err.count("\n") == 1


def test_bag_recover_tool(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = tmp_path / "bag"
    with BagWriter(bag) as writer:
        writer.add_topic("/counter", "std_msgs/msg/Int32")
        for i in range(5):
            writer.write("/counter", (i + 1) * 1000, T["std_msgs/msg/Int32"](data=i))
    (bag / "metadata.yaml").unlink()
    assert bag_recover([str(bag), "-o", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert f"recovered 5 messages from {bag} into {tmp_path / 'out'} (mcap)" in out
    assert "/counter [std_msgs/msg/Int32]: 5" in out
    assert bag_recover([str(bag), "-o", str(tmp_path / "out")]) == 1  # never overwrites
    assert "exists already" in capsys.readouterr().err
