"""Continuous SAC from Stable-Baselines3 (the trusted reference) on the same maze task and budgets.

The networks match SAC-discrete's (``SacConfig.hidden`` for the actor and each critic), and the
learning-rate, γ, τ, batch, buffer and learning-starts values come from the same ``SacConfig``.
SB3 makes one gradient update per primitive env step (``train_freq=1, gradient_steps=1``).
Evaluation uses the same deterministic success-rate protocol as the discrete trainer. SB3's own
``.zip`` checkpoints use pickle for some entries: load them only from trusted files.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from sas_ros.config import TrainConfig
from sas_ros.files import atomic_write
from sas_ros.rl.actor import EVAL_SEED_OFFSET, evaluate
from sas_ros.rl.run_files import SB3_CHECKPOINT, SB3_REPLAY, SB3_WALL, checkpoint_wall_s
from sas_ros.rl.sac_discrete import SacConfig
from sas_ros.rl.trainer import RunLogger
from sas_ros.sim.mazes import MazeTask, flatten_observation, make_env, reset_options


class FlatObservation(gym.ObservationWrapper[np.ndarray, Any, Any]):
    """The maze goal dict as the flat ``observation ⊕ achieved_goal ⊕ desired_goal`` vector."""

    def __init__(self, env: gym.Env[Any, Any]) -> None:
        super().__init__(env)
        sizes = [int(np.prod(s.shape)) for s in env.observation_space.spaces.values()]  # type: ignore[attr-defined]
        dim = sum(sizes)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (dim,), dtype=np.float64)

    def observation(self, observation: Any) -> np.ndarray:  # noqa: ANN401
        return flatten_observation(observation)


class FixedResetOptions(gym.Wrapper[Any, Any, Any, Any]):
    """Apply the task's start/goal reset options on every reset (SB3 resets without options)."""

    def __init__(self, env: gym.Env[Any, Any], options: dict[str, Any]) -> None:
        super().__init__(env)
        self.options = options

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        return self.env.reset(seed=seed, options=options if options is not None else self.options)


def make_flat_env(task: MazeTask) -> gym.Env[Any, Any]:
    """The task's env with flat observations and its start/goal cells applied on every reset."""
    return FixedResetOptions(FlatObservation(make_env(task)), reset_options(task))


def make_sb3_sac(env: gym.Env[Any, Any], sac: SacConfig, seed: int, tensorboard_log: str | None = None) -> Any:  # noqa: ANN401
    """An SB3 ``SAC`` with the network size and hyperparameters of ``sac``."""
    from stable_baselines3 import SAC  # noqa: PLC0415 - lazy: SB3 is only needed for this baseline

    return SAC(
        "MlpPolicy", env, learning_rate=sac.lr, buffer_size=sac.buffer_size, learning_starts=sac.learning_starts,
        batch_size=sac.batch_size, tau=sac.tau, gamma=sac.gamma, train_freq=1, gradient_steps=1,
        policy_kwargs={"net_arch": list(sac.hidden)}, seed=seed, device=sac.device, verbose=0,
        tensorboard_log=tensorboard_log,
    )


def evaluate_sb3(model: Any, env: gym.Env[Any, Any], episodes: int, seed: int) -> dict[str, float]:  # noqa: ANN401
    """Deterministic success rate, mean return and mean length over ``episodes`` episodes."""
    return evaluate(env, lambda obs: model.predict(obs, deterministic=True)[0], episodes, seed)


def train_sb3_sac(task: MazeTask, sac: SacConfig, config: TrainConfig, *, resume: bool = False) -> list[dict[str, float]]:
    """Train SB3 SAC for ``config.total_steps`` primitive steps, evaluating every ``eval_every``.

    Checkpoints (model and replay) follow each evaluation and at most ``checkpoint_minutes`` apart, in
    chunks of ``learn`` sized from the measured rate. A resumed run continues from its last checkpoint,
    though not bit for bit (SB3 keeps no RNG or environment state in its files), and the interrupted
    episode starts again."""
    from stable_baselines3 import SAC  # noqa: PLC0415

    log_dir = Path(config.log_dir)
    ckpt = log_dir / SB3_CHECKPOINT
    env, eval_env = make_flat_env(task), make_flat_env(task)
    resumed = resume and ckpt.exists()
    if resumed:
        model = SAC.load(ckpt, env=env, device=sac.device)
        buffer_path = log_dir / SB3_REPLAY
        if buffer_path.exists():
            model.load_replay_buffer(buffer_path)
    else:
        model = make_sb3_sac(env, sac, config.seed)
    logger = RunLogger(log_dir, tensorboard=config.tensorboard, resume_step=model.num_timesteps if resumed else None)
    rows: list[dict[str, float]] = []
    start = last_checkpoint = time.perf_counter()
    wall_file = log_dir / SB3_WALL
    wall_before = checkpoint_wall_s(log_dir) if resumed else 0.0

    def wall() -> float:
        return wall_before + time.perf_counter() - start

    next_eval = (model.num_timesteps // config.eval_every + 1) * config.eval_every
    step_rate = 50.0  # steps/s until measured; sizes the first chunk between time-based checkpoints
    try:
        while model.num_timesteps < config.total_steps and not config.out_of_time(wall()):
            chunk = min(next_eval, config.total_steps) - model.num_timesteps
            if config.checkpoint_minutes is not None:
                chunk = min(chunk, max(1, int(step_rate * config.checkpoint_minutes * 60.0 / 4)))
            chunk_start, steps_before = time.perf_counter(), model.num_timesteps
            model.learn(total_timesteps=chunk, reset_num_timesteps=False, progress_bar=config.progress_bar)
            step_rate = (model.num_timesteps - steps_before) / max(time.perf_counter() - chunk_start, 1e-6)
            final = model.num_timesteps >= config.total_steps or config.out_of_time(wall())
            if model.num_timesteps >= next_eval or final:
                episodes = config.final_eval_episodes if final else None
                result = evaluate_sb3(model, eval_env, episodes or config.eval_episodes, seed=config.seed + EVAL_SEED_OFFSET)
                row = {"step": model.num_timesteps, "episodes": model._episode_num,  # noqa: SLF001
                       "updates": model._n_updates, **result, "wall_s": wall()}  # noqa: SLF001
                logger.evaluation(row)
                rows.append(row)
                while next_eval <= model.num_timesteps:
                    next_eval += config.eval_every
            overdue = config.checkpoint_overdue(time.perf_counter() - last_checkpoint)
            stop = not final and config.stop_requested()  # checked between chunks of learn
            if (final or overdue or stop
                    or (config.checkpoint_every is not None and rows and rows[-1]["step"] == model.num_timesteps)):
                model.save(ckpt)
                model.save_replay_buffer(log_dir / SB3_REPLAY)
                atomic_write(wall_file, json.dumps({"wall_s": wall(), "step": model.num_timesteps}))
                last_checkpoint = time.perf_counter()
                if stop:
                    raise config.stopped(model.num_timesteps)
    finally:
        logger.close()
        env.close()
        eval_env.close()
    return rows
