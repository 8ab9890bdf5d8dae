"""A deliberately simple reference of the merge step: recount everything from scratch after every merge."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from sas_ros.skills.bpe import get_stats, merge


def reference_merges(episodes: Sequence[Sequence[int]], k: int, n_max: int, *, method: str = "freq",
                     obs: Sequence[npt.NDArray[np.float64]] | None = None, epsilon: float = 1e-6,
                     min_occurrences: int = 1, max_length: int | None = None) -> list[tuple[Any, ...]]:
    """Returns [(left, right, new_id, count, length, q, score)] computed naively.

    ``episodes``: list of lists of labels; ``obs``: list of (T, D) arrays or None.
    """
    seqs = [list(e) for e in episodes]
    # parallel list of token start steps per episode
    starts = [list(range(len(e))) for e in episodes]
    length = {i: 1 for i in range(k)}
    dims = 0 if obs is None else obs[0].shape[1]
    merged_q = []
    out = []
    for z in range(k, n_max):
        stats = get_stats(seqs)
        # per-pair occurrence q (non-overlapping left to right), recomputed from scratch
        qs = {}
        for e, ids in enumerate(seqs):
            taken = {}
            for i in range(len(ids) - 1):
                pair = (ids[i], ids[i + 1])
                if pair[0] == pair[1] and taken.get(pair, -2) == i - 1:
                    continue
                taken[pair] = i
                s = starts[e][i]
                L = length[pair[0]] + length[pair[1]]
                if dims:
                    o = obs[e]
                    q = np.array([sum(o[s + r, d] - o[s, d] for r in range(L)) / L for d in range(dims)])
                else:
                    q = np.zeros(0)
                qs.setdefault(pair, []).append(q)
        cands = [p for p, c in stats.items() if c >= max(1, min_occurrences)
                 and (max_length is None or length[p[0]] + length[p[1]] <= max_length)]
        if not cands:
            break
        if method == "freq":
            best = max(cands, key=lambda p: (stats[p], -p[0], -p[1]))
            score = float(stats[best])
        else:
            if merged_q:
                m = np.mean(merged_q, axis=0)
                c = np.cov(np.array(merged_q).T, bias=True).reshape(dims, dims)
            else:
                m, c = np.zeros(dims), np.eye(dims)
            prec = np.linalg.inv(c + epsilon * np.eye(dims))

            def dist(p: tuple[int, int]) -> float:
                diff = np.mean(qs[p], axis=0) - m
                return float(diff @ prec @ diff)

            scores = {p: dist(p) for p in cands}
            top = max(scores.values())
            # near-ties (float noise between implementations) resolved to the smallest pair
            best = min(p for p in cands if scores[p] >= top - 1e-9 * max(1.0, abs(top)))
            score = scores[best]
        q = np.mean(qs[best], axis=0) if qs[best] and dims else np.zeros(dims)
        L = length[best[0]] + length[best[1]]
        out.append((best[0], best[1], z, stats[best], L, q, score))
        if method == "dist":
            merged_q.append(q)
        length[z] = L
        for e in range(len(seqs)):
            ids = seqs[e]
            new_ids = merge(ids, best, z)
            # recompute starts from lengths
            new_st, t = [], 0
            for tok in new_ids:
                new_st.append(t)
                t += length[tok]
            seqs[e], starts[e] = new_ids, new_st
    return out


def _contains(inner: Sequence[int], outer: Sequence[int]) -> bool:
    """Contiguous containment via string search on a separator-joined encoding."""
    enc = lambda seq: "," + ",".join(map(str, seq)) + ","  # noqa: E731
    return enc(inner) in enc(outer)


def reference_prune_freq(entries: Sequence[tuple[int, Sequence[int], int]], n_min: int) -> list[int]:
    """entries: list of (token_id, primitive_ids, count). Same rule as docs/algorithm.md, written naively."""
    alive = [e for e in entries]
    visited = set()

    def value(e: tuple[int, Sequence[int], int]) -> tuple[int, int, int]:  # least valuable sorts first
        return (len(e[1]), e[2], -e[0])

    while len(alive) > n_min:
        pending = [e for e in alive if e[0] not in visited]
        if not pending:
            alive.remove(min(alive, key=value))
            continue
        outer = min(pending, key=lambda e: (-len(e[1]), -e[2], e[0]))
        visited.add(outer[0])
        inside = [e for e in alive if e[0] != outer[0] and len(e[1]) <= len(outer[1]) and _contains(e[1], outer[1])]
        for e in sorted(inside, key=value):
            if len(alive) <= n_min:
                break
            alive.remove(e)
    return sorted(e[0] for e in alive)


def reference_prune_dist(entries: Sequence[tuple[int, int, Any]], n_min: int, epsilon: float) -> list[int]:
    """entries: list of (token_id, count, q). Recompute mean and covariance from scratch each round."""
    alive = list(entries)
    while len(alive) > n_min:
        qs = np.array([e[2] for e in alive], dtype=float).reshape(len(alive), -1)
        dims = qs.shape[1]
        mean = qs.mean(axis=0)
        cov = np.cov(qs.T, bias=True).reshape(dims, dims) if len(alive) > 1 else np.zeros((dims, dims))
        prec = np.linalg.inv(cov + epsilon * np.eye(dims))
        d = [float((q - mean) @ prec @ (q - mean)) for q in qs]
        lo = min(d)
        tied = [e for e, di in zip(alive, d) if di <= lo + 1e-9 * max(1.0, abs(lo))]
        alive.remove(min(tied, key=lambda e: (e[1], -e[0])))
    return sorted(e[0] for e in alive)
