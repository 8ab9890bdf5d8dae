"""Paper-scale SaS training on two cores: the simulator and the learner overlapped, in lockstep rounds.

:class:`PipelineTrainer` trains SAC-discrete over skills as :class:`~sas_ros.rl.trainer.DiscreteTrainer`
does (the same configs, ``progress.csv``, TensorBoard scalars and checkpoints), with the simulator in
an actor process and the learning in this one. The two meet every ``round_decisions`` skill
decisions::

    round r   actor:    collect the round's decisions with the weights sent at its start
              learner:  make the updates owed for the transitions stored before round r
    barrier   the learner stores round r's transitions, then sends its weights for round r + 1

Both cores work at once, and the run stays deterministic: what either side computes in a round
depends only on what crossed the barriers, never on timing, so the actor in its own process and the
actor run inline (``actor_process=False``) give the same run bit for bit. A checkpoint is taken at a
barrier and holds the actor's simulator state too, so a resumed run continues bit for bit.

Deviation from the serial loop, by design: a decision acts with weights up to two rounds old, and an
update samples a replay that lacks at most the current round's transitions (64 decisions, against
~100k updates in 1M AntMaze steps). At every barrier the update count is the serial loop's
(``updates_per_transition`` per transition once ``learning_starts`` are stored), and the round's
actions are uniformly random while fewer than ``learning_starts`` transitions are stored.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import torch

from sas_ros.config import TrainConfig
from sas_ros.errors import ConfigError
from sas_ros.files import atomic_write
from sas_ros.rl.actor import ActorConfig, ActorProcess, InlineActor, RoundResult
from sas_ros.rl.replay import ReplayBuffer
from sas_ros.rl.run_files import CHECKPOINT, CHECKPOINT_SUMMARY
from sas_ros.rl.sac_discrete import SacConfig, SacDiscrete
from sas_ros.rl.schedule import UpdateSchedule
from sas_ros.rl.skill_env import SkillEnv
from sas_ros.rl.threads import ThreadTuner
from sas_ros.rl.trainer import RunLogger, agent_columns

FloatArray = npt.NDArray[np.float64]
ROUND_DECISIONS = 64
"""Skill decisions per round: long enough that a barrier's cost vanishes, short against the run."""
SECOND_THREAD_MIN_WEIGHTS = 100_000
"""Hidden-to-hidden weights from which the learner beside an actor process runs a second torch thread: a
learner that slow leaves the actor's core waiting most of a round, and the second thread takes that time;
below, the thread costs the actor more than it gives (docs/benchmarks.md, the AntMaze loops)."""


def learner_threads(hidden: tuple[int, ...]) -> int:
    """torch threads of the learner beside an actor process, for an agent with these hidden layers."""
    weights = sum(a * b for a, b in zip(hidden, hidden[1:]))
    return 2 if weights >= SECOND_THREAD_MIN_WEIGHTS else 1


def learner_thread_choices(agent: SacDiscrete) -> tuple[int, ...]:
    """The thread counts a :class:`~sas_ros.rl.threads.ThreadTuner` picks between beside an actor process:
    :func:`learner_threads`, then one, where an update comes out the same at both, so that a count chosen
    from timings never changes a run (else only the first)."""
    first = learner_threads(agent.config.hidden)
    if first == 1:
        return (1,)
    return (first, 1) if _updates_agree((first, 1), agent.obs_dim, agent.n_actions, agent.config) else (first,)


def _updates_agree(counts: tuple[int, ...], obs_dim: int, n_actions: int, sac: SacConfig) -> bool:
    """Whether one update of a fresh agent gives bit-identical weights at each of these thread counts."""
    threads = torch.get_num_threads()
    buffer = ReplayBuffer(obs_dim, 2 * sac.batch_size, seed=0)
    rng = np.random.default_rng(0)
    for _ in range(2 * sac.batch_size):
        buffer.add(rng.normal(size=obs_dim), int(rng.integers(n_actions)), float(rng.integers(2)), 0.99,
                   rng.normal(size=obs_dim))
    batch = buffer.sample(sac.batch_size)
    weights = set()
    try:
        for n in counts:
            torch.set_num_threads(n)
            agent = SacDiscrete(obs_dim, n_actions, sac, seed=0)
            agent.update(batch)
            weights.add(agent.policy_weights())
    finally:
        torch.set_num_threads(threads)
    return len(weights) == 1


# ---------------------------------------------------------------------------------------------
# The learner: this process
# ---------------------------------------------------------------------------------------------
class PipelineTrainer:
    """SAC-discrete over skills with the simulator in an actor process (see the module docstring).

    Args:
        make_env: builds the training :class:`SkillEnv`; picklable when ``actor_process`` (e.g.
            :class:`~sas_ros.rl.actor.MazeSkillEnv`).
        sac: agent hyperparameters.
        config: budgets, logging and checkpoints (``checkpoint_minutes`` bounds the work a kill loses).
        make_eval_env: builds the evaluation env (default: ``make_env``).
        reset_options: passed to every reset (start and goal cells).
        resume: continue from ``log_dir/checkpoint.pt`` if it exists.
        round_decisions: skill decisions between two barriers.
        actor_process: run the actor in a process of its own; False runs it inline (same results).
        on_positions: called with each round's (x, y) per primitive step, where the env records them.
        thread_choices: the learner's torch thread counts, the first to start at (default: two then one for
            an agent slow enough beside an actor process, :func:`learner_thread_choices`; else the current).
    """

    def __init__(self, make_env: Callable[[], SkillEnv], sac: SacConfig, config: TrainConfig, *,
                 make_eval_env: Callable[[], SkillEnv] | None = None, reset_options: dict[str, Any] | None = None,
                 resume: bool = False, round_decisions: int = ROUND_DECISIONS, actor_process: bool = True,
                 on_positions: Callable[[npt.NDArray[np.float32]], None] | None = None,
                 thread_choices: tuple[int, ...] | None = None) -> None:
        if round_decisions < 1:
            msg = f"round_decisions must be >= 1, got {round_decisions}"
            raise ConfigError(msg)
        self.config, self.sac = config, sac
        self.schedule = UpdateSchedule.of(sac)
        self._wall_before = 0.0
        self.round_decisions = round_decisions
        self.on_positions = on_positions
        self.thread_choices = thread_choices
        self.log_dir = Path(config.log_dir)
        self.checkpoint_path = self.log_dir / CHECKPOINT
        actor_cfg = ActorConfig(seed=config.seed, gamma=sac.gamma, authors_release_returns=sac.authors_release_returns,
                                reset_options=reset_options, eval_episodes=config.eval_episodes)
        kind = ActorProcess if actor_process else InlineActor
        self.actor: ActorProcess | InlineActor = kind(make_env, make_eval_env or make_env, actor_cfg)
        try:
            self._setup(resume)
        except BaseException:
            self.actor.close()
            raise

    def _setup(self, resume: bool) -> None:  # noqa: FBT001
        cfg, sac = self.config, self.sac
        info = self.actor.call("info")
        obs_dim, n_actions = info["obs_dim"], info["n_actions"]
        self.state: dict[str, Any] = {"step": 0, "episodes": 0, "wall_s": 0.0, "next_eval": cfg.eval_every,
                                      "next_checkpoint": cfg.first_checkpoint_step}
        self.resumed = resume and self.checkpoint_path.exists()
        if self.resumed:
            agent, buf, extra = SacDiscrete.load_with_extra(self.checkpoint_path, device=sac.device)
            if (agent.obs_dim, agent.n_actions) != (obs_dim, n_actions) or buf is None or "actor" not in extra:
                msg = (f"{self.checkpoint_path}: agent is {agent.obs_dim}→{agent.n_actions} with "
                       f"{'no' if buf is None else 'a'} replay buffer; this run needs {obs_dim}→{n_actions} with one, "
                       "and the actor's state a pipeline checkpoint holds")
                raise ConfigError(msg)
            self.agent, self.buffer = agent, buf
            self.state.update(extra["trainer"])
            self.actor.call("restore", extra["actor"])
        else:
            self.agent = SacDiscrete(obs_dim, n_actions, sac, seed=cfg.seed)
            self.buffer = ReplayBuffer(obs_dim, sac.buffer_size, seed=cfg.seed, device=sac.device)
        self.logger = RunLogger(self.log_dir, tensorboard=cfg.tensorboard,
                                resume_step=int(self.state["step"]) if self.resumed else None)

    # -- the loop -------------------------------------------------------------------------------
    def run(self) -> list[dict[str, float]]:
        """Train until ``total_steps`` primitive steps (or ``max_wall_s``); returns the evaluation rows of
        this run, the last one at the end of the budget."""
        cfg, st = self.config, self.state
        rows: list[dict[str, float]] = []
        start = last_checkpoint = time.perf_counter()
        self._wall_before = float(st["wall_s"])
        threads = torch.get_num_threads()
        if self.thread_choices is not None:
            choices = self.thread_choices
        else:
            choices = learner_thread_choices(self.agent) if isinstance(self.actor, ActorProcess) else (threads,)
        self.tuner = ThreadTuner(choices)
        torch.set_num_threads(self.tuner.threads)
        bar = None
        if cfg.progress_bar:
            from tqdm import tqdm  # noqa: PLC0415

            bar = tqdm(total=cfg.total_steps, initial=st["step"], unit="step", dynamic_ncols=True, smoothing=0.05)
        try:
            while st["step"] < cfg.total_steps and not self._out_of_time(start):
                eval_weights = self.agent.policy_weights() if st["step"] >= st["next_eval"] else None
                eval_at = (st["step"], self.agent.num_updates)
                self.actor.submit("round", self.round_decisions, self._weights(), cfg.total_steps,
                                  eval_weights=eval_weights)
                self._make_due_updates()
                result: RoundResult = self.actor.result()
                if result.evaluation is not None:
                    rows.append(self._log_evaluation(result.evaluation, *eval_at, start))
                    self._advance("next_eval", cfg.eval_every)
                self._store(result)
                if bar is not None:
                    bar.update(int(result.primitive_steps.sum()))
                    bar.set_postfix(episodes=st["episodes"], updates=self.agent.num_updates,
                                    success=f"{st.get('recent_success', 0.0):.0%}", refresh=False)
                now = time.perf_counter()
                due = st["step"] >= st["next_checkpoint"]
                overdue = cfg.checkpoint_overdue(now - last_checkpoint)
                stop = cfg.stop_requested()
                if (due or overdue or stop) and st["step"] < cfg.total_steps and not self._out_of_time(start):
                    self.save_checkpoint(start)
                    last_checkpoint = now
                    if due:
                        self._advance("next_checkpoint", cfg.checkpoint_every)
                    if stop:
                        raise cfg.stopped(st["step"])
            self._make_due_updates()
            evaluation = self.actor.call("evaluate", self.agent.policy_weights(), cfg.final_eval_episodes)
            rows.append(self._log_evaluation(evaluation, st["step"], self.agent.num_updates, start))
            self._advance("next_eval", cfg.eval_every)
            self.save_checkpoint(start)
        finally:
            torch.set_num_threads(threads)
            if bar is not None:
                bar.close()
        return rows

    def _weights(self) -> bytes | None:
        """The round's policy: None (uniformly random skills) until ``learning_starts`` are stored."""
        if self.schedule.explores(self.buffer.added) or self.agent.num_updates == 0:
            return None
        return self.agent.policy_weights()

    def _make_due_updates(self) -> None:
        sac, cfg = self.sac, self.config
        due = self.schedule.due(self.buffer.added)
        tuner = self.tuner
        while self.agent.num_updates < due:
            if tuner.threads != torch.get_num_threads():
                torch.set_num_threads(tuner.threads)
            start = time.perf_counter()
            metrics = self.agent.update(self.buffer.sample(sac.batch_size))
            tuner.record(time.perf_counter() - start)
            if self.agent.num_updates % cfg.log_every_updates == 0:
                self.logger.scalars({**metrics, "perf/learner_threads": float(tuner.current)}, self.state["step"])

    def _store(self, result: RoundResult) -> None:
        st = self.state
        for i in range(len(result.skill)):
            self.buffer.add(result.obs[i], int(result.skill[i]), float(result.reward[i]), float(result.discount[i]),
                            result.next_obs[i])
        st["step"] += int(result.primitive_steps.sum())
        for ep in result.episodes:
            st["episodes"] += 1
            st["recent_success"] = 0.9 * st.get("recent_success", 0.0) + 0.1 * ep["success"]
            self.logger.scalars({"charts/episode_return": ep["return"], "charts/episode_length": ep["length"],
                                 "charts/success": ep["success"]}, int(ep["step"]))
        self.logger.scalars({"perf/actor_round_s": result.seconds}, st["step"])
        if result.positions is not None and self.on_positions is not None:
            self.on_positions(result.positions)

    def _advance(self, key: str, every: int | None) -> None:
        if every is not None:
            while self.state[key] <= self.state["step"]:
                self.state[key] += every

    def _log_evaluation(self, result: dict[str, float], step: int, updates: int, start: float) -> dict[str, float]:
        row = {"step": step, "episodes": self.state["episodes"], "updates": updates, **result,
               "wall_s": self._wall_s(start), **agent_columns(self.agent)}
        self.logger.scalars({"charts/updates": updates}, step)
        self.logger.evaluation(row)
        row["sps"] = self.state["step"] / max(row["wall_s"], 1e-9)
        return row

    def _out_of_time(self, start: float) -> bool:
        return self.config.out_of_time(self._wall_s(start))

    def _wall_s(self, start: float) -> float:
        """Training wall time, the runs this one resumed included (start: this run's perf_counter)."""
        return self._wall_before + time.perf_counter() - start

    def save_checkpoint(self, start: float) -> None:
        """Agent, replay, loop counters and the actor's state, at a barrier (so it resumes bit for bit)."""
        self.state["wall_s"] = self._wall_s(start)
        snap = self.actor.call("snapshot")
        self.agent.save(self.checkpoint_path, replay=self.buffer, extra={"trainer": dict(self.state), "actor": snap})
        # where the run stands, readable without loading the checkpoint (experiments status)
        summary = {k: self.state[k] for k in ("step", "episodes", "wall_s")}
        atomic_write(self.log_dir / CHECKPOINT_SUMMARY,
                     json.dumps({**summary, "updates": self.agent.num_updates, "transitions": self.buffer.added}))

    def close(self) -> None:
        self.logger.close()
        self.actor.close()
