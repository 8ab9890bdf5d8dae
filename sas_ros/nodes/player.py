"""player: publishes a bag's messages with their original timing.

Options: a rate factor, looping, a start offset, a topic subset, and /clock
from bag time. Topic remaps are ordinary ROS remaps (``--ros-args -r
/skill_id:=/worker1/skill_id``): they apply to the player's publishers.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path

from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock

from sas_ros.data.bag import BagMessage, bag_topics, read_raw_messages
from sas_ros.errors import ConfigError
from sas_ros.nodes.common import LATCHED_QOS, STREAM_QOS, declare_params, run_node
from sas_ros.nodes.convert import time_msg
from sas_ros.nodes.message_types import message_class
from sas_ros.nodes.params import PlayerParams


class Player(Node):
    def __init__(self) -> None:
        super().__init__("player")
        self.params = declare_params(self, PlayerParams)
        self.finished = Future()
        path = Path(self.params.bag)
        available = bag_topics(path)  # raises BagError naming a missing or corrupt bag
        topics = self.params.topics or [t for t in available if t != "/clock" or not self.params.publish_clock]
        missing = sorted(set(topics) - set(available))
        if missing:
            msg = f"bag {path} has no topic(s) {missing}; it has {sorted(available)}"
            raise ConfigError(msg)
        self.publishers_by_topic = {}
        for topic in topics:
            qos = LATCHED_QOS if topic in self.params.latched_topics else STREAM_QOS
            self.publishers_by_topic[topic] = self.create_publisher(message_class(available[topic][0]), topic, qos)
        self.clock_pub = self.create_publisher(Clock, "/clock", STREAM_QOS) if self.params.publish_clock else None
        self.path = path
        self.topics = topics
        self.published = 0
        self.done = threading.Event()
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._play, name="player", daemon=True)
        self.thread.start()
        self.create_timer(0.05, self._check_done)

    def _play(self) -> None:
        # Volatile topics drop what is published before a subscriber matched.
        deadline = time.monotonic() + self.params.wait_for_subscribers_s
        while time.monotonic() < deadline and not self.stop.is_set():
            if all(pub.get_subscription_count() > 0 for pub in self.publishers_by_topic.values()):
                break
            self.stop.wait(0.05)
        while not self.stop.is_set():
            self._play_once()
            if not self.params.loop:
                break
        self.done.set()

    def _play_once(self) -> None:
        start_bag_ns: int | None = None
        start_wall = time.monotonic()
        offset_ns = int(self.params.start_offset_s * 1e9)
        first_ns: int | None = None
        message: BagMessage
        for message in read_raw_messages(self.path, self.topics):
            if self.stop.is_set():
                return
            first_ns = message.timestamp_ns if first_ns is None else first_ns
            if message.timestamp_ns - first_ns < offset_ns:
                continue
            if start_bag_ns is None:
                start_bag_ns = message.timestamp_ns
            due = start_wall + (message.timestamp_ns - start_bag_ns) / 1e9 / self.params.rate
            delay = due - time.monotonic()
            if delay > 0:
                self.stop.wait(delay)
            if self.clock_pub is not None:
                self.clock_pub.publish(Clock(clock=time_msg(message.timestamp_ns)))
            self.publishers_by_topic[message.topic].publish(message.message)
            self.published += 1

    def _check_done(self) -> None:
        if self.done.is_set() and not self.finished.done():
            self.get_logger().info(f"played {self.published} messages from {self.path}")
            self.finished.set_result(0)

    def close(self) -> None:
        self.stop.set()
        self.thread.join(timeout=2.0)


def main(args: list[str] | None = None) -> int:
    return run_node(Player, args)


if __name__ == "__main__":
    raise SystemExit(main())
