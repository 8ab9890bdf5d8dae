"""The record topics besides commands (docs/interfaces.md): sim_bridge's task states and episode outcomes, and
skill_executor's skill status. Each reuses one message whose layout is built once."""

from __future__ import annotations

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray, Int32MultiArray, MultiArrayDimension

from sas_ros.interfaces import TASK_STATE_HEADER, TaskState
from sas_ros.nodes.common import STREAM_QOS
from sas_ros.nodes.convert import task_state_batch_msg
from sas_ros.skills.streamer import Status

EPISODE_FIELDS = ("episode", "steps", "success", "truncated")
"""task/episode: one Int32MultiArray per finished episode, one value per field."""


class StateTopic:
    """The task state records: each alone on ``task/state``, or, ``batched``, on ``task/state_batch``: the
    states of one command batch (between :meth:`begin_batch` and :meth:`end_batch`) in one message, every
    other state alone."""

    def __init__(self, node: Node, observation_dim: int, *, batched: bool) -> None:
        self.batched = batched
        self.topic = "task/state_batch" if batched else "task/state"
        self.pub = node.create_publisher(Float64MultiArray, self.topic, STREAM_QOS)
        self.pending: list[TaskState] | None = None
        """batched: the states of the command batch being stepped through (None outside one)."""
        self.msg = Float64MultiArray()  # one message, its layout built once: only data changes per step
        sizes = [*(1,) * len(TASK_STATE_HEADER), observation_dim]
        self.msg.layout.dim = [MultiArrayDimension(label=label, size=size, stride=size)
                               for label, size in zip((*TASK_STATE_HEADER, "observation"), sizes, strict=True)]

    def subscribers(self) -> int:
        return self.pub.get_subscription_count()

    def begin_batch(self) -> None:
        self.pending = [] if self.batched else None

    def end_batch(self) -> None:
        states, self.pending = self.pending, None
        if states:
            self.pub.publish(task_state_batch_msg(states))

    def publish(self, state: TaskState) -> None:
        if self.batched:
            if self.pending is not None:
                self.pending.append(state)  # published when the batch is through
            else:
                self.pub.publish(task_state_batch_msg([state]))
            return
        self.msg.data = [float(state.episode), float(state.step), state.reward, float(state.terminated),
                         float(state.truncated), float(state.success), *state.observation.tolist()]
        self.pub.publish(self.msg)


class EpisodeTopic:
    """``task/episode``: each finished episode's number, steps, success and truncation."""

    def __init__(self, node: Node) -> None:
        self.pub = node.create_publisher(Int32MultiArray, "task/episode", STREAM_QOS)
        self.msg = Int32MultiArray()
        self.msg.layout.dim = [MultiArrayDimension(label=label, size=1, stride=1) for label in EPISODE_FIELDS]

    def publish(self, state: TaskState) -> None:
        self.msg.data = [state.episode, state.step, int(state.success), int(state.truncated)]
        self.pub.publish(self.msg)


STATUS_FIELDS = ("skill", "steps_executed", "length", "interrupted")
"""skill_status: one Int32MultiArray per skill that ended, one value per field."""


class SkillStatusTopic:
    """``skill_status``: each skill that ended. With ``defer_s`` (lockstep batches) a status waits for the
    next command_batch (:meth:`flush` after it), at most that long: published from the state that completes
    the batch, it would hold the executor while the policy's next id waits."""

    def __init__(self, node: Node, defer_s: float | None) -> None:
        self.pub = node.create_publisher(Int32MultiArray, "skill_status", STREAM_QOS)
        self.msg = Int32MultiArray()
        self.msg.layout.dim = [MultiArrayDimension(label=label, size=1, stride=1) for label in STATUS_FIELDS]
        self.timer = None
        """Runs while a status waits."""
        if defer_s is not None:
            self.timer = node.create_timer(defer_s, self.flush, clock=Clock(clock_type=ClockType.STEADY_TIME))
            self.timer.cancel()

    def publish(self, status: Status) -> None:
        self.flush()  # an earlier skill's first: statuses stay in order
        self.msg.data = [status.skill, status.sent, status.length, int(status.interrupted)]
        if self.timer is None:
            self.pub.publish(self.msg)
        else:
            self.timer.reset()  # sent after the next command_batch, or when this fires

    def flush(self) -> None:
        """Publish the deferred status, if one waits."""
        if self.timer is not None and not self.timer.is_canceled():
            self.timer.cancel()
            self.pub.publish(self.msg)
