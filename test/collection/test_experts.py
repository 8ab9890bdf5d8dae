"""Scripted maze experts: planning, and success rates on a few episodes."""

from __future__ import annotations

import numpy as np
import pytest

from sas_ros.collection.experts import (
    ANT_GAITS,
    AntExpertConfig,
    AntMazeExpert,
    PointExpertConfig,
    PointMazeExpert,
    ant_gait,
    free_cells,
    make_expert,
    plan_waypoints,
    shortest_path,
)
from sas_ros.errors import ConfigError
from sas_ros.sim.mazes import MazeTask, control_dt, make_env, reset_options

U_MAZE = [[1, 1, 1, 1, 1], [1, 0, 0, 0, 1], [1, 1, 1, 0, 1], [1, 0, 0, 0, 1], [1, 1, 1, 1, 1]]


def test_shortest_path_known_answer() -> None:
    assert shortest_path(U_MAZE, (3, 1), (1, 1)) == [(3, 1), (3, 2), (3, 3), (2, 3), (1, 3), (1, 2), (1, 1)]
    assert shortest_path(U_MAZE, (1, 2), (1, 2)) == [(1, 2)]
    assert len(free_cells(U_MAZE)) == 7


def test_shortest_path_errors() -> None:
    with pytest.raises(ConfigError, match=r"start cell \[0, 0\] is a wall"):
        shortest_path(U_MAZE, (0, 0), (1, 1))
    walled = [[1, 1, 1, 1], [1, 0, 1, 0], [1, 1, 1, 1]]
    with pytest.raises(ConfigError, match=r"goal cell \[1, 3\] is unreachable from \[1, 1\]"):
        shortest_path(walled, (1, 1), (1, 3))


def test_expert_config_errors() -> None:
    with pytest.raises(ConfigError, match="PointExpertConfig"):
        PointExpertConfig(noise=-1.0)
    with pytest.raises(ConfigError, match="AntExpertConfig"):
        AntExpertConfig(frequency_hz=0.0)


def run_episodes(env_id: str, episodes: int, noise: float, seed: int = 0) -> tuple[list[bool], list[float]]:
    """(success per episode, torso/ball distance travelled per episode) in diverse mode."""
    env = make_env(MazeTask(env_id=env_id, start_cell=None, goal_cell=None, max_episode_steps=1000 if "Ant" in env_id else 600))
    rng = np.random.default_rng(seed)
    expert = make_expert(env, noise=noise, rng=np.random.default_rng(seed + 1))
    cells = free_cells(env.unwrapped.maze.maze_map)
    successes, travelled = [], []
    env.reset(seed=seed)
    for _ in range(episodes):
        i, j = rng.choice(len(cells), size=2, replace=False)
        obs, _ = env.reset(options=reset_options(MazeTask(env_id=env_id), cells[int(i)], cells[int(j)]))
        start = obs["achieved_goal"].copy()
        expert.reset(obs)
        far = 0.0
        while True:
            obs, _, terminated, truncated, info = env.step(expert.act(obs))
            far = max(far, float(np.linalg.norm(obs["achieved_goal"] - start)))
            if terminated or truncated:
                break
        successes.append(bool(info["success"]))
        travelled.append(far)
    env.close()
    return successes, travelled


@pytest.mark.parametrize("env_id", ["PointMaze_UMaze-v3", "PointMaze_Medium-v3", "PointMaze_Large-v3"])
def test_point_expert_reaches_the_goal(env_id: str) -> None:
    successes, _ = run_episodes(env_id, episodes=12, noise=0.3)
    assert np.mean(successes) >= 0.95


def test_point_expert_waypoints_end_at_the_goal() -> None:
    env = make_env(MazeTask())
    obs, _ = env.reset(seed=0, options=reset_options(MazeTask()))
    assert control_dt(env) == pytest.approx(0.01)
    expert = make_expert(env, rng=np.random.default_rng(0))
    assert isinstance(expert, PointMazeExpert)
    expert.reset(obs)
    np.testing.assert_array_equal(expert.waypoints[-1], obs["desired_goal"])
    waypoints = plan_waypoints(env.unwrapped.maze, obs["achieved_goal"], obs["desired_goal"])
    assert len(waypoints) == len(shortest_path(env.unwrapped.maze.maze_map, (6, 1), (1, 6))) - 1
    action = expert.act(obs)
    assert action.shape == (2,) and np.abs(action).max() <= 1.0
    env.close()


def test_ant_expert_walks_and_reaches_goals_in_medium() -> None:
    successes, travelled = run_episodes("AntMaze_Medium-v5", episodes=8, noise=0.1)
    assert np.mean(successes) >= 0.3
    assert np.mean(np.asarray(travelled) >= 3.0) >= 0.8


def test_ant_expert_gait_targets_stay_in_joint_ranges() -> None:
    env = make_env(MazeTask(env_id="AntMaze_UMaze-v5", start_cell=(3, 1), goal_cell=(1, 1)))
    expert = make_expert(env, rng=np.random.default_rng(0))
    model = env.unwrapped.ant_env.model
    ranges = np.asarray([model.jnt_range[j] for j in range(1, 9)])
    assert control_dt(env) == pytest.approx(0.05)
    assert isinstance(expert, AntMazeExpert)
    assert expert.params()["type"] == "ant_gait"
    for error in (-2.0, -0.2, 0.0, 0.3, 2.0):
        for step in range(20):
            expert._time = step * 0.05  # noqa: SLF001 - sweep the gait phase
            targets = expert.joint_targets(error)
            assert np.all(targets >= ranges[:, 0] - 1e-9) and np.all(targets <= ranges[:, 1] + 1e-9)
    env.close()


def test_ant_gait_follows_the_motors_and_d4rls_ant_reaches_the_umaze_goal_in_d4rls_700_steps() -> None:
    with pytest.raises(ConfigError, match="no scripted ant gait for motors of gear 75"):
        ant_gait(75.0)
    task = MazeTask(env_id="AntMaze_UMaze_D4RL-v5")
    env = make_env(task)
    expert = make_expert(env, rng=np.random.default_rng(0))
    assert isinstance(expert, AntMazeExpert)
    assert expert.config == ANT_GAITS[30.0] != ANT_GAITS[150.0] == AntExpertConfig()  # gymnasium's unchanged
    assert task.max_episode_steps == 700  # D4RL's 70 s
    reached = []
    for seed in range(3):
        obs, _ = env.reset(seed=seed, options=reset_options(task))
        expert.reset(obs)
        for _ in range(task.max_episode_steps):
            obs, _, terminated, truncated, info = env.step(expert.act(obs))
            if terminated or truncated:
                break
        reached.append(bool(info["success"]))
    env.close()
    assert sum(reached) >= 2  # 9 of 12 episodes from the start cell
