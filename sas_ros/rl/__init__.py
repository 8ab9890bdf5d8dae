"""Reinforcement learning over skills: SMDP returns, replay, SAC-discrete, the skill-action env (ROS-free).

Names load on first use, so ``from sas_ros.rl import SkillPolicy`` (numpy inference) does not import torch.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from sas_ros.rl.policy import SkillPolicy, policy_weights_path
    from sas_ros.rl.replay import Batch, ReplayBuffer
    from sas_ros.rl.sac_discrete import SacConfig, SacDiscrete, bfloat16_emulated, onednn_matmuls
    from sas_ros.rl.schedule import UpdateSchedule
    from sas_ros.rl.skill_env import SkillEnv, primitive_skills, skill_actions
    from sas_ros.rl.smdp import smdp_return

_MODULES = {
    "Batch": "replay", "ReplayBuffer": "replay",
    "SacConfig": "sac_discrete", "SacDiscrete": "sac_discrete", "bfloat16_emulated": "sac_discrete",
    "onednn_matmuls": "sac_discrete",
    "SkillPolicy": "policy", "policy_weights_path": "policy",
    "UpdateSchedule": "schedule",
    "SkillEnv": "skill_env", "primitive_skills": "skill_env", "skill_actions": "skill_env",
    "smdp_return": "smdp",
}

__all__ = ["Batch", "ReplayBuffer", "SacConfig", "SacDiscrete", "SkillEnv", "SkillPolicy", "UpdateSchedule",
           "bfloat16_emulated", "onednn_matmuls", "policy_weights_path", "primitive_skills", "skill_actions",
           "smdp_return"]
assert sorted(__all__) == sorted(_MODULES)  # noqa: S101 - one entry per lazily loaded name


def __getattr__(name: str) -> Any:  # noqa: ANN401 - whatever the module holds
    if name not in _MODULES:
        msg = f"module {__name__!r} has no attribute {name!r}"
        raise AttributeError(msg)
    value = getattr(importlib.import_module(f"{__name__}.{_MODULES[name]}"), name)
    globals()[name] = value
    return value
