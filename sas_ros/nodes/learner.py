"""learner: SAC-discrete over skills, trained asynchronously from logged SMDP transitions.

Transitions arrive live on ``transition_topics`` (one per rollout worker; validated on arrival) and/or are
read from recorded bags at start-up. Training runs in its own thread; weights
go out on ``/policy_weights`` (std_msgs/UInt8MultiArray holding a versioned
.npz blob, transient local) whenever they changed, at most every
``publish_period_s``. Checkpoints hold the agent, its optimisers and the replay
buffer, and load without arbitrary pickle.
"""

from __future__ import annotations

import threading
import time

import torch
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray, UInt8MultiArray

from sas_ros.data.bag import bag_topics, read_messages
from sas_ros.errors import ConfigError
from sas_ros.interfaces import LayoutError, SkillTransition
from sas_ros.nodes.common import LATCHED_QOS, STREAM_QOS, VocabularyFeed, declare_params, rejections_of, run_node
from sas_ros.nodes.convert import transition_from
from sas_ros.nodes.params import LearnerParams
from sas_ros.rl import bfloat16_emulated, onednn_matmuls, policy_weights_path
from sas_ros.rl.async_learner import AsyncLearner
from sas_ros.skills import Vocabulary


class Learner(Node):
    def __init__(self) -> None:
        super().__init__("learner")
        self.params = declare_params(self, LearnerParams)
        config = self.params.sac
        if config.matmul_dtype == "bfloat16" and bfloat16_emulated(config.device):
            self.get_logger().warning(
                "matmul_dtype 'bfloat16' on a CPU without AMX or AVX512-BF16: torch emulates its matmuls, "
                "tens of times slower than 'float32' (docs/benchmarks.md)",
            )
        kernels = "oneDNN's" if onednn_matmuls(config.device, config.matmul_backend, config.matmul_dtype) else "torch's"
        self.get_logger().info(f"training matmuls: {config.matmul_dtype} on {config.device}, in {kernels} kernels")
        torch.set_num_threads(self.params.torch_threads)
        self.rejections = rejections_of(self)
        if self.params.resume is not None:
            self.core = AsyncLearner.resume(self.params.resume, config, seed=self.params.seed)
            self.get_logger().info(
                f"resumed {self.params.resume}: {self.core.updates_at_start} updates, "
                f"{len(self.core.buffer) if self.core.buffer else 0} transitions",
            )
        else:
            self.core = AsyncLearner(config, seed=self.params.seed)
        self.received_by_topic = dict.fromkeys(self.params.transition_topics, 0)
        for bag in self.params.bags:
            self._read_bag(bag)
        self.weights_pub = self.create_publisher(UInt8MultiArray, "/policy_weights", LATCHED_QOS)
        self.feed = VocabularyFeed(self, lambda vocab: self.core.fits(len(vocab)), self._set_vocabulary,
                                   self.params.vocabulary_file)
        for topic in self.params.transition_topics:
            self.create_subscription(
                Float64MultiArray, topic, lambda msg, topic=topic: self._on_transition(msg, topic), STREAM_QOS,
            )
        self.create_timer(self.params.publish_period_s, self._publish_weights)
        self.create_timer(self.params.checkpoint_period_s, self._checkpoint)
        if self.params.stats_period_s is not None:
            self.create_timer(self.params.stats_period_s, self._log_stats)
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self.core.run, args=(self.stop,), name="sac-train", daemon=True)
        self.thread.start()
        self.started_s = time.monotonic()

    # --- data in ---------------------------------------------------------------------------
    def _read_bag(self, bag: str) -> None:
        recorded = bag_topics(bag)
        topics = [t for t in self.params.transition_topics if t in recorded]
        if not topics:
            msg = f"bag {bag} has none of the transition topics {self.params.transition_topics}"
            raise ConfigError(msg)
        read = 0
        for message in read_messages(bag, topics):
            try:
                transition = transition_from(message.message)
            except LayoutError as err:
                self.rejections.reject(f"{bag} {message.topic}", f"at t={message.timestamp_ns / 1e9:.3f}: {err}")
                continue
            read += 1
            self._add(transition, "bags")
        self.get_logger().info(f"{bag}: {read} transitions")

    def _set_vocabulary(self, vocab: Vocabulary | None) -> None:
        for source, why in self.core.set_actions(None if vocab is None else len(vocab)):
            self.rejections.reject(source, why)

    def _on_transition(self, msg: Float64MultiArray, topic: str) -> None:
        try:
            transition = transition_from(msg)
        except LayoutError as err:
            self.rejections.reject(topic, err)
            return
        if self.core.n_actions is None:
            self.get_logger().info("transitions held until the vocabulary arrives", once=True)
        if self._add(transition, topic):
            self.received_by_topic[topic] += 1

    def _add(self, transition: SkillTransition, source: str) -> bool:
        why = self.core.add(transition, source)
        if why is not None:
            self.rejections.reject(source, why)
        return why is None

    # --- data out --------------------------------------------------------------------------
    def _publish_weights(self) -> None:
        blob = self.core.new_weights()
        if blob is not None:
            self.weights_pub.publish(UInt8MultiArray(data=blob))

    def _checkpoint(self) -> None:
        if self.params.checkpoint is not None:
            self.core.save(self.params.checkpoint)

    def _log_stats(self) -> None:
        sources = ""
        if len(self.received_by_topic) > 1:
            sources = " from " + ", ".join(f"{t} {n}" for t, n in self.received_by_topic.items())
        self.get_logger().info(f"transitions {self.core.received}{sources} (rejected {self.rejections.total}), "
                               f"{self.core.stats(time.monotonic() - self.started_s)}")

    def close(self) -> None:
        self.stop.set()
        self.thread.join(timeout=10.0)
        self._log_stats()  # the final counts
        self._checkpoint()
        agent = self.core.agent
        if self.params.checkpoint is not None and agent is not None:
            self.get_logger().info(f"checkpoint {self.params.checkpoint} ({agent.num_updates} updates), "
                                   f"policy weights {policy_weights_path(self.params.checkpoint)}")


def main(args: list[str] | None = None) -> int:
    return run_node(Learner, args)


if __name__ == "__main__":
    raise SystemExit(main())
