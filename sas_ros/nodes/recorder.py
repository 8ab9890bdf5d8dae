"""recorder: records topics from raw (serialized) subscriptions into a rosbag2 MCAP directory.

Topics are given as a list (``/name`` waits for discovery to learn the type;
``/name:pkg/msg/Type`` subscribes at once, so nothing published at start-up is
missed) or, when the list is empty, every topic discovered. Each subscription
matches its publishers' durability, so latched topics are recorded too. A message's
bag time is when its publisher sent it (the middleware's source timestamp), not when
it arrived or its callback ran, so that on one host a reply is never recorded before
what it answered (a latched message sent before the recorder subscribed: its
arrival). On SIGINT/SIGTERM the bag is flushed and closed with its metadata.yaml.

With ``split_max_bytes`` or ``split_max_duration_s`` the bag is split into several
storage files (see :class:`~sas_ros.data.bag.BagWriter`). A recording killed before
it was closed is turned into a valid bag by ``bag_recover``.

Messages lost before they reached the recorder (a queue that overflowed: a publisher faster
than the recorder) show as gaps in their publisher's sequence numbers
(:class:`~sas_ros.data.gaps.SequenceGaps`): each is a warning in the log (per topic, at most
one a second), the closing summary counts them, and the bag's metadata holds them per topic
(``custom_data`` ``sas_ros``: ``{"recorder": {"message_loss": {topic: {"lost", "gaps",
"publishers"}}}}``, ``null`` for a topic whose middleware gave no sequence numbers).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy
from rclpy.subscription import MessageInfo, Subscription

from sas_ros.config import run_stamp
from sas_ros.data.bag import BagWriter
from sas_ros.data.gaps import SequenceGaps
from sas_ros.errors import ConfigError, SasError
from sas_ros.nodes.common import LATCHED_QOS, STREAM_QOS, declare_params, run_node
from sas_ros.nodes.message_types import message_class
from sas_ros.nodes.params import RecorderParams

ALWAYS_SKIPPED = ("/rosout", "/parameter_events")


DRAIN_PER_WAKEUP = 2000
"""Messages written per executor wake-up at most (two full 1000-deep topic queues)."""
LOSS_LOG_PERIOD_S = 1.0
"""A topic's loss warnings come at most this often; what it lost meanwhile comes in the next one."""


class Recorder(Node):
    required_executor = "single"
    """Its callbacks take a MessageInfo (the send time), which the EventsExecutor cannot pass."""

    def __init__(self) -> None:
        super().__init__("recorder")
        self.params = declare_params(self, RecorderParams)
        output = f"runs/{run_stamp()}/bag" if self.params.output is None else self.params.output
        self.path = Path(output)
        if self.path.exists():
            msg = f"recorder output {self.path} already exists"
            raise ConfigError(msg)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.bag = BagWriter(
            self.path,
            storage=self.params.storage,
            compression=self.params.compression,
            split_max_bytes=self.params.split_max_bytes,
            split_max_duration_s=self.params.split_max_duration_s,
        )
        self.bag.open()
        self.wanted: dict[str, str | None] = {}
        for entry in self.params.topics:
            name, _, type_name = entry.partition(":")
            self.wanted[name] = type_name or None
        self.writers: dict[str, tuple[Subscription, Callable[[bytes, MessageInfo], None]]] = {}
        """Topic -> (its subscription, what writes one of its messages to the bag)."""
        self.unrecordable: set[str] = set()
        """Topics whose type could not be loaded (logged once)."""
        self.gaps: dict[str, SequenceGaps] = {}
        """Topic -> the messages it lost on the way here."""
        self.loss_logged: dict[str, tuple[float, int]] = {}
        """Topic -> (when its last loss warning was logged, the count it gave)."""
        for name, type_name in self.wanted.items():
            if type_name:
                self._subscribe(name, type_name, latched=False)
        self.create_timer(self.params.discovery_period_s, self._discover)
        self.create_timer(LOSS_LOG_PERIOD_S, self._log_losses)
        self.get_logger().info(f"recording to {self.path}")

    def _discover(self) -> None:
        for name, types in self.get_topic_names_and_types():
            known = name in self.writers or name in self.unrecordable
            if known or name in ALWAYS_SKIPPED or name in self.params.exclude:
                continue
            if self.wanted and name not in self.wanted:
                continue
            publishers = self.get_publishers_info_by_topic(name)
            if not publishers:
                continue
            latched = all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in publishers)
            self._subscribe(name, types[0], latched=latched)

    def _subscribe(self, topic: str, type_name: str, *, latched: bool) -> None:
        try:
            msg_class = message_class(type_name)
            self.bag.add_topic(topic, type_name)
        except SasError as err:
            self.get_logger().error(f"not recording {topic}: {err}")
            self.unrecordable.add(topic)
            return

        # Bag time = when the publisher sent the message. Callback times follow the order the
        # executor takes the topics in, and even receive times can put a /command before the
        # /task/state it answered (the bridge still delivering to this reader when the executor
        # already replied); send times on one host keep cause before effect. A latched message
        # sent before this subscription existed counts from its arrival instead.
        subscribed_ns = time.time_ns()
        gaps = self.gaps[topic] = SequenceGaps()
        add = gaps.add

        def write(data: bytes, info: MessageInfo) -> None:
            sent, received = info.get("source_timestamp") or 0, info.get("received_timestamp") or 0
            stamp = received if latched and sent < subscribed_ns else sent
            self.bag.write_raw(topic, stamp or received or time.time_ns(), data)
            sequence, publisher = info.get("publication_sequence_number"), info.get("publisher_gid")
            if sequence and publisher and add(publisher["data"], sequence):
                self._log_loss(topic, gaps)

        def on_message(data: bytes, info: MessageInfo) -> None:
            write(data, info)
            # The executor's bookkeeping costs far more than taking a message (the
            # SingleThreadedExecutor rebuilds its wait set per message), so each wake-up takes
            # everything queued on every topic: a burst of thousands of messages a second is kept.
            # (Bounded, so that a stream faster than the disk still lets timers and signals in.)
            self._drain(limit=DRAIN_PER_WAKEUP)

        qos = LATCHED_QOS if latched else STREAM_QOS
        subscription = self.create_subscription(msg_class, topic, on_message, qos, raw=True)
        self.writers[topic] = (subscription, write)
        self.get_logger().info(f"recording {topic} [{type_name}]")

    def _log_losses(self) -> None:
        for topic, gaps in self.gaps.items():
            if gaps.lost > self.loss_logged.get(topic, (0.0, 0))[1]:
                self._log_loss(topic, gaps)

    def _log_loss(self, topic: str, gaps: SequenceGaps) -> None:
        now = time.monotonic()
        logged_at, logged = self.loss_logged.get(topic, (-LOSS_LOG_PERIOD_S, 0))
        if now - logged_at < LOSS_LOG_PERIOD_S:
            return  # the timer logs it
        self.loss_logged[topic] = (now, gaps.lost)
        self.get_logger().warning(
            f"lost {gaps.lost - logged} message(s) on {topic} before they reached the recorder (gaps in the "
            f"publisher's sequence numbers): {gaps.lost} lost on it so far, in {gaps.gaps} gap(s)",
        )

    def message_loss(self) -> dict[str, dict[str, int] | None]:
        """Per recorded topic: :meth:`SequenceGaps.summary`, or None where no sequence numbers came."""
        return {
            topic: gaps.summary() if gaps.publishers else None
            for topic, gaps in sorted(self.gaps.items()) if self.bag.message_counts.get(topic)
        }

    def close(self) -> None:
        drained = self._drain()
        if drained:
            self.get_logger().info(f"recorded {drained} message(s) still queued at shutdown")
        loss = self.message_loss()
        self.bag.set_metadata({"recorder": {"message_loss": loss}})
        self.bag.close()
        counts = ", ".join(f"{t} {n}" for t, n in sorted(self.bag.message_counts.items()))
        files = f" in {self.bag.parts} files" if self.bag.split else ""
        self.get_logger().info(f"closed {self.path}{files}: {counts}")
        lost = {topic: entry for topic, entry in loss.items() if entry and entry["lost"]}
        if lost:
            self.get_logger().warning("messages lost before they reached the recorder: " + ", ".join(
                f"{topic} {entry['lost']} in {entry['gaps']} gap(s)" for topic, entry in lost.items()))
        unknown = [topic for topic, entry in loss.items() if entry is None]
        if unknown:
            self.get_logger().info(f"no sequence numbers from the middleware on {', '.join(unknown)}: losses there "
                                   "cannot be told")

    def _drain(self, limit: int | None = None) -> int:
        """Write the messages the middleware holds for us that no callback took yet (the rest of a
        burst; at a stop, all that was still queued), at most ``limit``; the number written."""
        drained = 0
        for subscription, write in self.writers.values():
            while limit is None or drained < limit:
                with subscription.handle:
                    taken = subscription.handle.take_message(subscription.msg_type, subscription.raw)
                if taken is None:
                    break
                write(*taken)
                drained += 1
        return drained


def main(args: list[str] | None = None) -> int:
    return run_node(Recorder, args)


if __name__ == "__main__":
    raise SystemExit(main())
