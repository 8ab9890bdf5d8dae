"""Large collections of expert demonstrations (``make_demos``): shards on several processes, resumable, as
one rosbag2 bag with its provenance (ROS-free).

Each shard is an expert run of :mod:`sas_ros.collection.collect` written as its own bag; the finished
shards' storage files move into the dataset folder, whose metadata.yaml lists them in order.
"""

from __future__ import annotations

import json
import logging
import os
import platform
import re
import shutil
import signal
import subprocess
import time
import traceback
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import yaml

from sas_ros.collection.collect import (
    CollectConfig,
    EpisodeBagWriter,
    ExpertRunner,
    Rates,
    default_task,
    episode_info,
    process_context,
)
from sas_ros.data.bag import METADATA_KEY, BagWriter, _bagfile_information, _merge_parts, read_metadata
from sas_ros.errors import BagError, ConfigError
from sas_ros.files import atomic_write
from sas_ros.interfaces import BAG_LAYOUT
from sas_ros.machine import cpu_model
from sas_ros.runtime.process import die_with_parent

logger = logging.getLogger(__name__)

DATA_DIR_ENV = "SAS_ROS_DATA"
"""Environment variable naming the folder of collected datasets (default: ``data`` in the working directory)."""
SHARD_EPISODES = 100
"""Default shard size of a collection counted in episodes."""
SHARD_TRANSITIONS = 50_000
"""Default shard size of a collection counted in transitions."""
PROVENANCE_FILE = "provenance.json"
"""The dataset's provenance and counts, readable beside its bag: metadata.yaml's, without the episodes and
each shard's rosbag2 file information."""
DATASET_FORMAT = 1
_WORK_DIR = ".incomplete"
_LOCK_FILE = ".lock"
_SHARD_FILE = re.compile(r"shard_\d{5}\.(mcap|db3)(\.zstd)?")


def default_data_dir() -> Path:
    """``$SAS_ROS_DATA``, else ``data`` (git ignores the repository's ``data/``)."""
    return Path(os.environ.get(DATA_DIR_ENV) or "data")


def dataset_name(config: CollectConfig) -> str:
    """The folder name of a collection: what sets its content, except the amount (which can grow)."""
    name = f"{config.env_id}_{config.mode}_noise{config.noise:g}_seed{config.seed}"
    if config.contact_forces and config.env_id.startswith("AntMaze_"):
        name += "_cfrc"
    if config.max_episode_steps is not None:
        name += f"_T{config.max_episode_steps}"
    return name


@dataclass(frozen=True)
class ShardPlan:
    """One shard of a collection: its quota, and where its sim time and episode numbers start."""

    index: int
    kind: str
    """'episodes' or 'transitions' (whole episodes until at least ``quota`` steps)."""
    quota: int
    first_step: int
    first_episode: int

    @property
    def name(self) -> str:
        return f"shard_{self.index:05d}"


def plan_shards(config: CollectConfig, shard_size: int, max_episode_steps: int) -> list[ShardPlan]:
    """The shards of a collection of ``config.transitions`` (if set) or ``config.episodes``."""
    if shard_size < 1:
        msg = f"shard size must be >= 1, got {shard_size}"
        raise ConfigError(msg)
    kind, total = ("transitions", config.transitions) if config.transitions is not None else ("episodes", config.episodes)
    # every step shard k could hold comes before shard k+1, so time never runs back in the merged bag
    span = shard_size * max_episode_steps if kind == "episodes" else shard_size - 1 + max_episode_steps
    return [
        ShardPlan(k, kind, min(shard_size, total - k * shard_size), k * (span + 1), k * shard_size)
        for k in range(-(-total // shard_size))
    ]


@dataclass(kw_only=True)
class DatasetSummary(Rates):
    """Where a collection stands (running totals while it runs, shards in flight included; ``seconds``: the
    wall time of every session, this one included)."""

    path: Path
    shards: int = 0
    """Shards written (this session and before)."""
    shards_total: int = 0
    collected_shards: int = 0
    """Shards this session wrote."""
    complete: bool = False
    target: dict[str, int] = field(default_factory=dict)


def _collect_shard(
    config: CollectConfig, plan: ShardPlan, work_dir: Path, report: Callable[[int, dict[str, Any]], None],
) -> dict[str, Any]:
    """Simulate one shard into the bag ``work_dir/<shard name>``; its episodes, run info and time."""
    started = time.perf_counter()
    runner = ExpertRunner(config, shard=plan.index)
    path = work_dir / plan.name
    episodes: list[dict[str, Any]] = []
    try:
        with BagWriter(path, storage=config.storage, compression=config.compression) as bag:
            writer = EpisodeBagWriter(bag, runner.info, first_step=plan.first_step, first_episode=plan.first_episode)
            for record in runner.episodes(**{plan.kind: plan.quota}):
                writer.write(record)
                episodes.append(episode_info(record))
                report(plan.index, episodes[-1])
    finally:
        runner.close()
    info = runner.info
    run = {"task": asdict(info.task), "expert": info.expert, "dt": info.dt_ns / 1e9, "obs_dim": info.obs_dim,
           "action_dim": info.action_dim}
    return {"index": plan.index, "bag": str(path), "episodes": episodes, "run": run,
            "seconds": time.perf_counter() - started}


def _shard_worker(config: CollectConfig, work_dir: Path, tasks: Any, events: Any) -> None:  # noqa: ANN401
    """Worker process: collect the shards it takes from ``tasks`` until a None, reporting on ``events``."""
    die_with_parent()
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # the parent stops workers with SIGTERM, whatever it inherited
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the whole group: the parent alone stops them
    try:
        while (plan := tasks.get()) is not None:
            result = _collect_shard(config, plan, work_dir, lambda index, ep: events.put(("episode", (index, ep))))
            events.put(("shard", result))
        events.put(("done", None))
    except BaseException as err:  # noqa: BLE001 - every failure goes back to the parent
        events.put(("error", (err, traceback.format_exc())))


def _run_shards(
    config: CollectConfig,
    plans: list[ShardPlan],
    work_dir: Path,
    workers: int,
    on_episode: Callable[[int, dict[str, Any]], None],
    on_shard: Callable[[dict[str, Any]], None],
) -> None:
    """Collect ``plans`` in this process (one worker) or in ``workers`` processes, a shard at a time each."""
    if workers <= 1 or len(plans) <= 1:
        for plan in plans:
            on_shard(_collect_shard(config, plan, work_dir, on_episode))
        return
    import queue as queues  # noqa: PLC0415

    context = process_context()
    tasks, events = context.Queue(), context.Queue()
    count = min(workers, len(plans))
    for task in [*plans, *[None] * count]:
        tasks.put(task)
    processes = [
        context.Process(target=_shard_worker, args=(config, work_dir, tasks, events), daemon=True,
                        name=f"make_demos-worker-{i}")
        for i in range(count)
    ]
    for process in processes:
        process.start()
    running = count
    try:
        while running:
            try:
                kind, payload = events.get(timeout=1.0)
            except queues.Empty:
                dead = [p for p in processes if p.exitcode not in (None, 0)]
                if dead:
                    msg = f"shard worker {dead[0].name} died (exit code {dead[0].exitcode}); the shards written are kept"
                    raise BagError(msg) from None
                continue
            if kind == "episode":
                on_episode(*payload)
            elif kind == "shard":
                on_shard(payload)
            elif kind == "done":
                running -= 1
            else:
                err, trace = payload
                err.add_note(f"in a shard worker:\n{trace}")
                raise err
    finally:
        for process in processes:
            if process.is_alive():
                process.terminate()
        for process in processes:
            process.join(timeout=5)


def _git_state() -> tuple[str | None, list[str] | None]:
    """(commit, the uncommitted changes under sas_ros/) of the checkout this module runs from, if any."""
    here = Path(__file__).resolve()
    try:
        top = subprocess.run(["git", "-C", str(here.parent), "rev-parse", "--show-toplevel", "HEAD"],  # noqa: S603
                             capture_output=True, text=True, timeout=10, check=True).stdout.split()
        if len(top) != 2 or (Path(top[0]) / Path(*__name__.split("."))).with_suffix(".py").resolve() != here:  # noqa: PLR2004
            return None, None  # installed, not run from a checkout
        status = subprocess.run(["git", "-C", top[0], "status", "--porcelain", "--", "sas_ros"],  # noqa: S603
                                capture_output=True, text=True, timeout=30, check=True).stdout
    except (OSError, subprocess.SubprocessError):
        return None, None
    return top[1], [line[3:] for line in status.splitlines() if line.strip()]


def _software() -> dict[str, str | None]:
    from importlib import metadata  # noqa: PLC0415

    versions: dict[str, str | None] = {"python": platform.python_version()}
    for name in ("sas_ros", "numpy", "gymnasium", "gymnasium-robotics", "mujoco", "rosbags"):
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return versions


class _Dataset:
    """The manifest of a collection, kept in its metadata.yaml (sas_ros custom data) and provenance.json."""

    def __init__(self, path: Path, settings: dict[str, Any], target: dict[str, int]) -> None:
        self.path = path
        self.settings = settings
        self.target = target
        """What this session collects towards: {'episodes': n} or {'transitions': n}."""
        self.shards: dict[int, dict[str, Any]] = {}
        """Shard index -> its manifest entry (quota, counts, the rosbag2 info of its file, its episodes)."""
        self.run: dict[str, Any] | None = None
        self.sessions: list[dict[str, Any]] = []

    @classmethod
    def open(cls, path: Path, settings: dict[str, Any], target: dict[str, int]) -> _Dataset:
        """Read the manifest of ``path`` (none: a new dataset); refuse another collection's or a plain bag."""
        dataset = cls(path, settings, target)
        if not (path / "metadata.yaml").is_file():
            ours = {_LOCK_FILE, _WORK_DIR, PROVENANCE_FILE, f"{PROVENANCE_FILE}.tmp", "metadata.yaml.tmp"}
            others = sorted(p.name for p in path.iterdir() if p.name not in ours and not _SHARD_FILE.fullmatch(p.name))
            if others:
                msg = f"cannot collect into {path}: it holds {others[:5]} but no collection (no metadata.yaml)"
                raise BagError(msg)
            return dataset
        meta = read_metadata(path)
        manifest = meta.get("dataset")
        if not isinstance(manifest, dict) or manifest.get("format") != DATASET_FORMAT:
            msg = f"cannot collect into {path}: it is a bag, not a collection of make_demos (no dataset manifest)"
            raise BagError(msg)
        if manifest["settings"] != settings:
            changed = sorted(k for k in {*settings, *manifest["settings"]}
                             if settings.get(k) != manifest["settings"].get(k))
            have = ", ".join(f"{k}={manifest['settings'].get(k)!r}" for k in changed)
            want = ", ".join(f"{k}={settings.get(k)!r}" for k in changed)
            msg = f"{path} holds a collection with {have}; this one asks {want}: use another output folder"
            raise ConfigError(msg)
        episodes = meta.get("episodes", [])
        for entry in manifest["shards"]:
            first = entry["first_episode_row"]
            dataset.shards[entry["index"]] = {**entry, "episode_list": episodes[first : first + entry["episodes"]]}
        dataset.run = {key: meta[key] for key in ("task", "expert", "dt", "obs_dim", "action_dim")}
        dataset.sessions = list(manifest.get("sessions", []))
        return dataset

    def prune(self, plans: list[ShardPlan]) -> list[str]:
        """Drop written shards the plan has not (or with another quota) and any file no shard lists."""
        dropped = []
        wanted = {p.index: (p.kind, p.quota) for p in plans}
        for index, entry in sorted(self.shards.items()):
            if wanted.get(index) != (entry["kind"], entry["quota"]):
                dropped.append(f"shard {index} ({entry['kind']} {entry['quota']})")
                del self.shards[index]
        listed = {name for entry in self.shards.values() for name in entry["part"]["relative_file_paths"]}
        for child in self.path.iterdir():
            if _SHARD_FILE.fullmatch(child.name) and child.name not in listed:
                child.unlink()
        shutil.rmtree(self.path / _WORK_DIR, ignore_errors=True)
        if dropped:
            self.write(complete=False)
        return dropped

    def add(self, result: dict[str, Any], plan: ShardPlan, session: dict[str, Any]) -> None:
        """Move a worker's shard file into the dataset and list it (the file first: a crash between keeps
        an unlisted file, which the next run removes)."""
        bag = Path(result["bag"])
        part = _bagfile_information(bag / "metadata.yaml")
        for name in part["relative_file_paths"]:
            (bag / name).replace(self.path / name)
        shutil.rmtree(bag)
        part.pop("custom_data", None)
        episodes = result["episodes"]
        self.shards[plan.index] = {
            "index": plan.index, "kind": plan.kind, "quota": plan.quota, "episodes": len(episodes),
            "transitions": sum(e["steps"] for e in episodes), "successes": sum(e["success"] for e in episodes),
            "seconds": round(result["seconds"], 3), "git_commit": session["git_commit"], "part": part,
            "episode_list": episodes,
        }
        if self.run is None:
            self.run = result["run"]
        elif self.run != result["run"]:
            msg = f"{self.path}: shard {plan.index} ran {result['run']}, unlike the dataset's {self.run}"
            raise BagError(msg)

    def counts(self) -> dict[str, Any]:
        entries = self.shards.values()
        episodes = sum(e["episodes"] for e in entries)
        successes = sum(e["successes"] for e in entries)
        return {"shards": len(self.shards), "episodes": episodes, "transitions": sum(e["transitions"] for e in entries),
                "successes": successes, "success_rate": successes / episodes if episodes else None}

    def wall_seconds(self) -> float:
        return sum(s["wall_seconds"] for s in self.sessions)

    def write(self, *, complete: bool) -> None:
        """Rewrite metadata.yaml (atomically; it lists the shard files in order) and provenance.json."""
        if not self.shards or self.run is None:
            for name in ("metadata.yaml", PROVENANCE_FILE):
                (self.path / name).unlink(missing_ok=True)
            return
        entries = [self.shards[i] for i in sorted(self.shards)]
        rows, row = [], 0
        for entry in entries:
            rows.append({k: v for k, v in entry.items() if k != "episode_list"} | {"first_episode_row": row})
            row += entry["episodes"]
        counts = self.counts()
        wall = self.wall_seconds()
        manifest = {
            "format": DATASET_FORMAT,
            "settings": self.settings,
            "target": self.target,
            "complete": complete,
            "counts": counts,
            "wall_seconds": round(wall, 3),
            "transitions_per_s": round(counts["transitions"] / wall, 1) if wall > 0 else None,
            "sessions": self.sessions,
            "shards": rows,
        }
        meta = {
            "layout": BAG_LAYOUT,
            "env_id": self.settings["env_id"],
            **self.run,
            "seed": self.settings["seed"],
            "mode": self.settings["mode"],
            "episodes": [episode for entry in entries for episode in entry["episode_list"]],
            "dataset": manifest,
        }
        merged = {"rosbag2_bagfile_information": _merge_parts([e["part"] for e in entries],
                                                              {METADATA_KEY: json.dumps(meta, sort_keys=True)})}
        atomic_write(self.path / "metadata.yaml", yaml.safe_dump(merged, sort_keys=False))
        provenance = {k: v for k, v in meta.items() if k != "episodes"}
        provenance["dataset"] = {**manifest, "shards": [
            {k: v for k, v in row.items() if k != "part"} | {"files": row["part"]["relative_file_paths"]} for row in rows]}
        atomic_write(self.path / PROVENANCE_FILE, json.dumps(provenance, indent=2, sort_keys=True) + "\n")


class _Lock:
    """An exclusive flock on ``<dataset>/.lock``: two collections never write one dataset."""

    def __init__(self, path: Path, wait_s: float = 5.0) -> None:
        self.path = path / _LOCK_FILE
        self.wait_s = wait_s
        """The workers of a killed collection hold the lock until their death signal lands: wait that long."""
        self.file: Any = None

    def __enter__(self) -> _Lock:
        import fcntl  # noqa: PLC0415

        self.file = self.path.open("w")
        deadline = time.monotonic() + self.wait_s
        while True:
            try:
                fcntl.flock(self.file, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                if time.monotonic() < deadline:
                    time.sleep(0.05)
                    continue
                self.file.close()
                msg = f"{self.path.parent}: another collection is writing it (locked)"
                raise BagError(msg) from None
            return self

    def __exit__(self, *exc: object) -> None:
        self.file.close()


def collection_settings(config: CollectConfig, shard_size: int) -> dict[str, Any]:
    """What decides a collection's content, shard by shard (the amount aside): kept in its manifest."""
    task = default_task(config.env_id, config.max_episode_steps, contact_forces=config.contact_forces)
    kind = "transitions" if config.transitions is not None else "episodes"
    return {
        "env_id": config.env_id, "mode": config.mode, "noise": config.noise, "seed": config.seed,
        "max_episode_steps": task.max_episode_steps, "contact_forces": config.contact_forces,
        "storage": config.storage, "compression": config.compression, "shard_kind": kind, "shard_size": shard_size,
    }


def collect_dataset(
    config: CollectConfig,
    out: Path | str | None = None,
    *,
    workers: int = 2,
    shard_size: int | None = None,
    progress: Callable[[DatasetSummary], None] | None = None,
) -> DatasetSummary:
    """Collect ``config``'s episodes or transitions in shards into one rosbag2 bag at ``out``, resumably.

    Each shard is a whole number of episodes (``shard_size`` episodes, or whole episodes until
    ``shard_size`` transitions when ``config.transitions`` is set), simulated from seeds of its own
    (:func:`sas_ros.collection.collect.shard_seeds`), so its content depends on the settings, the seed
    and its index only, not on how many workers ran or on interruptions. A worker writes its shard as a bag in
    ``out/.incomplete/``; when done, its storage file moves into ``out`` and metadata.yaml, which
    lists the shard files in order (a split bag, read by :func:`sas_ros.data.reader.load_demonstrations`
    as one), is rewritten atomically, with the manifest (settings, shards, counts, sessions with their
    git commit and wall time) in its sas_ros custom data and copied to provenance.json. A second
    run with the same settings adds the missing shards only; a different amount keeps the shards
    both plans share.

    Args:
        config: what to collect (``transitions`` if set, else ``episodes``).
        out: the dataset folder; default ``default_data_dir() / dataset_name(config)``.
        workers: processes simulating shards in parallel (1: this process).
        shard_size: episodes or transitions per shard (default :data:`SHARD_EPISODES` or :data:`SHARD_TRANSITIONS`).
        progress: called at the start, after every episode and after every shard, with the running totals.

    Raises:
        BagError: ``out`` holds something else, or another collection is writing it.
        ConfigError: invalid settings, or ``out`` holds a collection with other settings.
    """
    started, started_at = time.perf_counter(), time.strftime("%Y-%m-%dT%H:%M:%S%z")
    if shard_size is None:
        shard_size = SHARD_TRANSITIONS if config.transitions is not None else SHARD_EPISODES
    if workers < 1:
        msg = f"workers must be >= 1, got {workers}"
        raise ConfigError(msg)
    settings = collection_settings(config, shard_size)
    plans = plan_shards(config, shard_size, settings["max_episode_steps"])
    by_index = {plan.index: plan for plan in plans}
    target = {plans[0].kind: config.transitions if config.transitions is not None else config.episodes}
    out = Path(out) if out is not None else default_data_dir() / dataset_name(config)
    if out.exists() and not out.is_dir():
        msg = f"cannot collect into {out}: it is a file"
        raise BagError(msg)
    out.mkdir(parents=True, exist_ok=True)
    with _Lock(out):
        dataset = _Dataset.open(out, settings, target)
        dropped = dataset.prune(plans)
        for what in dropped:
            logger.warning("%s: dropping %s, which this collection's plan has not", out, what)
        missing = [plan for plan in plans if plan.index not in dataset.shards]
        commit, changes = _git_state()
        session: dict[str, Any] = {"started": started_at, "workers": min(workers, max(1, len(missing))), "git_commit": commit,
                   "git_uncommitted": changes, "cpu": cpu_model(), "software": _software(), "shards": 0, "wall_seconds": 0.0}
        counts, before = dataset.counts(), dataset.wall_seconds()
        summary = DatasetSummary(path=out, shards=counts["shards"], shards_total=len(plans),
                                 episodes=counts["episodes"], transitions=counts["transitions"],
                                 successes=counts["successes"], seconds=before, target=target)
        if progress is not None:
            progress(summary)

        def on_episode(_index: int, episode: dict[str, Any]) -> None:
            summary.episodes += 1
            summary.transitions += episode["steps"]
            summary.successes += int(episode["success"])
            summary.seconds = before + time.perf_counter() - started
            if progress is not None:
                progress(summary)

        def on_shard(result: dict[str, Any]) -> None:
            if session not in dataset.sessions:
                dataset.sessions.append(session)
            session["wall_seconds"] = round(time.perf_counter() - started, 3)
            session["shards"] += 1
            dataset.add(result, by_index[result["index"]], session)
            dataset.write(complete=len(dataset.shards) == len(plans))
            summary.shards, summary.collected_shards = len(dataset.shards), session["shards"]
            if progress is not None:
                progress(summary)

        if missing:
            (out / _WORK_DIR).mkdir()
            try:
                _run_shards(config, missing, out / _WORK_DIR, workers, on_episode, on_shard)
            finally:
                shutil.rmtree(out / _WORK_DIR, ignore_errors=True)
        else:  # nothing to simulate: the manifest still takes this run's target
            dataset.write(complete=True)
        counts = dataset.counts()
        summary.episodes, summary.transitions, summary.successes = (
            counts["episodes"], counts["transitions"], counts["successes"])
        summary.seconds = dataset.wall_seconds()
        summary.complete = True
    return summary
