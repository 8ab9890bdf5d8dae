"""Scripted maze experts that produce demonstrations (ROS-free).

Both experts plan the same way: a breadth-first search over the free cells of
the gymnasium-robotics maze grid gives the shortest cell path from the robot's
cell to the goal cell; the centres of the cells on that path are waypoints,
and the last waypoint is the goal position itself. They differ in how they
follow the waypoints:

* :class:`PointMazeExpert` is a PD force controller on the ball,
  ``u = clip(kp·(wp − p) − kd·v, −1, 1)``, moving to the next waypoint once the
  ball is within ``switch_radius`` cells of the current one.
* :class:`AntMazeExpert` is a hand-designed gait: sinusoidal hip/ankle angle
  targets (walking along the torso's heading, or turning in place) tracked by a
  joint PD loop that outputs torques, steered towards the waypoints. It is
  suboptimal by design: it bumps walls, gets stuck and sometimes flips, like
  the D4RL antmaze demonstrations.

Both accept Gaussian action noise (σ in action units, applied after the
controller, then clipped to the action box). Every expert is driven the same
way: ``expert.reset(obs)`` after each ``env.reset``, then ``expert.act(obs)``.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import asdict, dataclass, replace
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from sas_ros.errors import ConfigError

FloatArray = npt.NDArray[np.float64]
Cell = tuple[int, int]


# ---------------------------------------------------------------------------
# Planning over the maze grid
# ---------------------------------------------------------------------------


def free_cells(maze_map: list[list[Any]]) -> list[Cell]:
    """Every (row, col) of ``maze_map`` that is not a wall (wall cells hold ``1``)."""
    return [(r, c) for r, row in enumerate(maze_map) for c, value in enumerate(row) if value != 1]


def shortest_path(maze_map: list[list[Any]], start: Cell, goal: Cell) -> list[Cell]:
    """Shortest 4-connected cell path from ``start`` to ``goal`` (both included), by BFS.

    Neighbours are expanded in the fixed order down, up, right, left, so ties
    between equally short paths are broken deterministically.

    Example (a U-maze; ``1`` is a wall)::

        >>> m = [[1, 1, 1, 1, 1], [1, 0, 0, 0, 1], [1, 1, 1, 0, 1], [1, 0, 0, 0, 1], [1, 1, 1, 1, 1]]
        >>> shortest_path(m, (3, 1), (1, 1))
        [(3, 1), (3, 2), (3, 3), (2, 3), (1, 3), (1, 2), (1, 1)]

    Raises:
        ConfigError: ``start`` or ``goal`` is a wall, or ``goal`` is unreachable.
    """
    rows, cols = len(maze_map), len(maze_map[0])
    for name, (r, c) in (("start", start), ("goal", goal)):
        if not (0 <= r < rows and 0 <= c < cols) or maze_map[r][c] == 1:
            msg = f"{name} cell {[r, c]} is a wall or outside the maze"
            raise ConfigError(msg)
    parent: dict[Cell, Cell | None] = {start: None}
    queue: deque[Cell] = deque([start])
    while queue:
        cell = queue.popleft()
        if cell == goal:
            break
        r, c = cell
        for nxt in ((r + 1, c), (r - 1, c), (r, c + 1), (r, c - 1)):
            nr, nc = nxt
            if 0 <= nr < rows and 0 <= nc < cols and maze_map[nr][nc] != 1 and nxt not in parent:
                parent[nxt] = cell
                queue.append(nxt)
    if goal not in parent:
        msg = f"goal cell {list(goal)} is unreachable from {list(start)}"
        raise ConfigError(msg)
    path: list[Cell] = []
    node: Cell | None = goal
    while node is not None:
        path.append(node)
        node = parent[node]
    return path[::-1]


class _Maze(Protocol):
    """The parts of gymnasium-robotics' ``Maze`` the experts use."""

    maze_map: list[list[Any]]
    maze_size_scaling: float

    def cell_rowcol_to_xy(self, rowcol_pos: Any) -> Any: ...  # noqa: ANN401
    def cell_xy_to_rowcol(self, xy_pos: Any) -> Any: ...  # noqa: ANN401


def plan_waypoints(maze: _Maze, position: FloatArray, goal: FloatArray) -> FloatArray:
    """(K, 2) waypoints from ``position`` to ``goal``: centres of the path's cells after the first, then the goal."""
    start = _cell_of(maze, position)
    goal_cell = _cell_of(maze, goal)
    path = shortest_path(maze.maze_map, start, goal_cell)
    centres = [np.asarray(maze.cell_rowcol_to_xy(np.asarray(cell)), dtype=np.float64) for cell in path[1:-1]]
    return np.asarray([*centres, np.asarray(goal, dtype=np.float64)], dtype=np.float64).reshape(-1, 2)


def _cell_of(maze: _Maze, xy: FloatArray) -> Cell:
    row, col = maze.cell_xy_to_rowcol(np.asarray(xy))
    row = min(max(int(row), 0), len(maze.maze_map) - 1)
    col = min(max(int(col), 0), len(maze.maze_map[0]) - 1)
    if maze.maze_map[row][col] == 1:  # noise or a wall bump put the point on a wall cell: use the nearest free one
        free = free_cells(maze.maze_map)
        centres = np.asarray([maze.cell_rowcol_to_xy(np.asarray(c)) for c in free])
        row, col = free[int(np.argmin(np.linalg.norm(centres - np.asarray(xy), axis=1)))]
    return (row, col)


# ---------------------------------------------------------------------------
# Experts
# ---------------------------------------------------------------------------


class Expert(Protocol):
    """What the collector drives: reset with the first observation, then act."""

    def reset(self, obs: dict[str, Any]) -> None: ...
    def act(self, obs: dict[str, Any]) -> FloatArray: ...
    def params(self) -> dict[str, Any]: ...


@dataclass(frozen=True)
class PointExpertConfig:
    """Gains of the PointMaze waypoint follower."""

    kp: float = 10.0
    """Proportional gain on the waypoint error (force per metre)."""
    kd: float = 1.0
    """Damping gain on the ball velocity."""
    switch_radius: float = 0.35
    """Advance to the next waypoint within this many cells of the current one."""
    noise: float = 0.0
    """Standard deviation of Gaussian noise added to each action (before clipping)."""

    def __post_init__(self) -> None:
        if self.kp <= 0 or self.kd < 0 or self.switch_radius <= 0 or self.noise < 0:
            msg = f"PointExpertConfig: kp, switch_radius must be > 0 and kd, noise >= 0, got {asdict(self)}"
            raise ConfigError(msg)


class PointMazeExpert:
    """Shortest-path waypoints followed by a PD force controller (PointMaze_*)."""

    def __init__(self, maze: _Maze, config: PointExpertConfig | None = None, *, rng: np.random.Generator) -> None:
        self.maze = maze
        self.config = config or PointExpertConfig()
        self.rng = rng
        self._radius = self.config.switch_radius * float(maze.maze_size_scaling)
        self.waypoints = np.zeros((0, 2))
        self._index = 0

    def params(self) -> dict[str, Any]:
        return {"type": "point_pd", **asdict(self.config)}

    def reset(self, obs: dict[str, Any]) -> None:
        self.waypoints = plan_waypoints(self.maze, obs["achieved_goal"], obs["desired_goal"])
        self._index = 0

    def act(self, obs: dict[str, Any]) -> FloatArray:
        state = obs["observation"]
        position, velocity = state[:2], state[2:4]
        last = len(self.waypoints) - 1
        while self._index < last and math.dist(position, self.waypoints[self._index]) < self._radius:
            self._index += 1
        error = self.waypoints[self._index] - position
        action = self.config.kp * error - self.config.kd * velocity
        if self.config.noise > 0:
            action = action + self.rng.normal(0.0, self.config.noise, size=2)
        return np.clip(action, -1.0, 1.0)


@dataclass(frozen=True)
class AntExpertConfig:
    """The AntMaze gait, its joint PD loop and the steering rule (defaults tuned on Ant-v5, see the module doc;
    D4RL's ant: :data:`ANT_GAITS`)."""

    frequency_hz: float = 2.0
    """Gait cycle frequency."""
    hip_amplitude: float = 0.3
    """Hip swing amplitude (rad) when walking."""
    ankle_offset: float = 0.6
    """Mean ankle bend (rad, sign per leg; the joint range is 0.52..1.22)."""
    ankle_lift: float = 0.2
    """Extra ankle bend (rad) at the top of a leg's swing."""
    turn_amplitude: float = 0.45
    """Hip swing amplitude (rad) when turning in place."""
    kp: float = 4.0
    """Joint PD proportional gain (torque per rad)."""
    kd: float = 0.3
    """Joint PD damping (torque per rad/s)."""
    turn_threshold: float = 0.5
    """Turn in place while the heading error exceeds this (rad); walk otherwise."""
    steer_gain: float = 1.0
    """While walking, the stride of the legs on the inside of the turn shrinks by this × heading error."""
    switch_radius: float = 0.3
    """Advance to the next waypoint within this many cells of the current one."""
    noise: float = 0.0
    """Standard deviation of Gaussian noise added to each torque (before clipping)."""

    def __post_init__(self) -> None:
        if self.frequency_hz <= 0 or self.kp <= 0 or self.kd < 0 or self.noise < 0 or self.switch_radius <= 0:
            msg = f"AntExpertConfig: frequency, kp, switch_radius must be > 0 and kd, noise >= 0, got {asdict(self)}"
            raise ConfigError(msg)


ANT_GAITS: dict[float, AntExpertConfig] = {
    150.0: AntExpertConfig(),
    30.0: AntExpertConfig(frequency_hz=1.25, hip_amplitude=0.45, kp=40.0, kd=3.0),
}
"""The gait of each ant, by its motors' gear: gymnasium's Ant-v5 (150) and D4RL's (30, steps of 0.1 s;
tuned there on UMaze from the start cell: the goal in 333-792 steps, no flips). The weaker motors need
gains in proportion and a longer, slower stride than gymnasium's 2 Hz (at 1.5 Hz it flipped)."""


def motor_gear(env: Any) -> float:  # noqa: ANN401 - a gymnasium AntMaze env
    """The gear of the ant's motors (all alike) in ``env``'s MuJoCo model."""
    return float(env.unwrapped.ant_env.model.actuator_gear[0, 0])


def ant_gait(gear: float) -> AntExpertConfig:
    """The :data:`ANT_GAITS` entry of an ant whose motors have ``gear``."""
    for known, config in ANT_GAITS.items():
        if math.isclose(gear, known):
            return config
    msg = f"no scripted ant gait for motors of gear {gear:g} (known: {', '.join(f'{g:g}' for g in ANT_GAITS)})"
    raise ConfigError(msg)


class AntMazeExpert:
    """A hand-designed trotting/turning gait steered along the cell waypoints (AntMaze_*).

    The observation dict of AntMaze holds ``qpos[2:]`` then ``qvel``: the torso
    quaternion is ``observation[1:5]``, the 8 hinge angles ``observation[5:13]``
    (hip_1, ankle_1, ..., hip_4, ankle_4; legs 1..4 sit at (+x,+y), (−x,+y),
    (−x,−y), (+x,−y) of the torso) and their velocities ``observation[19:27]``.

    Gait (phase ``φ_i = 2π f t + φ0_i``, diagonal legs 1/3 and 2/4 in phase):
    hip target ``s_i · A · sin φ_i`` (``s`` = +1 for legs 1, 2 and −1 for 3, 4
    walks along the torso's +x), ankle target ``σ_i · (offset + lift · max(0, cos φ_i))``
    with ``σ_i`` the sign of the ankle's joint range. Turning in place drives
    every hip with the same sign. Torques are ``clip(kp · (q* − q) − kd · q̇, −1, 1)``.
    Tuned on Ant-v5 (10 s runs): ~0.6 m/s with < 0.1 rad of heading drift.
    """

    _ANKLE_SIGN = np.array([1.0, -1.0, -1.0, 1.0])
    _PHASE = np.array([0.0, math.pi, 0.0, math.pi])
    _HIP_FORWARD = np.array([1.0, 1.0, -1.0, -1.0])
    _LEFT = np.array([True, True, False, False])

    def __init__(
        self,
        maze: _Maze,
        actuator_joints: npt.NDArray[np.int64],
        dt: float,
        config: AntExpertConfig | None = None,
        *,
        rng: np.random.Generator,
    ) -> None:
        """``actuator_joints[k]`` = index (0..7, in hinge order) of the joint that actuator ``k`` drives."""
        self.maze = maze
        self.config = config or AntExpertConfig()
        self.rng = rng
        self.dt = float(dt)
        self.actuator_joints = np.asarray(actuator_joints, dtype=np.int64)
        if sorted(self.actuator_joints.tolist()) != list(range(8)):
            msg = f"actuator_joints must be a permutation of 0..7, got {self.actuator_joints.tolist()}"
            raise ConfigError(msg)
        self._radius = self.config.switch_radius * float(maze.maze_size_scaling)
        self.waypoints = np.zeros((0, 2))
        self._index = 0
        self._time = 0.0

    @classmethod
    def for_env(cls, env: Any, config: AntExpertConfig | None = None, *, rng: np.random.Generator) -> AntMazeExpert:  # noqa: ANN401
        """Build for a gymnasium AntMaze env, reading the actuator→joint map and the motors' gear (the
        default gait: :func:`ant_gait`) from its MuJoCo model."""
        unwrapped = env.unwrapped
        model = unwrapped.ant_env.model
        joints = np.asarray([int(model.jnt_qposadr[j]) - 7 for j in model.actuator_trnid[:, 0]], dtype=np.int64)
        config = config or ant_gait(motor_gear(env))
        return cls(unwrapped.maze, joints, float(unwrapped.ant_env.dt), config, rng=rng)

    def params(self) -> dict[str, Any]:
        return {"type": "ant_gait", **asdict(self.config)}

    def reset(self, obs: dict[str, Any]) -> None:
        self.waypoints = plan_waypoints(self.maze, obs["achieved_goal"], obs["desired_goal"])
        self._index = 0
        self._time = 0.0

    @staticmethod
    def heading(obs: dict[str, Any]) -> float:
        """Yaw of the torso (rad) from its quaternion."""
        w, x, y, z = obs["observation"][1:5]
        return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))

    def joint_targets(self, heading_error: float) -> FloatArray:
        """Target hinge angles (hip_1, ankle_1, ..., hip_4, ankle_4) for this instant."""
        cfg = self.config
        phase = 2.0 * math.pi * cfg.frequency_hz * self._time + self._PHASE
        swing = np.sin(phase)
        if abs(heading_error) > cfg.turn_threshold:
            # Turning in place: every hip swings the same way; this sign turns counter-clockwise.
            hips = -math.copysign(cfg.turn_amplitude, heading_error) * swing
        else:
            # Shorter strides on the side the torso should turn towards.
            shrink = min(1.0, cfg.steer_gain * abs(heading_error))
            inside = self._LEFT if heading_error > 0 else ~self._LEFT
            amplitude = np.where(inside, cfg.hip_amplitude * (1.0 - shrink), cfg.hip_amplitude)
            hips = self._HIP_FORWARD * amplitude * swing
        ankles = self._ANKLE_SIGN * (cfg.ankle_offset + cfg.ankle_lift * np.maximum(0.0, np.cos(phase)))
        targets = np.empty(8)
        targets[0::2] = hips
        targets[1::2] = ankles
        return targets

    def act(self, obs: dict[str, Any]) -> FloatArray:
        position = np.asarray(obs["achieved_goal"], dtype=np.float64)
        last = len(self.waypoints) - 1
        while self._index < last and math.dist(position, self.waypoints[self._index]) < self._radius:
            self._index += 1
        delta = self.waypoints[self._index] - position
        error = math.atan2(delta[1], delta[0]) - self.heading(obs)
        error = (error + math.pi) % (2.0 * math.pi) - math.pi
        state = obs["observation"]
        angles, rates = state[5:13], state[19:27]
        torque_by_joint = self.config.kp * (self.joint_targets(error) - angles) - self.config.kd * rates
        action = torque_by_joint[self.actuator_joints]
        if self.config.noise > 0:
            action = action + self.rng.normal(0.0, self.config.noise, size=8)
        self._time += self.dt
        return np.clip(action, -1.0, 1.0)


def make_expert(env: Any, *, noise: float = 0.0, rng: np.random.Generator) -> PointMazeExpert | AntMazeExpert:  # noqa: ANN401
    """The expert for a gymnasium PointMaze_* or AntMaze_* env, with default gains."""
    unwrapped = env.unwrapped
    if hasattr(unwrapped, "ant_env"):
        return AntMazeExpert.for_env(env, replace(ant_gait(motor_gear(env)), noise=noise), rng=rng)
    if hasattr(unwrapped, "point_env"):
        return PointMazeExpert(unwrapped.maze, PointExpertConfig(noise=noise), rng=rng)
    msg = f"no scripted expert for {type(unwrapped).__name__}: use a PointMaze_* or AntMaze_* env"
    raise ConfigError(msg)
