"""sim_bridge: a gymnasium-robotics maze behind ROS topics, publishing /clock.

Lockstep mode steps once per command; real-time mode steps at the physics rate
holding the last command. After every reset and step it publishes the task
state record, the robot's joint states and the sim clock.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from geometry_msgs.msg import PointStamped
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from sas_ros.errors import ConfigError
from sas_ros.nodes.common import LATCHED_QOS, STREAM_QOS, declare_params, param, run_node
from sas_ros.nodes.convert import action_from, goal_msg, joint_state_msg, task_state_msg, time_msg
from sas_ros.sim.mazes import MazeSim, MazeTask


@dataclass(frozen=True)
class SimBridgeParams:
    env_id: str = param("PointMaze_Medium-v3", "gymnasium-robotics maze id (PointMaze_*-v3, AntMaze_*-v5)", read_only=True)
    start_cell: list[int] = param([6, 1], "[row, col] start cell; [] lets the env draw one")
    goal_cell: list[int] = param([1, 6], "[row, col] goal cell; [] lets the env draw one")
    max_episode_steps: int = param(600, "primitive steps before truncation", read_only=True)
    include_cfrc_ext_in_observation: bool = param(True, "AntMaze: keep contact forces in the observation", read_only=True)
    seed: int = param(0, "seed of the first reset", read_only=True)
    mode: str = param("lockstep", "'lockstep' (one step per command) or 'realtime' (physics rate, hold last command)")
    auto_reset: bool = param(True, "start the next episode as soon as one terminates or truncates")
    max_episodes: int = param(0, "stop stepping after this many episodes (0: no limit)")
    republish_period_s: float = param(1.0, "lockstep: republish the last state if no command came for this long")
    publish_clock: bool = param(True, "publish sim time on /clock")
    wait_for_subscribers: int = param(0, "hold the first state until task/state has this many subscribers")
    wait_timeout_s: float = param(30.0, "give up waiting for subscribers after this long and start anyway")

    def __post_init__(self) -> None:
        if self.mode not in ("lockstep", "realtime"):
            msg = f"mode must be 'lockstep' or 'realtime', got {self.mode!r}"
            raise ConfigError(msg)
        if self.republish_period_s <= 0:
            msg = f"republish_period_s must be > 0, got {self.republish_period_s}"
            raise ConfigError(msg)

    def task(self) -> MazeTask:
        return MazeTask.from_dict(
            {
                "env_id": self.env_id,
                "start_cell": self.start_cell,
                "goal_cell": self.goal_cell,
                "max_episode_steps": self.max_episode_steps,
                "include_cfrc_ext_in_observation": self.include_cfrc_ext_in_observation,
            },
        )


class SimBridge(Node):
    def __init__(self) -> None:
        super().__init__("sim_bridge")
        self.params = declare_params(self, SimBridgeParams)
        self.sim = MazeSim(self.params.task(), seed=self.params.seed)
        self.state_pub = self.create_publisher(Float64MultiArray, "task/state", STREAM_QOS)
        self.joint_pub = self.create_publisher(JointState, "joint_states", STREAM_QOS)
        self.goal_pub = self.create_publisher(PointStamped, "task/goal", LATCHED_QOS)
        self.clock_pub = self.create_publisher(Clock, "/clock", STREAM_QOS) if self.params.publish_clock else None
        self.create_subscription(Float64MultiArray, "command", self._on_command, STREAM_QOS)
        self.create_service(Trigger, "task/reset", self._on_reset)
        self.held_action = np.zeros(self.sim.action_dim)
        self.episodes_done = 0
        self.idle_since_ns = time.monotonic_ns()
        self.started = False
        self.created_ns = time.monotonic_ns()
        # The bridge is the source of sim time: its own timers run on the steady clock.
        steady = RosClock(clock_type=ClockType.STEADY_TIME)
        if self.params.mode == "realtime":
            self.create_timer(self.sim.dt, self._on_physics_tick, clock=steady)
        else:
            self.create_timer(self.params.republish_period_s / 2, self._on_republish_check, clock=steady)
        self.start_timer = self.create_timer(0.05, self._on_start_check, clock=steady)
        self.get_logger().info(
            f"{self.params.env_id} ({self.params.mode}), obs dim {self.sim.observation_dim}, "
            f"action dim {self.sim.action_dim}, dt {self.sim.dt} s",
        )

    # --- callbacks --------------------------------------------------------------------------
    def _on_command(self, msg: Float64MultiArray) -> None:
        action = action_from(msg)
        if action.shape != (self.sim.action_dim,) or not np.isfinite(action).all():
            self.get_logger().error(
                f"ignored command: expected {self.sim.action_dim} finite values, got {action.tolist()}",
                throttle_duration_sec=1.0,
            )
            return
        if self.params.mode == "realtime":
            self.held_action = action
            return
        self._step(action)

    def _on_start_check(self) -> None:
        # A state published before its subscribers matched would be lost: wait for them.
        waited_s = (time.monotonic_ns() - self.created_ns) / 1e9
        have = self.state_pub.get_subscription_count()
        if have < self.params.wait_for_subscribers and waited_s < self.params.wait_timeout_s:
            return
        if have < self.params.wait_for_subscribers:
            self.get_logger().warning(f"starting with {have}/{self.params.wait_for_subscribers} subscribers")
        self.start_timer.cancel()
        self.started = True
        self._reset()

    def _on_physics_tick(self) -> None:
        if self.started:
            self._step(self.held_action)

    def _on_republish_check(self) -> None:
        # Lost messages must never deadlock lockstep: repeat the state nobody acted on.
        idle_ns = time.monotonic_ns() - self.idle_since_ns
        if self.started and idle_ns >= self.params.republish_period_s * 1e9 and self._running():
            self._publish()

    def _on_reset(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.start_timer.cancel()
        self.started = True
        self._reset()
        response.success = True
        response.message = f"episode {self.sim.episode} started"
        return response

    # --- stepping ---------------------------------------------------------------------------
    def _running(self) -> bool:
        return self.params.max_episodes == 0 or self.episodes_done < self.params.max_episodes

    def _step(self, action: np.ndarray) -> None:
        if not self.started or self.sim.state.done or not self._running():
            return
        state = self.sim.step(action)
        self._publish()
        if state.done:
            self.episodes_done += 1
            if self.params.auto_reset and self._running():
                self._reset()

    def _reset(self) -> None:
        params = self.params
        start = tuple(params.start_cell) if params.start_cell else None
        goal = tuple(params.goal_cell) if params.goal_cell else None
        self.sim.reset(start, goal)  # type: ignore[arg-type]
        self.held_action = np.zeros(self.sim.action_dim)
        self.goal_pub.publish(goal_msg(self.sim.sim_time_ns, self.sim.goal))
        self._publish()

    def _publish(self) -> None:
        stamp = self.sim.sim_time_ns
        if self.clock_pub is not None:
            self.clock_pub.publish(Clock(clock=time_msg(stamp)))
        joints = self.sim.joints()
        self.joint_pub.publish(joint_state_msg(stamp, joints.names, joints.position, joints.velocity, joints.effort))
        self.state_pub.publish(task_state_msg(self.sim.state))
        self.idle_since_ns = time.monotonic_ns()

    def close(self) -> None:
        self.state_pub.wait_for_all_acked(Duration(seconds=1.0))
        self.sim.close()


def main(args: list[str] | None = None) -> int:
    return run_node(SimBridge, args)


if __name__ == "__main__":
    raise SystemExit(main())
