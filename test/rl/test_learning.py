"""Learning sanity: SAC-discrete over skills solves a small sparse task within a fixed primitive-step budget."""

from __future__ import annotations

import csv
import math
import dataclasses
import shutil
from pathlib import Path

import numpy as np
import pytest

from sas_ros.rl import SacConfig, SkillEnv
from sas_ros.config import TrainConfig
from sas_ros.rl.trainer import DiscreteTrainer

# The sparse-maze entropy target and initial temperature: with the default 0.98·log|V| (Christodoulou 2019)
# the temperature grows until the entropy bonus of staying alive outweighs the terminal reward of 1, and the
# agent learns to avoid the goal after first finding it (seen on this task at scales 0.5 and 0.98).
SAC = SacConfig.from_preset("sparse_maze", hidden=(64, 64), batch_size=64, learning_starts=200, buffer_size=20_000,
                            lr=1e-3, updates_per_transition=1)


def _trainer(chain_env: type, skills: list[np.ndarray], tmp_path: Path, total_steps: int, *,
             resume: bool = False, seed: int = 1, eval_every: int = 2_000,
             checkpoint_every: int = 2_000, sac: SacConfig = SAC) -> DiscreteTrainer:
    cfg = TrainConfig(total_steps=total_steps, eval_every=eval_every, eval_episodes=3,
                      checkpoint_every=checkpoint_every, seed=seed, log_dir=str(tmp_path / "run"),
                      progress_bar=False)
    return DiscreteTrainer(lambda: SkillEnv(chain_env(n=16, max_steps=40), skills), sac, cfg, resume=resume)


@pytest.mark.slow
@pytest.mark.parametrize("matmul_dtype", ["float32", "bfloat16"])
def test_sac_discrete_with_skills_solves_sparse_chain(chain_env: type, chain_skills: list, tmp_path: Path,
                                                      matmul_dtype: str) -> None:
    # random skills reach the goal in ~1 of 8 episodes, random primitives essentially never
    sac = dataclasses.replace(SAC, matmul_dtype=matmul_dtype)
    trainer = _trainer(chain_env, chain_skills, tmp_path, total_steps=3_000, sac=sac)
    rows = trainer.run()
    trainer.close()
    assert rows[-1]["step"] >= 3_000
    assert rows[-1]["success_rate"] == 1.0, rows
    assert rows[-1]["mean_length"] <= 25  # shortest path 15 steps, time limit 40
    with (tmp_path / "run" / "progress.csv").open() as f:
        logged = list(csv.DictReader(f))
    assert len(logged) == len(rows) and float(logged[-1]["success_rate"]) == 1.0
    assert list((tmp_path / "run").glob("events.out.tfevents.*"))
    assert (tmp_path / "run" / "checkpoint.pt").exists()


def test_resume_continues_counters_and_log(chain_env: type, chain_skills: list, tmp_path: Path) -> None:
    first = _trainer(chain_env, chain_skills, tmp_path, total_steps=2_000)
    first.run()
    first.close()
    updates = first.agent.num_updates
    second = _trainer(chain_env, chain_skills, tmp_path, total_steps=4_000, resume=True)
    assert second.resumed and second.state["step"] >= 2_000 and second.agent.num_updates == updates
    assert len(second.buffer) == len(first.buffer)
    rows = second.run()
    second.close()
    assert rows[0]["step"] >= 4_000 and second.agent.num_updates > updates
    with (tmp_path / "run" / "progress.csv").open() as f:
        logged = list(csv.DictReader(f))
    steps = [int(float(r["step"])) for r in logged]
    assert steps == sorted(steps) and len(steps) == 2
    # the agent's temperature and policy entropy at each evaluation, the resumed process's too
    assert float(logged[-1]["alpha"]) == pytest.approx(second.agent.alpha)
    assert 0.0 <= float(logged[-1]["policy_entropy"]) <= math.log(len(chain_skills)) + 1e-6
    assert all(float(r["alpha"]) > 0 for r in logged)


def test_resume_after_a_crash_rewrites_the_evaluations_after_the_checkpoint(
        chain_env: type, chain_skills: list, tmp_path: Path) -> None:
    """A run that dies after its checkpoint logged evaluations that the resumed run repeats: one row each."""
    first = _trainer(chain_env, chain_skills, tmp_path, total_steps=2_000, eval_every=500, checkpoint_every=1_000)
    checkpoint = tmp_path / "run" / "checkpoint.pt"
    saved_at_first_checkpoint = tmp_path / "first_checkpoint.pt"
    save = first.save_checkpoint

    def keep_first_checkpoint(start: float) -> None:
        save(start)
        if not saved_at_first_checkpoint.exists():
            shutil.copy(checkpoint, saved_at_first_checkpoint)

    first.save_checkpoint = keep_first_checkpoint  # type: ignore[method-assign]
    first.run()
    first.close()
    shutil.copy(saved_at_first_checkpoint, checkpoint)  # the crash: only the first checkpoint survived
    second = _trainer(chain_env, chain_skills, tmp_path, total_steps=2_000, resume=True, eval_every=500,
                      checkpoint_every=1_000)
    resumed_at = second.state["step"]
    assert 1_000 <= resumed_at < 2_000
    second.run()
    second.close()
    with (tmp_path / "run" / "progress.csv").open() as f:
        rows = list(csv.DictReader(f))
    steps = [int(float(r["step"])) for r in rows]
    assert steps == sorted(set(steps)), steps
    assert steps[-1] >= 2_000 and any(s <= resumed_at for s in steps) and any(s > resumed_at for s in steps)
    walls = [float(r["wall_s"]) for r in rows]
    assert walls == sorted(walls), "wall time counts the interrupted run too"
