"""skill_executor: streams each subword's actions open loop, in lockstep with the simulator or on a timer.

The output is a std_msgs/Float64MultiArray stream (the ros2_control
forward-command controller convention): remapping ``command`` to
``/effort_controller/commands`` drives such a controller. In lockstep mode, by
default (``lockstep_batch``), each skill goes out as one ``command_batch``
record instead: the sim steps through it and still reports every state, with
one DDS round trip per skill instead of one per step. For viewers it publishes the skill in
progress on ``skill/markers`` at most ``marker_rate_hz``. docs/interfaces.md
("sim_bridge and skill_executor") documents topics, layouts and parameters.
"""

from __future__ import annotations

import time

import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray, Int32, MultiArrayDimension

from sas_ros.errors import ConfigError
from sas_ros.interfaces import CommandBatch, LayoutError, TaskState
from sas_ros.nodes.common import (
    LATCHED_QOS,
    STREAM_QOS,
    VocabularyFeed,
    declare_params,
    rejections_of,
    run_node,
    subscribe_task_states,
    with_changes,
)
from sas_ros.nodes.convert import action_space_from, command_batch_msg
from sas_ros.nodes.params import SkillExecutorParams
from sas_ros.nodes.task_topics import SkillStatusTopic
from sas_ros.nodes.viewer_topics import SkillMarkers
from sas_ros.runtime.process import apply_thread_scheduling
from sas_ros.runtime.tick_phase import TickKeeper
from sas_ros.skills import Vocabulary
from sas_ros.skills.streamer import Batch, Command, Output, SkillStreamer

STATUS_DEFER_S = 0.005
"""Lockstep batches: a finished skill's skill_status waits for the next command_batch, at most this long.
Published from the state that completes the batch, it held the executor while the policy's next id
waited (62 % of skill cycles, bench/lockstep_trace); after the next batch it overlaps the bridge's steps."""


class SkillExecutor(Node):
    """The wiring of a :class:`~sas_ros.skills.streamer.SkillStreamer`: ids and states in, commands out.

    Args:
        streamer: the state machine to drive (default: a new one); it runs on this node's parameters.
    """

    def __init__(self, streamer: SkillStreamer | None = None) -> None:
        super().__init__("skill_executor")
        self.params = declare_params(self, SkillExecutorParams)
        self.rejections = rejections_of(self)
        clock_ns = self.get_clock().now().nanoseconds
        self.streamer = streamer or SkillStreamer(self.params, reject=self.rejections.reject,
                                                  log=self.get_logger().info, now_ns=clock_ns)
        self.streamer.settings = self.params  # an injected one runs on this node's parameters too
        self.batch_msgs: dict[int, tuple[np.ndarray, Float64MultiArray]] = {}
        """Each skill's command_batch message, built once from the streamer's batch array."""
        self.command_pub = self.create_publisher(Float64MultiArray, "command", STREAM_QOS)
        self.command_msg = Float64MultiArray()  # one message, its layout built once
        self.batch_pub = (
            self.create_publisher(Float64MultiArray, "command_batch", STREAM_QOS) if self.params.sends_batches else None
        )
        self.status = SkillStatusTopic(self, STATUS_DEFER_S if self.params.sends_batches else None)
        if self.params.sends_batches:
            # A simulator that takes only per-step commands would never step: say where they go.
            self.get_logger().info("lockstep: each skill goes out as one command_batch (lockstep_batch; "
                                   "false: a command per step on command)")
        self.markers = SkillMarkers(self, self.params.marker_rate_hz,
                                    vocabulary_from_file=bool(self.params.vocabulary_file))
        self.keeper: TickKeeper | None = None
        subscribe_task_states(self, self._on_state)
        self.skill_sub = None
        self.sim_action_dim: int | None = None
        """The simulator's action size (its latched task/action_space), once known."""
        self.feed = VocabularyFeed(self, self._fits, self._set_vocabulary, self.params.vocabulary_file)
        self.create_subscription(Float64MultiArray, "task/action_space", self._on_action_space, LATCHED_QOS)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        if self.params.mode == "timer":
            self._start_timer()

    def _start_timer(self) -> None:
        """Timer mode: the tick on the node clock (wall, or /clock with use_sim_time: then the sim must
        run in real time), its timing kept on the steady clock, and the threads' scheduling."""
        rate = self.params.control_rate_hz
        self.tick_timer = self.create_timer(1.0 / rate, self._on_tick)
        use_sim_time = bool(self.get_parameter("use_sim_time").value)
        if not use_sim_time:
            lag = self.params.tick_phase_after_state if self.params.tick_phase_after_state >= 0 else None
            self.keeper = TickKeeper(rate, self.tick_timer.timer_period_ns, lag, self.get_logger().info)
        scheduling = apply_thread_scheduling(self.params.thread_priority, self.params.thread_slice_us)
        if scheduling is not None:
            applied, line = scheduling
            (self.get_logger().info if applied else self.get_logger().warning)(line)
        if use_sim_time and self.params.sim_time_check_s > 0:
            self.sim_time_seen = self.get_clock().now().nanoseconds
            self.create_timer(self.params.sim_time_check_s, self._on_sim_time_check,
                              clock=Clock(clock_type=ClockType.STEADY_TIME))

    # --- inputs -----------------------------------------------------------------------------
    def _on_set_parameters(self, changes: list[Parameter]) -> SetParametersResult:
        """Run-time changes (clamps, watchdog, preempt/queue) are checked by the parameter dataclass."""
        try:
            self.params = with_changes(self.params, changes)
        except (ConfigError, TypeError, ValueError) as err:
            return SetParametersResult(successful=False, reason=str(err))
        self.streamer.settings = self.params
        return SetParametersResult(successful=True)

    def _on_sim_time_check(self) -> None:
        # A timer on sim time fires only while /clock advances: a lockstep bridge (which steps only
        # on commands) or no bridge at all leaves a timer-mode executor silent forever.
        now = self.get_clock().now().nanoseconds
        stalled, self.sim_time_seen = now == self.sim_time_seen, now
        if stalled and self.streamer.busy:
            self.get_logger().warning(
                f"timer mode on sim time, but sim time stood still for {self.params.sim_time_check_s} s with a skill "
                "waiting: is /clock published by a sim_bridge in 'realtime' mode?",
            )

    def _fits(self, vocab: Vocabulary) -> str | None:
        """Why ``vocab`` cannot drive the simulator, or None (None too while its action size is unknown)."""
        if self.sim_action_dim is not None and vocab.action_dim != self.sim_action_dim:
            return (f"its actions are {vocab.action_dim}-dimensional, the simulator's (task/action_space) "
                    f"{self.sim_action_dim}-dimensional")
        return None

    def _on_action_space(self, msg: Float64MultiArray) -> None:
        try:
            low, _high = action_space_from(msg)
        except LayoutError as err:
            self.rejections.reject("task/action_space", err)
            return
        if self.sim_action_dim != len(low):
            self.sim_action_dim = len(low)
            self.get_logger().info(f"simulator's action size: {self.sim_action_dim}")
            self.feed.recheck()

    def _set_vocabulary(self, vocab: Vocabulary | None) -> None:
        dropped = self.streamer.set_vocabulary(vocab)
        if dropped:
            self.get_logger().warning(f"vocabulary changed: {dropped} skill id(s) chosen under the old one dropped")
        self.markers.use(vocab)
        if vocab is None:
            return
        if self.skill_sub is None:
            # Subscribed only now that ids mean something: a policy waiting for its subscribers
            # then makes no choice this executor would have to drop. Created after task/state,
            # so when both wait the executor takes states first (creation order).
            self.skill_sub = self.create_subscription(Int32, "skill_id", self._on_skill_id, STREAM_QOS)
        lengths = [len(s.actions) for s in vocab.skills]
        self.get_logger().info(
            f"vocabulary: {len(vocab)} skills, length {np.mean(lengths):.1f} ± {np.std(lengths):.1f}, "
            f"action dim {vocab.action_dim}",
        )

    def _on_skill_id(self, msg: Int32) -> None:
        if self.streamer.vocab is None:
            self.get_logger().warning(f"skill {msg.data} ignored: no vocabulary yet", throttle_duration_sec=1.0)
            return
        self._emit(self.streamer.on_skill(int(msg.data)))

    def _on_state(self, state: TaskState) -> None:
        if self.keeper is not None:
            self.keeper.arrived(time.monotonic_ns())
        self._emit(self.streamer.on_state(state))
        self.markers.on_state(self.streamer.running, self.streamer.vocab)

    def _on_tick(self) -> None:
        if self.keeper is not None and (period := self.keeper.tick(time.monotonic_ns())) is not None:
            self.tick_timer.timer_period_ns = period
        self._emit(self.streamer.on_tick(self.get_clock().now().nanoseconds))

    # --- outputs ----------------------------------------------------------------------------
    def _emit(self, outputs: list[Output]) -> None:
        for out in outputs:
            if isinstance(out, Command):
                msg = self.command_msg
                if len(msg.layout.dim) != 1 or msg.layout.dim[0].size != len(out.values):
                    msg.layout.dim = [MultiArrayDimension(label="action", size=len(out.values), stride=len(out.values))]
                msg.data = out.values.tolist()
                self.command_pub.publish(msg)
            elif isinstance(out, Batch):
                self._publish_batch(out)
            else:
                self.status.publish(out)

    def _publish_batch(self, batch: Batch) -> None:
        assert self.batch_pub is not None  # noqa: S101 - made when batches are sent
        cached = self.batch_msgs.get(batch.skill)
        if cached is None or cached[0] is not batch.commands:  # the streamer's array is built once per skill
            msg = command_batch_msg(CommandBatch(0, 0, batch.commands))
            cached = self.batch_msgs[batch.skill] = (batch.commands, msg)
        msg = cached[1]
        msg.data[0], msg.data[1] = batch.episode, batch.step  # the CommandBatch record's episode and step
        self.batch_pub.publish(msg)
        self.status.flush()

    def close(self) -> None:
        self.get_logger().info(
            f"executed {self.streamer.skills_executed} skills, {self.streamer.unknown_ids} unknown ids ignored")
        summary = None if self.keeper is None else self.keeper.close()
        if summary is not None:
            self.get_logger().info(summary)
        self.status.flush()


def main(args: list[str] | None = None) -> int:
    return run_node(SkillExecutor, args)


if __name__ == "__main__":
    raise SystemExit(main())
