"""Which skills a SaS run's policy picks, read from its checkpoint: the short-skill collapse, measured.

With Σ γ^t r_t and a γ^L bootstrap, a sparse task's only reward before the first goal is the entropy
bonus that soft Q-learning pays at every decision. A policy collects it fastest with the shortest
skills, so Q falls with skill length and the policy settles on one-step skills: it explores like a
random walk of primitives. This module measures that from what a run leaves behind.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sas_ros.rl.run_files import CHECKPOINT, CHECKPOINT_SUMMARY

RECENT = 5_000
"""Observations of the replay buffer's newest transitions at which the final policy is read."""


@dataclass(frozen=True)
class SkillChoice:
    """How a run's policy chose among its skills."""

    steps_per_decision: float
    """Primitive env steps per skill decision over the whole run so far."""
    vocab_mean_length: float
    """The vocabulary's mean subword length: what uniform choices would average."""
    policy_mean_length: float
    """The final policy's expected skill length at the newest replay observations."""
    q_length_correlation: float
    """Pearson r between each skill's mean Q (min of the twin critics) there and its length."""
    alpha: float
    """The temperature at the checkpoint."""
    policy_entropy: float = float("nan")
    """The final policy's mean entropy there, in nats (log|V| at most: uniform); NaN where not measured."""
    goal_hits: int | None = None
    """Training episodes that have reached the goal so far (the replay's rewarded transitions; fewer once the
    replay has wrapped); None where not measured."""


def skill_choice(run_dir: Path, skill_lengths: Sequence[int]) -> SkillChoice | None:
    """Read ``checkpoint.json`` and ``checkpoint.pt`` of a SaS run folder whose skills have these lengths
    (its vocabulary's, in order); None where the run has no checkpoint yet."""
    import torch  # noqa: PLC0415 - the report imports this module without training anything

    from sas_ros.rl.sac_discrete import SacDiscrete  # noqa: PLC0415

    meta_path, ckpt = run_dir / CHECKPOINT_SUMMARY, run_dir / CHECKPOINT
    if not (meta_path.exists() and ckpt.exists()):
        return None
    meta = json.loads(meta_path.read_text())
    agent, replay = SacDiscrete.load(ckpt)
    if replay is None or replay.size == 0 or meta.get("transitions", 0) == 0:
        return None
    lengths = np.asarray(skill_lengths, dtype=np.float64)
    if agent.n_actions != len(lengths):
        msg = f"{ckpt} acts over {agent.n_actions} skills, the vocabulary has {len(lengths)}"
        raise ValueError(msg)
    newest = (replay.pos - 1 - np.arange(min(RECENT, replay.size))) % replay.capacity
    obs = torch.from_numpy(replay.obs[newest])
    with torch.inference_mode():
        log_pi = torch.log_softmax(agent.actor(obs)[0].float(), -1).double()
        pi = log_pi.exp().numpy()
        entropy = float(-(log_pi.exp() * log_pi).sum(-1).mean())
        q1, q2 = agent.critic(obs)
        q = torch.minimum(q1, q2).double().mean(0).numpy()
    corr = float(np.corrcoef(q, lengths)[0, 1]) if q.std() > 0 and lengths.std() > 0 else float("nan")
    return SkillChoice(steps_per_decision=meta["step"] / meta["transitions"],
                       vocab_mean_length=float(lengths.mean()),
                       policy_mean_length=float((pi @ lengths).mean()),
                       q_length_correlation=corr, alpha=agent.alpha, policy_entropy=entropy,
                       goal_hits=replay.rewarded())
