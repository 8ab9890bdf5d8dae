"""Each maze's default task from config/maze_tasks.yaml, and the default (D4RL) AntMaze observation."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from sas_ros.errors import ConfigError
from sas_ros.experiments.grid import TASKS
from sas_ros.sim.mazes import (
    MAZE_DEFAULT,
    MazeTask,
    control_dt,
    d4rl_ant_xml,
    flatten_observation,
    make_env,
    maze_defaults,
    maze_tasks,
    maze_tasks_path,
    register_envs,
    reset_options,
)

REPO = Path(__file__).resolve().parents[2]
MAZES = ("PointMaze_UMaze-v3", "PointMaze_Medium-v3", "PointMaze_Large-v3",
         "AntMaze_UMaze-v5", "AntMaze_Medium-v5", "AntMaze_Large-v5",
         "AntMaze_UMaze_D4RL-v5", "AntMaze_Medium_D4RL-v5", "AntMaze_Large_D4RL-v5")


def test_every_maze_has_its_task_in_the_one_config_file() -> None:
    assert maze_tasks_path() == REPO / "config" / "maze_tasks.yaml"
    assert tuple(maze_tasks()) == MAZES


@pytest.mark.parametrize("env_id", MAZES)
def test_default_cells_are_free_and_the_step_limit_is_the_envs(env_id: str) -> None:
    task = MazeTask(env_id=env_id)
    assert (task.start_cell, task.goal_cell, task.max_episode_steps) == maze_defaults(env_id)
    register_envs()
    assert gym.spec(env_id).max_episode_steps == task.max_episode_steps  # gymnasium-robotics' own limit
    make_env(task).close()  # refuses a wall or out-of-maze cell


def test_the_grid_tasks_use_the_config_cells() -> None:
    for spec in TASKS.values():
        assert maze_defaults(spec.env_id) == (spec.start_cell, spec.goal_cell, spec.max_episode_steps), spec.name


def test_given_cells_and_steps_win_and_none_lets_the_env_draw() -> None:
    task = MazeTask(env_id="AntMaze_UMaze-v5")
    assert (task.start_cell, task.goal_cell, task.max_episode_steps) == ((3, 1), (1, 1), 700)
    task = MazeTask(env_id="AntMaze_UMaze-v5", start_cell=None, goal_cell=(3, 3), max_episode_steps=5)
    assert (task.start_cell, task.goal_cell, task.max_episode_steps) == (None, (3, 3), 5)
    task = MazeTask.from_dict({"env_id": "PointMaze_Large-v3", "start_cell": list(MAZE_DEFAULT), "goal_cell": []})
    assert (task.start_cell, task.goal_cell, task.max_episode_steps) == ((7, 1), None, 800)
    assert MazeTask() == MazeTask(env_id="PointMaze_Medium-v3", start_cell=(6, 1), goal_cell=(1, 6), max_episode_steps=600)


@pytest.mark.parametrize(("env_id", "match"), [
    ("AntMaze_Huge-v5", r"env_id 'AntMaze_Huge-v5': Environment `AntMaze_Huge` doesn't exist\. Did you mean: `AntMaze_Large`"),
    ("PointMaze_Open-v3", r"env_id 'PointMaze_Open-v3' has no default start/goal cells .*maze_tasks\.yaml \(it has "
                          r"PointMaze_UMaze-v3, .*AntMaze_Large_D4RL-v5\): give the cells and max_episode_steps"),
])
def test_a_maze_without_defaults_is_a_config_error_naming_it(env_id: str, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        MazeTask(env_id=env_id)
    # with everything given, a gymnasium maze that has no entry still runs
    if env_id == "PointMaze_Open-v3":
        make_env(MazeTask(env_id=env_id, start_cell=None, goal_cell=None, max_episode_steps=10)).close()


def test_antmaze_observation_is_d4rls_29_and_the_goal_by_default() -> None:
    """D4RL antmaze: qpos (15, torso x/y included) and qvel (14), no contact forces."""
    task = MazeTask(env_id="AntMaze_UMaze-v5")
    assert not task.include_cfrc_ext_in_observation
    env = make_env(task)
    try:
        obs, _ = env.reset(seed=0, options=reset_options(task))
        obs, *_ = env.step(env.action_space.sample())
        data = env.unwrapped.ant_env.data
        assert obs["observation"].shape == (27,)
        np.testing.assert_array_equal(obs["observation"], np.concatenate([data.qpos[2:15], data.qvel[0:14]]))
        np.testing.assert_array_equal(obs["achieved_goal"], data.qpos[0:2])
        flat = flatten_observation(obs)
        assert flat.shape == (31,)
        np.testing.assert_array_equal(np.sort(flat[:29]), np.sort(np.concatenate([data.qpos, data.qvel])))
    finally:
        env.close()
    forces = make_env(MazeTask(env_id="AntMaze_UMaze-v5", include_cfrc_ext_in_observation=True))
    try:
        obs, _ = forces.reset(seed=0)
        assert flatten_observation(obs).shape == (109,)  # the option: + 78 contact forces
    finally:
        forces.close()


def test_d4rl_ant_mazes_are_gymnasiums_with_d4rls_ant() -> None:
    """The same maze and bodies; D4RL's physics step, motor gear and contact softness (its ant.xml)."""
    ours, theirs = (make_env(MazeTask(env_id=f"AntMaze_UMaze{suffix}-v5")) for suffix in ("_D4RL", ""))
    try:
        model, reference = ours.unwrapped.ant_env.model, theirs.unwrapped.ant_env.model
        assert ours.unwrapped.maze.maze_map == theirs.unwrapped.maze.maze_map
        np.testing.assert_array_equal(model.body_mass, reference.body_mass)
        assert (model.opt.timestep, reference.opt.timestep) == (0.02, 0.01)
        assert (control_dt(ours), control_dt(theirs)) == (pytest.approx(0.1), pytest.approx(0.05))
        np.testing.assert_array_equal(model.actuator_gear[:, 0], np.full(8, 30.0))
        np.testing.assert_array_equal(reference.actuator_gear[:, 0], np.full(8, 150.0))
        torso = model.geom("torso_geom").id
        np.testing.assert_allclose(model.geom_solimp[torso][:3], [0.8, 0.8, 0.01])
        np.testing.assert_allclose(model.geom_solref[torso], [0.02, 1.0])
        assert ours.observation_space["observation"].shape == (27,)
    finally:
        ours.close()
        theirs.close()
    assert d4rl_ant_xml() == d4rl_ant_xml()  # written once per content
