"""vocab_builder: reads demonstrations from bags, builds the skill vocabulary, writes it and serves it latched.

``ros2 run sas_ros vocab_builder --ros-args -p bag:=bags/point_maze_medium_diverse -p method:=freq``
The vocabulary is published on ``/skill_vocabulary`` (std_msgs/String, JSON,
transient local, like robot_description) and kept there until shutdown unless
``exit_after_write`` is set; beside it, latched on ``/skill_vocabulary/markers``, each skill's mean
path in the demonstrations (visualization_msgs/MarkerArray, coloured by skill id).
"""

from __future__ import annotations

import time
from pathlib import Path

from rclpy.node import Node
from rclpy.task import Future
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from sas_ros.data.reader import load_demonstrations
from sas_ros.nodes.common import LATCHED_QOS, declare_params, run_node
from sas_ros.nodes.params import VocabBuilderParams
from sas_ros.nodes.viewer_msgs import vocabulary_markers
from sas_ros.skills import build_vocabulary
from sas_ros.skills.paths import mean_skill_paths


class VocabBuilder(Node):
    def __init__(self) -> None:
        super().__init__("vocab_builder")
        self.params = declare_params(self, VocabBuilderParams)
        log = self.get_logger()
        started = time.perf_counter()
        demos = load_demonstrations(self.params.bag, self.params.mapping(), drop_invalid=self.params.drop_invalid)
        load_s = time.perf_counter() - started
        info = demos.summary()
        log.info(
            f"demonstrations: {info['episodes']} episodes, {info['transitions']} transitions, "
            f"action dim {info['action_dim']}, obs dim {info['obs_dim']} ({load_s:.2f} s)",
        )
        vocab = build_vocabulary(demos, self.params.vocab, progress=True)
        path = vocab.save(Path(self.params.output))
        stats = vocab.stats()
        stages = ", ".join(f"{k} {v:.2f} s" for k, v in (stats.get("stage_seconds") or {}).items())
        log.info(
            f"{stats['method']} vocabulary: {stats['n_skills']} skills, length {stats['length_mean']:.2f} ± "
            f"{stats['length_std']:.2f} (max {stats['length_max']}), k={stats['k']}; {stages}; wrote {path}",
        )
        started = time.perf_counter()
        paths = mean_skill_paths(vocab, demos)
        log.info(f"skill paths: {sum(p is not None for p in paths)} of {len(paths)} skills seen in the "
                 f"demonstrations ({time.perf_counter() - started:.2f} s)")
        # Before the vocabulary: an executor that draws a skill's path has it when the first skill comes.
        self.markers_publisher = self.create_publisher(MarkerArray, "/skill_vocabulary/markers", LATCHED_QOS)
        self.markers_publisher.publish(vocabulary_markers(paths))
        self.publisher = self.create_publisher(String, "/skill_vocabulary", LATCHED_QOS)
        self.publisher.publish(String(data=vocab.to_json()))
        self.finished: Future | None = None
        if self.params.exit_after_write:
            self.finished = Future()
            self.finished.set_result(0)


def main(args: list[str] | None = None) -> int:
    return run_node(VocabBuilder, args)


if __name__ == "__main__":
    raise SystemExit(main())
