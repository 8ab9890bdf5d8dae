"""Reinforcement learning over skills: SMDP returns, replay, SAC-discrete, the skill-action env (ROS-free)."""

from sas_ros.rl.replay import Batch, ReplayBuffer
from sas_ros.rl.sac_discrete import (SacConfig, SacDiscrete, SkillPolicy, bfloat16_emulated, onednn_matmuls,
                                     policy_weights_path)
from sas_ros.rl.schedule import UpdateSchedule
from sas_ros.rl.skill_env import SkillEnv, primitive_skills, skill_actions
from sas_ros.rl.smdp import smdp_return

__all__ = ["Batch", "ReplayBuffer", "SacConfig", "SacDiscrete", "SkillEnv",
           "SkillPolicy", "UpdateSchedule", "bfloat16_emulated", "onednn_matmuls", "policy_weights_path", "primitive_skills", "skill_actions", "smdp_return"]
