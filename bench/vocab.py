"""Benchmark: sas_ros skill vocabularies (SaS-freq, SaS-dist) against the authors' released pipeline.

Data: seeded synthetic random walks (``--transitions`` steps in episodes of ``--episode-steps``;
actions ``clip(cumsum(N(0, 0.1)), -1, 1)`` in ``--action-dim`` dims, observations ``cumsum(N(0, 0.1))``
in ``--obs-dim`` dims), and the project's bundled demonstration bags when present.

The reference is the pipeline of the authors' release: ``KMeans(n_init=10, max_iter=1000)``, then
HuggingFace ``tokenizers`` ``BpeTrainer`` (each episode one word of ``chr(label)`` characters, a
1,000,000 vocabulary cap), then their pick: the earliest-merged subwords of length ``--subword-len``,
then of the next length down, until ``n_min`` are chosen.

Every variant runs in its own process (so peak RSS is its own), ``--repeat`` times (default 2; the
fastest run is reported, all totals are printed) and is timed per stage. The last
line printed is one JSON object (``freq_s``, ``dist_s``, ``reference_s``, ``speedup_freq``,
``peak_rss_mb``, ...).

Example::

    .venv/bin/python bench/vocab.py                       # 1M transitions
    .venv/bin/python bench/vocab.py --transitions 10000000 --skip-reference
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import resource
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
from host import machine  # bench/host.py, next to this file

REPO = Path(__file__).resolve().parent.parent
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from sas_ros.data.demos import Demonstrations, Episode  # noqa: E402
from sas_ros.skills import VocabConfig, build_vocabulary  # noqa: E402

BAGS = ("bags/point_maze_medium_diverse", "bags/ant_maze_umaze_diverse")


def synthetic_demos(transitions: int, episode_steps: int, action_dim: int, obs_dim: int, seed: int) -> Demonstrations:
    """Seeded random-walk demonstrations (generated one episode at a time to bound memory)."""
    rng = np.random.default_rng(seed)
    episodes = []
    remaining = transitions
    while remaining > 0:
        steps = min(episode_steps, remaining)
        if steps < 2:  # noqa: PLR2004 - an episode needs two steps
            break
        actions = np.clip(np.cumsum(rng.normal(0.0, 0.1, (steps, action_dim)), axis=0), -1.0, 1.0)
        obs = np.cumsum(rng.normal(0.0, 0.1, (steps, obs_dim)), axis=0)
        episodes.append(Episode(actions=actions, observations=obs))
        remaining -= steps
    return Demonstrations(tuple(episodes), {"source": "synthetic random walk", "seed": seed})


def load_data(spec: str, ns: argparse.Namespace) -> Demonstrations:
    if spec == "synthetic":
        return synthetic_demos(ns.transitions, ns.episode_steps, ns.action_dim, ns.obs_dim, ns.seed)
    from sas_ros.data.reader import load_demonstrations  # noqa: PLC0415

    return load_demonstrations(REPO / spec)


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def run_ours(demos: Demonstrations, method: str, ns: argparse.Namespace, k: int | None) -> dict[str, Any]:
    cfg = VocabConfig(method=method, k=k, n_max=ns.n_max, n_min=ns.n_min, seed=ns.seed)
    start = time.perf_counter()
    vocab = build_vocabulary(demos, cfg)
    total = time.perf_counter() - start
    stats = vocab.stats()
    stages = dict(stats["stage_seconds"])
    stages["other"] = total - sum(stages.values())  # hashing the input, observation prefix sums
    return {
        "total_s": total,
        "stages": stages,
        "n_skills": stats["n_skills"],
        "length_mean": stats["length_mean"],
        "length_std": stats["length_std"],
    }


def run_reference(demos: Demonstrations, ns: argparse.Namespace, k: int) -> dict[str, Any]:
    """The authors' released pipeline, re-expressed (k-means, HF BPE, pick by length)."""
    from sklearn.cluster import KMeans  # noqa: PLC0415
    from tokenizers import Tokenizer, models, trainers  # noqa: PLC0415

    stages: dict[str, float] = {}
    start = time.perf_counter()
    km = KMeans(n_clusters=k, n_init=10, max_iter=1000, random_state=ns.seed).fit(demos.all_actions())
    labels = km.labels_
    stages["kmeans"] = time.perf_counter() - start

    start = time.perf_counter()
    bounds = np.cumsum([0] + [len(e.actions) for e in demos.episodes])
    strings = ["".join(map(chr, labels[a:b].tolist())) for a, b in zip(bounds[:-1], bounds[1:])]
    tokenizer = Tokenizer(models.BPE())
    trainer = trainers.BpeTrainer(vocab_size=1_000_000, show_progress=False)
    tokenizer.train_from_iterator(
        (strings[i : i + 1000] for i in range(0, len(strings), 1000)),
        trainer=trainer,
    )
    vocab = {i: [ord(c) for c in s] for s, i in tokenizer.get_vocab().items()}
    stages["merge"] = time.perf_counter() - start

    start = time.perf_counter()
    by_len: dict[int, list[list[int]]] = defaultdict(list)
    for i in range(len(vocab)):
        by_len[len(vocab[i])].append(vocab[i])
    chosen: list[list[int]] = []
    length = ns.subword_len
    while len(chosen) < ns.n_min and length > 0:  # the release has no `length > 0` and can loop forever
        chosen.extend(by_len[length][: ns.n_min - len(chosen)])
        length -= 1
    stages["prune"] = time.perf_counter() - start
    lengths = np.asarray([len(c) for c in chosen], dtype=float)
    return {
        "total_s": sum(stages.values()),
        "stages": stages,
        "n_skills": len(chosen),
        "length_mean": float(lengths.mean()) if len(lengths) else 0.0,
        "length_std": float(lengths.std()) if len(lengths) else 0.0,
        "hf_vocab_size": len(vocab),
    }


def worker(ns: argparse.Namespace) -> None:
    import sklearn.cluster  # noqa: F401, PLC0415 - import time (seconds here) is not part of any stage
    import tokenizers  # noqa: F401, PLC0415

    demos = load_data(ns.data, ns)
    data_rss = peak_rss_mb()
    k = ns.k if ns.data == "synthetic" else None  # bags: the default 2 * action_dim
    runs = []
    for _ in range(ns.repeat):
        if ns.worker == "reference":
            runs.append(run_reference(demos, ns, k if k is not None else 2 * demos.action_dim))
        else:
            runs.append(run_ours(demos, ns.worker, ns, k))
    result = min(runs, key=lambda r: r["total_s"])  # best of the repeats: the least disturbed by other load
    result["all_totals_s"] = [round(r["total_s"], 3) for r in runs]
    result.update(variant=ns.worker, data=ns.data, transitions=demos.num_transitions, episodes=len(demos.episodes))
    result.update(data_rss_mb=data_rss, peak_rss_mb=peak_rss_mb())
    print(json.dumps(result))  # noqa: T201


def spawn(variant: str, data: str, ns: argparse.Namespace) -> dict[str, Any]:
    cmd = [sys.executable, __file__, "--worker", variant, "--data", data]
    for name in ("transitions", "episode_steps", "action_dim", "obs_dim", "k", "n_max", "n_min", "seed", "subword_len",
                 "repeat"):
        cmd += [f"--{name.replace('_', '-')}", str(getattr(ns, name))]
    done = subprocess.run(cmd, check=True, capture_output=True, text=True, env=os.environ.copy())  # noqa: S603
    return json.loads(done.stdout.strip().splitlines()[-1])


def describe(r: dict[str, Any]) -> str:
    stages = "  ".join(f"{k} {v:.3f}" for k, v in r["stages"].items())
    return (
        f"{r['variant']:>9} on {r['data']} ({r['transitions']:,} steps): total {r['total_s']:.3f} s  [{stages}]  "
        f"peak RSS {r['peak_rss_mb']:.0f} MB (data {r['data_rss_mb']:.0f} MB)  "
        f"{r['n_skills']} skills, length {r['length_mean']:.2f} +- {r['length_std']:.2f}  "
        f"(runs: {', '.join(map(str, r['all_totals_s']))} s)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--transitions", type=int, default=1_000_000)
    parser.add_argument("--episode-steps", type=int, default=1000)
    parser.add_argument("--action-dim", type=int, default=8)
    parser.add_argument("--obs-dim", type=int, default=29)
    parser.add_argument("--k", type=int, default=16)
    parser.add_argument("--n-max", type=int, default=128)
    parser.add_argument("--n-min", type=int, default=16)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--subword-len", type=int, default=10, help="reference pick: the release's max_subword_len")
    parser.add_argument("--repeat", type=int, default=2, help="runs per variant in one process; the fastest is kept")
    parser.add_argument("--skip-reference", action="store_true", help="time sas_ros only (e.g. at 10M transitions)")
    parser.add_argument("--skip-bags", action="store_true", help="synthetic data only")
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    parser.add_argument("--data", default="synthetic", help=argparse.SUPPRESS)
    ns = parser.parse_args()
    if ns.worker:
        worker(ns)
        return

    print(  # noqa: T201
        f"# {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC, {machine()}",
        flush=True,
    )
    variants = ["freq", "dist"] + ([] if ns.skip_reference else ["reference"])
    results: dict[str, dict[str, Any]] = {}
    for variant in variants:
        results[variant] = spawn(variant, "synthetic", ns)
        print(describe(results[variant]), flush=True)  # noqa: T201
    bag_results = []
    if not ns.skip_bags:
        for bag in BAGS:
            if (REPO / bag).exists():
                for variant in variants:
                    r = spawn(variant, bag, ns)
                    bag_results.append(r)
                    print(describe(r), flush=True)  # noqa: T201
    summary: dict[str, Any] = {
        "transitions": results["freq"]["transitions"],
        "freq_s": round(results["freq"]["total_s"], 3),
        "dist_s": round(results["dist"]["total_s"], 3),
        "reference_s": round(results["reference"]["total_s"], 3) if "reference" in results else None,
        "peak_rss_mb": round(max(r["peak_rss_mb"] for r in results.values()), 1),
    }
    summary["speedup_freq"] = (
        round(summary["reference_s"] / summary["freq_s"], 2) if summary["reference_s"] is not None else None
    )
    summary["peak_rss_mb_by_variant"] = {v: round(r["peak_rss_mb"], 1) for v, r in results.items()}
    summary["stages"] = {v: {k: round(s, 3) for k, s in r["stages"].items()} for v, r in results.items()}
    summary["bags"] = [
        {"data": r["data"], "variant": r["variant"], "total_s": round(r["total_s"], 3)} for r in bag_results
    ]
    print(json.dumps(summary))  # noqa: T201


if __name__ == "__main__":
    main()
