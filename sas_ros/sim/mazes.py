"""Sparse-reward maze tasks from gymnasium-robotics, with a flat observation vector.

The task observation is ``observation ⊕ achieved_goal ⊕ desired_goal`` of the
gymnasium-robotics goal dict. PointMaze: 4 + 2 + 2 = 8 values. AntMaze, by default
(no contact forces): 27 + 2 + 2 = 31, i.e. qpos[2:15] and qvel[0:14], then the torso's
x, y (qpos[0:2]) and the goal: D4RL's 29 antmaze values (reordered) plus the goal;
``include_cfrc_ext_in_observation=True`` adds the 78 contact forces (105 + 2 + 2 = 109).
Start and goal cells are fixed per task, as in the paper's sparse tasks (bottom-left
to top-right), unless a reset overrides them; each maze's defaults are in
config/maze_tasks.yaml.

``AntMaze_{UMaze,Medium,Large}_D4RL-v5`` are the same mazes with D4RL's ant
(d4rl/locomotion/assets/ant.xml) in place of gymnasium's: torques of at most 30 N·m
(gear 30, gymnasium's 150), a physics step of 0.02 s (gymnasium's 0.01) and so env
steps of 0.1 s (gymnasium's 0.05; frame skip 5 in both), and D4RL's contact softness.
D4RL's AntMaze time limits (700, 1000 steps) are then D4RL's 70 and 100 s.
"""

from __future__ import annotations

import functools
import hashlib
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt
import yaml

from sas_ros.config import reject_unknown_keys
from sas_ros.errors import ConfigError
from sas_ros.files import atomic_write, config_file
from sas_ros.interfaces import TaskState

FloatArray = npt.NDArray[np.float64]
Cell = tuple[int, int]

_registered = False

MAZE_DEFAULT: Cell = (-1, -1)
"""A start or goal cell that stands for the maze's own (config/maze_tasks.yaml); None lets the env draw."""

MAZE_TASKS_FILE = "maze_tasks.yaml"


def maze_tasks_path() -> Path:
    """config/maze_tasks.yaml of the source tree, or of the installed package (share/sas_ros/config)."""
    try:
        return config_file(MAZE_TASKS_FILE)
    except FileNotFoundError as err:
        raise ConfigError(str(err)) from None


@functools.cache
def maze_tasks() -> dict[str, tuple[Cell, Cell, int]]:
    """Every maze of config/maze_tasks.yaml: env id -> (start cell, goal cell, max episode steps)."""
    path = maze_tasks_path()
    document = yaml.safe_load(path.read_text(encoding="utf-8"))
    if not isinstance(document, dict):
        msg = f"{path}: expected a mapping of env ids"
        raise ConfigError(msg)
    tasks = {}
    for env_id, entry in document.items():
        if not isinstance(entry, dict) or set(entry) != {"start_cell", "goal_cell", "max_episode_steps"}:
            msg = f"{path}: {env_id} must have exactly start_cell, goal_cell and max_episode_steps"
            raise ConfigError(msg)
        start, goal = (_as_cell(f"{path}: {env_id} {key}", entry[key]) for key in ("start_cell", "goal_cell"))
        steps = entry["max_episode_steps"]
        if start is None or goal is None or isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
            msg = f"{path}: {env_id} needs [row, col] cells and max_episode_steps >= 1"
            raise ConfigError(msg)
        tasks[str(env_id)] = (start, goal, steps)
    return tasks


def maze_defaults(env_id: str) -> tuple[Cell, Cell, int]:
    """(start cell, goal cell, max episode steps) of ``env_id``'s sparse task, from config/maze_tasks.yaml.

    Raises:
        ConfigError: naming gymnasium's nearest maze where ``env_id`` is none, or the mazes the file
            has where ``env_id`` exists but has no entry there.
    """
    tasks = maze_tasks()
    if env_id in tasks:
        return tasks[env_id]
    register_envs()
    try:
        gym.spec(env_id)
    except gym.error.Error as err:
        msg = f"env_id {env_id!r}: {err}"
        raise ConfigError(msg) from None
    msg = (f"env_id {env_id!r} has no default start/goal cells and step limit in {maze_tasks_path()} "
           f"(it has {', '.join(tasks)}): give the cells and max_episode_steps")
    raise ConfigError(msg)


D4RL_ANT = {"timestep": "0.02", "gear": "30", "solref": ".02 1", "solimp": ".8 .8 .01"}
"""What D4RL's ant.xml sets differently from gymnasium's Ant-v5 model (same bodies, joints and masses):
the physics step, the motors' torque per unit action (D4RL's ctrlrange ±30 behind its [-1, 1]
action normalisation) and the contact softness of every geom."""
D4RL_ANT_MAZES = {"UMaze": ("U_MAZE", 700), "Medium": ("MEDIUM_MAZE", 1000), "Large": ("LARGE_MAZE", 1000)}
"""AntMaze_<maze>_D4RL-v5: gymnasium-robotics's maze map and D4RL's step limit (the same as gymnasium's)."""


def d4rl_ant_xml() -> Path:
    """gymnasium's Ant-v5 model with :data:`D4RL_ANT`'s values, written once per content under the temp folder."""
    from gymnasium.envs.mujoco import ant_v5  # noqa: PLC0415

    source = Path(ant_v5.__file__).parent / "assets" / "ant.xml"
    root = ET.fromstring(source.read_text(encoding="utf-8"))
    option, geom = root.find("option"), root.find("default/geom")
    if option is None or geom is None or not root.findall("actuator/motor"):
        msg = f"{source}: not the Ant model sas_ros patches (no option, default geom or motors)"
        raise ConfigError(msg)
    option.set("timestep", D4RL_ANT["timestep"])
    geom.set("solref", D4RL_ANT["solref"])
    geom.set("solimp", D4RL_ANT["solimp"])
    for motor in root.findall("actuator/motor"):
        motor.set("gear", D4RL_ANT["gear"])
    text = ET.tostring(root, encoding="unicode")
    path = Path(tempfile.gettempdir()) / f"sas_ros_ant_d4rl_{hashlib.sha256(text.encode()).hexdigest()[:12]}.xml"
    if not path.is_file():
        atomic_write(path, text)
    return path


def _d4rl_ant_maze(**kwargs: Any) -> gym.Env[Any, Any]:  # noqa: ANN401
    from gymnasium_robotics.envs.maze.ant_maze_v5 import AntMazeEnv  # noqa: PLC0415

    return AntMazeEnv(xml_file=str(d4rl_ant_xml()), **kwargs)


def register_envs() -> None:
    """Register the gymnasium-robotics environments and the D4RL-ant mazes (once per process)."""
    global _registered  # noqa: PLW0603 - gymnasium's registry is process-global anyway
    if not _registered:
        try:  # an Adroit-hand notice printed on every import; sas_ros uses no Adroit env
            import farama_notifications  # noqa: PLC0415

            farama_notifications.notifications.pop("gymnasium_robotics", None)
        except ImportError:
            pass
        import gymnasium_robotics  # noqa: PLC0415

        gym.register_envs(gymnasium_robotics)
        from gymnasium_robotics.envs.maze import maps  # noqa: PLC0415

        for maze, (layout, steps) in D4RL_ANT_MAZES.items():
            gym.register(f"AntMaze_{maze}_D4RL-v5", entry_point=_d4rl_ant_maze, max_episode_steps=steps,
                         kwargs={"maze_map": getattr(maps, layout), "reward_type": "sparse"})
        _registered = True


@dataclass(frozen=True)
class MazeTask:
    """A sparse maze task: which environment, where it starts, where the goal is."""

    env_id: str = "PointMaze_Medium-v3"
    """gymnasium-robotics id: PointMaze_{UMaze,Medium,Large}-v3 or AntMaze_{UMaze,Medium,Large}-v5."""
    start_cell: Cell | None = MAZE_DEFAULT
    """(row, col) of the start cell; None lets the env draw one. Default: the maze's (config/maze_tasks.yaml)."""
    goal_cell: Cell | None = MAZE_DEFAULT
    """(row, col) of the goal cell; None lets the env draw one. Default: the maze's (config/maze_tasks.yaml)."""
    max_episode_steps: int | None = None
    """Primitive steps before truncation. Default (None): the maze's (config/maze_tasks.yaml)."""
    include_cfrc_ext_in_observation: bool = False
    """AntMaze only: add the 78 contact forces to the observation (109 values, not D4RL's 29 + the goal's 2)."""

    def __post_init__(self) -> None:
        if not (self.env_id.startswith("PointMaze_") or self.env_id.startswith("AntMaze_")):
            msg = f"env_id {self.env_id!r}: only PointMaze_* and AntMaze_* tasks are supported"
            raise ConfigError(msg)
        if self.start_cell == MAZE_DEFAULT or self.goal_cell == MAZE_DEFAULT or self.max_episode_steps is None:
            start, goal, steps = maze_defaults(self.env_id)
            # frozen: the maze's values are written once, here, so the fields always hold real ones
            if self.start_cell == MAZE_DEFAULT:
                object.__setattr__(self, "start_cell", start)
            if self.goal_cell == MAZE_DEFAULT:
                object.__setattr__(self, "goal_cell", goal)
            if self.max_episode_steps is None:
                object.__setattr__(self, "max_episode_steps", steps)
        if self.max_episode_steps is None or self.max_episode_steps < 1:
            msg = f"max_episode_steps must be >= 1, got {self.max_episode_steps}"
            raise ConfigError(msg)

    @property
    def is_ant(self) -> bool:
        return self.env_id.startswith("AntMaze_")

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> MazeTask:
        """Build from a parameter mapping; cells may be lists, an empty list means None, [-1, -1] the maze's."""
        reject_unknown_keys(values, cls, "task")
        kwargs = dict(values)
        for key in ("start_cell", "goal_cell"):
            if key in kwargs:
                kwargs[key] = _as_cell(key, kwargs[key])
        return cls(**kwargs)


def _as_cell(name: str, value: Any) -> Cell | None:  # noqa: ANN401
    if value is None or (hasattr(value, "__len__") and len(value) == 0):
        return None
    cell = tuple(int(v) for v in value)
    if len(cell) != 2:  # noqa: PLR2004 - (row, col)
        msg = f"{name} must be [row, col], got {value!r}"
        raise ConfigError(msg)
    return cell


def make_env(task: MazeTask) -> gym.Env[Any, Any]:
    """Create the gymnasium environment of ``task`` (sparse reward, episodes end at the goal)."""
    register_envs()
    kwargs: dict[str, Any] = {
        "continuing_task": False,  # the default (True) never ends an episode and pays reward every step
        "reward_type": "sparse",
        "max_episode_steps": task.max_episode_steps,
    }
    if task.is_ant:
        kwargs["include_cfrc_ext_in_observation"] = task.include_cfrc_ext_in_observation
    try:
        env = gym.make(task.env_id, **kwargs)
    except gym.error.Error as err:  # an unknown maze or version: gymnasium names the nearest one
        msg = f"env_id {task.env_id!r}: {err}"
        raise ConfigError(msg) from None
    maze_map = env.unwrapped.maze.maze_map  # type: ignore[attr-defined]
    for name, cell in (("start_cell", task.start_cell), ("goal_cell", task.goal_cell)):
        if cell is None:
            continue
        row, col = cell
        if not (0 <= row < len(maze_map) and 0 <= col < len(maze_map[0])) or maze_map[row][col] == 1:
            env.close()
            msg = f"{name} {list(cell)} is a wall or outside the {task.env_id} maze"
            raise ConfigError(msg)
    return env


def reset_options(task: MazeTask, start_cell: Cell | None = None, goal_cell: Cell | None = None) -> dict[str, Any]:
    """Reset options placing start and goal (overrides first, then the task's cells)."""
    options: dict[str, Any] = {}
    start = start_cell if start_cell is not None else task.start_cell
    goal = goal_cell if goal_cell is not None else task.goal_cell
    if start is not None:
        options["reset_cell"] = np.asarray(start)
    if goal is not None:
        options["goal_cell"] = np.asarray(goal)
    return options


def control_dt(env: gym.Env[Any, Any]) -> float:
    """Seconds of simulated time per primitive step (0.01 PointMaze, 0.05 AntMaze)."""
    inner = env.unwrapped
    robot = getattr(inner, "point_env", None) or getattr(inner, "ant_env", None)
    return float(robot.dt)  # type: ignore[union-attr]


def flatten_observation(obs: dict[str, Any]) -> FloatArray:
    """``observation ⊕ achieved_goal ⊕ desired_goal`` as one float64 vector."""
    return np.concatenate(
        [np.asarray(obs["observation"]), np.asarray(obs["achieved_goal"]), np.asarray(obs["desired_goal"])],
    ).astype(np.float64)


def observation_dim(task: MazeTask) -> int:
    """Length of the flat observation of ``task``."""
    sim = MazeSim(task)
    try:
        return sim.observation_dim
    finally:
        sim.close()


@dataclass(frozen=True)
class RobotJoints:
    """The robot part of the state, as a sensor_msgs/JointState would carry it."""

    names: list[str]
    position: FloatArray
    velocity: FloatArray
    effort: FloatArray


class MazeSim:
    """A maze task stepped one primitive action at a time, reporting :class:`TaskState` records.

    Keeps the episode counter and a sim clock that runs on over episodes
    (``sim_time_ns = total steps · dt``), as the bridge publishes on /clock.
    """

    def __init__(self, task: MazeTask, seed: int = 0) -> None:
        self.task = task
        self.env = make_env(task)
        self.seed = seed
        self.dt = control_dt(self.env)
        space = self.env.action_space
        self.action_low = np.asarray(space.low, dtype=np.float64)  # type: ignore[attr-defined]
        self.action_high = np.asarray(space.high, dtype=np.float64)  # type: ignore[attr-defined]
        self.action_dim = int(self.action_low.shape[0])
        sizes = [int(np.prod(space.shape)) for space in self.env.observation_space.spaces.values()]  # type: ignore[attr-defined]
        self.observation_dim = sum(sizes)
        self.episode = -1
        self.step_in_episode = 0
        self.total_steps = 0
        self.last_action = np.zeros(self.action_dim)
        self.goal = np.zeros(2)
        self.start_xy = np.zeros(2)
        """The robot's (x, y) at the episode's start."""
        self.state: TaskState | None = None

    @property
    def sim_time_ns(self) -> int:
        return round(self.total_steps * self.dt * 1e9)

    def reset(self, start_cell: Cell | None = None, goal_cell: Cell | None = None) -> Any:  # noqa: ANN401
        """Start the next episode (the first reset uses ``seed``; later ones continue its RNG)."""
        self.episode += 1
        seed = self.seed if self.episode == 0 else None
        obs, _ = self.env.reset(seed=seed, options=reset_options(self.task, start_cell, goal_cell))
        self.step_in_episode = 0
        self.last_action = np.zeros(self.action_dim)
        self.goal = np.asarray(obs["desired_goal"], dtype=np.float64)
        self.start_xy = np.asarray(obs["achieved_goal"], dtype=np.float64)
        self.state = TaskState(self.episode, 0, 0.0, False, False, False, flatten_observation(obs))
        return self.state

    def step(self, action: FloatArray) -> Any:  # noqa: ANN401
        """Apply one action (clipped to the action space) and return the new state."""
        if self.state is None or self.state.done:
            msg = "step() after the episode ended: reset() first"
            raise RuntimeError(msg)
        # minimum/maximum: ~1 µs a step less than np.clip's dispatch (lockstep runs ~30k steps/s)
        clipped = np.minimum(np.maximum(np.asarray(action, dtype=np.float64), self.action_low), self.action_high)
        obs, reward, terminated, truncated, info = self.env.step(clipped)
        self.step_in_episode += 1
        self.total_steps += 1
        self.last_action = clipped
        self.state = TaskState(
            self.episode,
            self.step_in_episode,
            float(reward),
            bool(terminated),
            bool(truncated),
            bool(info.get("success", terminated)),
            flatten_observation(obs),
        )
        return self.state

    def joints(self) -> RobotJoints:
        """Joint positions/velocities of the robot and the last applied action as effort."""
        data = self.env.unwrapped.data  # type: ignore[attr-defined]
        if self.task.is_ant:
            import mujoco  # noqa: PLC0415

            model = self.env.unwrapped.model  # type: ignore[attr-defined]

            names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(1, 9)]
            return RobotJoints(names, data.qpos[7:15].copy(), data.qvel[6:14].copy(), self.last_action.copy())
        return RobotJoints(["ball_x", "ball_y"], data.qpos[:2].copy(), data.qvel[:2].copy(), self.last_action.copy())

    def close(self) -> None:
        self.env.close()
