"""The paper grid, the planner's estimates and `experiments status` (no training: fixed rates)."""

from __future__ import annotations

import json
from dataclasses import replace
import os
from pathlib import Path

import numpy as np
import pytest

from sas_ros.data.demos import Demonstrations, Episode
from sas_ros.experiments.grid import PAPER_AGENT, RunSpec, build_grid
from sas_ros.experiments.plan import CALIBRATION, _hours, calibrate, estimate, plan_text, run_state
from sas_ros.experiments.inputs import vocabulary_of_mean_length
from sas_ros.experiments.layout import RUNNING, runs_dir, vocab_path
from sas_ros.experiments.runner import request_stop
from sas_ros.skills import VocabConfig, build_vocabulary
from sas_ros.rl.run_files import SB3_WALL

CAL = {"format": 1, "cpu_model": "test CPU", "cores": 2, "measured_at": "now",
       "sim_steps_per_s": {"AntMaze_UMaze-v5": 2000.0, "AntMaze_Medium-v5": 2000.0, "PointMaze_Large-v3": 8000.0},
       "updates_per_s": {"[[256, 256, 256, 256], 256]": 50.0, "[[256, 256], 256]": 125.0,
                         "[[128, 128], 256]": 300.0},
       "sb3_steps_per_s": {'["AntMaze_UMaze-v5", [256, 256, 256, 256]]': 40.0}}


def _run(group: str, method: str, variant: str | None = None) -> RunSpec:
    return next(r for r in build_grid("paper") if r.group == group and r.method == method
                and (variant is None or r.variant == variant))


def test_the_paper_grid_has_the_issue_rows_with_distinct_ids() -> None:
    grid = build_grid("paper")
    assert len({r.run_id for r in grid}) == len(grid)
    umaze = [r for r in grid if r.group == "paper" and r.task.name == "antmaze-umaze-diverse"]
    assert {r.method for r in umaze} == {"sas-dist", "sas-freq"} and len(umaze) == 10
    assert all(r.agent == PAPER_AGENT and r.task.budget >= 2_000_000 and r.task.final_eval_episodes == 100
               for r in umaze)
    assert PAPER_AGENT.hidden == (256,) * 4 and PAPER_AGENT.updates_per_transition == 1
    assert PAPER_AGENT.target_entropy_scale == -1.0
    medium = [r for r in grid if r.group == "paper" and r.task.name == "antmaze-medium-diverse"]
    assert {r.method for r in medium} == {"sas-dist"} and len(medium) >= 3
    baselines = [r for r in grid if r.group == "baselines"]
    assert {(r.method, r.equal_time_as is not None) for r in baselines} == {
        ("sac", True), ("sac", False), ("sac-discrete", True), ("sac-discrete", False)}
    assert all(r.task.budget >= 200_000 for r in baselines)
    # D4RL's ant has its own flat baselines, at the CPU time of its own SaS-dist rows
    d4rl = [r for r in grid if r.group == "d4rl-ant" and r.equal_time_as]
    assert {(r.method, r.task.name, r.seed) for r in d4rl} == {
        (m, "antmaze-umaze-d4rl", s) for m in ("sac", "sac-discrete") for s in range(3)}
    assert all(r.equal_time_group == "d4rl-ant" for r in d4rl)
    assert all(r.equal_time_group == "paper" for r in baselines)
    # every run that borrows a wall time borrows it from one SaS run, its seed's, which runs before it
    for run in (r for r in grid if r.equal_time_as):
        refs = [r for r in grid if run.takes_time_from(r)]
        assert len(refs) == 1 and refs[0].seed == run.seed and refs[0].method == run.equal_time_as
        assert refs[0].group == run.equal_time_group and refs[0].priority < run.priority


def test_the_release_returns_rows_are_labelled_variants_beside_the_defaults() -> None:
    grid = build_grid("paper")
    release = [r for r in grid if r.agent.authors_release_returns]
    assert {r.group for r in release} == {"agent-size", "robust", "returns", "exploration", "time-limit",
                                          "d4rl-ant"}
    assert all(r.run_id.endswith(f"-release__s{r.seed}") and "release" in r.variant for r in release)
    # the paper rows keep Σ γ^t r_t and γ^L, and their ids (their checkpoints are keyed by them)
    paper = _run("paper", "sas-dist")
    assert not paper.agent.authors_release_returns
    assert paper.run_id == ("antmaze-umaze-diverse__sas-dist__antmaze-umaze-diverse-dist-len10__b2000000"
                            "__te-1-a1-u1-h256x256x256x256__s0")
    umaze = [r for r in release if r.group == "returns"]
    assert {(r.method, r.agent.hidden) for r in umaze} == {("sas-dist", PAPER_AGENT.hidden),
                                                          ("sas-freq", PAPER_AGENT.hidden)}
    # the exploration variant: the same, but a target entropy above zero and the tuned α₀
    explores = [r for r in release if r.group == "exploration"]
    assert {(r.method, r.seed) for r in explores} == {(m, s) for m in ("sas-dist", "sas-freq") for s in range(3)}
    assert all(r.agent == replace(umaze[0].agent, target_entropy_scale=0.2, initial_alpha=0.05)
               and r.task == umaze[0].task and r.priority[0] == umaze[0].priority[0] for r in explores)
    # the time-limit variant: the exploration agent on the same task with D4RL's 70 s per episode
    longer = [r for r in release if r.group == "time-limit"]
    assert {(r.method, r.seed) for r in longer} == {(r.method, r.seed) for r in explores}
    assert all(r.agent == explores[0].agent and r.task == replace(umaze[0].task, name=r.task.name,
                                                                  max_episode_steps=1400)
               and r.vocab in {e.vocab for e in explores} for r in longer)
    # the D4RL-ant variant: the exploration agent on the same mazes, cells and step limits with D4RL's ant, and
    # vocabularies of its own demonstrations; UMaze as the exploration rows, Medium as the paper's SaS-dist rows
    d4rl = [r for r in release if r.group == "d4rl-ant" and r.equal_time_as is None]  # its SaS rows
    medium = [r for r in grid if r.group == "paper" and r.task.name == "antmaze-medium-diverse"]
    assert {(r.task.env_id, r.method, r.seed) for r in d4rl} == (
        {("AntMaze_UMaze_D4RL-v5", r.method, r.seed) for r in explores}
        | {("AntMaze_Medium_D4RL-v5", r.method, r.seed) for r in medium})
    assert all(r.agent == explores[0].agent and r.vocab is not None and r.vocab.source_task == r.task.name
               and r.task == replace((umaze if "UMaze" in r.task.env_id else medium)[0].task, name=r.task.name,
                                     env_id=r.task.env_id) for r in d4rl)


def test_estimates_follow_the_rates(tmp_path: Path) -> None:
    grid = build_grid("paper")
    sas = estimate(_run("paper", "sas-dist"), CAL, tmp_path)
    # learner-bound: 2M steps / L 10 = 200k updates at 50/s = 4000 s, x 1.1, plus 20 x 10 + 100 evaluation
    # episodes of 700 steps at 2000 steps/s
    assert sas.cores == 2 and sas.wall_s == pytest.approx(4000 * 1.1 + 300 * 700 / 2000)
    fixed = estimate(_run("baselines", "sac", "200k steps"), CAL, tmp_path)
    assert fixed.cores == 1 and fixed.wall_s == pytest.approx(200_000 / 40 + (10 * 10 + 100) * 700 / 2000)
    baseline = _run("baselines", "sac-discrete", "equal CPU time")
    assert estimate(baseline, CAL, tmp_path, grid).wall_s == sas.wall_s
    # once its SaS run has finished, the wall time it took
    ref = next(r for r in grid if baseline.takes_time_from(r))
    folder = runs_dir(tmp_path) / ref.run_id
    folder.mkdir(parents=True)
    (folder / "result.json").write_text(json.dumps({"run_id": ref.run_id, "spec": ref.to_dict(),
                                                    "train_wall_s": 1234.0}))
    assert estimate(baseline, CAL, tmp_path, grid).wall_s == 1234.0


def test_a_paired_grid_estimates_its_free_runs_on_one_core_at_the_paired_speed(tmp_path: Path) -> None:
    from sas_ros.experiments.plan import PAIRED_SPEED
    from sas_ros.experiments.runner import timing_runs

    grid = build_grid("paper")
    alone = timing_runs(grid)
    free, tied = _run("paper", "sas-freq"), _run("paper", "sas-dist")
    assert free.run_id not in alone and tied.run_id in alone
    by_itself = estimate(free, CAL, tmp_path, grid)
    paired = estimate(free, CAL, tmp_path, grid, alone=alone)
    assert paired.cores == 1 and paired.wall_s == pytest.approx(by_itself.wall_s / PAIRED_SPEED)
    assert paired.cpu_hours < by_itself.cpu_hours
    assert estimate(tied, CAL, tmp_path, grid, alone=alone) == estimate(tied, CAL, tmp_path, grid)


def test_estimates_take_the_steps_per_decision_a_row_has_shown(tmp_path: Path) -> None:
    """A policy that settles on one-step skills makes ten times the updates its vocabulary's mean
    length promises: once a run of the row has a checkpoint, its rows' estimates follow it."""
    grid = build_grid("paper")
    row = [r for r in grid if r.group == "paper" and r.method == "sas-dist" and r.task.name == "antmaze-umaze-diverse"]
    before = estimate(row[1], CAL, tmp_path, grid)
    folder = runs_dir(tmp_path) / row[0].run_id
    folder.mkdir(parents=True)
    (folder / "checkpoint.json").write_text(json.dumps({"step": 150_000, "transitions": 100_000}))
    after = estimate(row[1], CAL, tmp_path, grid)
    assert (before.mean_length, after.mean_length) == (10.0, 1.5)
    assert after.wall_s > 5 * before.wall_s
    other = next(r for r in grid if r.group == "paper" and r.method == "sas-freq")
    assert estimate(other, CAL, tmp_path, grid).mean_length == 10.0  # another row keeps its own


def test_estimates_take_the_wall_time_a_row_has_measured_on_this_cpu(tmp_path: Path) -> None:
    """A row's finished runs, on this CPU with the cores a run will hold, foretell its next runs; runs of
    another CPU, of other cores or of another row do not."""
    from sas_ros.experiments.plan import PAIRED_SPEED
    from sas_ros.experiments.runner import timing_runs

    grid = build_grid("paper")
    alone = timing_runs(grid)
    row = [r for r in grid if r.group == "paper" and r.method == "sas-freq" and r.task.name == "antmaze-umaze-diverse"]
    rated = estimate(row[2], CAL, tmp_path, grid, alone=alone)

    def finish(run: RunSpec, wall: float, segments: list[tuple[str, int]]) -> None:
        folder = runs_dir(tmp_path) / run.run_id
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "result.json").write_text(json.dumps({
            "run_id": run.run_id, "spec": run.to_dict(), "train_wall_s": wall,
            "segments": [{"cpu_model": cpu, "cores": cores} for cpu, cores in segments]}))

    finish(row[0], 9000.0, [("test CPU", 1), ("another CPU", 1)])  # partly elsewhere
    finish(row[1], 5000.0, [("test CPU", 2)])  # alone, where this paired row's runs hold one core
    assert estimate(row[2], CAL, tmp_path, grid, alone=alone) == rated
    finish(row[1], 5000.0, [("test CPU", 1), ("test CPU", 1)])
    finish(row[3], 7000.0, [("test CPU", 1)])
    paired = estimate(row[2], CAL, tmp_path, grid, alone=alone)
    assert (paired.wall_s, paired.cores, paired.mean_length) == (6000.0, 1, rated.mean_length)
    assert rated.wall_s != pytest.approx(6000.0)
    # without pairing every run holds both cores, which no finished run of the row did
    assert estimate(row[2], CAL, tmp_path, grid).wall_s == pytest.approx(rated.wall_s * PAIRED_SPEED)
    other = next(r for r in grid if r.group == "returns" and r.method == "sas-freq")
    assert estimate(other, CAL, tmp_path, grid, alone=alone).wall_s != 6000.0  # another row keeps the rates
    text = plan_text(row, CAL, tmp_path, status=True, alone=alone)
    assert "finished 3, running 0, remaining 2" in text
    assert f"{2 * 6000.0 / 3600:.1f} CPU-hours left" in text
    # an equal-compute baseline whose SaS-dist run has not started: that row's measured wall time
    dist = [r for r in grid if r.group == "paper" and r.method == "sas-dist" and r.task.name == row[0].task.name]
    finish(dist[0], 8000.0, [("test CPU", 2)])
    baseline = next(r for r in grid if r.equal_time_as and r.takes_time_from(dist[1]))
    assert estimate(dist[1], CAL, tmp_path, grid, alone=alone).wall_s == 8000.0
    assert estimate(baseline, CAL, tmp_path, grid, alone=alone).wall_s == 8000.0


def test_status_counts_finished_running_and_left(tmp_path: Path) -> None:
    runs = [r for r in build_grid("paper") if r.group == "agent-size"][:3]
    done, running, left = runs
    (runs_dir(tmp_path) / done.run_id).mkdir(parents=True)
    (runs_dir(tmp_path) / done.run_id / "result.json").write_text("{}")
    folder = runs_dir(tmp_path) / running.run_id
    folder.mkdir()
    (folder / RUNNING).write_text(json.dumps({"pid": os.getpid()}))
    (folder / "progress.csv").write_text("step,episodes,success_rate\n100000,3,0.2\n")
    assert run_state(done, tmp_path)[0] == "finished"
    assert run_state(running, tmp_path) == ("running", 100_000)
    assert run_state(left, tmp_path) == ("remaining", 0)
    text = plan_text(runs, CAL, tmp_path, status=True)
    assert "finished 1, running 1, remaining 1" in text
    per_run = estimate(left, CAL, tmp_path).cpu_hours
    assert f"{per_run * 1.5:.1f} CPU-hours left (~" in text  # half of the running run, all of the remaining one
    assert "stop requested" not in text
    assert text.splitlines()[-1] == (f"next: agent-size {left.method} s{left.seed} on {left.task.name} "
                                     f"(~{_hours(estimate(left, CAL, tmp_path).wall_s)})")
    planned = estimate(running, CAL, tmp_path).wall_s
    assert (f"running: agent-size {running.method} s{running.seed} on {running.task.name}, 100,000 env steps of "
            f"{running.task.budget:,}, ~{_hours(planned / 2)} left by the plan; last evaluation 0.20 at 100,000"
            ) in text.splitlines()  # no checkpoint yet, so no pace
    (folder / "checkpoint.json").write_text(json.dumps({"step": 100_000, "wall_s": 600.0}))
    text = plan_text(runs, CAL, tmp_path, status=True)
    assert (f"running: agent-size {running.method} s{running.seed} on {running.task.name}, 100,000 env steps of "
            f"{running.task.budget:,}, ~10 min left; last evaluation 0.20 at 100,000") in text.splitlines()
    # just past warm-up, which trains nothing: the plan's estimate, not 501 steps' pace
    (folder / "checkpoint.json").write_text(json.dumps({"step": 501, "wall_s": 0.5}))
    assert (f"{running.task.budget:,}, ~{_hours(planned * (1 - 501 / running.task.budget))} left by the plan; last"
            in plan_text(runs, CAL, tmp_path, status=True))
    # a marker left by a worker killed long ago, whose pid a later process has now
    (folder / RUNNING).write_text(json.dumps({"pid": os.getpid(), "started": 1.0}))
    assert run_state(running, tmp_path)[0] == "started"
    request_stop(tmp_path)
    assert "stop requested" in plan_text(runs, CAL, tmp_path, status=True).splitlines()[-1]


def test_status_names_the_next_runs_in_the_order_a_paired_grid_starts_them(tmp_path: Path) -> None:
    from sas_ros.experiments.plan import NEXT_SHOWN
    from sas_ros.experiments.runner import run_order, timing_runs

    grid = build_grid("paper")
    alone = timing_runs(grid)
    order = run_order(grid, alone)
    first = order[0]
    (runs_dir(tmp_path) / first.run_id).mkdir(parents=True)
    (runs_dir(tmp_path) / first.run_id / "result.json").write_text("{}")
    cal = {**CAL, "sim_steps_per_s": {**CAL["sim_steps_per_s"], "AntMaze_UMaze_D4RL-v5": 2000.0,
                                      "AntMaze_Medium_D4RL-v5": 2000.0}}
    text = plan_text(grid, cal, tmp_path, status=True, alone=alone)
    [line] = [x for x in text.splitlines() if x.startswith("next: ")]
    named = line.removeprefix("next: ").split("; ")
    assert len(named) == NEXT_SHOWN
    for run, item in zip(order[1:], named):
        how = "alone" if run.run_id in alone else "paired"
        assert item.startswith(f"{run.group} {run.method} s{run.seed} on {run.task.name} ({how}, ~")


def test_status_gives_a_running_equal_time_baseline_its_wall_time_against_its_budget(tmp_path: Path) -> None:
    grid = build_grid("paper")
    sas = next(r for r in grid if r.group == "d4rl-ant" and r.method == "sas-dist" and r.seed == 0)
    baseline = next(r for r in grid if r.method == "sac-discrete" and r.takes_time_from(sas))
    (runs_dir(tmp_path) / sas.run_id).mkdir(parents=True)
    (runs_dir(tmp_path) / sas.run_id / "result.json").write_text(json.dumps(
        {"run_id": sas.run_id, "spec": {"group": sas.group}, "train_wall_s": 3600.0}))
    folder = runs_dir(tmp_path) / baseline.run_id
    folder.mkdir()
    (folder / RUNNING).write_text(json.dumps({"pid": os.getpid()}))
    (folder / "checkpoint.json").write_text(json.dumps({"step": 50_000, "wall_s": 900.0}))
    cal = {**CAL, "sim_steps_per_s": {**CAL["sim_steps_per_s"], sas.task.env_id: 2000.0}}
    text = plan_text([sas, baseline], cal, tmp_path, status=True)
    assert (f"running: d4rl-ant sac-discrete s0 on {baseline.task.name}, 50,000 env steps in 900 s of its "
            "reference's 3,600 s, ~45 min left") in text.splitlines()
    # SB3 SAC's checkpoint keeps its steps and wall time in its own file, before any evaluation
    sb3 = next(r for r in grid if r.method == "sac" and r.takes_time_from(sas))
    folder = runs_dir(tmp_path) / sb3.run_id
    folder.mkdir()
    (folder / RUNNING).write_text(json.dumps({"pid": os.getpid()}))
    (folder / SB3_WALL).write_text(json.dumps({"wall_s": 954.8, "step": 24_774}))
    text = plan_text([sas, sb3], cal, tmp_path, status=True)
    assert (f"running: d4rl-ant sac s0 on {sb3.task.name}, 24,774 env steps in 955 s of its "
            "reference's 3,600 s, ~44 min left") in text.splitlines()


def test_n_max_is_chosen_for_a_mean_length_near_the_target() -> None:
    rng = np.random.default_rng(0)
    directions = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    episodes = [Episode(actions=np.repeat(directions[rng.integers(4, size=30)], 6, axis=0)
                        + rng.normal(0, 0.01, (180, 2)), observations=rng.normal(size=(180, 4))) for _ in range(8)]
    built, tried = vocabulary_of_mean_length(Demonstrations(tuple(episodes)), VocabConfig(k=4, n_min=8), 6.0)
    assert tried and built.config.n_max in tried
    best = min(tried.values(), key=lambda length: abs(length - 6.0))
    assert float(built.stats()["length_mean"]) == best


def test_the_paper_report_puts_finished_runs_beside_the_paper(tmp_path: Path) -> None:
    from sas_ros.experiments.paper_report import PaperReport, write_paper_report

    runs = [r for r in build_grid("paper") if r.group == "paper" and r.task.name == "antmaze-umaze-diverse"
            and r.method == "sas-dist"][:3]
    running = runs.pop()
    folder = runs_dir(tmp_path) / running.run_id  # stopped at 300k: its evaluations and visits so far
    folder.mkdir(parents=True)
    (folder / "progress.csv").write_text("step,success_rate,wall_s,alpha,policy_entropy\n"
                                         "100000,0.0,900.0,0.5,2.0\n300000,0.1,2700.0,0.01,\n")
    np.zeros((10, 2), dtype=np.float32).tofile(folder / "positions.f32")
    for run, success in zip(runs, (1.0, 0.6)):
        folder = runs_dir(tmp_path) / run.run_id
        folder.mkdir(parents=True)
        curve = [{"step": 1_000_000.0, "success_rate": 0.0, "wall_s": 1800.0},
                 {"step": 2_000_000.0, "success_rate": success, "wall_s": 3600.0}]
        (folder / "result.json").write_text(json.dumps({"spec": {}, "curve": curve, "final": curve[-1]}))
        np.save(folder / "positions.npy", np.zeros((10, 2), dtype=np.float32))
    pointmaze = next(r.vocab for r in build_grid("paper") if r.vocab is not None and r.task.env_id.startswith("Point"))
    rng = np.random.default_rng(0)
    pushes = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    episodes = [Episode(actions=np.repeat(pushes[rng.integers(4, size=20)], 5, axis=0),
                        observations=rng.normal(size=(100, 4))) for _ in range(4)]
    vocab = build_vocabulary(Demonstrations(tuple(episodes)), VocabConfig(k=4, n_min=6, n_max=8))
    vocab.save(vocab_path(tmp_path, pointmaze))
    written = write_paper_report(tmp_path)
    text = (tmp_path / "paper.md").read_text()
    skills = f"paper_skills_{pointmaze.name}.png"  # a built vocabulary's skills, executed on its maze
    assert f"![paper_skills_{pointmaze.name}](figures/{skills})" in text
    assert skills in {p.name for p in written}
    assert "paper_agent_antmaze-umaze-diverse.png" in {p.name for p in written}  # the running run's α and entropy
    curves = PaperReport(build_grid("paper"), tmp_path, "paper").curves_of("antmaze-umaze-diverse")
    assert set(curves) == {r.run_id for r in [*runs, running]}  # drawn beside the finished ones
    assert [row["step"] for row in curves[running.run_id]] == [100_000.0, 300_000.0]
    assert "| SaS-dist (paper, paper settings) | antmaze-umaze-diverse | 2,000,000 env steps | 0.80 ± 0.20 (n=2), " \
           "2 of 5 finished | 0.76 ± 0.43 |" in text
    assert "agrees: ours 0.80 (runs: 1.00, 0.60) against the paper's 0.76 (so far: 2 of 5 runs)" in text
    assert "pending: no run finished" in text  # AntMaze-Medium
    assert "| antmaze-umaze-diverse-dist-len10 | not built |" in text  # the skills table, before any vocabulary
    assert {p.name for p in written} >= {"paper.md", "paper_visitation_antmaze-umaze-diverse.png",
                                          "paper_curves_antmaze-umaze-diverse.png"}


def test_the_curves_tell_seeds_apart_by_marker_and_variants_by_line_style() -> None:
    from sas_ros.experiments.paper_report import _look

    row = [r for r in build_grid("paper") if r.group == "paper" and r.task.name == "antmaze-umaze-diverse"
           and r.method == "sas-dist"]
    other = _run("returns", "sas-dist")
    variants = [row[0].variant, other.variant]
    looks = [_look(r, variants) for r in row]
    assert len({look["marker"] for look in looks}) == len(row) == 5
    assert len({(look["color"], look["linestyle"]) for look in looks}) == 1  # one row: one colour, one style
    assert _look(other, variants)["linestyle"] != looks[0]["linestyle"]


def test_a_pipe_in_a_table_cell_stays_in_its_column() -> None:
    from sas_ros.experiments.results import _table

    text = _table(["variant", "n"], [["target entropy 0.2·log|V|", "3"]])
    assert text.splitlines()[2] == "| target entropy 0.2·log\\|V\\| | 3 |"


def test_a_report_never_silently_drops_finished_runs_this_machine_lacks(tmp_path: Path) -> None:
    from sas_ros.errors import SasError
    from sas_ros.experiments.report import write_report
    from sas_ros.experiments.results import RUN_KEY, Report

    grid = build_grid("quick")
    run = grid[0]
    key = [run.group, run.variant, run.task.name, run.method, run.vocab.name if run.vocab else "", run.seed,
           run.task.budget]
    (tmp_path / "runs.csv").write_text(",".join(RUN_KEY) + ",final_success\n" + ",".join(map(str, key)) + ",1.0\n")
    with pytest.raises(SasError, match=r"lists 1 finished runs .* would drop them"):
        write_report(grid, tmp_path, grid_name="quick")
    assert (tmp_path / "runs.csv").read_text().count("\n") == 2  # nothing written
    folder = runs_dir(tmp_path) / run.run_id  # the run here: nothing is lost
    folder.mkdir(parents=True)
    curve = [{"step": 600.0, "success_rate": 1.0, "mean_return": 1.0, "updates": 10.0, "episodes": 2.0,
              "wall_s": 1.0}]
    (folder / "result.json").write_text(json.dumps({"spec": {}, "curve": curve, "final": curve[-1],
                                                    "train_wall_s": 1.0, "inference_ms_per_decision": 0.1,
                                                    "mean_skill_length": 1.0, "train_goal_hits": 1}))
    assert Report(grid, tmp_path, "quick").runs_lost() == []


def test_a_baseline_starts_once_the_sas_run_it_takes_its_time_from_has_finished() -> None:
    from sas_ros.experiments.runner import next_ready

    grid = sorted((r for r in build_grid("paper") if r.group == "d4rl-ant" and r.task.name == "antmaze-umaze-d4rl"),
                  key=lambda r: r.priority)
    dist0, freq0, discrete0, sac0, dist1 = grid[:5]
    assert [(r.method, r.seed) for r in grid[:5]] == [("sas-dist", 0), ("sas-freq", 0), ("sac-discrete", 0),
                                                      ("sac", 0), ("sas-dist", 1)]
    queue = list(grid)
    assert next_ready(queue, []) is dist0
    queue.remove(dist0)
    assert next_ready(queue, [dist0]) is freq0
    queue.remove(freq0)
    # seed 0's baselines wait for SaS-dist s0, so a third worker takes seed 1's SaS-dist
    assert next_ready(queue, [dist0, freq0]) is dist1
    assert next_ready(queue, [freq0]) is discrete0
    assert next_ready([discrete0, sac0], [dist0]) is None
    assert next_ready([discrete0], []) is discrete0  # nothing left to wait on: it runs, and names what it lacks


def test_calibration_is_cached_per_cpu_and_a_corrupt_cache_is_measured_again(tmp_path: Path) -> None:
    run = next(r for r in build_grid("paper") if r.group == "robust" and r.task.name == "pointmaze-large-diverse")
    cache = runs_dir(tmp_path) / CALIBRATION
    cache.parent.mkdir(parents=True)
    cache.write_text('{"format": 1, "sim_steps_')  # not JSON: a hand edit gone wrong
    said: list[str] = []
    cal = calibrate([run], tmp_path, seconds=0.05, log=said.append)
    assert said[0].startswith(f"calibrating again: {cache} is not a calibration")
    assert cal["sim_steps_per_s"][run.task.env_id] > 0 and cal["updates_per_s"]
    assert cal["other_cores"] >= 0.0  # what else held the cores meanwhile (the other test worker, here)
    said.clear()
    assert calibrate([run], tmp_path, seconds=0.05, log=said.append) == json.loads(cache.read_text()) == cal
    assert said == []  # read back, nothing measured


def test_the_plan_says_when_other_work_shared_the_cores_it_was_calibrated_on(tmp_path: Path) -> None:
    runs = [r for r in build_grid("paper") if r.group == "agent-size"][:1]
    note = "note: other work held 1.2 of the 2 cores while calibrating, so the estimates run high"
    assert note in plan_text(runs, {**CAL, "other_cores": 1.2}, tmp_path)
    assert "note:" not in plan_text(runs, {**CAL, "other_cores": 0.1}, tmp_path)
    assert "note:" not in plan_text(runs, CAL, tmp_path)  # a calibration of an older runner does not say
