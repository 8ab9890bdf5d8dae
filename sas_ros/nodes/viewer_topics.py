"""The viewer topics a node publishes beside its work, each at most at its rate (docs/interfaces.md, "Viewer topics").

:class:`BridgeViewer` is sim_bridge's maze, odom and episode path; :class:`SkillMarkers` is the
executor's skill in progress. Both are checked as states go out, never a message per step.
"""

from __future__ import annotations

import time

import numpy as np
from nav_msgs.msg import Odometry, Path
from rclpy.node import Node
from visualization_msgs.msg import MarkerArray

from sas_ros.interfaces import TaskState
from sas_ros.nodes.common import LATCHED_QOS, STREAM_QOS
from sas_ros.nodes.params import SimBridgeParams
from sas_ros.nodes.viewer_msgs import maze_markers, odometry_msg, path_msg, skill_markers, skill_paths_from
from sas_ros.sim.mazes import MazeSim
from sas_ros.sim.scene import MazeScene, ViewerSchedule, cell_center, robot_pose
from sas_ros.skills import Vocabulary
from sas_ros.skills.paths import POSITION_DIMS, PredictedPaths
from sas_ros.skills.streamer import Running


def _period_ns(rate_hz: float) -> int | None:
    return round(1e9 / rate_hz) if rate_hz > 0 else None


class BridgeViewer:
    """sim_bridge's ``maze/markers`` (latched), ``odom`` and ``path``, each on when its rate is (ViewerSchedule)."""

    def __init__(self, node: Node, sim: MazeSim, params: SimBridgeParams) -> None:
        self.sim = sim
        self.success_radius = params.success_radius
        """The goal circle's radius on the maze (sim_bridge keeps it current)."""
        p = params
        self.schedule = ViewerSchedule(_period_ns(p.maze_rate_hz), _period_ns(p.odom_rate_hz), _period_ns(p.path_rate_hz))
        self.maze_pub = node.create_publisher(MarkerArray, "maze/markers", LATCHED_QOS) if p.maze_rate_hz else None
        self.odom_pub = node.create_publisher(Odometry, "odom", STREAM_QOS) if p.odom_rate_hz else None
        self.path_pub = node.create_publisher(Path, "path", STREAM_QOS) if p.path_rate_hz else None
        self.scene = MazeScene.of(sim.env) if self.maze_pub is not None else None
        self.path_xy: list[np.ndarray] = []
        """path_rate_hz: the robot's (x, y) at every state of the episode so far."""

    def reset(self) -> None:
        self.path_xy = []
        self.schedule.reset()

    def on_state(self, state: TaskState, now_ns: int) -> None:
        if self.path_pub is not None:
            self.path_xy.append(state.observation[POSITION_DIMS[0] : POSITION_DIMS[1] + 1])
        if self.schedule.due(now_ns):
            self._publish(now_ns)

    def _publish(self, now_ns: int) -> None:
        """Whichever topics are due; each at most once per its period of wall time."""
        stamp, sim = self.sim.sim_time_ns, self.sim
        start = cell_center(sim.env, sim.start_xy) if self.scene is not None else np.zeros(2)
        due = self.schedule.take(now_ns, sim.total_steps, start.tobytes() + sim.goal.tobytes())
        if due.maze and self.maze_pub is not None and self.scene is not None:
            self.maze_pub.publish(maze_markers(self.scene, start, sim.goal, self.success_radius, stamp))
        if due.odom and self.odom_pub is not None:
            self.odom_pub.publish(odometry_msg(stamp, robot_pose(sim.env, is_ant=sim.task.is_ant)))
        if due.path and self.path_pub is not None:
            z = robot_pose(sim.env, is_ant=sim.task.is_ant).position[2]
            self.path_pub.publish(path_msg(stamp, np.asarray(self.path_xy), float(z)))


class SkillMarkers:
    """skill_executor's ``skill/markers``: the skill in progress and where it goes, at most ``rate_hz``.

    Its path is vocab_builder's mean path where one was published for the vocabulary in use (read
    from ``/skill_vocabulary/markers`` unless the vocabulary came from a file), else the one its q predicts.
    """

    def __init__(self, node: Node, rate_hz: float, *, vocabulary_from_file: bool) -> None:
        self.node = node
        self.paths = PredictedPaths()
        self.period_ns = round(1e9 / rate_hz) if rate_hz else 0
        self.due_ns = 0
        self.pub = node.create_publisher(MarkerArray, "skill/markers", STREAM_QOS) if self.period_ns else None
        if self.pub is not None and not vocabulary_from_file:
            node.create_subscription(MarkerArray, "/skill_vocabulary/markers",
                                     lambda msg: self.paths.use_demo_paths(skill_paths_from(msg)), LATCHED_QOS)

    def use(self, vocab: Vocabulary | None) -> None:
        self.paths.use(vocab)

    def on_state(self, running: Running | None, vocab: Vocabulary | None) -> None:
        """After a state: the running skill's marker if one is due (``vocab``: the one now in use)."""
        if self.pub is None or running is None or running.origin is None:
            return
        if (now := time.monotonic_ns()) < self.due_ns:
            return
        self.due_ns = now + self.period_ns
        if running.vocab is vocab:  # else its vocabulary was replaced: its path is no longer known
            origin = running.origin
            position = np.array([origin[POSITION_DIMS[0]], origin[POSITION_DIMS[1]], 0.0])
            self.pub.publish(skill_markers(self.node.get_clock().now().nanoseconds, running.skill, running.sent,
                                           len(running.actions), position, self.paths.of(running.skill, len(origin))))
