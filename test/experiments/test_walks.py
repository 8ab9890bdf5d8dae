"""Random walks on the real mazes: their counts, their reach and the ant's flips, kept and read back."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from sas_ros.experiments import walks
from sas_ros.experiments.grid import PAPER_TASKS, TASKS
from sas_ros.experiments.walks import EXPERT, UNIFORM, load_walks, random_walk, save_walk


def test_a_walk_counts_decisions_episodes_and_how_far_it_went(tmp_path: Path) -> None:
    task = replace(TASKS["pointmaze-medium"], max_episode_steps=100)
    right, left = np.tile([[1.0, 0.0]], (5, 1)), np.tile([[-1.0, 0.0]], (5, 1))
    walk, visits = random_walk(task, [right, left], "right or left", steps=450, seed=3, progress=False)
    assert (walk.env_steps, walk.decisions, walk.episodes) == (450, 90, 5)  # the last episode cut by the budget
    assert walk.steps_per_decision == 5.0
    assert visits.steps == 450 and 0 < walk.coverage < 1
    assert 0 < walk.reach_median_m <= walk.reach_max_m
    assert walk.upside_down is walk.flipped_episodes is walk.flip_step_median is None  # a ball has no up
    assert walk.goal_hits == 0
    save_walk(tmp_path, walk, visits)
    [(kept, kept_visits)] = load_walks(tmp_path)
    assert kept == walk
    np.testing.assert_array_equal(kept_visits.weight, visits.weight)


def test_uniform_actions_step_once_per_decision_and_a_still_ant_stays_upright() -> None:
    task = replace(PAPER_TASKS["antmaze-umaze-diverse"], max_episode_steps=150)
    still, _ = random_walk(task, [np.zeros((10, 8))], "still", steps=300, progress=False)
    assert still.upside_down == still.flipped_episodes == 0.0 and still.flip_step_median is None
    assert still.reach_max_m < 0.5
    uniform, _ = random_walk(task, None, UNIFORM, steps=300, progress=False)
    assert uniform.decisions == uniform.env_steps == 300 and uniform.episodes == 2
    assert uniform.upside_down is not None and 0.0 <= uniform.upside_down <= 1.0


def test_walk_grid_reads_a_kept_walk_back_instead_of_walking_again(tmp_path: Path,
                                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    task = replace(TASKS["pointmaze-medium"], max_episode_steps=50)
    walk, visits = random_walk(task, None, UNIFORM, steps=100, progress=False)
    expert, expert_visits = random_walk(task, None, EXPERT, steps=100, progress=False)
    monkeypatch.setattr(walks, "walks_dir", lambda out: tmp_path)
    save_walk(tmp_path, walk, visits)
    save_walk(tmp_path, expert, expert_visits)

    class Run:  # walk_grid reads a run's task and vocabulary only
        def __init__(self) -> None:
            self.task, self.vocab = task, None

    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("walked again")

    monkeypatch.setattr(walks, "random_walk", refuse)
    assert walks.walk_grid([Run()], tmp_path, steps=100) == [walk, expert]


def test_the_expert_walk_reaches_a_near_goal_and_says_after_how_many_steps() -> None:
    task = replace(TASKS["pointmaze-medium"], start_cell=(1, 1), goal_cell=(1, 2), max_episode_steps=300)
    walk, _ = random_walk(task, None, EXPERT, steps=600, progress=False)
    assert walk.goal_hits == walk.episodes - 1 >= 2  # the last episode is cut by the budget
    assert walk.goal_step_median is not None and walk.goal_step_median < 300
    assert walk.decisions == walk.env_steps


def test_the_paper_report_tables_and_draws_the_kept_walks(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from sas_ros.experiments.paper_report import PaperReport

    task = replace(PAPER_TASKS["pointmaze-large-diverse"], max_episode_steps=50)
    monkeypatch.setattr("sas_ros.experiments.paper_report.walks_dir", lambda out: tmp_path / "walks")
    for actions in (UNIFORM, EXPERT):
        save_walk(tmp_path / "walks", *random_walk(task, None, actions, steps=100, progress=False))
    table, [figure] = PaperReport([], tmp_path, "paper").walks()
    rows = [line for line in table.splitlines() if line.startswith(f"| {task.name} |")]
    assert [row.split(" | ")[1] for row in rows] == [EXPERT, UNIFORM]
    assert figure.name == f"paper_walks_{task.name}.png" and figure.stat().st_size > 0
