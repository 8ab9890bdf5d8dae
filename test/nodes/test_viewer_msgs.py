"""nodes/viewer_msgs: the converters, without DDS."""

from __future__ import annotations

import numpy as np

from sas_ros.nodes.viewer_msgs import (
    VOCABULARY_FRAME,
    maze_markers,
    odometry_msg,
    path_msg,
    skill_markers,
    skill_paths_from,
    vocabulary_markers,
)
from sas_ros.sim.scene import MazeScene, RobotPose


def test_the_vocabularys_paths_read_back_from_its_markers() -> None:
    paths = [np.array([[0.0, 0.0], [0.1, 0.2]]), None, np.array([[0.0, 0.0], [-0.3, 0.0], [-0.5, 0.1]])]
    msg = vocabulary_markers(paths)
    assert {m.header.frame_id for m in msg.markers} == {VOCABULARY_FRAME}
    assert [m.text for m in msg.markers if m.ns == "skill_id"] == ["0", "2"]
    back = skill_paths_from(msg)
    assert sorted(back) == [0, 2]
    np.testing.assert_allclose(back[2], paths[2])
    colours = {(m.color.r, m.color.g, m.color.b) for m in msg.markers if m.ns == "skill_path"}
    assert len(colours) == 2


def test_maze_odometry_path_and_skill_messages() -> None:
    scene = MazeScene(wall_centers=np.array([[1.0, 2.0, 0.2], [2.0, 2.0, 0.2]]), wall_size=np.array([1.0, 1.0, 0.4]),
                      floor_center=np.zeros(2), floor_size=np.array([4.0, 5.0]))
    maze = {m.ns: m for m in maze_markers(scene, np.array([0.5, 0.5]), np.array([-1.0, 1.5]), 0.45, 10).markers}
    assert [(p.x, p.y) for p in maze["walls"].points] == [(1.0, 2.0), (2.0, 2.0)]
    assert (maze["goal"].pose.position.x, maze["goal"].scale.x) == (-1.0, 0.9)
    assert (maze["floor"].scale.x, maze["floor"].scale.y) == (4.0, 5.0)
    pose = RobotPose(np.array([1.0, 2.0, 0.0]), np.array([0.0, 0.0, 0.0, 1.0]), np.array([0.5, 0.0, 0.0]), np.zeros(3))
    odom = odometry_msg(1_500_000_000, pose)
    assert (odom.header.stamp.sec, odom.header.stamp.nanosec, odom.twist.twist.linear.x) == (1, 500_000_000, 0.5)
    assert [p.pose.position.y for p in path_msg(0, np.array([[0.0, 1.0], [0.0, 2.0]]), 0.1).poses] == [1.0, 2.0]
    shown = {m.ns: m for m in skill_markers(0, 3, 2, 5, np.array([1.0, 1.0, 0.0]), np.array([[0, 0], [1, 0]])).markers}
    assert shown["skill_label"].text == "skill 3 2/5"
    assert [(p.x, p.y) for p in shown["skill_path"].points] == [(1.0, 1.0), (2.0, 1.0)]
    unknown = {m.ns: m for m in skill_markers(0, 3, 2, 5, np.zeros(3), None).markers}
    assert unknown["skill_path"].action == unknown["skill_path"].DELETE
