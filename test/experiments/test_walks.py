"""Random walks on the real mazes: their counts, their reach and the ant's flips, kept and read back."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sas_ros.experiments import walks
from sas_ros.experiments.grid import PAPER_TASKS, TASKS, build_grid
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

    class Run:  # walk_grid reads a run's task, vocabulary, method and id only
        def __init__(self) -> None:
            self.task, self.vocab, self.method, self.run_id = task, None, "sac", "a-baseline"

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


def test_a_finished_runs_policy_walks_from_the_start_and_a_run_without_weights_is_skipped(tmp_path: Path) -> None:
    from sas_ros.config import SacConfig
    from sas_ros.data.demos import Demonstrations, Episode
    from sas_ros.experiments.grid import build_grid
    from sas_ros.experiments.layout import runs_dir, vocab_path
    from sas_ros.rl.policy import policy_weights_path
    from sas_ros.rl.sac_discrete import SacDiscrete
    from sas_ros.skills import VocabConfig, build_vocabulary

    grid = [replace(r, task=replace(r.task, max_episode_steps=30)) for r in build_grid("paper")
            if r.group == "robust" and r.task.name == "pointmaze-large-diverse"][:2]
    finished, unfinished = grid
    rng = np.random.default_rng(0)
    pushes = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    episodes = [Episode(actions=np.repeat(pushes[rng.integers(4, size=20)], 5, axis=0),
                        observations=rng.normal(size=(100, 4))) for _ in range(4)]
    vocab = build_vocabulary(Demonstrations(tuple(episodes)), VocabConfig(k=4, n_min=6, n_max=8))
    vocab.save(vocab_path(tmp_path, finished.vocab))
    agent = SacDiscrete(8, len(vocab.skills), SacConfig(hidden=(16,)), seed=0)
    for run in grid:
        (runs_dir(tmp_path) / run.run_id).mkdir(parents=True)
    folder = runs_dir(tmp_path) / finished.run_id
    (folder / "result.json").write_text("{}")
    policy_weights_path(folder / "checkpoint.pt").write_bytes(agent.policy_weights())
    [walk] = walks.policy_walks(grid, tmp_path, {})
    assert walk.actions == walks.policy_walk_name(finished) == f"{walks.POLICY} (robust sas-dist s0)"
    assert walk.episodes == walks.EXPERT_EPISODES and walk.env_steps == walks.EXPERT_EPISODES * 30
    assert walk.decisions < walk.env_steps  # skills of several steps, one decision each
    assert unfinished.run_id not in walk.actions
    # kept: read back, not walked again
    assert walks.policy_walks(grid, tmp_path, {(walk.task, walk.actions, 0, walk.env_steps): walk}) == [walk]
    assert [w.actions for w, _ in load_walks(walks.walks_dir(tmp_path))] == [walk.actions]
    # SAC-discrete's policy walks too, one decision per primitive step
    flat = replace(finished, method="sac-discrete")
    folder = runs_dir(tmp_path) / flat.run_id
    folder.mkdir(parents=True)
    (folder / "result.json").write_text("{}")
    primitives = SacDiscrete(8, len(vocab.centroids), SacConfig(hidden=(16,)), seed=0)
    policy_weights_path(folder / "checkpoint.pt").write_bytes(primitives.policy_weights())
    [flat_walk] = walks.policy_walks([flat], tmp_path, {})
    assert flat_walk.actions == f"{walks.POLICY} (robust sac-discrete s0)"
    assert flat_walk.decisions == flat_walk.env_steps == walks.EXPERT_EPISODES * 30


def test_a_final_policy_walk_that_fails_says_so_in_a_line_and_leaves_its_finished_run_standing(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    from sas_ros.experiments import runner

    def gone(runs: list[Any], out: Path) -> None:
        raise RuntimeError("the simulator is gone")

    monkeypatch.setattr(runner, "walk_new_final_policies", gone)
    run = build_grid("paper")[0]
    runner.walk_or_say(run, tmp_path)  # no raise: the run has finished
    assert capsys.readouterr().out.splitlines() == [
        f"{run.run_id}: final policy not walked (RuntimeError: the simulator is gone); `experiments walk` retries"]
