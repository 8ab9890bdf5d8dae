"""skill_choice: what a SaS run's checkpoint says about the skills its policy picks."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from sas_ros.experiments.diagnosis import skill_choice
from sas_ros.rl import ReplayBuffer, SacConfig, SacDiscrete
from sas_ros.rl.smdp import smdp_return

LENGTHS = (1, 2, 3, 5, 8, 13, 21)


def _run(tmp_path: Path, *, authors_release: bool, goals: int = 0) -> tuple[Path, SacDiscrete, ReplayBuffer]:
    """A reward-free SMDP (the sparse task before its first goal), learned for a few hundred updates; with
    ``goals``, that many of its last transitions reach the goal (reward 1, terminal)."""
    tmp_path.mkdir(exist_ok=True)
    lengths = LENGTHS
    cfg = SacConfig(hidden=(32, 32), batch_size=64, learning_starts=0, target_entropy_scale=0.2,
                    initial_alpha=0.05, authors_release_returns=authors_release)
    agent = SacDiscrete(3, len(lengths), cfg, seed=0)
    replay = ReplayBuffer(3, 2_000, seed=0)
    rng = np.random.default_rng(0)
    steps = 0
    for i in range(1_000):
        obs, action = rng.normal(size=3), int(rng.integers(len(lengths)))
        goal = i >= 1_000 - goals
        rewards = np.zeros(lengths[action])
        rewards[-1] = float(goal)
        reward, discount = smdp_return(rewards, cfg.gamma, goal, authors_release=authors_release)
        replay.add(obs, action, reward, discount, rng.normal(size=3))
        steps += lengths[action]
    agent.learn(replay, 300)
    agent.save(tmp_path / "checkpoint.pt", replay)
    (tmp_path / "checkpoint.json").write_text(json.dumps({"step": steps, "transitions": 1_000}))
    return tmp_path, agent, replay


@pytest.mark.parametrize("authors_release", [False, True])
def test_skill_choice_reads_the_policy_and_critics_at_the_newest_observations(tmp_path: Path,
                                                                             authors_release: bool) -> None:
    run_dir, agent, replay = _run(tmp_path, authors_release=authors_release)
    lengths = np.array(LENGTHS, dtype=np.float64)
    choice = skill_choice(run_dir, LENGTHS)
    assert choice is not None
    with torch.no_grad():
        obs = torch.from_numpy(replay.obs[:1_000])
        pi = torch.softmax(agent.actor(obs)[0], -1).numpy()
        q = torch.minimum(*agent.critic(obs)).mean(0).numpy()
    assert choice.policy_mean_length == pytest.approx(float((pi @ lengths).mean()), rel=1e-5)
    assert choice.q_length_correlation == pytest.approx(float(np.corrcoef(q, lengths)[0, 1]), abs=1e-5)
    assert choice.vocab_mean_length == pytest.approx(lengths.mean())
    assert choice.alpha == pytest.approx(agent.alpha)
    entropy = float(-(pi * np.log(pi)).sum(-1).mean())
    assert choice.policy_entropy == pytest.approx(entropy, rel=1e-5)
    assert 0.0 < choice.policy_entropy <= np.log(len(LENGTHS)) + 1e-9
    assert choice.steps_per_decision == pytest.approx(json.loads((run_dir / "checkpoint.json").read_text())["step"]
                                                      / 1_000)
    assert choice.goal_hits == 0


def test_goal_hits_count_the_training_episodes_that_reached_the_goal(tmp_path: Path) -> None:
    choice = skill_choice(_run(tmp_path, authors_release=True, goals=7)[0], LENGTHS)
    assert choice is not None and choice.goal_hits == 7


def test_under_gamma_to_the_length_q_falls_with_skill_length(tmp_path: Path) -> None:
    """The collapse's mechanism: with no reward, the entropy bonus makes short skills worth more under γ^L,
    while the release's fixed γ per decision pays every skill alike."""
    discounted = skill_choice(_run(tmp_path / "gl", authors_release=False)[0], LENGTHS)
    release = skill_choice(_run(tmp_path / "fixed", authors_release=True)[0], LENGTHS)
    assert discounted is not None and release is not None
    assert discounted.q_length_correlation < -0.8 and abs(release.q_length_correlation) < 0.5
    assert discounted.policy_mean_length < release.policy_mean_length


def test_a_run_without_a_checkpoint_has_no_choice_yet(tmp_path: Path) -> None:
    assert skill_choice(tmp_path, LENGTHS) is None
