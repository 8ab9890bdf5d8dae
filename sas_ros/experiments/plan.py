"""What a grid costs on this machine, and where it stands: ``experiments plan`` and ``experiments status``.

The estimates come from a row's finished runs on this CPU where it has some, else from rates measured here
by a short calibration (simulator steps/s per maze, SAC-discrete updates/s per network size, SB3 SAC steps/s
at one update per step), cached in ``<out>/runs/calibration.json`` (working data, as the runs are) with the
CPU model, and re-measured when the CPU differs. A pipelined run holds two cores (actor and learner) and takes
the longer of its simulation and its learning; SB3 SAC holds one. Evaluations are counted at full episode
length, so the rates' estimates lean high.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sas_ros.errors import ConfigError
from sas_ros.experiments.grid import TARGET_MEAN_LENGTH, RunSpec, unique_runs
from sas_ros.experiments.layout import STOP, read_curve, read_json, result_path, runs_dir, vocab_path
from sas_ros.experiments.runner import (default_jobs, equal_time_budget, result_segments, run_order, running_run_ids,
                                        worker_cores)
from sas_ros.files import atomic_write
from sas_ros.machine import busy_core_seconds, cpu_model
from sas_ros.rl.run_files import CHECKPOINT_SUMMARY, PROGRESS, checkpoint_summary, checkpoint_wall_s
from sas_ros.sim.mazes import MazeTask, make_env

CALIBRATION = "calibration.json"
CALIBRATION_FORMAT = 3
"""3: update rates of the learner's default matmul kernels (oneDNN's where ``matmul_backend`` auto picks them);
2: SB3 SAC at its worker's cores. Rates of another format are measured again."""
BUSY_CALIBRATION_CORES = 0.25
"""Cores held by other work while calibrating from which ``experiments plan`` says its estimates run high."""
PAIRED_SPEED = 0.75
"""A run's speed beside another in a paired grid (``experiments run --pair``), as a share of its speed alone
(two pipelined 4 x 256 AntMaze runs on Zen 5, a core each: 0.71-0.80, docs/training.md)."""
PIPELINE_OVERHEAD = 1.1
"""Barriers, replay insertion and logging on top of the longer side of a pipelined run."""
PACE_FRACTION = 0.05
"""Share of its budget a running run has done before ``experiments status`` extrapolates its own pace."""
NEXT_SHOWN = 3
"""Runs ``experiments status`` names as the next to start."""


# ---------------------------------------------------------------------------------------------
# Calibration
# ---------------------------------------------------------------------------------------------
def _sim_rate(env_id: str, seconds: float) -> float:
    env = make_env(MazeTask(env_id=env_id, start_cell=None, goal_cell=None))
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    actions = rng.uniform(-1, 1, (4096, *env.action_space.shape)).astype(np.float32)  # type: ignore[misc]
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        _, _, terminated, truncated, _ = env.step(actions[steps % len(actions)])
        steps += 1
        if terminated or truncated:
            env.reset()
    rate = steps / (time.perf_counter() - start)
    env.close()
    return rate


def _update_rate(hidden: tuple[int, ...], batch_size: int, obs_dim: int, seconds: float) -> float:
    import torch  # noqa: PLC0415

    from sas_ros.rl import ReplayBuffer, SacConfig, SacDiscrete  # noqa: PLC0415

    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # a pipelined run's learner, without its second thread's gain (it shares a core)
    try:
        agent = SacDiscrete(obs_dim, 16, SacConfig(hidden=hidden, batch_size=batch_size))
        buf = ReplayBuffer(obs_dim, 10_000)
        rng = np.random.default_rng(0)
        for _ in range(1_000):
            buf.add(rng.normal(size=obs_dim), int(rng.integers(16)), 0.0, 0.99, rng.normal(size=obs_dim))
        for _ in range(3):
            agent.update(buf.sample(batch_size))
        n, start = 0, time.perf_counter()
        while time.perf_counter() - start < seconds:
            agent.update(buf.sample(batch_size))
            n += 1
        return n / (time.perf_counter() - start)
    finally:
        torch.set_num_threads(threads)


def _sb3_rate(env_id: str, hidden: tuple[int, ...], steps: int) -> float:
    import torch  # noqa: PLC0415

    from sas_ros.rl import SacConfig  # noqa: PLC0415
    from sas_ros.rl.baselines import make_flat_env, make_sb3_sac  # noqa: PLC0415

    threads = torch.get_num_threads()
    torch.set_num_threads(worker_cores(default_jobs()))  # what a grid's SB3 run gets
    try:
        env = make_flat_env(MazeTask(env_id=env_id))
        model = make_sb3_sac(env, SacConfig(hidden=hidden, learning_starts=100), seed=0)
        model.learn(total_timesteps=200)  # past learning_starts: every later step makes an update
        start = time.perf_counter()
        model.learn(total_timesteps=steps, reset_num_timesteps=False)
        rate = steps / (time.perf_counter() - start)
        env.close()
        return rate
    finally:
        torch.set_num_threads(threads)


def _needs(runs: list[RunSpec]) -> dict[str, set[Any]]:
    needs: dict[str, set[Any]] = {"sim": set(), "updates": set(), "sb3": set()}
    for run in runs:
        needs["sim"].add(run.task.env_id)
        if run.method == "sac":
            needs["sb3"].add((run.task.env_id, run.agent.hidden))
        else:
            needs["updates"].add((run.agent.hidden, run.agent.batch_size))
    return needs


def _key(value: Any) -> str:  # noqa: ANN401
    return json.dumps(value)


def calibrate(runs: list[RunSpec], out: Path, *, seconds: float = 2.0, sb3_steps: int = 300,
              log: Any = print) -> dict[str, Any]:  # noqa: ANN401
    """Rates for ``runs`` measured on this machine, read from ``out/runs/calibration.json`` where it has
    them for this CPU; what is missing is measured and added."""
    path = runs_dir(out) / CALIBRATION
    cal: dict[str, Any] = {}
    if path.exists():
        try:
            cal = json.loads(path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as err:  # a cache: measure again
            log(f"calibrating again: {path} is not a calibration ({err})")
        cal = cal if isinstance(cal, dict) else {}
    if cal.get("format") != CALIBRATION_FORMAT or cal.get("cpu_model") != cpu_model():
        cal = {"format": CALIBRATION_FORMAT, "cpu_model": cpu_model(), "cores": os.cpu_count(),
               "sim_steps_per_s": {}, "updates_per_s": {}, "sb3_steps_per_s": {}}
    needs = _needs(runs)
    measured = False
    busy, own, started = busy_core_seconds(), time.process_time(), time.monotonic()  # to tell others' share
    obs_dims = {}
    for env_id in sorted(needs["sim"]):
        if env_id not in cal["sim_steps_per_s"]:
            log(f"calibrating: {env_id} simulator steps/s ...")
            cal["sim_steps_per_s"][env_id] = _sim_rate(env_id, seconds)
            measured = True
        obs_dims[env_id] = 31 if env_id.startswith("AntMaze_") else 8
    for hidden, batch in sorted(needs["updates"]):
        key = _key([list(hidden), batch])
        if key not in cal["updates_per_s"]:
            log(f"calibrating: SAC-discrete {'x'.join(map(str, hidden))} updates/s at batch {batch} ...")
            cal["updates_per_s"][key] = _update_rate(hidden, batch, max(obs_dims.values(), default=31), seconds)
            measured = True
    for env_id, hidden in sorted(needs["sb3"]):
        key = _key([env_id, list(hidden)])
        if key not in cal["sb3_steps_per_s"]:
            log(f"calibrating: SB3 SAC steps/s on {env_id} ...")
            cal["sb3_steps_per_s"][key] = _sb3_rate(env_id, hidden, sb3_steps)
            measured = True
    if measured:
        cal["measured_at"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
        cal["other_cores"] = _cores_held_by_others(busy, own, started)  # rates taken beside other work come out low
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(path, json.dumps(cal, indent=1))
    return cal


def _cores_held_by_others(busy: float | None, own: float, started: float) -> float | None:
    """How many cores, on average since ``started`` (``time.monotonic``), were busy with anything but this
    process (other processes, the kernel, the hypervisor's steal); ``busy`` and ``own``: the cores' busy seconds
    (:func:`~sas_ros.machine.busy_core_seconds`) and this process's CPU time then. None where /proc says nothing."""
    now, elapsed = busy_core_seconds(), time.monotonic() - started
    if busy is None or now is None or elapsed <= 0:
        return None
    return max(0.0, (now - busy - (time.process_time() - own)) / elapsed)


# ---------------------------------------------------------------------------------------------
# Estimates
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Estimate:
    """One run's expected wall time and the cores it holds."""

    wall_s: float
    cores: int
    mean_length: float

    @property
    def cpu_hours(self) -> float:
        return self.wall_s * self.cores / 3600.0


def mean_length(run: RunSpec, out: Path, row: list[RunSpec] | None = None) -> float:
    """The env steps per decision to expect of ``run``: as measured by the runs of its ``row`` so far
    (a policy may pick shorter skills than its vocabulary averages), else its vocabulary's mean
    skill length where built, else the paper's target (SaS) or 1."""
    if run.method in ("sac", "sac-discrete"):
        return 1.0
    seen = [m for r in row or [] if (m := steps_per_decision(r, out)) is not None]
    if seen:
        return float(np.mean(seen))
    stats = vocab_path(out, run.vocab).with_suffix(".stats.json") if run.vocab is not None else None
    if stats is not None and stats.exists():
        return float(read_json(stats)["length_mean"])
    return TARGET_MEAN_LENGTH


def steps_per_decision(run: RunSpec, out: Path) -> float | None:
    """Env steps per skill decision of a SaS run so far: at its latest checkpoint, else as archived."""
    summary = runs_dir(out) / run.run_id / CHECKPOINT_SUMMARY
    try:
        meta = json.loads(summary.read_text())
        if meta.get("transitions"):
            return float(meta["step"]) / float(meta["transitions"])
    except (OSError, ValueError, KeyError, TypeError):
        pass
    result = result_path(out, run)
    if result.exists():
        choice = read_json(result).get("skill_choice")
        if choice:
            return float(choice["steps_per_decision"])
    return None


def estimate(run: RunSpec, cal: dict[str, Any], out: Path, runs: list[RunSpec] | None = None, *,
             alone: set[str] | None = None) -> Estimate:
    """Expected wall time of ``run``: the mean of its row's finished runs on this CPU with the cores it will
    hold (:func:`measured_wall_s`), else from the calibration (an equal-time run: its reference's, or the wall
    time it trains for once that run has finished), at the steps per decision its row has shown so far
    (:func:`mean_length`). With ``alone`` (a paired grid's :func:`~sas_ros.experiments.runner.timing_runs`),
    a run not in it trains beside another on one core, at :data:`PAIRED_SPEED`."""
    est = _alone_estimate(run, cal, out, runs)
    paired = alone is not None and run.run_id not in alone
    if run.equal_time_as is None:
        held = max(1, cal["cores"] // 2) if paired else cal["cores"]  # as run_grid gives them
        seen = measured_wall_s(_row(run, runs), out, cal["cpu_model"], held)
        if seen is not None:
            return Estimate(seen, 1 if paired else est.cores, est.mean_length)
    if not paired:
        return est
    return Estimate(est.wall_s / PAIRED_SPEED, 1, est.mean_length)


def measured_wall_s(row: list[RunSpec], out: Path, cpu: str, cores: int) -> float | None:
    """The mean training wall time of the ``row``'s finished runs that trained on ``cpu`` holding ``cores``
    cores in every segment, else None: a row's own runs foretell its next ones better than the rates, which
    miss what a policy's choices cost (evaluations, episode resets, the learner's pace beside the actor)."""
    walls = []
    for run in row:
        path = result_path(out, run)
        if not path.exists():
            continue
        try:
            result = read_json(path)
            if all(s.get("cpu_model") == cpu and s.get("cores") == cores for s in result_segments(result)):
                walls.append(float(result["train_wall_s"]))
        except (OSError, ValueError, KeyError, TypeError, AttributeError):  # an unreadable result: the rates
            continue
    return float(np.mean(walls)) if walls else None


def _row(run: RunSpec, runs: list[RunSpec] | None) -> list[RunSpec]:
    """The runs of ``runs`` in ``run``'s row of the plan: its group, variant, task and method."""
    key = (run.group, run.variant, run.task.name, run.method)
    return [r for r in runs or [] if (r.group, r.variant, r.task.name, r.method) == key]


def _alone_estimate(run: RunSpec, cal: dict[str, Any], out: Path, runs: list[RunSpec] | None) -> Estimate:
    if run.equal_time_as is not None:
        cores = worker_cores(1)  # it trains alone (run_grid), SB3 SAC's matmuls on all cores
        try:
            return Estimate(equal_time_budget(out, run), cores, 1.0)
        except ConfigError:  # its reference has not finished
            ref = next((r for r in runs or [] if run.takes_time_from(r)), None)
            if ref is not None:
                return Estimate(estimate(ref, cal, out, runs).wall_s, cores, 1.0)  # it trains alone
    task = run.task
    sim = cal["sim_steps_per_s"][task.env_id]
    episodes = (task.budget // task.eval_every) * task.eval_episodes + (task.final_eval_episodes or task.eval_episodes)
    eval_s = episodes * task.max_episode_steps / sim
    if run.method == "sac":
        rate = cal["sb3_steps_per_s"][_key([task.env_id, list(run.agent.hidden)])]
        return Estimate(task.budget / rate + eval_s, 1, 1.0)
    length = mean_length(run, out, _row(run, runs))
    updates = task.budget / length * run.agent.updates_per_transition
    learn_s = updates / cal["updates_per_s"][_key([list(run.agent.hidden), run.agent.batch_size])]
    return Estimate(max(learn_s, task.budget / sim) * PIPELINE_OVERHEAD + eval_s, 2, length)


# ---------------------------------------------------------------------------------------------
# Where a grid stands
# ---------------------------------------------------------------------------------------------
def run_state(run: RunSpec, out: Path) -> tuple[str, int]:
    """('finished' | 'running' | 'started' | 'remaining', primitive steps done as of the last checkpoint)."""
    if result_path(out, run).exists():
        return "finished", run.task.budget
    folder = runs_dir(out) / run.run_id
    steps = _progress_step(folder)
    if run.run_id in running_run_ids(out):
        return "running", steps
    return ("started" if steps else "remaining"), steps


def _running_line(run: RunSpec, steps: int, out: Path, planned: Estimate) -> str:
    """Where a running run stands: its env steps as of the last checkpoint, the training wall time left at
    its pace so far (the plan's estimate until it has a pace worth extrapolating), and its latest evaluation."""
    line = f"running: {run.group} {run.method} s{run.seed} on {run.task.name}, {steps:,} env steps"
    try:
        wall = checkpoint_wall_s(runs_dir(out) / run.run_id)
        if run.equal_time_as is None:
            line += f" of {run.task.budget:,}"
            if steps >= PACE_FRACTION * run.task.budget and wall > 0:
                line += f", ~{_hours((run.task.budget - steps) * wall / steps)} left"
            else:  # warm-up steps train nothing, so an early pace runs far too fast
                line += f", ~{_hours(planned.wall_s * (1 - steps / run.task.budget))} left by the plan"
        else:  # its budget is its reference's wall time
            budget = equal_time_budget(out, run)
            line += f" in {wall:,.0f} s of its reference's {budget:,.0f} s, ~{_hours(max(budget - wall, 0.0))} left"
    except (OSError, ValueError, KeyError, ConfigError):
        pass
    try:
        last = read_curve(runs_dir(out) / run.run_id / PROGRESS)[-1]
        return f"{line}; last evaluation {last['success_rate']:.2f} at {int(last['step']):,}"
    except (OSError, IndexError, KeyError, ValueError):
        return line


def _next_item(run: RunSpec, planned: Estimate, alone: set[str] | None) -> str:
    """A run to start, as ``experiments status`` names it: what it is, whether it trains alone in a paired grid,
    and its estimated wall time."""
    how = "" if alone is None else ("alone, " if run.run_id in alone else "paired, ")
    return f"{run.group} {run.method} s{run.seed} on {run.task.name} ({how}~{_hours(planned.wall_s)})"


def _progress_step(folder: Path) -> int:
    """Steps as of the last checkpoint, else of the last evaluation."""
    try:
        summary = checkpoint_summary(folder)
        if summary is not None:
            return int(summary["step"])
    except (OSError, ValueError, KeyError, TypeError):
        pass
    path = folder / PROGRESS
    if not path.exists():
        return 0
    lines = path.read_text().splitlines()
    return int(float(lines[-1].split(",")[0])) if len(lines) > 1 else 0


def _hours(seconds: float) -> str:
    return f"{seconds / 3600:.1f} h" if seconds >= 3600 else f"{seconds / 60:.0f} min"  # noqa: PLR2004


def plan_text(runs: list[RunSpec], cal: dict[str, Any], out: Path, *, status: bool = False,
              alone: set[str] | None = None) -> str:
    """A row per (group, variant, task, method): seeds, budget, estimated wall per run and CPU-hours; with
    ``status``, the finished/running/remaining counts and the CPU-hours left; with ``alone``, for a paired
    grid (:func:`estimate`)."""
    runs = unique_runs(runs)
    rows: dict[tuple[str, str, str, str], list[RunSpec]] = {}
    for run in runs:
        rows.setdefault((run.group, run.variant, run.task.name, run.method), []).append(run)
    header = ["group", "variant", "task", "method", "seeds", "budget", "steps/decision", "wall/run", "CPU-h"]
    if status:
        header += ["done", "running", "left", "CPU-h left"]
    lines = [header]
    total = left_total = 0.0
    counts = {"finished": 0, "running": 0, "started": 0, "remaining": 0}
    running: list[str] = []
    waiting: dict[str, Estimate] = {}
    for (group, variant, task, method), members in rows.items():
        est = [estimate(r, cal, out, runs, alone=alone) for r in members]
        cpu_h = sum(e.cpu_hours for e in est)
        total += cpu_h
        first = members[0]
        budget = f"{first.task.budget:,}" if first.equal_time_as is None else f"= {first.equal_time_as} wall"
        line = [group, variant, task, method, str(len(members)), budget, f"{est[0].mean_length:.1f}",
                _hours(est[0].wall_s), f"{cpu_h:.1f}"]
        if status:
            states = [run_state(r, out) for r in members]
            left = sum(e.cpu_hours * (1 - min(steps / r.task.budget, 1.0))
                       for e, r, (_, steps) in zip(est, members, states))
            left_total += left
            for state, _ in states:
                counts[state] += 1
            waiting |= {r.run_id: e for r, e, (state, _) in zip(members, est, states)
                        if state in ("started", "remaining")}
            running += [_running_line(r, steps, out, e)
                        for r, e, (state, steps) in zip(members, est, states) if state == "running"]
            line += [str(sum(s == "finished" for s, _ in states)), str(sum(s == "running" for s, _ in states)),
                     str(sum(s in ("started", "remaining") for s, _ in states)), f"{left:.1f}"]
        lines.append(line)
    widths = [max(len(row[i]) for row in lines) for i in range(len(header))]
    text = ["  ".join(cell.ljust(w) for cell, w in zip(row, widths)).rstrip() for row in lines]
    text.append("wall/run: the mean of a row's finished runs on this CPU where it has some, else from the rates")
    text.append(f"total: {len(runs)} runs, {total:.1f} CPU-hours on {cal['cores']} cores "
                f"(~{_hours(total / max(cal['cores'], 1) * 3600)} wall), rates of {cal['cpu_model']} "
                f"measured {cal.get('measured_at', '?')}")
    others = cal.get("other_cores")
    if others is not None and others >= BUSY_CALIBRATION_CORES:
        text.append(f"note: other work held {others:.1f} of the {cal['cores']} cores while calibrating, so the "
                    f"estimates run high; delete runs/{CALIBRATION} and plan again on idle cores")
    if status:
        text.append(f"finished {counts['finished']}, running {counts['running']}, "
                    f"remaining {counts['started'] + counts['remaining']} ({counts['started']} with a checkpoint); "
                    f"{left_total:.1f} CPU-hours left (~{_hours(left_total / max(cal['cores'], 1) * 3600)} wall on "
                    f"{cal['cores']} cores)")
        text += running
        queue = [r for r in run_order(runs, alone) if r.run_id in waiting][:NEXT_SHOWN]
        if queue:
            text.append("next: " + "; ".join(_next_item(r, waiting[r.run_id], alone) for r in queue))
        if (runs_dir(out) / STOP).exists():
            text.append(f"stop requested ({runs_dir(out) / STOP}): no run starts until `experiments run`")
    return "\n".join(text)

