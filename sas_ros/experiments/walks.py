"""Where uniformly random actions take the robot: the policy every run of the grid starts from.

A *walk* steps a grid task (its start cell, goal and episode length) with a uniformly random choice at
every decision: a skill of one of the grid's vocabularies, one of its k-means primitives (SAC-discrete's
action space), or a uniform action of the env's box (SAC's warm-up). Before a sparse reward is first
found, soft Q-learning has nothing but this walk to learn from, so a walk that never leaves the start arm
within an episode says the action space, not the learner, bounds what training can find. For scale, the
scripted expert and each finished run's trained policy walk the same task too.

A walk keeps one result file and its visits binned (:meth:`MazeGeometry.binned`) under
``<out>/archive/walks/``, for git and for the report.
"""

from __future__ import annotations

import functools
import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sas_ros.experiments.geometry import MazeGeometry, Visits, maze_task
from sas_ros.experiments.grid import TaskSpec
from sas_ros.experiments.inputs import run_skills
from sas_ros.experiments.layout import archive_dir, read_json, runs_dir, vocab_path
from sas_ros.files import atomic_write
from sas_ros.machine import cpu_model

WALKS = "walks"
"""Folder of the walks under the archive."""
UNIFORM = "uniform actions"
"""The walk of SAC's warm-up: a uniform action of the env's box at every step."""
PRIMITIVES = "primitives"
"""The walk of SAC-discrete's action space: the k-means primitives of a vocabulary, one per decision."""
EXPERT = "scripted expert (closed loop, no noise)"
"""Not random: the demonstrations' expert from the task's start cell, as a bound on what the task asks for."""
POLICY = "final policy, deterministic"
"""Not random either: a finished run's trained policy, from the task's start cell, as it is evaluated."""
EXPERT_EPISODES = 20
"""The expert's walk is this many episodes long (at most): it varies little from one to the next."""


@dataclass(frozen=True)
class Walk:
    """What one walk measured."""

    task: str
    actions: str
    """A vocabulary's name, ``primitives (<vocabulary>)``, :data:`UNIFORM`, :data:`EXPERT` or a run's policy
    (:func:`policy_walk_name`)."""
    seed: int
    env_steps: int
    decisions: int
    episodes: int
    goal_hits: int
    """Episodes that reached the goal."""
    coverage: float
    """Share of the maze's free cells visited."""
    reach_median_m: float
    """Per episode, the largest distance from the start position; the median over episodes."""
    reach_max_m: float
    upside_down: float | None
    """AntMaze: share of env steps with the torso upside down (its up axis pointing below the horizon)."""
    flipped_episodes: float | None
    """AntMaze: share of episodes in which the ant turned upside down."""
    flip_step_median: float | None
    """AntMaze: median env step of an episode's first upside-down step, over the episodes that flipped."""
    seconds: float
    cpu_model: str
    goal_step_median: float | None = None
    """Median length of the episodes that reached the goal."""

    @property
    def steps_per_decision(self) -> float:
        return self.env_steps / max(self.decisions, 1)


def random_walk(task: TaskSpec, skills: list[np.ndarray] | None, actions: str, *, steps: int, seed: int = 0,
                progress: bool = True, policy: Callable[[np.ndarray], int] | None = None) -> tuple[Walk, Visits]:
    """Step ``task`` for ``steps`` env steps, each decision a uniform choice among ``skills`` (each an
    (L, action_dim) array run open loop), or with ``skills`` None a uniform action of the box per step;
    with ``actions`` :data:`EXPERT`, the scripted expert acts instead; with ``policy`` (the flat
    observation to a skill's index), a trained policy chooses among ``skills``."""
    from tqdm import tqdm  # noqa: PLC0415

    from sas_ros.collection.experts import make_expert  # noqa: PLC0415
    from sas_ros.sim.mazes import flatten_observation, make_env, reset_options  # noqa: PLC0415

    maze = maze_task(task)
    env = make_env(maze)
    options = reset_options(maze)
    rng = np.random.default_rng(seed)
    low, high = env.action_space.low, env.action_space.high  # type: ignore[attr-defined]
    ant = getattr(env.unwrapped, "ant_env", None)
    xy: list[np.ndarray] = []
    reaches: list[float] = []
    flips: list[int] = []
    goal_steps: list[int] = []
    decisions = episodes = hits = upside_down = done = 0
    start = time.perf_counter()
    bar = tqdm(total=steps, desc=f"walk {task.name}: {actions}", unit="step", disable=not progress, leave=False)
    expert = make_expert(env, rng=rng) if actions == EXPERT else None
    obs, _ = env.reset(seed=seed, options=options)
    origin, reach, step, flip = np.asarray(obs["achieved_goal"], dtype=np.float64)[:2], 0.0, 0, None
    if expert is not None:
        expert.reset(obs)
    while done < steps:
        if expert is not None:
            plan = expert.act(obs)[None]
        elif policy is not None and skills:
            plan = skills[policy(flatten_observation(obs))]
        else:
            plan = skills[int(rng.integers(len(skills)))] if skills else rng.uniform(low, high)[None]
        decisions += 1
        for action in plan:
            obs, _, terminated, truncated, info = env.step(action)
            done += 1
            step += 1
            here = np.asarray(obs["achieved_goal"], dtype=np.float64)[:2]
            xy.append(here)
            reach = max(reach, float(np.linalg.norm(here - origin)))
            if ant is not None:
                _, qx, qy, _ = ant.data.qpos[3:7]
                down = 1.0 - 2.0 * (qx * qx + qy * qy) < 0.0  # the torso's z axis, world frame: below the horizon
                upside_down += int(down)
                flip = step if down and flip is None else flip
            if terminated or truncated or done >= steps:
                episodes += 1
                hits += int(bool(info.get("success", False)))
                goal_steps.extend([step] if info.get("success", False) else [])
                reaches.append(reach)
                flips.extend([] if flip is None else [flip])
                obs, _ = env.reset(options=options)
                origin, reach, step, flip = np.asarray(obs["achieved_goal"], dtype=np.float64)[:2], 0.0, 0, None
                if expert is not None:
                    expert.reset(obs)
                break
        bar.update(len(xy) - bar.n)
    bar.close()
    env.close()
    geometry = MazeGeometry(task)
    visits = geometry.binned(Visits.of(np.asarray(xy)))
    walk = Walk(task=task.name, actions=actions, seed=seed, env_steps=done, decisions=decisions, episodes=episodes,
                goal_hits=hits, coverage=geometry.coverage(visits), reach_median_m=float(np.median(reaches)),
                reach_max_m=float(np.max(reaches)), upside_down=None if ant is None else upside_down / done,
                flipped_episodes=None if ant is None else len(flips) / episodes,
                flip_step_median=float(np.median(flips)) if flips else None,
                seconds=time.perf_counter() - start, cpu_model=cpu_model(),
                goal_step_median=float(np.median(goal_steps)) if goal_steps else None)
    return walk, visits


def save_walk(folder: Path, walk: Walk, visits: Visits) -> Path:
    """``<name>.npz`` (the binned visits), then ``<name>.json`` (the walk) last: a walk with its json is whole."""
    folder.mkdir(parents=True, exist_ok=True)
    name = f"{walk.task}__{walk.actions.replace(' ', '-').replace('(', '').replace(')', '')}"
    visits.save(folder / f"{name}.npz")
    return atomic_write(folder / f"{name}.json", json.dumps(asdict(walk), indent=1) + "\n")


def load_walks(folder: Path) -> list[tuple[Walk, Visits]]:
    """Every whole walk in ``folder``, by task and actions."""
    out = []
    for path in sorted(folder.glob("*.json")) if folder.exists() else []:
        out.append((Walk(**read_json(path)), Visits.load(path.with_suffix(".npz"))))
    return out


def walk_sets(vocabs: dict[str, Any]) -> list[tuple[str, list[np.ndarray] | None]]:
    """The action sets to walk for one task: each vocabulary's skills, the primitives of the first, uniform
    actions, and the scripted expert for comparison. ``vocabs`` maps a vocabulary's name to the loaded vocabulary."""
    from sas_ros.rl.skill_env import primitive_skills, skill_actions  # noqa: PLC0415

    sets: list[tuple[str, list[np.ndarray] | None]] = [(name, skill_actions(v)) for name, v in vocabs.items()]
    if vocabs:
        name, first = next(iter(vocabs.items()))
        sets.append((f"{PRIMITIVES} ({name})", primitive_skills(first)))
    sets.append((UNIFORM, None))
    sets.append((EXPERT, None))
    return sets


def walks_dir(out: Path) -> Path:
    return archive_dir(out) / WALKS


def kept_walks(out: Path) -> dict[tuple[str, str, int, int], Walk]:
    """The walks kept under :func:`walks_dir`, by (task, actions, seed, env steps)."""
    return {(w.task, w.actions, w.seed, w.env_steps): w for w, _ in load_walks(walks_dir(out))}


def _policy_walk_key(run: Any, seed: int) -> tuple[str, str, int, int]:  # noqa: ANN401 - a RunSpec
    return run.task.name, policy_walk_name(run), seed, EXPERT_EPISODES * run.task.max_episode_steps


def walk_grid(runs: list[Any], out: Path, *, steps: int, seed: int = 0) -> list[Walk]:
    """Walk every task of ``runs`` with each of :func:`walk_sets` (of its built vocabularies); a walk already
    kept is read back, not repeated. Returns the walks in task order."""
    from sas_ros.skills import Vocabulary  # noqa: PLC0415

    folder = walks_dir(out)
    kept = kept_walks(out)
    walks = []
    tasks = {r.task.name: r.task for r in runs}
    for name, task in tasks.items():
        specs = sorted({r.vocab for r in runs if r.vocab is not None and r.task.name == name}, key=lambda v: v.name)
        vocabs = {s.name: Vocabulary.load(vocab_path(out, s)) for s in specs if vocab_path(out, s).exists()}
        for actions, skills in walk_sets(vocabs):
            n = min(steps, EXPERT_EPISODES * task.max_episode_steps) if actions == EXPERT else steps
            walk = kept.get((name, actions, seed, n))
            if walk is None:
                walk, visits = random_walk(task, skills, actions, steps=n, seed=seed)
                save_walk(folder, walk, visits)
            print(summary(walk), flush=True)  # noqa: T201
            walks.append(walk)
        walks += policy_walks([r for r in runs if r.task.name == name], out, kept, seed=seed)
    return walks


def summary(walk: Walk) -> str:
    """One line of what a walk measured, as ``experiments walk`` prints it."""
    return (f"{walk.task}: {walk.actions}: {walk.episodes} episodes, coverage {walk.coverage:.2f}, reach "
            f"{walk.reach_median_m:.1f} m (median; max {walk.reach_max_m:.1f}), goal hits {walk.goal_hits}"
            + ("" if walk.upside_down is None else f", upside down {walk.upside_down:.0%}"))


def policy_walk_name(run: Any) -> str:  # noqa: ANN401 - a RunSpec
    return f"{POLICY} ({run.group} {run.method} s{run.seed})"


def walk_new_final_policies(runs: list[Any], out: Path, *, seed: int = 0) -> list[Walk]:
    """:func:`policy_walks` of the finished runs of ``runs`` whose final policy has no walk kept yet."""
    kept = kept_walks(out)
    return policy_walks([r for r in runs if _policy_walk_key(r, seed) not in kept], out, kept, seed=seed)


def policy_walks(runs: list[Any], out: Path, kept: dict[tuple[str, str, int, int], Walk], *,
                 seed: int = 0) -> list[Walk]:
    """The deterministic final policy of each finished SaS or SAC-discrete run of ``runs`` whose weights are
    still under runs/, from the start cell for :data:`EXPERT_EPISODES` episodes: where training's result goes."""
    from sas_ros.rl.policy import SkillPolicy  # noqa: PLC0415
    from sas_ros.rl.skill_env import skill_actions  # noqa: PLC0415

    walks = []
    for run in runs:
        folder = runs_dir(out) / run.run_id
        weights = folder / "checkpoint.policy.npz"
        discrete = run.method.startswith("sas-") or run.method == "sac-discrete"
        if not (discrete and (folder / "result.json").exists() and weights.exists()):
            continue
        key = _policy_walk_key(run, seed)
        _, name, _, n = key
        walk = kept.get(key)
        if walk is None:
            policy = SkillPolicy.from_file(weights)
            walk, visits = random_walk(run.task, skill_actions(run_skills(out, run)), name, steps=n, seed=seed,
                                       policy=functools.partial(policy.act, deterministic=True))
            save_walk(walks_dir(out), walk, visits)
        print(summary(walk), flush=True)  # noqa: T201
        walks.append(walk)
    return walks
