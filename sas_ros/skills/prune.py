"""Step 3 of Algorithm 1: pruning the vocabulary from N_max down to N_min (paper Section 3.4)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from threadpoolctl import threadpool_limits

from sas_ros.skills.bpe import TIE_TOLERANCE, mahalanobis, population_cov

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Candidate:
    """What pruning needs to know of one vocabulary entry."""

    token_id: int
    primitive_ids: tuple[int, ...]
    count: int
    q: FloatArray


def is_contained(inner: Sequence[int], outer: Sequence[int]) -> bool:
    """Whether ``inner`` occurs in ``outer`` as a contiguous run of primitives.

    Example:
        >>> is_contained((1, 2), (0, 1, 2)), is_contained((0, 2), (0, 1, 2))
        (True, False)
    """
    m = len(inner)
    inner = tuple(inner)
    return any(tuple(outer[i : i + m]) == inner for i in range(len(outer) - m + 1))


def _drop_key(c: Candidate) -> tuple[int, int, int]:
    """Least valuable first: shortest, then least frequent, then most recently minted."""
    return (len(c.primitive_ids), c.count, -c.token_id)


def prune_freq(candidates: Sequence[Candidate], n_min: int) -> list[int]:
    """Containment pruning of SaS-freq; returns the surviving token ids, ascending.

    Subwords are visited from the longest (ties: most frequent, then smallest id). Each
    visited subword removes the remaining subwords contained in it (shorter contiguous
    runs of its primitives, or an identical primitive sequence), least valuable first,
    stopping as soon as ``n_min`` remain. If every subword was visited and more than
    ``n_min`` remain, the least valuable are dropped (shortest, then least frequent,
    then highest id).

    Example: with ``n_min=2``, (0, 1, 2) removes what it contains, shortest first
    (primitive 2, then primitive 0), and stops with two entries left:

        >>> z = np.zeros(0)
        >>> c = [Candidate(0, (0,), 9, z), Candidate(2, (2,), 5, z),
        ...      Candidate(3, (0, 1), 4, z), Candidate(4, (0, 1, 2), 3, z)]
        >>> prune_freq(c, 2)
        [3, 4]
    """
    alive = {c.token_id: c for c in candidates}
    order = sorted(candidates, key=lambda c: (-len(c.primitive_ids), -c.count, c.token_id))
    for outer in order:
        if len(alive) <= n_min:
            break
        if outer.token_id not in alive:
            continue
        inside = [
            c
            for c in alive.values()
            if c.token_id != outer.token_id
            and len(c.primitive_ids) <= len(outer.primitive_ids)
            and is_contained(c.primitive_ids, outer.primitive_ids)
        ]
        for c in sorted(inside, key=_drop_key):
            if len(alive) <= n_min:
                break
            del alive[c.token_id]
    for c in sorted(alive.values(), key=_drop_key):
        if len(alive) <= n_min:
            break
        del alive[c.token_id]
    return sorted(alive)


def prune_dist(candidates: Sequence[Candidate], n_min: int, epsilon: float) -> list[int]:
    """Distance pruning of SaS-dist; returns the surviving token ids, ascending.

    Repeatedly removes the entry whose q is closest (Mahalanobis, population covariance
    + epsilon I) to the mean of the remaining entries' q, recomputing mean and covariance
    after each removal. Ties (distances within ``TIE_TOLERANCE``, relative): least
    frequent, then highest id first.

    Example: the two primitives (q = 0) sit at the mean side; the outlier survives:

        >>> c = [Candidate(0, (0,), 5, np.zeros(1)), Candidate(1, (1,), 4, np.zeros(1)),
        ...      Candidate(2, (0, 1), 2, np.array([3.0]))]
        >>> prune_dist(c, 2, 1e-6)
        [0, 2]
    """
    with threadpool_limits(limits=1, user_api="blas"):  # small matrices: BLAS threads only contend
        return _prune_dist(list(candidates), n_min, epsilon)


def _prune_dist(alive: list[Candidate], n_min: int, epsilon: float) -> list[int]:
    while len(alive) > n_min:
        q = np.asarray([c.q for c in alive], dtype=np.float64).reshape(len(alive), -1)
        d = mahalanobis(q, q.mean(axis=0), population_cov(q), epsilon)
        counts = np.asarray([c.count for c in alive])
        ids = np.asarray([c.token_id for c in alive])
        tied = d <= d.min() + TIE_TOLERANCE * max(1.0, abs(float(d.min())))
        order = np.lexsort((-ids, counts, ~tied))  # among the (near-)tied smallest: fewest, then highest id
        del alive[int(order[0])]
    return sorted(c.token_id for c in alive)
