"""Run the grid: its inputs first (:mod:`sas_ros.experiments.inputs`), then every training run in worker
processes.

Each run writes ``<out>/runs/<run_id>/result.json`` last, atomically; a run whose result file
exists is skipped, and an interrupted run resumes from the trainer's checkpoint in its folder. A finished
run is then archived for git (:mod:`sas_ros.experiments.archive`), and its final policy walked from the start
cell (:mod:`sas_ros.experiments.walks`).
"""

from __future__ import annotations

import json
import math
import os
import time
import traceback
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from functools import partial
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np

from sas_ros.errors import ConfigError, TrainingStoppedError
from sas_ros.experiments.archive import archive_finished, archive_or_say, archive_run
from sas_ros.experiments.geometry import maze_task
from sas_ros.experiments.grid import RunSpec, TaskSpec, unique_runs
from sas_ros.experiments.inputs import ensure_vocab, release_demos, run_skills
from sas_ros.experiments.layout import (POSITIONS, RESULT, RUNNING, SEGMENTS, STOP, archive_dir, read_curve,
                                        read_json, result_path, runs_dir, write_json)
from sas_ros.experiments.recording import PositionLog, positions_from_sb3_buffer
from sas_ros.experiments.walks import walk_new_final_policies
from sas_ros.machine import cpu_model
from sas_ros.rl.run_files import CHECKPOINT, PROGRESS, SB3_CHECKPOINT, SB3_REPLAY, checkpoint_wall_s
from sas_ros.runtime.process import die_with_parent


# ---------------------------------------------------------------------------------------------
# One run (in a worker process)

def _time_calls(fn: Callable[[], Any], n: int = 300) -> float:
    fn()
    start = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - start) / n * 1e3


def training_goal_hits(run_dir: Path, method: str) -> int:
    """Training episodes that reached the goal (transitions with a positive reward in the replay buffer)."""
    if method == "sac":
        from stable_baselines3.common.save_util import load_from_pkl  # noqa: PLC0415

        buffer = load_from_pkl(run_dir / SB3_REPLAY)
        n = buffer.buffer_size if buffer.full else buffer.pos
        return int((buffer.rewards[:n] > 0).sum())
    from sas_ros.rl.sac_discrete import SacDiscrete  # noqa: PLC0415

    _, replay, _ = SacDiscrete.load_with_extra(run_dir / CHECKPOINT, device="cpu")
    return 0 if replay is None else replay.rewarded()


def equal_time_budget(out: Path, run: RunSpec) -> float:
    """The training wall time of the finished run an equal-compute baseline takes it from: the run of
    ``run.equal_time_as`` in ``run.equal_time_group`` on its task with its seed (:meth:`RunSpec.takes_time_from`)."""
    walls = {}
    for folder in (archive_dir(out), runs_dir(out)):  # a working copy wins over its archive
        for path in folder.glob(f"{run.task.name}__{run.equal_time_as}__*__s{run.seed}/{RESULT}"):
            result = read_json(path)
            if result["spec"]["group"] == run.equal_time_group:
                walls[result["run_id"]] = float(result["train_wall_s"])
    if not walls:
        msg = (f"{run.run_id}: no finished {run.equal_time_group} run of {run.equal_time_as} on {run.task.name} "
               f"with seed {run.seed} to take its wall time from (it runs first)")
        raise ConfigError(msg)
    return float(np.mean(list(walls.values())))


def default_jobs() -> int:
    """Workers a grid runs on by default: one per two cores, since a pipelined run holds two."""
    return max(1, (os.cpu_count() or 1) // 2)


def worker_cores(jobs: int) -> int:
    """The cores each of ``jobs`` workers holds."""
    return max(1, (os.cpu_count() or 1) // jobs)


def running_run_ids(out: Path) -> list[str]:
    """The runs under ``out/runs`` whose worker is alive: its :data:`RUNNING` marker names a live pid, of a
    process started before the marker was written (not one that got the pid of a worker killed since)."""
    alive = []
    for marker in sorted(runs_dir(out).glob(f"*/{RUNNING}")):
        try:
            info = json.loads(marker.read_text())
            pid, written = int(info["pid"]), float(info.get("started", math.inf))
            os.kill(pid, 0)
        except (OSError, ValueError, KeyError, TypeError):
            continue
        started = _process_start_time(pid)
        if started is None or started <= written + 1.0:
            alive.append(marker.parent.name)
    return alive


def _process_start_time(pid: int) -> float | None:
    """When process ``pid`` started (Unix time), from /proc; None where /proc does not say."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        boot = next(float(line.split()[1]) for line in Path("/proc/stat").read_text().splitlines()
                    if line.startswith("btime "))
    except (OSError, IndexError, StopIteration, ValueError):
        return None
    return boot + int(fields[19]) / os.sysconf("SC_CLK_TCK")  # field 22 of stat: start time in clock ticks


def request_stop(out: Path) -> Path:
    """Ask the grid running in ``out`` to checkpoint its running runs and stop (:data:`STOP`)."""
    path = runs_dir(out) / STOP
    path.parent.mkdir(parents=True, exist_ok=True)
    path.touch()
    return path


def _start_segment(run_dir: Path, method: str, matmuls: str | None, cores: int) -> list[dict[str, Any]]:
    """Append this start's line to :data:`SEGMENTS`; the run's segments so far, each with the CPU model it ran
    on, the cores it held, its learner's matmul kernels (``matmuls``: SaS and SAC-discrete) and its span of
    training wall time (the last one's ``to_wall_s`` is None until it ends)."""
    path = run_dir / SEGMENTS
    lines = path.read_text().splitlines() if path.exists() else []
    starts = [json.loads(line) for line in lines if line.strip()]
    now = {"cpu_model": cpu_model(), "cores": cores, "from_wall_s": checkpoint_wall_s(run_dir),
           "started": time.time(), **({"matmuls": matmuls} if matmuls is not None else {})}
    with path.open("a") as f:
        f.write(json.dumps(now) + "\n")
    starts.append(now)
    # a segment ends at the checkpoint the next one resumed from; its work past that checkpoint was redone
    kept = [s for i, s in enumerate(starts) if all(s["from_wall_s"] < t["from_wall_s"] for t in starts[i + 1:])]
    return [{**s, "to_wall_s": nxt["from_wall_s"]} for s, nxt in zip(kept, kept[1:])] + [{**kept[-1], "to_wall_s": None}]


def result_segments(result: dict[str, Any]) -> list[dict[str, Any]]:
    """A finished run's segments (:func:`_start_segment`), or for a run from before them one of its CPU and cores."""
    return result.get("segments") or [{"cpu_model": result.get("cpu_model"), "cores": result.get("cores")}]


def run_cpu_models(result: dict[str, Any]) -> set[str]:
    """The CPU models a finished run trained on: every segment's, or for runs without segments its one."""
    return {str(s["cpu_model"]) for s in result_segments(result)}


def execute(run: RunSpec, out: Path, *, cores: int = 1) -> dict[str, Any]:
    """Train ``run`` (resuming from its checkpoint if one exists) on ``cores`` cores and write its result file."""
    marker = runs_dir(out) / run.run_id / RUNNING
    write_json(marker, {"pid": os.getpid(), "started": time.time()})
    try:
        return _execute(run, out, cores)
    finally:
        marker.unlink(missing_ok=True)


def _execute(run: RunSpec, out: Path, cores: int) -> dict[str, Any]:
    import torch  # noqa: PLC0415

    # SB3 SAC's matmuls take the worker's cores (an equal-time budget is the wall of a SaS run that used
    # them); a pipelined run gives its learner threads itself and keeps a core for its actor.
    torch.set_num_threads(cores if run.method == "sac" else 1)
    from sas_ros.config import TrainConfig  # noqa: PLC0415
    from sas_ros.sim.mazes import reset_options  # noqa: PLC0415

    run_dir = runs_dir(out) / run.run_id
    run_dir.mkdir(parents=True, exist_ok=True)
    task = maze_task(run.task)
    budget = run.task.budget
    sac = run.agent.sac_config(buffer_size=min(max(budget, 1_000), run.agent.buffer_size))
    max_wall_s = equal_time_budget(out, run) if run.equal_time_as is not None else None
    train = TrainConfig(total_steps=budget, max_wall_s=max_wall_s, eval_every=run.task.eval_every,
                        eval_episodes=run.task.eval_episodes, final_eval_episodes=run.task.final_eval_episodes,
                        checkpoint_every=max(budget // 4, 1), seed=run.seed, log_dir=str(run_dir),
                        stop_file=str(runs_dir(out) / STOP), progress_bar=False, tensorboard=False)
    limit = max(1, int(run.record_fraction * budget))
    positions = run_dir / POSITIONS
    if run.method == "sac":
        matmuls = None
    else:
        from sas_ros.rl.sac_discrete import onednn_matmuls  # noqa: PLC0415

        matmuls = "onednn" if onednn_matmuls(sac.device, sac.matmul_backend, sac.matmul_dtype) else "torch"
    segments = _start_segment(run_dir, run.method, matmuls, cores)
    extra: dict[str, Any] = {}
    if run.method == "sac":
        from stable_baselines3 import SAC  # noqa: PLC0415

        from sas_ros.rl.baselines import make_flat_env, train_sb3_sac  # noqa: PLC0415

        train_sb3_sac(task, sac, train, resume=True)
        wall = checkpoint_wall_s(run_dir)  # resumed runs' time included
        if not positions.exists():
            obs_dim = int(make_flat_env(task).observation_space.shape[0])  # type: ignore[index]
            xy = positions_from_sb3_buffer(run_dir / SB3_REPLAY, limit, slice(obs_dim - 4, obs_dim - 2))
            np.save(positions, xy.astype(np.float32))
        env = make_flat_env(task)
        obs, _ = env.reset(seed=0)
        model = SAC.load(run_dir / SB3_CHECKPOINT, device="cpu")
        extra["inference_ms_per_decision"] = _time_calls(lambda: model.predict(obs, deterministic=True))
        extra["mean_skill_length"] = 1.0
        env.close()
    else:
        from sas_ros.rl.actor import MazeSkillEnv  # noqa: PLC0415
        from sas_ros.rl.pipeline import PipelineTrainer  # noqa: PLC0415
        from sas_ros.rl.policy import SkillPolicy  # noqa: PLC0415

        skills = run_skills(out, run)
        eval_env = MazeSkillEnv.of(task, skills)
        # a worker of one core keeps its learner at one thread: a second would wait on the other run's processes
        trainer = PipelineTrainer(MazeSkillEnv.of(task, skills, record_positions=True), sac, train,
                                  make_eval_env=eval_env, reset_options=reset_options(task), resume=True,
                                  thread_choices=(1,) if cores == 1 else None)
        try:
            trainer.on_positions = log = PositionLog(positions, limit, resume_step=trainer.state["step"])
            wall = trainer.run()[-1]["wall_s"]  # resumed runs' time included
            log.finish()
            policy = SkillPolicy.from_weights(trainer.agent.policy_weights())
        finally:
            trainer.close()
        env = eval_env()
        obs, _ = env.reset(seed=0, options=reset_options(task))
        extra["inference_ms_per_decision"] = _time_calls(lambda: policy.act(obs))
        env.close()
        extra["mean_skill_length"] = float(np.mean([len(a) for a in eval_env.skills]))
    extra["train_goal_hits"] = training_goal_hits(run_dir, run.method)
    curve = read_curve(run_dir / PROGRESS)
    result = {"run_id": run.run_id, "spec": run.to_dict(), "final": curve[-1], "curve": curve,
              "train_wall_s": wall, "max_wall_s": max_wall_s, "cpu_model": cpu_model(), "cores": cores,
              "segments": [{**s, "to_wall_s": wall if s["to_wall_s"] is None else s["to_wall_s"]} for s in segments],
              **extra}
    write_json(run_dir / RESULT, result)
    archive_or_say(run.run_id, partial(archive_run, out, run))
    walk_or_say(run, out)
    return result


def walk_or_say(run: RunSpec, out: Path) -> None:
    """Walk a finished run's final policy from the start cell (:func:`walk_new_final_policies`) while its weights
    are at hand, or say in one line why not: the result stands without it, and `experiments walk` retries."""
    try:
        walk_new_final_policies([run], out)
    except Exception as err:  # noqa: BLE001 - the run has finished whatever its walk does
        print(f"{run.run_id}: final policy not walked ({type(err).__name__}: {err}); "  # noqa: T201
              "`experiments walk` retries", flush=True)


def _worker(run: RunSpec, out: str, cores: int) -> tuple[str, float, str | None]:
    start = time.perf_counter()
    try:
        result = execute(run, Path(out), cores=cores)
    except TrainingStoppedError as err:
        return run.run_id, time.perf_counter() - start, f"stopped: {err}"
    except Exception:  # noqa: BLE001 - report and go on with the other runs
        return run.run_id, time.perf_counter() - start, traceback.format_exc()
    return run.run_id, time.perf_counter() - start, f"success {result['final']['success_rate']:.2f}"


# ---------------------------------------------------------------------------------------------
# The grid

def next_ready(queue: list[RunSpec], running: list[RunSpec]) -> RunSpec | None:
    """The first run of ``queue`` whose equal-time reference is neither queued nor running, so that a baseline
    starts once the SaS run it takes its wall time from has finished; ``None`` while every queued run waits on
    a running one."""
    waiting = queue + running
    ready = next((r for r in queue if not any(r.takes_time_from(w) for w in waiting)), None)
    return ready if ready is not None or running else queue[0]


def timing_runs(runs: list[RunSpec]) -> set[str]:
    """The ids of ``runs`` whose wall time is a budget or spends one: the equal-compute baselines and the SaS
    runs they take their wall time from. They run alone, so that both sides of such a budget have the machine."""
    return {r.run_id for r in runs if r.equal_time_as is not None or any(o.takes_time_from(r) for o in runs)}


def next_start(queue: list[RunSpec], running: list[RunSpec], alone: set[str]) -> RunSpec | None:
    """The run to start beside ``running`` in a paired grid (:func:`run_grid`'s ``pair``): the next ready one
    (:func:`next_ready`), unless it or a running run is in ``alone`` (:func:`timing_runs`), which waits until
    the machine is free; None while nothing can start."""
    run = next_ready(queue, running)
    if run is None or not running:
        return run
    return None if run.run_id in alone or any(r.run_id in alone for r in running) else run


def run_order(runs: list[RunSpec], alone: set[str] | None = None) -> list[RunSpec]:
    """The order a grid starts ``runs`` in: by :attr:`RunSpec.priority`, in grid order within one. In a paired
    grid (``alone``: :func:`timing_runs`) a rank's runs that train alone go first, so that the free runs after
    them pair up and a core idles only where a rank ends, not after every seed."""
    if alone is None:
        return sorted(runs, key=lambda r: r.priority)
    return sorted(runs, key=lambda r: (r.priority[0], r.run_id not in alone, *r.priority[1:]))


def run_grid(runs: list[RunSpec], out: Path, *, jobs: int | None = None, pair: bool = False,
             grid: list[RunSpec] | None = None, tasks: dict[str, TaskSpec] | None = None) -> dict[str, Any]:
    """Prepare vocabularies, then train every unfinished run on ``jobs`` workers (default: half the cores).

    A vocabulary's demonstrations are those of its source task: a run's task of that name, else ``tasks``'s
    (:func:`sas_ros.experiments.grid.grid_tasks`; by default the main grid's tasks).

    With ``pair``, two runs train side by side on half the cores each, except the runs whose wall time is a
    budget or spends one (:func:`timing_runs` of ``grid``, by default ``runs``), which train alone on all of them.
    While ``runs/stop`` (:data:`STOP`) exists, running runs checkpoint and stop and no run starts; one left from
    before is removed first, since this call asks to run. Returns counts (``total``, ``skipped``, ``ran``,
    ``failed``, ``stopped``: the runs stopped at a checkpoint or never started; ``deferred``: bfloat16 runs left
    for a CPU that has it natively) and ``seconds``.
    """
    from sas_ros.experiments.grid import TASKS  # noqa: PLC0415

    start = time.perf_counter()
    if pair and jobs is not None:
        msg = "pair sets the workers itself (two, or one for a run that trains alone): give no jobs"
        raise ConfigError(msg)
    jobs = 2 if pair else jobs or default_jobs()
    alone = timing_runs(unique_runs(grid if grid is not None else runs)) if pair else set()
    tasks = {**(TASKS if tasks is None else tasks), **{r.task.name: r.task for r in runs}}
    todo_all = unique_runs(runs)
    vocabs = {r.vocab.name: r.vocab for r in todo_all if r.vocab is not None}
    for vocab in sorted(vocabs.values(), key=lambda v: v.source_task):  # one read of each bag
        ensure_vocab(out, vocab, tasks)
    release_demos()
    archive_finished(out, todo_all)  # the vocabularies, and runs that finished under an older runner
    todo = [r for r in todo_all if not result_path(out, r).exists()]
    skipped = len(todo_all) - len(todo)
    deferred = _deferred_on_this_cpu(todo)
    todo = [r for r in todo if r.run_id not in deferred]
    workers = "2 process(es), side by side except the runs whose wall time is a budget" if pair else f"{jobs} process(es)"
    print(f"{len(todo_all)} runs: {skipped} finished (skipped), {len(todo)} to run on {workers}", flush=True)  # noqa: T201
    if deferred:
        print(f"{len(deferred)} bfloat16 runs deferred: this CPU emulates bfloat16 (tens of times slower than "  # noqa: T201
              "float32); they run on one with AMX or AVX512-BF16", flush=True)
    queue = run_order(todo, alone if pair else None)
    stop = runs_dir(out) / STOP
    if stop.exists():
        stop.unlink()
        print(f"removed {stop}, a stop request from before", flush=True)  # noqa: T201
    failed: list[str] = []
    stopped: list[str] = []
    done = 0
    if queue:
        # die_with_parent: a killed runner must not leave workers writing into run directories
        with ProcessPoolExecutor(max_workers=min(jobs, len(queue)), mp_context=get_context("spawn"),
                                 initializer=die_with_parent) as pool:
            running: dict[Future[tuple[str, float, str | None]], RunSpec] = {}
            while queue or running:
                if stop.exists() and not running:
                    break
                while (queue and len(running) < jobs and not stop.exists()
                       and (run := next_start(queue, list(running.values()), alone)) is not None):
                    queue.remove(run)
                    cores = worker_cores(1 if run.run_id in alone else jobs)
                    running[pool.submit(_worker, run, str(out), cores)] = run
                finished, _ = wait(running, return_when=FIRST_COMPLETED)
                for fut in finished:
                    del running[fut]
                    run_id, seconds, note = fut.result()
                    done += 1
                    if note is not None and note.startswith("stopped"):
                        stopped.append(run_id)
                        print(f"[{done}/{len(todo)}] {run_id}: {seconds:.0f} s, {note}", flush=True)  # noqa: T201
                        continue
                    ok = note is not None and note.startswith("success")
                    if not ok:
                        failed.append(run_id)
                    print(f"[{done}/{len(todo)}] {run_id}: {seconds:.0f} s, "  # noqa: T201
                          f"{note if ok else 'FAILED'}", flush=True)
                    if not ok:
                        print(note, flush=True)  # noqa: T201
    stopped += [r.run_id for r in queue]
    if stopped:
        print(f"stopped on request ({stop}): {len(stopped)} runs left; `experiments run` goes on", flush=True)  # noqa: T201
    seconds = time.perf_counter() - start
    return {"total": len(todo_all), "skipped": skipped, "ran": len(todo) - len(failed) - len(stopped),
            "failed": failed, "stopped": stopped, "deferred": deferred, "seconds": seconds}


def _deferred_on_this_cpu(runs: list[RunSpec]) -> list[str]:
    """The ids of ``runs`` that train in bfloat16 matmuls where this CPU would emulate them."""
    from sas_ros.rl import bfloat16_emulated  # noqa: PLC0415

    wanted = [r.run_id for r in runs if r.method != "sac" and r.agent.matmul_dtype == "bfloat16"]
    return wanted if wanted and bfloat16_emulated("cpu") else []
