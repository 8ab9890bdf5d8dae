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
import multiprocessing as mp
import os
import time
import traceback
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt
import torch

from sas_ros.errors import ConfigError, SasError
from sas_ros.files import atomic_write
from sas_ros.rl.replay import ReplayBuffer
from sas_ros.rl.policy import SkillPolicy
from sas_ros.rl.sac_discrete import SacConfig, SacDiscrete
from sas_ros.rl.schedule import UpdateSchedule
from sas_ros.rl.skill_env import SkillEnv, skill_actions
from sas_ros.rl.smdp import smdp_return
from sas_ros.rl.threads import ThreadTuner
from sas_ros.rl.trainer import (
    CHECKPOINT_NAME,
    RunLogger,
    TrainConfig,
    agent_columns,
    episode_success,
    evaluate,
)
from sas_ros.sim.mazes import MazeTask, flatten_observation, make_env

FloatArray = npt.NDArray[np.float64]
ROUND_DECISIONS = 64
"""Skill decisions per round: long enough that a barrier's cost vanishes, short against the run."""
SECOND_THREAD_MIN_WEIGHTS = 100_000
"""Hidden-to-hidden weights from which the learner beside an actor process runs a second torch thread: a
learner that slow leaves the actor's core waiting most of a round, and the second thread takes that time;
below, the thread costs the actor more than it gives (docs/benchmarks.md, the AntMaze loops)."""
EVAL_SEED_OFFSET = 7_919  # the serial trainer's evaluation seeds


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
# What the actor builds: picklable, so a spawned process can build it too
# ---------------------------------------------------------------------------------------------
class PositionTap(gym.Wrapper[Any, Any, Any, Any]):
    """Keeps the robot's (x, y) (``achieved_goal``) after every primitive step until :meth:`drain`."""

    def __init__(self, env: gym.Env[Any, Any]) -> None:
        super().__init__(env)
        self._xy: list[FloatArray] = []

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict[str, Any]]:  # noqa: ANN401
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._xy.append(np.asarray(obs["achieved_goal"], dtype=np.float64)[:2].copy())
        return obs, reward, terminated, truncated, info

    def drain(self) -> npt.NDArray[np.float32]:
        out = np.asarray(self._xy, dtype=np.float32).reshape(-1, 2)
        self._xy = []
        return out


@dataclass(frozen=True)
class MazeSkillEnv:
    """Builds the :class:`SkillEnv` of a sparse maze task (a picklable factory for the actor process)."""

    task: MazeTask
    skills: tuple[FloatArray, ...]
    """The (L, action_dim) action arrays, e.g. ``tuple(skill_actions(vocabulary))``."""
    record_positions: bool = False
    """Wrap the maze in a :class:`PositionTap`, whose positions each round reports."""

    @classmethod
    def of(cls, task: MazeTask, skills: Any, *, record_positions: bool = False) -> MazeSkillEnv:  # noqa: ANN401
        """From a vocabulary or a list of action arrays."""
        return cls(task, tuple(skill_actions(skills)), record_positions=record_positions)

    def __call__(self) -> SkillEnv:
        inner: gym.Env[Any, Any] = make_env(self.task)
        if self.record_positions:
            inner = PositionTap(inner)
        return SkillEnv(inner, list(self.skills), obs_fn=flatten_observation)


# ---------------------------------------------------------------------------------------------
# Simulator state, for checkpoints that resume bit for bit
# ---------------------------------------------------------------------------------------------
def _wrappers(env: gym.Env[Any, Any]) -> Iterator[gym.Env[Any, Any]]:
    while True:
        yield env
        if not isinstance(env, gym.Wrapper):
            return
        env = env.env


def _mujoco_owner(env: gym.Env[Any, Any]) -> Any:  # noqa: ANN401
    """The object holding the MuJoCo ``model`` and ``data`` of ``env`` (the env, or the robot inside
    a gymnasium-robotics maze), or None."""
    import mujoco  # noqa: PLC0415

    base = env.unwrapped
    for obj in (base, *vars(base).values()):
        if isinstance(getattr(obj, "model", None), mujoco.MjModel) and isinstance(getattr(obj, "data", None),
                                                                                   mujoco.MjData):
            return obj
    return None


def env_snapshot(env: gym.Env[Any, Any]) -> dict[str, Any] | None:
    """What continues ``env``'s episode exactly: MuJoCo's integration state, the step counts of its
    time limits and a maze's goal, as plain values. None for an env that is not MuJoCo's."""
    import mujoco  # noqa: PLC0415

    owner = _mujoco_owner(env)
    if owner is None:
        return None
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    state = np.empty(mujoco.mj_stateSize(owner.model, spec))
    mujoco.mj_getState(owner.model, owner.data, state, spec)
    limits = [int(w._elapsed_steps or 0) for w in _wrappers(env) if isinstance(w, gym.wrappers.TimeLimit)]  # noqa: SLF001
    goal = getattr(env.unwrapped, "goal", None)
    return {"mujoco": state.tolist(), "elapsed_steps": limits,
            "goal": None if goal is None else np.asarray(goal, dtype=np.float64).tolist()}


def restore_env(env: gym.Env[Any, Any], snapshot: dict[str, Any]) -> None:
    """Put an env that has been reset into the state :func:`env_snapshot` took."""
    import mujoco  # noqa: PLC0415

    owner = _mujoco_owner(env)
    if owner is None:
        msg = "the checkpoint holds a MuJoCo simulator state, but this environment is not MuJoCo's"
        raise ConfigError(msg)
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    state = np.asarray(snapshot["mujoco"], dtype=np.float64)
    if state.shape != (mujoco.mj_stateSize(owner.model, spec),):
        msg = f"the checkpoint's simulator state has {state.size} values, this model's has {mujoco.mj_stateSize(owner.model, spec)}"
        raise ConfigError(msg)
    mujoco.mj_setState(owner.model, owner.data, state, spec)
    mujoco.mj_forward(owner.model, owner.data)  # derived quantities (body positions) the next step reads
    limits = [w for w in _wrappers(env) if isinstance(w, gym.wrappers.TimeLimit)]
    for wrapper, elapsed in zip(limits, snapshot["elapsed_steps"], strict=True):
        setattr(wrapper, "_elapsed_steps", int(elapsed))  # TimeLimit's own counter (typed None before a reset)
    if snapshot["goal"] is not None:
        env.unwrapped.goal = np.asarray(snapshot["goal"], dtype=np.float64)  # type: ignore[attr-defined]


# ---------------------------------------------------------------------------------------------
# The actor: the simulator side
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ActorConfig:
    """What the actor needs besides its environments."""

    seed: int
    gamma: float
    authors_release_returns: bool
    reset_options: dict[str, Any] | None
    eval_episodes: int


@dataclass
class RoundResult:
    """One round's SMDP transitions and what happened in it."""

    obs: npt.NDArray[np.float32]
    skill: npt.NDArray[np.int64]
    reward: npt.NDArray[np.float64]
    discount: npt.NDArray[np.float64]
    next_obs: npt.NDArray[np.float32]
    primitive_steps: npt.NDArray[np.int64]
    episodes: list[dict[str, float]] = field(default_factory=list)
    """Finished episodes: ``step`` (at its end), ``return``, ``length``, ``success``."""
    positions: npt.NDArray[np.float32] | None = None
    evaluation: dict[str, float] | None = None
    """Deterministic evaluation with the round's weights, made before its decisions, if asked."""
    seconds: float = 0.0
    """Time the actor spent on the round."""


class Actor:
    """Collects skill decisions and runs evaluations; all its state is :meth:`snapshot`-able.

    Reset seeds follow the serial trainer (``seed + 1_000_003 · (episode + 1)``); exploration and
    policy sampling use their own seeded generators.
    """

    def __init__(self, make_env: Callable[[], SkillEnv], make_eval_env: Callable[[], SkillEnv],
                 config: ActorConfig) -> None:
        self.config = config
        self.env = make_env()
        self.eval_env = make_eval_env()
        self.n_actions = len(self.env.skills)
        self.obs_dim = int(np.prod(self.env.observation_space.shape))  # type: ignore[arg-type]
        self.explore_rng = np.random.default_rng(config.seed + 2)
        self.policy_rng = np.random.default_rng(config.seed + 3)
        self.tap = next((w for w in _wrappers(self.env) if isinstance(w, PositionTap)), None)
        self.episodes = 0
        self.step = 0
        self.ep_return = 0.0
        self.ep_length = 0
        self._policy: SkillPolicy | None = None
        self.obs = self._reset()

    def _reset(self) -> FloatArray:
        seed = self.config.seed + 1_000_003 * (self.episodes + 1)
        obs, _ = self.env.reset(seed=seed, options=self.config.reset_options)
        self.ep_return, self.ep_length = 0.0, 0
        return np.asarray(obs, dtype=np.float64)

    def _load(self, weights: bytes | None) -> SkillPolicy | None:
        if weights is None:
            return None
        policy = SkillPolicy.from_weights(weights)
        policy.rng = self.policy_rng  # one sampling stream over the whole run
        return policy

    def info(self) -> dict[str, int]:
        return {"obs_dim": self.obs_dim, "n_actions": self.n_actions}

    def round(self, decisions: int, weights: bytes | None, step_limit: int, *,
              eval_weights: bytes | None = None) -> RoundResult:
        """``decisions`` skill decisions (fewer once ``step_limit`` primitive steps are reached), by the
        policy of ``weights``, or uniformly random when None; first an evaluation of ``eval_weights``
        if given."""
        start = time.perf_counter()
        evaluation = self.evaluate(eval_weights) if eval_weights is not None else None
        policy = self._load(weights)
        cfg = self.config
        rows: dict[str, list[Any]] = {k: [] for k in ("obs", "skill", "reward", "discount", "next_obs", "steps")}
        episodes: list[dict[str, float]] = []
        for _ in range(decisions):
            if self.step >= step_limit:
                break
            skill = int(self.explore_rng.integers(self.n_actions)) if policy is None else policy.act(
                self.obs, deterministic=False)
            next_obs, reward, terminated, truncated, info = self.env.step(skill)
            r, d = smdp_return(info["rewards"], cfg.gamma, terminated, authors_release=cfg.authors_release_returns)
            n = int(info["primitive_steps"])
            for key, value in zip(rows, (self.obs, skill, r, d, next_obs, n)):
                rows[key].append(value)
            self.step += n
            self.ep_return += float(reward)
            self.ep_length += n
            if terminated or truncated:
                self.episodes += 1
                episodes.append({"step": self.step, "return": self.ep_return, "length": self.ep_length,
                                 "success": float(episode_success(terminated, info))})
                self.obs = self._reset()
            else:
                self.obs = np.asarray(next_obs, dtype=np.float64)
        dim = self.obs_dim
        return RoundResult(
            obs=np.asarray(rows["obs"], dtype=np.float32).reshape(-1, dim),
            skill=np.asarray(rows["skill"], dtype=np.int64),
            reward=np.asarray(rows["reward"], dtype=np.float64),
            discount=np.asarray(rows["discount"], dtype=np.float64),
            next_obs=np.asarray(rows["next_obs"], dtype=np.float32).reshape(-1, dim),
            primitive_steps=np.asarray(rows["steps"], dtype=np.int64),
            episodes=episodes,
            positions=self.tap.drain() if self.tap is not None else None,
            evaluation=evaluation,
            seconds=time.perf_counter() - start,
        )

    def evaluate(self, policy: SkillPolicy | bytes | None, episodes: int | None = None) -> dict[str, float]:
        """The deterministic policy over ``episodes`` (default ``eval_episodes``) episodes, on the serial
        trainer's seeds."""
        if isinstance(policy, bytes):
            policy = self._load(policy)
        if policy is None:
            msg = "evaluation needs policy weights"
            raise ConfigError(msg)
        act = policy.act
        return evaluate(self.eval_env, lambda o: act(o, deterministic=True), episodes or self.config.eval_episodes,
                        seed=self.config.seed + EVAL_SEED_OFFSET, reset_options=self.config.reset_options)

    def snapshot(self) -> dict[str, Any]:
        """Everything that continues this actor exactly (plain values, for a checkpoint)."""
        return {"episodes": self.episodes, "step": self.step, "ep_return": self.ep_return,
                "ep_length": self.ep_length, "obs": self.obs.tolist(),
                "explore_rng": dict(self.explore_rng.bit_generator.state),
                "policy_rng": dict(self.policy_rng.bit_generator.state),
                "env": env_snapshot(self.env)}

    def restore(self, snap: dict[str, Any]) -> None:
        """Continue from :meth:`snapshot`. Without a simulator state (an env that is not MuJoCo's), the
        interrupted episode starts again."""
        self.episodes, self.step = int(snap["episodes"]), int(snap["step"])
        self.explore_rng.bit_generator.state = snap["explore_rng"]
        self.policy_rng.bit_generator.state = snap["policy_rng"]
        self.obs = self._reset()
        if snap["env"] is not None:
            restore_env(self.env, snap["env"])
            self.obs = np.asarray(snap["obs"], dtype=np.float64)
            self.ep_return, self.ep_length = float(snap["ep_return"]), int(snap["ep_length"])

    def close(self) -> None:
        self.env.close()
        self.eval_env.close()


# ---------------------------------------------------------------------------------------------
# Where the actor runs: its own process, or inline
# ---------------------------------------------------------------------------------------------
class InlineActor:
    """The actor in this process: a submitted call runs when its result is asked for (after the
    learner's updates), which gives the same run as :class:`ActorProcess` on one core."""

    def __init__(self, *args: Any) -> None:  # noqa: ANN401
        self.actor = Actor(*args)
        self._pending: tuple[str, tuple[Any, ...], dict[str, Any]] | None = None

    def submit(self, method: str, *args: Any, **kwargs: Any) -> None:  # noqa: ANN401
        self._pending = (method, args, kwargs)

    def result(self) -> Any:  # noqa: ANN401
        assert self._pending is not None  # noqa: S101 - submit() first
        method, args, kwargs = self._pending
        self._pending = None
        return getattr(self.actor, method)(*args, **kwargs)

    def call(self, method: str, *args: Any, **kwargs: Any) -> Any:  # noqa: ANN401
        self.submit(method, *args, **kwargs)
        return self.result()

    def close(self) -> None:
        self.actor.close()


_SINGLE_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


@contextmanager
def _single_threaded_children() -> Iterator[None]:
    """A spawned child reads these at its imports: one core is the actor's, the other the learner's."""
    before = {k: os.environ.get(k) for k in _SINGLE_THREAD_VARS}
    os.environ.update(dict.fromkeys(_SINGLE_THREAD_VARS, "1"))
    try:
        yield
    finally:
        for key, value in before.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value


def _actor_main(conn: Any, args: tuple[Any, ...]) -> None:  # noqa: ANN401
    from sas_ros.runtime.process import die_with_parent  # noqa: PLC0415

    die_with_parent()
    try:
        actor = Actor(*args)
    except Exception as err:  # noqa: BLE001 - reported to the learner, which raises it
        conn.send(("error", f"{type(err).__name__}: {err}", traceback.format_exc()))
        return
    conn.send(("ok", actor.info()))
    try:
        while (message := conn.recv()) is not None:
            method, call_args, kwargs = message
            try:
                conn.send(("ok", getattr(actor, method)(*call_args, **kwargs)))
            except Exception as err:  # noqa: BLE001
                conn.send(("error", f"{type(err).__name__}: {err}", traceback.format_exc()))
    except (EOFError, KeyboardInterrupt):
        pass
    finally:
        actor.close()


class ActorProcess:
    """The actor in a spawned process of its own (one core for it, one for the learner)."""

    def __init__(self, *args: Any) -> None:  # noqa: ANN401
        ctx = mp.get_context("spawn")  # no fork of a process that holds torch's thread pools
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(target=_actor_main, args=(child, args), name="sas-actor", daemon=True)
        with _single_threaded_children():
            self._proc.start()
        child.close()
        self.info = self.result()

    def submit(self, method: str, *args: Any, **kwargs: Any) -> None:  # noqa: ANN401
        self._conn.send((method, args, kwargs))

    def result(self) -> Any:  # noqa: ANN401
        try:
            reply = self._conn.recv()
        except (EOFError, ConnectionResetError):
            self._proc.join(5)
            msg = f"the actor process ended (exit code {self._proc.exitcode})"
            raise SasError(msg) from None
        if reply[0] == "error":
            msg = f"actor process: {reply[1]}"
            raise SasError(msg)
        return reply[1]

    def call(self, method: str, *args: Any, **kwargs: Any) -> Any:  # noqa: ANN401
        self.submit(method, *args, **kwargs)
        return self.result()

    def close(self) -> None:
        if self._proc.is_alive():
            try:
                self._conn.send(None)
            except (BrokenPipeError, OSError):
                pass
            self._proc.join(10)
        if self._proc.is_alive():
            self._proc.terminate()
            self._proc.join(5)
        self._conn.close()


# ---------------------------------------------------------------------------------------------
# The learner: this process
# ---------------------------------------------------------------------------------------------
class PipelineTrainer:
    """SAC-discrete over skills with the simulator in an actor process (see the module docstring).

    Args:
        make_env: builds the training :class:`SkillEnv`; picklable when ``actor_process`` (e.g.
            :class:`MazeSkillEnv`).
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
        self.checkpoint_path = self.log_dir / CHECKPOINT_NAME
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
        atomic_write(self.checkpoint_path.with_suffix(".json"),
                     json.dumps({**summary, "updates": self.agent.num_updates, "transitions": self.buffer.added}))

    def close(self) -> None:
        self.logger.close()
        self.actor.close()
