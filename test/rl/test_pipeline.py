"""The pipelined trainer: deterministic across process layouts, resumable bit for bit, exact simulator snapshots."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

from sas_ros.errors import SasError, TrainingStoppedError
from sas_ros.rl import SacConfig, UpdateSchedule
from sas_ros.rl.actor import MazeSkillEnv, env_snapshot, restore_env
from sas_ros.rl.pipeline import PipelineTrainer
from sas_ros.config import TrainConfig
from sas_ros.sim.mazes import MazeTask, make_env, reset_options

TASK = MazeTask(env_id="PointMaze_UMaze-v3", start_cell=(3, 1), goal_cell=(1, 1), max_episode_steps=150)
SAC = SacConfig(hidden=(32, 32), batch_size=32, learning_starts=40, buffer_size=5_000)


def _skills() -> list[np.ndarray]:
    # eight headings, each held for 6-12 steps: random skills reach the UMaze goal now and then
    angles = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    return [np.tile([[np.cos(a), np.sin(a)]], (6 + 2 * (i % 4), 1)) for i, a in enumerate(angles)]


def _trainer(log_dir: Path, *, total: int = 2_400, actor_process: bool = False, resume: bool = False,
             checkpoint_every: int | None = None, positions: list[np.ndarray] | None = None,
             stop_file: Path | None = None) -> PipelineTrainer:
    cfg = TrainConfig(total_steps=total, eval_every=1_000, eval_episodes=2, checkpoint_every=checkpoint_every,
                      checkpoint_minutes=None, seed=3, log_dir=str(log_dir), progress_bar=False, tensorboard=False,
                      stop_file=None if stop_file is None else str(stop_file))
    return PipelineTrainer(MazeSkillEnv.of(TASK, _skills(), record_positions=positions is not None), SAC, cfg,
                           make_eval_env=MazeSkillEnv.of(TASK, _skills()), reset_options=reset_options(TASK),
                           resume=resume, round_decisions=16, actor_process=actor_process,
                           on_positions=positions.append if positions is not None else None)


def _outcome(trainer: PipelineTrainer, rows: list[dict[str, float]]) -> dict[str, Any]:
    n = len(trainer.buffer)
    return {"actor": trainer.agent.actor.flat.clone(), "critic": trainer.agent.critic.flat.clone(),
            "obs": trainer.buffer.obs[:n].copy(), "reward": trainer.buffer.reward[:n].copy(),
            "updates": trainer.agent.num_updates, "state": dict(trainer.state),
            "rows": [{k: v for k, v in r.items() if k not in ("wall_s", "sps")} for r in rows]}


def _run(trainer: PipelineTrainer) -> dict[str, Any]:
    try:
        return _outcome(trainer, trainer.run())
    finally:
        trainer.close()


def _same(a: dict[str, Any], b: dict[str, Any]) -> None:
    assert torch.equal(a["actor"], b["actor"])
    assert torch.equal(a["critic"], b["critic"])
    np.testing.assert_array_equal(a["obs"], b["obs"])
    np.testing.assert_array_equal(a["reward"], b["reward"])
    assert a["updates"] == b["updates"]
    assert {k: v for k, v in a["state"].items() if k != "wall_s"} == {
        k: v for k, v in b["state"].items() if k != "wall_s"}


def test_actor_process_and_inline_actor_give_the_same_run(tmp_path: Path) -> None:
    positions: list[np.ndarray] = []
    inline = _run(_trainer(tmp_path / "inline"))
    spawned = _run(_trainer(tmp_path / "spawned", actor_process=True, positions=positions))
    _same(inline, spawned)
    assert inline["rows"] == spawned["rows"]
    assert inline["updates"] == UpdateSchedule.of(SAC).due(len(spawned["obs"]))
    assert [r["step"] for r in spawned["rows"]][-1] == spawned["state"]["step"] >= 2_400
    # one (x, y) per primitive step, inside the UMaze (cells of 1 m around the origin)
    xy = np.concatenate(positions)
    assert xy.shape == (spawned["state"]["step"], 2)
    assert np.abs(xy).max() < 2.5


class _Interrupted(Exception):  # noqa: N818 - a stop signal the test raises, not an error
    pass


def test_a_run_killed_after_a_checkpoint_resumes_bit_for_bit(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    whole = _run(_trainer(tmp_path / "whole", checkpoint_every=900))

    real_save = PipelineTrainer.save_checkpoint
    saved: list[int] = []

    def save_then_die(self: PipelineTrainer, start: float) -> None:
        real_save(self, start)
        saved.append(self.state["step"])
        if len(saved) == 2:  # the second periodic checkpoint, mid-episode
            raise _Interrupted

    monkeypatch.setattr(PipelineTrainer, "save_checkpoint", save_then_die)
    first = _trainer(tmp_path / "split", checkpoint_every=900)
    with pytest.raises(_Interrupted):
        first.run()
    first.close()
    monkeypatch.setattr(PipelineTrainer, "save_checkpoint", real_save)
    resumed_trainer = _trainer(tmp_path / "split", checkpoint_every=900, resume=True)
    assert resumed_trainer.resumed and resumed_trainer.state["step"] == saved[1]
    resumed = _run(resumed_trainer)
    _same(whole, resumed)
    # the resumed run's progress.csv is the uninterrupted one's
    assert (tmp_path / "whole" / "progress.csv").read_text().count("\n") == (
        tmp_path / "split" / "progress.csv").read_text().count("\n")


def test_a_stop_file_checkpoints_and_stops_the_run_and_the_resumed_run_goes_on_bit_for_bit(tmp_path: Path) -> None:
    whole = _run(_trainer(tmp_path / "whole"))
    stop = tmp_path / "stop"
    stop.touch()
    first = _trainer(tmp_path / "split", stop_file=stop)
    try:
        with pytest.raises(TrainingStoppedError, match=r"stopped at the checkpoint of step [\d,]+ \(.*stop exists\)"):
            first.run()
    finally:
        first.close()
    assert 0 < json.loads((tmp_path / "split" / "checkpoint.json").read_text())["step"] < 2_400
    stop.unlink()
    _same(whole, _run(_trainer(tmp_path / "split", resume=True, stop_file=stop)))


@pytest.mark.parametrize(("env_id", "cells"), [("PointMaze_UMaze-v3", ((3, 1), (1, 1))),
                                               ("AntMaze_UMaze-v5", ((3, 1), (1, 1)))])
def test_env_snapshot_continues_an_episode_exactly(env_id: str, cells: tuple[Any, Any]) -> None:
    task = MazeTask(env_id=env_id, start_cell=cells[0], goal_cell=cells[1], max_episode_steps=60)
    options = reset_options(task)
    rng = np.random.default_rng(0)
    env, twin = make_env(task), make_env(task)
    try:
        actions = rng.uniform(-1, 1, (60, env.action_space.shape[0])).astype(np.float32)
        env.reset(seed=1, options=options)
        for a in actions[:20]:
            env.step(a)
        snap = env_snapshot(env)
        assert snap is not None
        twin.reset(seed=99, options=options)  # another start: the snapshot must override it
        restore_env(twin, snap)
        for i, a in enumerate(actions[20:]):
            o1, r1, te1, tr1, _ = env.step(a)
            o2, r2, te2, tr2, _ = twin.step(a)
            for key in o1:
                np.testing.assert_array_equal(o1[key], o2[key], err_msg=f"step {i}: {key}")
            assert (r1, te1, tr1) == (r2, te2, tr2)
        assert tr1  # the time limit's count came along: both truncate at step 60
    finally:
        env.close()
        twin.close()


def test_an_actor_that_cannot_start_is_one_error(tmp_path: Path) -> None:
    bad = [np.zeros((3, 8))]  # AntMaze's 8-dim actions for the 2-dim point mass
    cfg = TrainConfig(total_steps=100, log_dir=str(tmp_path), progress_bar=False, tensorboard=False)
    with pytest.raises(SasError, match=r"actor process: ConfigError: skills have action_dim 8"):
        PipelineTrainer(MazeSkillEnv.of(TASK, bad), SAC, cfg, actor_process=True)


def test_a_wall_time_budget_ends_the_run_with_a_final_evaluation(tmp_path: Path) -> None:
    cfg = TrainConfig(total_steps=10_000_000, max_wall_s=1.5, eval_every=1_000_000, eval_episodes=1,
                      final_eval_episodes=2, checkpoint_minutes=None, seed=0, log_dir=str(tmp_path),
                      progress_bar=False, tensorboard=False)
    trainer = PipelineTrainer(MazeSkillEnv.of(TASK, _skills()), SAC, cfg, reset_options=reset_options(TASK),
                              actor_process=False)
    try:
        rows = trainer.run()
    finally:
        trainer.close()
    assert 0 < trainer.state["step"] < cfg.total_steps
    assert rows[-1]["step"] == trainer.state["step"] and rows[-1]["wall_s"] >= 1.5
    assert (tmp_path / "checkpoint.pt").exists()
    assert json.loads((tmp_path / "checkpoint.json").read_text())["step"] == trainer.state["step"]


def test_a_second_learner_thread_only_for_an_agent_slow_enough_to_leave_the_actor_waiting() -> None:
    from sas_ros.rl.pipeline import learner_threads

    assert learner_threads((256, 256, 256, 256)) == 2  # the authors' agent: learner-bound
    assert learner_threads((256, 256)) == learner_threads((128, 128)) == learner_threads((512,)) == 1
