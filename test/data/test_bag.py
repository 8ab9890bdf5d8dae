"""bag.py extensions used by the reader: custom message types carried by the bag, damage hints."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from sas_ros.data.bag import read_messages
from sas_ros.data.reader import FieldSpec, TopicMapping, load_demonstrations
from sas_ros.errors import BagError

CUSTOM = "float64[] torques\nfloat32 gain\nstring note\n"


@pytest.mark.parametrize("storage", [StoragePlugin.MCAP, StoragePlugin.SQLITE3])
def test_custom_message_type_defined_in_the_bag(tmp_path: Path, storage: StoragePlugin) -> None:
    store = get_typestore(Stores.ROS2_KILTED)
    store.register(get_types_from_msg(CUSTOM, "my_robot/msg/TorqueCommand"))
    command = store.types["my_robot/msg/TorqueCommand"]
    point = store.types["geometry_msgs/msg/Point"]
    path = tmp_path / "custom"
    with Writer(path, version=9, storage_plugin=storage) as writer:
        cmd = writer.add_connection("/arm/torque", "my_robot/msg/TorqueCommand", typestore=store)
        obs = writer.add_connection("/arm/tip", "geometry_msgs/msg/Point", typestore=store)
        for i in range(6):
            t = (i + 1) * 10_000_000
            writer.write(obs, t, store.serialize_cdr(point(x=float(i), y=0.0, z=1.0), "geometry_msgs/msg/Point"))
            message = command(torques=np.array([i, -i], dtype=np.float64), gain=0.5, note="hi")
            writer.write(cmd, t, store.serialize_cdr(message, "my_robot/msg/TorqueCommand"))
    (first,) = [m for m in read_messages(path, ["/arm/torque"])][:1]
    assert first.message.note == "hi"
    demos = load_demonstrations(path, TopicMapping(FieldSpec("/arm/torque", "torques"), (FieldSpec("/arm/tip"),)))
    np.testing.assert_array_equal(demos.episodes[0].actions[:, 1], -np.arange(6))
    np.testing.assert_array_equal(demos.episodes[0].observations[:, 0], np.arange(6))
    whole = load_demonstrations(path, TopicMapping(FieldSpec("/arm/torque"), (FieldSpec("/arm/tip"),)))
    assert whole.action_dim == 3  # torques (2) and gain; the string is skipped


def test_directory_without_metadata_is_named(tmp_path: Path) -> None:
    (tmp_path / "notabag").mkdir()
    (tmp_path / "notabag" / "x.mcap").write_bytes(b"junk")
    with pytest.raises(BagError, match="no metadata.yaml: not a rosbag2 directory"):
        load_demonstrations(tmp_path / "notabag")


def test_truncated_bare_mcap_is_named(tmp_path: Path) -> None:
    path = tmp_path / "cut.mcap"
    path.write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 64)
    with pytest.raises(BagError, match="truncated or damaged"):
        load_demonstrations(path, TopicMapping(FieldSpec("/a"), (FieldSpec("/b"),)))
