"""The simulator side of training, without torch: evaluation, and the pipelined loop's actor.

:class:`Actor` collects skill decisions and runs evaluations for :class:`~sas_ros.rl.pipeline.PipelineTrainer`,
in a spawned process of its own (:class:`ActorProcess`) or inline (:class:`InlineActor`, the same run). Nothing
here imports torch, so the actor process starts without it; the policy it acts with is numpy
(:class:`~sas_ros.rl.policy.SkillPolicy`).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import time
import traceback
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt

from sas_ros.errors import ConfigError, SasError
from sas_ros.rl.policy import SkillPolicy
from sas_ros.rl.skill_env import SkillEnv, skill_actions
from sas_ros.rl.smdp import smdp_return
from sas_ros.sim.mazes import MazeTask, flatten_observation, make_env

FloatArray = npt.NDArray[np.float64]
EVAL_SEED_OFFSET = 7_919  # evaluation episodes reset from seed + this, in every trainer


def episode_success(terminated: bool, info: dict[str, Any]) -> bool:  # noqa: FBT001
    """Goal reached: the env's ``success`` flag if it reports one, else termination."""
    return bool(info.get("success", terminated))


def evaluate(env: gym.Env[Any, Any], act: Callable[[np.ndarray], Any], episodes: int, seed: int,
             reset_options: dict[str, Any] | None = None) -> dict[str, float]:
    """Run ``episodes`` deterministic episodes; success rate, mean return, mean primitive length.

    ``env`` is a :class:`SkillEnv` (each step reports its ``primitive_steps``) or a plain env (1 each).
    """
    successes, returns, lengths = [], [], []
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i, options=reset_options)
        total, steps, done, ok = 0.0, 0, False, False
        while not done:
            obs, reward, terminated, truncated, info = env.step(act(obs))
            total += float(reward)
            steps += int(info.get("primitive_steps", 1))
            done = terminated or truncated
            ok = episode_success(terminated, info) if done else ok
        successes.append(ok)
        returns.append(total)
        lengths.append(steps)
    return {"success_rate": float(np.mean(successes)), "mean_return": float(np.mean(returns)),
            "mean_length": float(np.mean(lengths))}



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
