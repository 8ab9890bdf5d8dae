"""Run a scripted expert for N episodes (or transitions) and write the run as a sas_ros/v1 bag (ROS-free).

The bag holds exactly the topics the live ``sim_bridge`` publishes (see the
"Bag layout (sas_ros/v1)" section of docs/interfaces.md), so an expert bag and a
recorded run read back the same way with :func:`sas_ros.data.reader.load_demonstrations`.
Messages are built as rosbags dataclasses and serialized directly; no rclpy.

:func:`collect` writes one bag in one go; :func:`sas_ros.collection.dataset.collect_dataset`
(``make_demos``) collects large sets in shards on several processes, resumably, into one bag.
"""

from __future__ import annotations

import itertools
import logging
import multiprocessing
import struct
import time
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass, field
from dataclasses import replace as dataclasses_replace
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
import numpy.typing as npt

from sas_ros.data.bag import BagWriter, typestore
from sas_ros.collection.experts import free_cells, make_expert
from sas_ros.interfaces import (
    BAG_LAYOUT,
    CLOCK_TOPIC,
    COMMAND_TOPIC,
    JOINT_STATES_TOPIC,
    TASK_GOAL_TOPIC,
    TASK_STATE_HEADER,
    TASK_STATE_TOPIC,
    TOPIC_TYPES,
    Fields,
    TaskState,
)
from sas_ros.errors import BagError, ConfigError
from sas_ros.sim.mazes import (
    Cell,
    MazeTask,
    control_dt,
    flatten_observation,
    make_env,
    maze_defaults,
    register_envs,
    reset_options,
)

FloatArray = npt.NDArray[np.float64]

logger = logging.getLogger(__name__)

MODES = ("fixed", "diverse")

@dataclass(frozen=True)
class CollectConfig:
    """What to collect and how to store it."""

    env_id: str = "PointMaze_Medium-v3"
    """gymnasium-robotics maze id (PointMaze_*-v3 or AntMaze_*-v5)."""
    episodes: int = 50
    """Number of episodes to run (unless ``transitions`` is set)."""
    transitions: int | None = None
    """If set: run whole episodes until at least this many transitions (``episodes`` is then ignored)."""
    mode: str = "diverse"
    """'diverse': random start and goal cell per episode (D4RL diverse); 'fixed': the task's cells."""
    noise: float = 0.0
    """Gaussian action noise σ of the expert."""
    seed: int = 0
    """Seeds the env (first reset), the cell draws and the expert noise."""
    max_episode_steps: int | None = None
    """Truncate episodes after this many steps; None: the env's default (PointMaze_Medium 600, AntMaze 700...)."""
    storage: str = "mcap"
    """rosbag2 storage: 'mcap' or 'sqlite3'."""
    compression: str | None = "zstd"
    """'zstd' (file compression) or None."""
    contact_forces: bool = False
    """AntMaze only: add the 78 contact-force values to the observation (default: D4RL's, without them)."""

    def __post_init__(self) -> None:
        if self.episodes < 1:
            msg = f"episodes must be >= 1, got {self.episodes}"
            raise ConfigError(msg)
        if self.mode not in MODES:
            msg = f"mode {self.mode!r}: use one of {list(MODES)}"
            raise ConfigError(msg)
        if self.transitions is not None and self.transitions < 1:
            msg = f"transitions must be >= 1, got {self.transitions}"
            raise ConfigError(msg)
        if self.seed < 0:
            msg = f"seed must be >= 0, got {self.seed}"
            raise ConfigError(msg)
        if self.noise < 0:
            msg = f"noise must be >= 0, got {self.noise}"
            raise ConfigError(msg)
        if self.max_episode_steps is not None and self.max_episode_steps < 1:
            msg = f"max_episode_steps must be >= 1, got {self.max_episode_steps}"
            raise ConfigError(msg)


@dataclass(kw_only=True)
class Rates:
    """A collection's counts, and what its summary derives from them."""

    episodes: int = 0
    transitions: int = 0
    successes: int = 0
    seconds: float = 0.0

    @property
    def success_rate(self) -> float:
        return self.successes / self.episodes if self.episodes else 0.0

    @property
    def transitions_per_s(self) -> float:
        return self.transitions / self.seconds if self.seconds > 0 else 0.0


@dataclass(kw_only=True)
class CollectSummary(Rates):
    """What a collection run produced."""

    path: Path
    episode_info: list[dict[str, Any]] = field(default_factory=list)


def default_task(env_id: str, max_episode_steps: int | None = None, *, contact_forces: bool = False) -> MazeTask:
    """The task of ``env_id`` with the env's own step limit unless given (cells drawn per episode)."""
    steps = max_episode_steps
    if steps is None:
        register_envs()
        steps = gymnasium.spec(env_id).max_episode_steps or 1000
    return MazeTask(
        env_id=env_id,
        start_cell=None,
        goal_cell=None,
        max_episode_steps=int(steps),
        include_cfrc_ext_in_observation=contact_forces,
    )


class CdrTemplate:
    """Fast CDR serialization of messages whose shape never changes (fixed labels, names, array sizes).

    The message is serialized once with rosbags; the byte offsets of its float64
    arrays (and of ``header.stamp`` / ``clock``, right after the 4-byte CDR
    header) are located, and :meth:`fill` patches new values into a copy of
    those bytes. Valid only while every string and array length stays the same,
    which :meth:`fill` checks for the arrays.
    """

    _STAMP = struct.Struct("<iI")

    def __init__(self, message: Any, msgtype: str, arrays: tuple[str, ...], *, stamped: bool) -> None:  # noqa: ANN401
        store = typestore()
        self.msgtype = msgtype
        self.stamped = stamped
        message = dataclasses_replace(
            message, **{name: np.zeros(len(getattr(message, name)), dtype=np.float64) for name in arrays},
        )
        self.template = bytes(store.serialize_cdr(message, msgtype))
        self.slots: list[tuple[int, int]] = []  # (byte offset, number of float64s) per array
        for index, name in enumerate(arrays):
            size = len(getattr(message, name))
            sentinel = np.full(size, -7.25e-300 * (index + 2), dtype=np.float64)  # a value no real message holds
            probe = dataclasses_replace(message, **{name: sentinel})
            offset = bytes(store.serialize_cdr(probe, msgtype)).find(sentinel.tobytes())
            if size == 0 or offset < 0:
                offset = len(self.template)  # an empty array: nothing to patch
            self.slots.append((offset, size))

    def fill(self, t_ns: int | None, *arrays: FloatArray) -> bytes:
        buffer = bytearray(self.template)
        if self.stamped and t_ns is not None:
            self._STAMP.pack_into(buffer, 4, t_ns // 1_000_000_000, t_ns % 1_000_000_000)
        for (offset, size), values in zip(self.slots, arrays, strict=True):
            data = np.ascontiguousarray(values, dtype=np.float64)
            if data.size != size:
                msg = f"{self.msgtype} template holds {size} values, got {data.size}"
                raise ValueError(msg)
            buffer[offset : offset + 8 * size] = data.tobytes()
        return bytes(buffer)


class _Messages:
    """Builds the rosbags message objects of the layout (one place for every conversion)."""

    def __init__(self, joint_names: list[str]) -> None:
        store = typestore()
        self.types = store.types
        self.joint_names = joint_names
        self._dims: dict[tuple[tuple[str, int], ...], Any] = {}

    def multiarray(self, data: FloatArray, fields: Fields) -> Any:  # noqa: ANN401
        key = tuple(fields)
        layout = self._dims.get(key)
        if layout is None:
            dim = self.types["std_msgs/msg/MultiArrayDimension"]
            layout = self.types["std_msgs/msg/MultiArrayLayout"](
                dim=[dim(label=label, size=size, stride=size) for label, size in fields],
                data_offset=0,
            )
            self._dims[key] = layout
        return self.types["std_msgs/msg/Float64MultiArray"](layout=layout, data=np.asarray(data, dtype=np.float64))

    def stamp(self, t_ns: int) -> Any:  # noqa: ANN401
        return self.types["builtin_interfaces/msg/Time"](sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)

    def header(self, t_ns: int, frame_id: str = "") -> Any:  # noqa: ANN401
        return self.types["std_msgs/msg/Header"](stamp=self.stamp(t_ns), frame_id=frame_id)

    def joint_state(self, t_ns: int, position: FloatArray, velocity: FloatArray, effort: FloatArray) -> Any:  # noqa: ANN401
        return self.types["sensor_msgs/msg/JointState"](
            header=self.header(t_ns),
            name=self.joint_names,
            position=np.asarray(position, dtype=np.float64),
            velocity=np.asarray(velocity, dtype=np.float64),
            effort=np.asarray(effort, dtype=np.float64),
        )

    def goal(self, t_ns: int, xy: FloatArray) -> Any:  # noqa: ANN401
        point = self.types["geometry_msgs/msg/Point"](x=float(xy[0]), y=float(xy[1]), z=0.0)
        return self.types["geometry_msgs/msg/PointStamped"](header=self.header(t_ns, "world"), point=point)

    def clock(self, t_ns: int) -> Any:  # noqa: ANN401
        return self.types["rosgraph_msgs/msg/Clock"](clock=self.stamp(t_ns))


def joint_layout(env: Any) -> tuple[list[str], Callable[[], tuple[FloatArray, FloatArray]]]:  # noqa: ANN401
    """Joint names of ``/joint_states`` and a function reading (position, velocity) from the sim."""
    unwrapped = env.unwrapped
    if hasattr(unwrapped, "ant_env"):
        model, data = unwrapped.ant_env.model, unwrapped.ant_env.data
        names = [model.joint(j).name for j in range(model.njnt) if model.jnt_type[j] == 3]  # noqa: PLR2004 - mjJNT_HINGE
        return names, lambda: (data.qpos[7:15].copy(), data.qvel[6:14].copy())
    data = unwrapped.point_env.data
    return ["ball_x", "ball_y"], lambda: (data.qpos[:2].copy(), data.qvel[:2].copy())


@dataclass(frozen=True)
class EpisodeRecord:
    """One expert episode of T steps, as simulated (index 0 = right after the reset)."""

    episode: int
    start_cell: Cell
    goal_cell: Cell
    goal: FloatArray
    """(2,) goal position."""
    observations: FloatArray
    """(T+1, obs_dim) flat task observations."""
    actions: FloatArray
    """(T, action_dim) applied actions."""
    rewards: FloatArray
    """(T,) reward of each step."""
    success: npt.NDArray[np.bool_]
    """(T,) the env's success flag after each step."""
    terminated: bool
    truncated: bool
    joint_position: FloatArray
    """(T+1, J) ``/joint_states`` positions."""
    joint_velocity: FloatArray
    """(T+1, J) ``/joint_states`` velocities."""

    @property
    def steps(self) -> int:
        return len(self.actions)


@dataclass(frozen=True)
class RunInfo:
    """What the bag writer needs to know about the simulation."""

    task: MazeTask
    dt_ns: int
    joint_names: list[str]
    expert: dict[str, Any]
    obs_dim: int
    action_dim: int


def shard_seeds(seed: int, shard: int) -> tuple[np.random.Generator, np.random.Generator, int]:
    """(cell draws, expert noise, seed of the first env reset) of a shard of a collection.

    Shard 0 draws exactly what a single-bag :func:`collect` draws (numpy ignores trailing zero words).
    """
    reset_seed = seed if shard == 0 else int(np.random.SeedSequence([seed, 2, shard]).generate_state(1)[0])
    return np.random.default_rng([seed, 0, shard]), np.random.default_rng([seed, 1, shard]), reset_seed


class ExpertRunner:
    """Runs the scripted expert of ``config`` episode after episode (deterministic for a seed and shard)."""

    def __init__(self, config: CollectConfig, shard: int = 0) -> None:
        self.config = config
        task = default_task(config.env_id, config.max_episode_steps, contact_forces=config.contact_forces)
        self.env = make_env(task)
        self._rng, noise_rng, self._reset_seed = shard_seeds(config.seed, shard)
        self.expert = make_expert(self.env, noise=config.noise, rng=noise_rng)
        self._cells = free_cells(self.env.unwrapped.maze.maze_map)  # type: ignore[attr-defined]
        names, self._read_joints = joint_layout(self.env)
        spaces = self.env.observation_space.spaces  # type: ignore[attr-defined]
        self.info = RunInfo(
            task=task,
            dt_ns=round(control_dt(self.env) * 1e9),
            joint_names=names,
            expert=self.expert.params(),
            obs_dim=int(sum(int(np.prod(space.shape)) for space in spaces.values())),
            action_dim=int(self.env.action_space.shape[0]),  # type: ignore[index]
        )

    def close(self) -> None:
        self.env.close()

    def episodes(self, episodes: int | None = None, transitions: int | None = None) -> Iterator[EpisodeRecord]:
        """``episodes`` episodes, or whole episodes until ``transitions`` steps (default: the config's)."""
        config, task, env = self.config, self.info.task, self.env
        if episodes is None and transitions is None:
            episodes, transitions = config.episodes, config.transitions
        steps = 0
        for episode in itertools.count():
            if steps >= transitions if transitions is not None else episode >= (episodes or 0):
                return
            if config.mode == "diverse":
                i, j = self._rng.choice(len(self._cells), size=2, replace=False)
                start_cell, goal_cell = self._cells[int(i)], self._cells[int(j)]
            else:
                start_cell, goal_cell = _fixed_cells(config.env_id)
            obs, _ = env.reset(
                seed=self._reset_seed if episode == 0 else None,
                options=reset_options(task, start_cell, goal_cell),
            )
            self.expert.reset(obs)
            observations, actions, rewards, successes = [flatten_observation(obs)], [], [], []
            position, velocity = self._read_joints()
            positions, velocities = [position], [velocity]
            goal = np.asarray(obs["desired_goal"], dtype=np.float64).copy()
            while True:
                action = self.expert.act(obs)
                obs, reward, terminated, truncated, info = env.step(action)
                actions.append(action)
                rewards.append(float(reward))
                successes.append(bool(info.get("success", False)))
                observations.append(flatten_observation(obs))
                position, velocity = self._read_joints()
                positions.append(position)
                velocities.append(velocity)
                if terminated or truncated:
                    break
            steps += len(actions)
            yield EpisodeRecord(
                episode=episode,
                start_cell=start_cell,
                goal_cell=goal_cell,
                goal=goal,
                observations=np.asarray(observations),
                actions=np.asarray(actions, dtype=np.float64),
                rewards=np.asarray(rewards),
                success=np.asarray(successes, dtype=bool),
                terminated=bool(terminated),
                truncated=bool(truncated),
                joint_position=np.asarray(positions),
                joint_velocity=np.asarray(velocities),
            )


class EpisodeBagWriter:
    """Writes :class:`EpisodeRecord` s into an open :class:`BagWriter` in the sas_ros/v1 layout."""

    def __init__(self, bag: BagWriter, info: RunInfo, *, first_step: int = 0, first_episode: int = 0) -> None:
        self.bag = bag
        self.info = info
        self.total_steps = first_step
        """Sim time of the next episode's reset, in steps (a shard starts after its predecessors' times)."""
        self.first_episode = first_episode
        """Added to each record's episode number in ``/task/state``."""
        for topic, msgtype in TOPIC_TYPES.items():
            bag.add_topic(topic, msgtype)
        build = _Messages(info.joint_names)
        self._build = build
        zeros_state, state_fields = TaskState(0, 0, 0.0, False, False, False, np.zeros(info.obs_dim)).pack()
        self._state_fields = state_fields
        joints = len(info.joint_names)
        self._state = CdrTemplate(build.multiarray(zeros_state, state_fields), TOPIC_TYPES[TASK_STATE_TOPIC],
                                  ("data",), stamped=False)
        self._command = CdrTemplate(build.multiarray(np.zeros(info.action_dim), [("action", info.action_dim)]),
                                    TOPIC_TYPES[COMMAND_TOPIC], ("data",), stamped=False)
        zeros = np.zeros(joints)
        self._joints = CdrTemplate(build.joint_state(0, zeros, zeros, np.zeros(info.action_dim)),
                                   TOPIC_TYPES[JOINT_STATES_TOPIC], ("position", "velocity", "effort"), stamped=True)
        self._clock = CdrTemplate(build.clock(0), TOPIC_TYPES[CLOCK_TOPIC], (), stamped=True)

    def write(self, record: EpisodeRecord) -> None:
        """Goal and reset state, then per step: command, the state after it (with joints and clock)."""
        bag, dt_ns = self.bag, self.info.dt_ns
        t_ns = self.total_steps * dt_ns
        bag.write(TASK_GOAL_TOPIC, t_ns, self._build.goal(t_ns, record.goal))
        header = np.zeros((record.steps + 1, len(TASK_STATE_HEADER)))
        header[:, 0] = self.first_episode + record.episode
        header[:, 1] = np.arange(record.steps + 1)
        header[1:, 2] = record.rewards
        header[-1, 3] = record.terminated
        header[-1, 4] = record.truncated
        header[1:, 5] = record.success
        states = np.concatenate((header, record.observations), axis=1)
        efforts = np.concatenate((np.zeros((1, self.info.action_dim)), record.actions))
        for step in range(record.steps + 1):
            t_ns = (self.total_steps + step) * dt_ns
            bag.write_raw(TASK_STATE_TOPIC, t_ns, self._state.fill(None, states[step]))
            bag.write_raw(
                JOINT_STATES_TOPIC, t_ns,
                self._joints.fill(t_ns, record.joint_position[step], record.joint_velocity[step], efforts[step]),
            )
            bag.write_raw(CLOCK_TOPIC, t_ns, self._clock.fill(t_ns))
            if step < record.steps:
                bag.write_raw(COMMAND_TOPIC, t_ns, self._command.fill(None, record.actions[step]))
        self.total_steps += record.steps


def _worker(config: CollectConfig, queue: Any) -> None:  # noqa: ANN401
    """Pipeline child: simulate and hand episodes to the writing parent."""
    try:
        runner = ExpertRunner(config)
        queue.put(runner.info)
        for record in runner.episodes():
            queue.put(record)
        runner.close()
        queue.put(None)
    except BaseException as err:  # noqa: BLE001 - every failure goes back to the parent
        queue.put(err)


def process_context() -> multiprocessing.context.ForkContext | multiprocessing.context.SpawnContext:
    """fork where there is one (a child starts without re-importing), spawn elsewhere."""
    if "fork" in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("fork")
    return multiprocessing.get_context("spawn")


def _pipelined(config: CollectConfig) -> tuple[RunInfo, Iterator[EpisodeRecord], Callable[[], None]]:
    context = process_context()
    queue = context.Queue(maxsize=32)
    process = context.Process(target=_worker, args=(config, queue), daemon=True)
    process.start()

    def receive() -> Any:  # noqa: ANN401
        item = queue.get()
        if isinstance(item, BaseException):
            raise item
        return item

    info = receive()

    def records() -> Iterator[EpisodeRecord]:
        while (item := receive()) is not None:
            yield item

    def stop() -> None:
        process.join(timeout=5)
        if process.is_alive():
            process.terminate()

    return info, records(), stop


def episode_info(record: EpisodeRecord) -> dict[str, Any]:
    """The bag metadata's entry for one episode."""
    return {
        "success": bool(record.success[-1]),
        "steps": record.steps,
        "start_cell": list(record.start_cell),
        "goal_cell": list(record.goal_cell),
    }


def bag_metadata(config: CollectConfig, info: RunInfo, episodes: list[dict[str, Any]]) -> dict[str, Any]:
    """The sas_ros metadata of an expert bag."""
    return {
        "layout": BAG_LAYOUT,
        "env_id": config.env_id,
        "task": asdict(info.task),
        "seed": config.seed,
        "mode": config.mode,
        "expert": info.expert,
        "dt": info.dt_ns / 1e9,
        "obs_dim": info.obs_dim,
        "action_dim": info.action_dim,
        "episodes": episodes,
    }


def collect(
    config: CollectConfig,
    out: Path | str,
    *,
    progress: Callable[[CollectSummary], None] | None = None,
    pipeline: bool = False,
) -> CollectSummary:
    """Run the scripted expert of ``config.env_id`` and write a sas_ros/v1 bag at ``out``.

    Args:
        config: what to collect.
        out: the rosbag2 directory to create (must not exist).
        progress: called after each episode with the running summary.
        pipeline: simulate in a child process while this one writes the bag (same bag content).
            Off by default: on shared 2-core machines it is no faster than in-process; it can pay
            off where two cores are really free.

    Returns:
        The summary (episodes, transitions, success rate, throughput).

    Raises:
        BagError: ``out`` exists or cannot be written.
        ConfigError: an invalid configuration.
    """
    summary = CollectSummary(path=Path(out))
    started = time.perf_counter()
    runner: ExpertRunner | None = None
    if pipeline:
        if Path(out).exists():  # fail before starting the child
            msg = f"cannot create bag {out}: it exists"
            raise BagError(msg)
        info, records, stop = _pipelined(config)
    else:
        runner = ExpertRunner(config)
        info, records, stop = runner.info, runner.episodes(), runner.close
    try:
        with BagWriter(out, storage=config.storage, compression=config.compression) as bag:
            writer = EpisodeBagWriter(bag, info)
            for record in records:
                writer.write(record)
                episode = episode_info(record)
                summary.episodes += 1
                summary.transitions += record.steps
                summary.successes += int(episode["success"])
                summary.episode_info.append(episode)
                summary.seconds = time.perf_counter() - started
                if progress is not None:
                    progress(summary)
            bag.set_metadata(bag_metadata(config, info, summary.episode_info))
    finally:
        stop()
    summary.seconds = time.perf_counter() - started
    return summary


def _fixed_cells(env_id: str) -> tuple[Cell, Cell]:
    """The sparse task's start and goal cells (config/maze_tasks.yaml: bottom-left to top-right; UMaze: around the U)."""
    try:
        start, goal, _ = maze_defaults(env_id)
    except ConfigError as err:
        msg = f"no fixed start/goal cells for {env_id}; use mode 'diverse' ({err})"
        raise ConfigError(msg) from None
    return start, goal

