"""sim_bridge: a gymnasium-robotics maze behind ROS topics, publishing /clock.

Lockstep mode steps once per command, or back to back through a
``command_batch`` (a whole skill, for the executor's ``lockstep_batch``);
real-time mode steps at the physics rate holding the last command. After every
reset and step (batch steps included) it publishes the task
state record, the robot's joint states and the sim clock (those two only while
someone subscribes). In lockstep mode, by default (``state_batch``), the state
records go out on ``task/state_batch`` instead: the states of one command batch
(the next episode's first state included) in one message, every other state
alone; in realtime mode always on ``task/state``. For viewers it publishes the latched maze
(``maze/markers``), the robot's ``odom`` and, optionally, the episode's ``path``, each at most at its
rate (checked as states go out: never a message per step), and each episode's outcome on
``task/episode``.
docs/interfaces.md ("sim_bridge and skill_executor") documents topics, layouts
and parameters.
"""

from __future__ import annotations

import time

import numpy as np
from geometry_msgs.msg import PointStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from sas_ros.errors import ConfigError
from sas_ros.interfaces import LayoutError, TaskState
from sas_ros.nodes.common import LATCHED_QOS, STREAM_QOS, declare_params, rejections_of, run_node, with_changes
from sas_ros.nodes.convert import (
    action_from,
    action_space_msg,
    command_batch_from,
    goal_msg,
    joint_state_msg,
    time_msg,
)
from sas_ros.nodes.params import SimBridgeParams
from sas_ros.nodes.task_topics import EpisodeTopic, StateTopic
from sas_ros.nodes.viewer_topics import BridgeViewer
from sas_ros.sim.driver import SimDriver
from sas_ros.sim.mazes import MazeSim

def _listed(cell: tuple[int, int] | None) -> str:
    return "drawn" if cell is None else str(list(cell))


class SimBridge(Node):
    """The wiring of a :class:`~sas_ros.sim.driver.SimDriver`: commands in; states, clock, joints and viewer topics out.

    Args:
        sim: the simulator to drive (default: the maze the parameters name).
    """

    def __init__(self, sim: MazeSim | None = None) -> None:
        super().__init__("sim_bridge")
        self.params = declare_params(self, SimBridgeParams)
        self.sim = sim or MazeSim(self.params.task(), seed=self.params.seed)
        self.driver = SimDriver(self.sim, self.params, self)
        self.states = StateTopic(self, self.sim.observation_dim, batched=self.params.batches_states)
        self.joint_pub = self.create_publisher(JointState, "joint_states", STREAM_QOS)
        self.goal_pub = self.create_publisher(PointStamped, "task/goal", LATCHED_QOS)
        # What the executor checks a vocabulary's action dimension against.
        self.create_publisher(Float64MultiArray, "task/action_space", LATCHED_QOS).publish(
            action_space_msg(self.sim.action_low, self.sim.action_high))
        self.clock_pub = self.create_publisher(Clock, "/clock", STREAM_QOS) if self.params.publish_clock else None
        self.episodes = EpisodeTopic(self)
        self.viewer = BridgeViewer(self, self.sim, self.params)
        self.rejections = rejections_of(self)
        self.create_subscription(Float64MultiArray, "command", self._on_command, STREAM_QOS)
        self.create_subscription(Float64MultiArray, "command_batch", self._on_command_batch, STREAM_QOS)
        self.create_service(Trigger, "task/reset", self._on_reset)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.clock_listened = self.joints_listened = False
        """Whether /clock and joint_states have subscribers, checked once per callback (not per batch step)."""
        self.ignored_commands = self.ignored_batches = 0
        self.idle_since_ns = self.created_ns = time.monotonic_ns()
        # The bridge is the source of sim time: its own timers run on the steady clock.
        steady = RosClock(clock_type=ClockType.STEADY_TIME)
        if self.params.mode == "realtime":
            self.create_timer(self.sim.dt, self._on_physics_tick, clock=steady)
        else:
            self.create_timer(self.params.republish_period_s / 2, self._on_republish_check, clock=steady)
        self.start_timer = self.create_timer(0.05, self._on_start_check, clock=steady)
        self.get_logger().info(
            f"{self.params.env_id} ({self.params.mode}), cells {_listed(self.sim.task.start_cell)} -> "
            f"{_listed(self.sim.task.goal_cell)}, {self.sim.task.max_episode_steps} steps per episode, "
            f"obs dim {self.sim.observation_dim}, action dim {self.sim.action_dim}, dt {self.sim.dt} s, "
            f"success radius {self.params.success_radius}, states on {self.states.topic}",
        )

    # --- callbacks --------------------------------------------------------------------------
    def _on_command(self, msg: Float64MultiArray) -> None:
        self._check_listeners()
        action = action_from(msg)
        if action.shape != (self.sim.action_dim,) or not np.isfinite(action).all():
            self.ignored_commands += 1
            # the values themselves only when few: a log line never carries a huge array
            got = action.tolist() if action.size <= 2 * self.sim.action_dim else f"{action.size} values"
            self.rejections.reject("command", f"expected {self.sim.action_dim} finite values, got {got}")
            return
        self.driver.on_command(action)

    def _on_command_batch(self, msg: Float64MultiArray) -> None:
        """Lockstep: step through a whole skill if it applies to the current state, one state per step."""
        try:
            batch = command_batch_from(msg, self.sim.action_dim)
        except LayoutError as err:
            self.ignored_batches += 1
            self.rejections.reject("command_batch", str(err).removeprefix("command_batch: "))
            return
        if self.params.mode == "realtime":
            self.ignored_batches += 1
            self.rejections.reject("command_batch", "realtime mode steps on its own clock")
            return
        stale = self.driver.stale(batch)
        if stale is not None:
            self.get_logger().warning(f"ignored stale command_batch for episode {batch.episode} step {batch.step} "
                                      f"({stale})", throttle_duration_sec=1.0)
            return
        self._check_listeners()
        self.states.begin_batch()
        self.driver.run_batch(batch.actions)
        self.states.end_batch()

    def _on_set_parameters(self, changes: list[Parameter]) -> SetParametersResult:
        """Validate run-time changes through the parameter dataclass (and the maze, for cells)."""
        try:
            updated = with_changes(self.params, changes)
            task = updated.task()  # the next reset's cells ([] draws one, [-1, -1] is the maze's)
        except (ConfigError, TypeError, ValueError) as err:
            return SetParametersResult(successful=False, reason=str(err))
        for name in ("start_cell", "goal_cell"):
            cell = getattr(task, name)
            if cell is not None and not self.driver.is_free(cell):
                return SetParametersResult(successful=False, reason=f"{name} {list(cell)} is a wall or outside the maze")
        self.params = self.driver.settings = updated
        self.viewer.success_radius = updated.success_radius
        self.sim.task = task
        return SetParametersResult(successful=True)

    def _on_start_check(self) -> None:
        # A state published before its subscribers matched would be lost: wait for them.
        waited_s = (time.monotonic_ns() - self.created_ns) / 1e9
        have = self.states.subscribers()
        if have < self.params.wait_for_subscribers and waited_s < self.params.wait_timeout_s:
            return
        if have < self.params.wait_for_subscribers:
            self.get_logger().warning(f"starting with {have}/{self.params.wait_for_subscribers} subscribers")
        self.start_timer.cancel()
        self.driver.start()

    def _on_physics_tick(self) -> None:
        if self.driver.started:
            self._check_listeners()
            self.driver.on_tick()

    def _on_republish_check(self) -> None:
        # Lost messages must never deadlock lockstep: repeat the state nobody acted on.
        idle_ns = time.monotonic_ns() - self.idle_since_ns
        if self.driver.started and idle_ns >= self.params.republish_period_s * 1e9 and self.driver.running:
            self._check_listeners()
            self.on_state(self.sim.state)

    def _on_reset(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        """Start a new episode now (counted as an episode; cells from the current parameters)."""
        self.start_timer.cancel()
        self.driver.start()
        response.success = True
        response.message = f"episode {self.sim.episode} started"
        return response

    def _check_listeners(self) -> None:
        # Nobody listening: skip building the messages (the lockstep loop runs thousands of steps/s).
        self.clock_listened = self.clock_pub is not None and self.clock_pub.get_subscription_count() > 0
        self.joints_listened = self.joint_pub.get_subscription_count() > 0

    # --- the driver's listener --------------------------------------------------------------
    def on_reset(self) -> None:
        self._check_listeners()
        self.goal_pub.publish(goal_msg(self.sim.sim_time_ns, self.sim.goal))
        self.viewer.reset()

    def on_episode(self, state: TaskState) -> None:
        self.episodes.publish(state)

    def on_state(self, state: TaskState) -> None:
        if self.clock_listened:
            self.clock_pub.publish(Clock(clock=time_msg(self.sim.sim_time_ns)))  # type: ignore[union-attr]
        if self.joints_listened:
            joints = self.sim.joints()
            self.joint_pub.publish(
                joint_state_msg(self.sim.sim_time_ns, joints.names, joints.position, joints.velocity, joints.effort),
            )
        self.idle_since_ns = now = time.monotonic_ns()
        self.viewer.on_state(state, now)
        self.states.publish(state)

    def close(self) -> None:
        summary, stale = self.driver.summary(), self.driver.stale_batches
        if summary is not None:
            self.get_logger().info(
                f"{summary}, {self.ignored_commands} commands ignored, {self.ignored_batches + stale} command batches "
                f"ignored ({stale} stale)",
            )
        self.driver.close()


def main(args: list[str] | None = None) -> int:
    return run_node(SimBridge, args)


if __name__ == "__main__":
    raise SystemExit(main())
