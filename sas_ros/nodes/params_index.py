"""Every node's parameter dataclass, by executable name (for config files, docs and tests)."""

from __future__ import annotations

from sas_ros.nodes.learner import LearnerParams
from sas_ros.nodes.player import PlayerParams
from sas_ros.nodes.policy import PolicyParams
from sas_ros.nodes.recorder import RecorderParams
from sas_ros.nodes.sim_bridge import SimBridgeParams
from sas_ros.nodes.skill_executor import SkillExecutorParams
from sas_ros.nodes.vocab_builder import VocabBuilderParams

NODE_PARAMS: dict[str, type] = {
    "vocab_builder": VocabBuilderParams,
    "policy": PolicyParams,
    "skill_executor": SkillExecutorParams,
    "sim_bridge": SimBridgeParams,
    "learner": LearnerParams,
    "recorder": RecorderParams,
    "player": PlayerParams,
}
