"""Reinforcement learning over skills: SMDP returns, replay, SAC-discrete, the skill-action env (ROS-free)."""

from sas_ros.rl.replay import Batch, ReplayBuffer
from sas_ros.rl.sac_discrete import SacConfig, SacDiscrete, SkillPolicy
from sas_ros.rl.smdp import smdp_return

__all__ = ["Batch", "ReplayBuffer", "SacConfig", "SacDiscrete", "SkillPolicy", "smdp_return"]
