"""Nodes given a file that is not what it should be: one line naming it, exit 2, no traceback."""

from __future__ import annotations

from pathlib import Path

from ros_harness import NodeProcess

from sas_ros.skills import Vocabulary


def test_every_node_that_reads_a_vocabulary_file_refuses_a_bad_one_in_one_line(
    tmp_path: Path, log_dir: Path, small_vocabulary: tuple[Path, Vocabulary]
) -> None:
    text = small_vocabulary[0].read_text()
    bad = {"binary": bytes(range(128, 256)), "nested": b"[" * 100_000, "truncated": text[: len(text) // 3].encode()}
    expected = {
        "binary": "is not a skill vocabulary: binary data, not UTF-8 JSON text (byte 0x80 at offset 0)",
        "nested": ": skill vocabulary is not valid JSON: nested too deeply to parse (no vocabulary nests so)",
        "truncated": "(the text ends early: truncated?)",
    }
    nodes = []
    for (kind, data), executable in zip(bad.items(), ("skill_executor", "policy", "learner")):
        path = tmp_path / f"{kind}.json"
        path.write_bytes(data)
        nodes.append((NodeProcess(executable, log_dir, params={"vocabulary_file": str(path)}), path, kind))
    for node, path, kind in nodes:
        assert node.wait(timeout=60) == 2, node.log()
        errors = [line for line in node.log().splitlines() if "error" in line.lower()]
        assert len(errors) == 1 and errors[0].startswith(f"[{node.name}] error: {path}"), node.log()
        assert expected[kind] in errors[0] and "Traceback" not in node.log()


def test_vocab_builder_names_what_it_was_given_instead_of_a_bag(tmp_path: Path, log_dir: Path) -> None:
    bag = Path(__file__).resolve().parents[2] / "bags" / "point_maze_medium_diverse"
    notes = tmp_path / "demos.json"
    notes.write_text('{"episodes": []}')
    given = {"compressed": (bag / "point_maze_medium_diverse.mcap.zstd",
                            f"is a zstd-compressed storage file of a bag: give the bag directory, {bag}"),
             "json": (notes, "is not a bag (JSON text): give a rosbag2 directory (with metadata.yaml) or a .mcap")}
    nodes = [(NodeProcess("vocab_builder", log_dir, name=f"vocab_builder_{kind}", params={"bag": [str(path)]}), path, text)
             for kind, (path, text) in given.items()]
    for node, path, text in nodes:
        assert node.wait(timeout=60) == 2, node.log()
        errors = [line for line in node.log().splitlines() if "error" in line.lower()]
        assert len(errors) == 1 and errors[0].startswith(f"[vocab_builder] error: {path} {text}"), node.log()
