"""Headless training loop: SAC-discrete over skills (or primitives) with budgets in primitive env steps.

The loop (``DiscreteTrainer.run``) reads top to bottom: act (uniformly random skills until
``learning_starts`` transitions, then sampled from the policy), store the SMDP transition,
update, and every ``eval_every`` primitive steps evaluate the deterministic policy over
``eval_episodes`` episodes (success rate), log (CSV + TensorBoard) and checkpoint. A
checkpoint holds the agent, its optimisers, the replay buffer and the loop counters, so
``resume=True`` continues where it stopped (the interrupted episode restarts).
"""

from __future__ import annotations

import csv
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from sas_ros.config import TrainConfig
from sas_ros.errors import ConfigError
from sas_ros.rl.actor import EVAL_SEED_OFFSET, episode_success, evaluate
from sas_ros.rl.replay import ReplayBuffer
from sas_ros.rl.run_files import CHECKPOINT, PROGRESS
from sas_ros.rl.sac_discrete import SacConfig, SacDiscrete
from sas_ros.rl.schedule import UpdateSchedule
from sas_ros.rl.skill_env import SkillEnv
from sas_ros.rl.smdp import smdp_return

AGENT_FIELDS = ("alpha", "policy_entropy")
"""progress.csv's columns of the agent at the evaluation (:func:`agent_columns`): the temperature and the
policy's entropy (nats) at the latest update's batch; empty where a run has none (SB3 SAC, rows of files
written before they existed, an evaluation before this process's first update)."""
EVAL_FIELDS = ("step", "episodes", "updates", "success_rate", "mean_return", "mean_length", "wall_s", *AGENT_FIELDS)
"""progress.csv's columns."""


def agent_columns(agent: SacDiscrete) -> dict[str, float]:
    """progress.csv's temperature and policy-entropy columns for ``agent`` now."""
    return {"alpha": agent.alpha, "policy_entropy": agent.last_metrics.get("losses/entropy", math.nan)}


def _is_nan(value: object) -> bool:
    return isinstance(value, float) and math.isnan(value)


class RunLogger:
    """progress.csv (one row per evaluation) plus optional TensorBoard scalars.

    ``resume_step``: continue a run resumed from a checkpoint taken at that primitive step. Rows the
    interrupted run logged after its checkpoint are dropped, since the resumed run evaluates those
    steps again; ``None`` starts a fresh file.
    """

    def __init__(self, log_dir: Path, *, tensorboard: bool, resume_step: int | None = None) -> None:
        log_dir.mkdir(parents=True, exist_ok=True)
        self.csv_path = log_dir / PROGRESS
        kept: list[dict[str, str]] = []
        if resume_step is not None and self.csv_path.exists():
            with self.csv_path.open(newline="") as f:
                kept = [row for row in csv.DictReader(f) if float(row["step"]) <= resume_step]
        self._csv = self.csv_path.open("w", newline="")
        self._writer = csv.DictWriter(self._csv, fieldnames=EVAL_FIELDS, restval="", extrasaction="ignore")
        self._writer.writeheader()
        self._writer.writerows(kept)
        self._csv.flush()
        self._tb: Any = None
        if tensorboard:
            from torch.utils.tensorboard import SummaryWriter  # lazy: pulls in tensorboard  # noqa: PLC0415

            self._tb = SummaryWriter(str(log_dir))

    def scalars(self, values: dict[str, float], step: int) -> None:
        if self._tb is not None:
            for key, value in values.items():
                self._tb.add_scalar(key, value, step)

    def evaluation(self, row: dict[str, float]) -> None:
        self._writer.writerow({k: row[k] for k in EVAL_FIELDS
                               if k not in AGENT_FIELDS or (k in row and not _is_nan(row[k]))})
        self._csv.flush()
        self.scalars({"eval/success_rate": row["success_rate"], "eval/mean_return": row["mean_return"]},
                     int(row["step"]))

    def close(self) -> None:
        self._csv.close()
        if self._tb is not None:
            self._tb.close()


class DiscreteTrainer:
    """SAC-discrete on a :class:`SkillEnv` (SaS skills, or length-1 primitives as the baseline).

    Args:
        make_env: builds a fresh :class:`SkillEnv` (called twice: training and evaluation).
        sac: agent hyperparameters.
        config: budgets, logging and checkpoints.
        reset_options: passed to every ``reset`` (e.g. start and goal cells).
        resume: continue from ``log_dir/checkpoint.pt`` if it exists.
    """

    def __init__(self, make_env: Callable[[], SkillEnv], sac: SacConfig, config: TrainConfig, *,
                 reset_options: dict[str, Any] | None = None, resume: bool = False) -> None:
        self.config = config
        self.sac = sac
        self.reset_options = reset_options
        self.env = make_env()
        self.eval_env = make_env()
        self.log_dir = Path(config.log_dir)
        self.checkpoint_path = self.log_dir / CHECKPOINT
        obs_dim = int(np.prod(self.env.observation_space.shape))  # type: ignore[arg-type]
        n_actions = len(self.env.skills)
        self.state: dict[str, Any] = {"step": 0, "episodes": 0, "wall_s": 0.0, "next_eval": config.eval_every,
                                      "next_checkpoint": config.first_checkpoint_step,
                                      "explore_rng": None}
        resumed = False
        if resume and self.checkpoint_path.exists():
            agent, buf, extra = SacDiscrete.load_with_extra(self.checkpoint_path, device=sac.device)
            if (agent.obs_dim, agent.n_actions) != (obs_dim, n_actions) or buf is None:
                msg = (f"{self.checkpoint_path}: agent is {agent.obs_dim}→{agent.n_actions} with "
                       f"{'no' if buf is None else 'a'} replay buffer; this run needs {obs_dim}→{n_actions} with one")
                raise ConfigError(msg)
            self.agent, self.buffer = agent, buf
            self.state.update(extra.get("trainer", {}))
            resumed = True
        else:
            self.agent = SacDiscrete(obs_dim, n_actions, sac, seed=config.seed)
            self.buffer = ReplayBuffer(obs_dim, sac.buffer_size, seed=config.seed, device=sac.device)
        self.explore_rng = np.random.default_rng(config.seed + 2)
        if self.state.get("explore_rng") is not None:
            self.explore_rng.bit_generator.state = self.state["explore_rng"]
        self.logger = RunLogger(self.log_dir, tensorboard=config.tensorboard,
                                resume_step=int(self.state["step"]) if resumed else None)
        self.resumed = resumed
        self._wall_before = 0.0

    def save_checkpoint(self, start: float) -> None:
        self.state["explore_rng"] = dict(self.explore_rng.bit_generator.state)
        self.state["wall_s"] = self._wall_s(start)
        self.agent.save(self.checkpoint_path, replay=self.buffer, extra={"trainer": dict(self.state)})

    def run(self) -> list[dict[str, float]]:
        """Train until ``total_steps`` primitive steps; returns the evaluation rows of this run."""
        cfg, sac, st = self.config, self.sac, self.state
        schedule = UpdateSchedule.of(sac)
        rows: list[dict[str, float]] = []
        start = last_checkpoint = time.perf_counter()
        self._wall_before = float(st["wall_s"])
        bar = None
        if cfg.progress_bar:
            from tqdm import tqdm  # noqa: PLC0415

            bar = tqdm(total=cfg.total_steps, initial=st["step"], unit="step", dynamic_ncols=True)
        obs, _ = self.env.reset(seed=cfg.seed + 1_000_003 * (st["episodes"] + 1), options=self.reset_options)
        ep_return, ep_len = 0.0, 0
        try:
            while st["step"] < cfg.total_steps:
                if schedule.explores(self.buffer.added):
                    skill = int(self.explore_rng.integers(self.agent.n_actions))
                else:
                    skill = int(self.agent.predict(obs))
                next_obs, reward, terminated, truncated, info = self.env.step(skill)
                r, d = smdp_return(info["rewards"], sac.gamma, terminated,
                                   authors_release=sac.authors_release_returns)
                self.buffer.add(obs, skill, r, d, next_obs)
                n = int(info["primitive_steps"])
                st["step"] += n
                ep_return += float(reward)
                ep_len += n
                if bar is not None:
                    bar.update(n)
                due = schedule.due(self.buffer.added)
                while self.agent.num_updates < due:
                    metrics = self.agent.update(self.buffer.sample(sac.batch_size))
                    if self.agent.num_updates % cfg.log_every_updates == 0:
                        self.logger.scalars(metrics, st["step"])
                if terminated or truncated:
                    st["episodes"] += 1
                    self.logger.scalars({"charts/episode_return": ep_return, "charts/episode_length": ep_len,
                                         "charts/success": float(episode_success(terminated, info))}, st["step"])
                    obs, _ = self.env.reset(seed=cfg.seed + 1_000_003 * (st["episodes"] + 1),
                                            options=self.reset_options)
                    ep_return, ep_len = 0.0, 0
                else:
                    obs = next_obs
                final = st["step"] >= cfg.total_steps or cfg.out_of_time(self._wall_s(start))
                if st["step"] >= st["next_eval"] or final:
                    rows.append(self._evaluate(start, cfg.final_eval_episodes if final else None))
                    while st["next_eval"] <= st["step"]:
                        st["next_eval"] += cfg.eval_every
                overdue = cfg.checkpoint_overdue(time.perf_counter() - last_checkpoint)
                stop = not final and (terminated or truncated) and cfg.stop_requested()  # checked once an episode
                if st["step"] >= st["next_checkpoint"] or final or overdue or stop:
                    self.save_checkpoint(start)
                    if stop:
                        raise cfg.stopped(st["step"])
                    last_checkpoint = time.perf_counter()
                    while st["next_checkpoint"] <= st["step"] and cfg.checkpoint_every is not None:
                        st["next_checkpoint"] += cfg.checkpoint_every
                if final:
                    break
        finally:
            if bar is not None:
                bar.close()
        return rows

    def _wall_s(self, start: float) -> float:
        """Training wall time including the runs this one resumed (start: this run's perf_counter)."""
        return self._wall_before + time.perf_counter() - start

    def _evaluate(self, start: float, episodes: int | None = None) -> dict[str, float]:
        st = self.state
        result = evaluate(self.eval_env, lambda o: int(self.agent.predict(o, deterministic=True)),
                          episodes or self.config.eval_episodes, seed=self.config.seed + EVAL_SEED_OFFSET, reset_options=self.reset_options)
        row = {"step": st["step"], "episodes": st["episodes"], "updates": self.agent.num_updates,
               **result, "wall_s": self._wall_s(start), **agent_columns(self.agent)}
        elapsed = max(row["wall_s"], 1e-9)
        self.logger.scalars({"charts/updates": self.agent.num_updates}, st["step"])
        self.logger.evaluation(row)
        row["sps"] = st["step"] / elapsed
        return row

    def close(self) -> None:
        self.logger.close()
        self.env.close()
        self.eval_env.close()
