"""A grid's inputs, prepared in the parent process before its runs: demonstrations and vocabularies."""

from __future__ import annotations

import math
import shutil
import time
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

import numpy as np

from sas_ros.experiments.grid import AUTO_N_MAX, TARGET_MEAN_LENGTH, RunSpec, TaskSpec, VocabSpec
from sas_ros.experiments.layout import runs_dir, vocab_path, write_json


def _dataset_config(task: TaskSpec) -> Any:  # noqa: ANN401
    from sas_ros.collection.collect import CollectConfig  # noqa: PLC0415

    return CollectConfig(env_id=task.env_id, transitions=int(task.demos.split(":", 1)[1]), mode="diverse",
                         noise=0.1, seed=0)


def demos_path(out: Path, task: TaskSpec) -> Path:
    """The bag of ``task``'s demonstrations: bundled, collected once under ``<out>/runs/demos``, or a
    dataset under the data folder (shared with ``make_demos``)."""
    if task.demos.startswith("dataset:"):
        from sas_ros.collection.dataset import dataset_name, default_data_dir  # noqa: PLC0415

        return default_data_dir() / dataset_name(_dataset_config(task))
    if not task.demos.startswith("collect:"):
        return Path(task.demos)
    episodes = int(task.demos.split(":", 1)[1])
    return runs_dir(out) / "demos" / f"{task.name}_diverse_{episodes}"


def ensure_demos(out: Path, task: TaskSpec) -> Path:
    path = demos_path(out, task)
    if task.demos.startswith("dataset:"):
        from sas_ros.collection.dataset import collect_dataset  # noqa: PLC0415

        print(f"demonstrations: {task.demos} on {task.env_id} -> {path} (collected or resumed if incomplete)",  # noqa: T201
              flush=True)
        collect_dataset(_dataset_config(task), path)
    elif task.demos.startswith("collect:") and not (path / "metadata.yaml").exists():
        from sas_ros.collection.collect import CollectConfig, collect  # noqa: PLC0415

        if path.exists():
            shutil.rmtree(path)  # an interrupted collection
        path.parent.mkdir(parents=True, exist_ok=True)
        episodes = int(task.demos.split(":", 1)[1])
        print(f"collecting {episodes} diverse expert episodes on {task.env_id} -> {path}", flush=True)  # noqa: T201
        collect(CollectConfig(env_id=task.env_id, episodes=episodes, mode="diverse", noise=0.1, seed=0), path)
    return path


_loaded: dict[Path, Any] = {}


def _load_demos(path: Path) -> Any:  # noqa: ANN401
    """The demonstrations at ``path``, kept while the next vocabulary comes from the same bag (a 1M-step
    dataset takes about a minute to read)."""
    from sas_ros.data.reader import load_demonstrations  # noqa: PLC0415

    if path not in _loaded:
        _loaded.clear()
        _loaded[path] = load_demonstrations(path)
    return _loaded[path]


def ensure_vocab(out: Path, vocab: VocabSpec, tasks: dict[str, TaskSpec]) -> Path:
    """Build (once) and save the vocabulary of ``vocab``, with its build timings next to it."""
    path = vocab_path(out, vocab)
    if path.exists():
        return path
    from sas_ros.data.demos import Demonstrations  # noqa: PLC0415
    from sas_ros.skills import VocabConfig, build_vocabulary  # noqa: PLC0415

    demos = _load_demos(ensure_demos(out, tasks[vocab.source_task]))
    if vocab.demo_fraction < 1.0:
        n = len(demos.episodes)
        keep = sorted(np.random.default_rng(0).permutation(n)[: max(1, math.ceil(vocab.demo_fraction * n))])
        demos = Demonstrations(tuple(demos.episodes[i] for i in keep),
                               provenance={**demos.provenance, "demo_fraction": vocab.demo_fraction})
    config = VocabConfig(method=vocab.method, k=vocab.k_per_dof * demos.action_dim, n_max=vocab.n_max or 128,
                         n_min=vocab.n_min, min_occurrences=vocab.min_occurrences)
    start = time.perf_counter()
    tried: dict[int, float] = {}
    if vocab.n_max == AUTO_N_MAX:
        built, tried = vocabulary_of_mean_length(demos, config, TARGET_MEAN_LENGTH)
    else:
        built = build_vocabulary(demos, config)
    seconds = time.perf_counter() - start
    path.parent.mkdir(parents=True, exist_ok=True)
    built.save(path)
    stats = built.stats()
    stats.update(build_seconds=seconds, episodes=len(demos.episodes), transitions=demos.num_transitions,
                 spec=asdict(vocab), n_max=built.config.n_max,
                 **({"mean_length_by_n_max": {str(k): v for k, v in tried.items()}} if tried else {}))
    write_json(path.with_suffix(".stats.json"), stats)
    print(f"vocabulary {vocab.name}: {stats['n_skills']} skills, length {stats['length_mean']:.1f} "  # noqa: T201
          f"± {stats['length_std']:.1f}, built in {seconds:.2f} s", flush=True)
    return path


N_MAX_CANDIDATES = (16, 24, 32, 48, 64, 96, 128, 192, 256, 384, 512, 768, 1024)


def vocabulary_of_mean_length(demos: Any, config: Any, target: float) -> tuple[Any, dict[int, float]]:  # noqa: ANN401
    """The paper's rule for N_max: of :data:`N_MAX_CANDIDATES`, the vocabulary whose mean subword length
    is closest to ``target`` (longer subwords come with larger N_max, so the search stops once past it)."""
    from sas_ros.skills import build_vocabulary  # noqa: PLC0415

    best, tried = None, {}
    for n_max in N_MAX_CANDIDATES:
        if n_max < config.n_min:
            continue
        built = build_vocabulary(demos, replace(config, n_max=n_max))
        tried[n_max] = float(built.stats()["length_mean"])
        if best is None or abs(tried[n_max] - target) < abs(float(best.stats()["length_mean"]) - target):
            best = built
        if tried[n_max] >= target:
            break
    assert best is not None  # noqa: S101 - N_MAX_CANDIDATES reach past n_min
    return best, tried


def run_skills(out: Path, run: RunSpec) -> Any:  # noqa: ANN401 - a Vocabulary or a list of skills
    """What a discrete run chooses among: its vocabulary's subwords, or for SAC-discrete its k-means primitives."""
    from sas_ros.rl.skill_env import primitive_skills  # noqa: PLC0415
    from sas_ros.skills import Vocabulary  # noqa: PLC0415

    assert run.vocab is not None  # noqa: S101 - grid invariant
    vocab = Vocabulary.load(vocab_path(out, run.vocab))
    return primitive_skills(vocab) if run.method == "sac-discrete" else vocab


def release_demos() -> None:
    """Drop the demonstrations kept for the next vocabulary (:func:`ensure_vocab`)."""
    _loaded.clear()
