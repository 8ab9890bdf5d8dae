"""Step 2 of Algorithm 1: byte-pair merging of primitive-label sequences (paper Section 3, Algorithm 1).

Two layers, minbpe style:

* ``get_stats`` / ``merge``: small pure helpers on Python lists, the definition of
  what is counted and how a merge retokenises (used by the docs and tests);
* :func:`train_merges`: the fast engine. It keeps, for every token value, the sorted
  start steps of its occurrences, and after each merge recounts only the pairs whose
  tokens or run parity can have changed (the merged occurrences, their neighbours and
  the runs of equal tokens around them), instead of the whole corpus.

Counting rule: within one episode, occurrences of a pair are taken left to right
without overlap, so a run ``a a a a`` holds two ``(a, a)`` and ``a a a`` one. Pairs
never span two episodes.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from threadpoolctl import threadpool_limits

from sas_ros.errors import ConfigError, SkillVocabError

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
Pair = tuple[int, int]


def get_stats(episodes: Sequence[Sequence[int]]) -> dict[Pair, int]:
    """Non-overlapping left-to-right occurrence count of every adjacent pair.

    Example:
        >>> get_stats([[0, 0, 0, 0, 1], [1, 0]])
        {(0, 0): 2, (0, 1): 1, (1, 0): 1}

    The run ``0 0 0 0`` holds two ``(0, 0)``; ``(0, 1)`` at the end of the first
    episode and ``1`` at the start of the second do not form a pair.
    """
    counts: dict[Pair, int] = {}
    for ids in episodes:
        last_taken: dict[Pair, int] = {}  # pair -> index of the last occurrence taken
        for i in range(len(ids) - 1):
            pair = (ids[i], ids[i + 1])
            if pair[0] == pair[1] and last_taken.get(pair, -2) == i - 1:
                continue  # overlaps the occurrence taken at i - 1
            last_taken[pair] = i
            counts[pair] = counts.get(pair, 0) + 1
    return counts


def merge(ids: Sequence[int], pair: Pair, new_id: int) -> list[int]:
    """Replace every non-overlapping occurrence of ``pair`` in ``ids``, left to right, by ``new_id``.

    Example:
        >>> merge([0, 0, 0, 1, 0, 1], (0, 1), 2)
        [0, 0, 2, 2]
        >>> merge([0, 0, 0], (0, 0), 2)
        [2, 0]
    """
    out: list[int] = []
    i = 0
    while i < len(ids):
        if i < len(ids) - 1 and ids[i] == pair[0] and ids[i + 1] == pair[1]:
            out.append(new_id)
            i += 2
        else:
            out.append(ids[i])
            i += 1
    return out


@dataclass(frozen=True)
class Merge:
    """One merge: tokens ``left`` and ``right`` became ``new_id``."""

    left: int
    right: int
    new_id: int
    count: int
    """Non-overlapping occurrences of the pair when it was merged."""
    length: int
    """Primitive steps of the new subword."""
    q: FloatArray | None
    """Mean over those occurrences of (1/L) * sum_r (o_{s+r} - o_s); None (not needed) for freq,
    see :meth:`mean_q`."""
    score: float
    """The selection criterion: ``count`` (freq) or the Mahalanobis distance d (dist)."""
    occurrences: IntArray
    """First step (episodes concatenated) of each occurrence that was merged."""

    def mean_q(self, prefix: ObsPrefix) -> FloatArray:
        """q of this merge (computed from its occurrences when the merge did not need it)."""
        if self.q is not None:
            return self.q
        return prefix.q(self.occurrences, self.length).mean(axis=0)


ProgressFn = Callable[[int, int], None]

TIE_TOLERANCE = 1e-9
"""Distances d within this relative margin of the best are ties (broken by pair or id order):
mathematically equal distances can differ in the last bits depending on summation order."""


def episode_ends(lengths: Sequence[int] | IntArray) -> IntArray:
    """For every step of the concatenated episodes, the (exclusive) end step of its episode.

    Example:
        >>> episode_ends([2, 3]).tolist()
        [2, 2, 5, 5, 5]
    """
    lengths = np.asarray(lengths, dtype=np.int64)
    ends = np.cumsum(lengths)
    return np.repeat(ends, lengths)


class ObsPrefix:
    """Per-episode prefix sums of the observations that feed q.

    Column ``s + e`` of ``table`` (e = episode of step s) holds the sum of that episode's
    observations before step s, so every window sum of one episode is one subtraction,
    and the sums restart at each episode (no precision lost to a long global sum). Stored
    (D, steps + episodes): row-wise prefix sums are several times faster than column-wise.
    """

    def __init__(self, table: FloatArray, shift: IntArray) -> None:
        self.table = table
        self.shift = shift
        """Episode index of every step (the column offset of its prefix)."""

    @property
    def dims(self) -> int:
        return int(self.table.shape[0])

    @classmethod
    def from_episodes(cls, observations: Sequence[FloatArray], dims: int | None = None) -> ObsPrefix:
        """From each episode's (T, D) observations (no concatenated copy is made)."""
        if dims is None:
            dims = int(observations[0].shape[1]) if len(observations) else 0
        lengths = np.asarray([len(o) for o in observations], dtype=np.int64)
        table = np.empty((dims, int(lengths.sum()) + len(lengths)))
        col = 0
        for obs in observations:
            table[:, col] = 0.0
            if dims:
                np.cumsum(np.ascontiguousarray(obs.T, dtype=np.float64), axis=1, out=table[:, col + 1 : col + 1 + len(obs)])
            col += len(obs) + 1
        return cls(table, np.repeat(np.arange(len(lengths), dtype=np.int64), lengths))

    @classmethod
    def from_array(cls, obs: FloatArray | None, lengths: IntArray) -> ObsPrefix:
        """From (steps, D) observations, episodes concatenated; None gives D = 0."""
        if obs is None:
            return cls.from_episodes([np.zeros((int(n), 0)) for n in lengths], dims=0)
        obs = np.asarray(obs, dtype=np.float64)
        if obs.ndim != 2 or len(obs) != int(np.sum(lengths)):  # noqa: PLR2004
            msg = f"obs must be (steps, D) with {int(np.sum(lengths))} steps, got shape {obs.shape}"
            raise SkillVocabError(msg)
        bounds = np.cumsum(lengths)[:-1]
        return cls.from_episodes(np.split(obs, bounds), dims=obs.shape[1])

    def q(self, starts: IntArray, length: IntArray | int) -> FloatArray:
        """q of each occurrence, (1/L) * sum_{r<L} (o_{s+r} - o_s), as an (n, D) array.

        Example (obs = 0, 1, 3, 6 in one dimension; the occurrence of length 3 at step 1
        has q = ((1-1) + (3-1) + (6-1)) / 3 = 7/3):

            >>> p = ObsPrefix.from_array(np.array([[0.0], [1.0], [3.0], [6.0]]), np.array([4]))
            >>> p.q(np.array([1]), 3).round(6).tolist()
            [[2.333333]]
        """
        length_arr = np.asarray(length, dtype=np.int64)
        col = starts + self.shift[starts]
        base = self.table[:, col]
        window = self.table[:, col + length_arr] - base
        window /= length_arr
        window -= self.table[:, col + 1] - base  # o_s
        return np.ascontiguousarray(window.T)


def mahalanobis(q: FloatArray, mean: FloatArray, cov: FloatArray, epsilon: float) -> FloatArray:
    """d = (q - mean)^T (cov + epsilon I)^-1 (q - mean) for each row of ``q``.

    Example (identity covariance, so d = |q|^2 / (1 + epsilon)):
        >>> mahalanobis(np.array([[3.0, 4.0]]), np.zeros(2), np.eye(2), 0.0).tolist()
        [25.0]
    """
    diff = q - mean
    precision = np.linalg.inv(cov + epsilon * np.eye(len(mean)))
    return ((diff @ precision) * diff).sum(axis=1)  # BLAS; a 3-operand einsum is a naive loop


def population_cov(q: FloatArray) -> FloatArray:
    """Covariance with divisor n (zero for a single row), as the mean of outer products."""
    centred = q - q.mean(axis=0)
    return centred.T @ centred / len(q)


class _Corpus:
    """Token sequences of all episodes, indexed by the first primitive step of each token."""

    def __init__(self, labels: IntArray, lengths: IntArray, vocab_cap: int, obs: ObsPrefix) -> None:
        n = len(labels)
        self.V = vocab_cap
        self.tok = labels.astype(np.int64, copy=True)  # meaningful only at token starts
        self.tlen = np.zeros(vocab_cap, dtype=np.int64)  # token id -> primitive steps
        self.ep_end = episode_ends(lengths)
        starts = np.cumsum(lengths) - lengths
        self.prev = np.arange(-1, n - 1, dtype=np.int64)  # start of the previous token, -1 at episode start
        self.prev[starts] = -1
        self.obs = obs
        order = np.argsort(self.tok, kind="stable")
        bounds = np.searchsorted(self.tok[order], np.arange(vocab_cap + 1))
        self.pos: list[IntArray] = [order[bounds[t] : bounds[t + 1]] for t in range(vocab_cap)]

    def pairs(self, tokens: IntArray) -> tuple[IntArray, IntArray]:
        """Counted pair occurrences among ``tokens`` (sorted starts): (left starts, pair codes).

        A pair (t, next(t)) is examined when both tokens are in ``tokens`` and in one
        episode; equal-token pairs are counted at even offsets of their run, which must
        begin inside ``tokens`` (the callers guarantee it).
        """
        values = self.tok[tokens]
        head = tokens[:-1]
        nxt = head + self.tlen[values[:-1]]
        # next(t) is in ``tokens`` iff it is the following element (no token starts in between)
        keep = (tokens[1:] == nxt) & (nxt < self.ep_end[head])
        left, right = head[keep], nxt[keep]
        lt, rt = values[:-1][keep], values[1:][keep]
        same = lt == rt
        if same.any():
            # Runs of equal pairs: a pair continues the previous run if both are equal-token
            # pairs and the previous pair's right token is this pair's left token.
            cont = np.zeros(len(left), dtype=bool)
            cont[1:] = same[1:] & same[:-1] & (right[:-1] == left[1:])
            j = np.arange(len(left))
            run_start = np.maximum.accumulate(np.where(cont, 0, j))
            counted = ~same | ((j - run_start) % 2 == 0)
            left, lt, rt = left[counted], lt[counted], rt[counted]
        return left, lt * self.V + rt

    def _runs(self, starts: IntArray, step: int) -> tuple[IntArray, IntArray]:
        """For sorted starts of one token value, the index of each one's run start and run end."""
        cont = np.zeros(len(starts), dtype=bool)
        if len(starts) > 1:
            cont[1:] = (starts[1:] == starts[:-1] + step) & (starts[1:] < self.ep_end[starts[:-1]])
        j = np.arange(len(starts))
        first = np.maximum.accumulate(np.where(cont, 0, j))
        cont_next = np.append(cont[1:], False)
        last = np.minimum.accumulate(np.where(cont_next, len(starts), j)[::-1])[::-1]
        return first, last

    def merge_plan(self, a: int, b: int) -> tuple[IntArray, IntArray, IntArray]:
        """Where (a, b) occurs and what its merge touches.

        Returns:
            occ: start steps of the non-overlapping left-to-right occurrences;
            gone_idx: indices, in the start list of ``b``, of the tokens the merge absorbs;
            touched: sorted token starts whose pairs can change: per occurrence, the
            token before the run of ``a`` that ends in it, that run, the run of ``b``
            that starts in it, and the token after that run.
        """
        la, lb = int(self.tlen[a]), int(self.tlen[b])
        a_pos = self.pos[a]
        a_first, a_last = self._runs(a_pos, la)
        if a == b:
            # a run of m tokens holds floor(m / 2) occurrences, at even offsets
            j = np.arange(len(a_pos))
            i_a = np.flatnonzero(((j - a_first) % 2 == 0) & (j < a_last))
            i_b = i_a + 1
            b_pos, b_last = a_pos, a_last
            starts = a_first[i_a]
            lo_a = starts[np.r_[True, starts[1:] != starts[:-1]]]  # each run once
            hi_a = a_last[lo_a] + 1
            lo_b = hi_b = np.zeros(0, dtype=np.int64)
            last_b = a_pos[hi_a - 1]
        else:
            b_pos = self.pos[b]
            after = a_pos + la
            ok = np.flatnonzero(after < self.ep_end[a_pos])
            i_a = ok[self.tok[after[ok]] == b]
            i_b = np.searchsorted(b_pos, a_pos[i_a] + la)
            b_last = self._runs(b_pos, lb)[1]
            lo_a, hi_a = a_first[i_a], i_a + 1  # a-run up to the occurrence
            lo_b, hi_b = i_b, b_last[i_b] + 1  # b-run from the occurrence
            last_b = b_pos[hi_b - 1]
        occ = a_pos[i_a]
        pieces = [_gather(a_pos, lo_a, hi_a), _gather(b_pos, lo_b, hi_b)]
        before = self.prev[a_pos[lo_a]]
        pieces.append(before[before >= 0])
        after_run = last_b + lb
        pieces.append(after_run[after_run < self.ep_end[last_b]])
        merged = np.sort(np.concatenate(pieces), kind="stable")  # sorted runs: timsort merges them
        touched = merged[np.r_[True, merged[1:] != merged[:-1]]]
        return occ, i_b, touched

    def apply(self, a: int, b: int, z: int, occ: IntArray, gone_idx: IntArray) -> None:
        """Retokenise: every occurrence in ``occ`` becomes token ``z``."""
        la, lb = self.tlen[a], self.tlen[b]
        self.tok[occ] = z
        self.tlen[z] = la + lb
        after = occ + la + lb
        ok = after < self.ep_end[occ]
        self.prev[after[ok]] = occ[ok]
        if a == b:
            keep = np.ones(len(self.pos[a]), dtype=bool)
            keep[gone_idx - 1] = False
            keep[gone_idx] = False
            self.pos[a] = self.pos[a][keep]
        else:
            keep_a = np.ones(len(self.pos[a]), dtype=bool)
            keep_a[np.searchsorted(self.pos[a], occ)] = False
            self.pos[a] = self.pos[a][keep_a]
            keep_b = np.ones(len(self.pos[b]), dtype=bool)
            keep_b[gone_idx] = False
            self.pos[b] = self.pos[b][keep_b]
        self.pos[z] = occ


def _gather(values: IntArray, lo: IntArray, hi: IntArray) -> IntArray:
    """Concatenation of ``values[lo[i]:hi[i]]`` over i, without a Python loop."""
    sizes = hi - lo
    total = int(sizes.sum())
    if total == 0:
        return np.zeros(0, dtype=np.int64)
    offsets = np.repeat(lo - np.cumsum(sizes) + sizes, sizes)
    return values[np.arange(total) + offsets]


def _remove_sorted(values: IntArray, drop: IntArray) -> IntArray:
    """``values`` without ``drop`` (both sorted; ``drop`` a subset of ``values``)."""
    keep = np.ones(len(values), dtype=bool)
    keep[np.searchsorted(values, drop)] = False
    return values[keep]


class _PairTable:
    """Occurrence count (and, for dist, sum of occurrence q) of every pair code a * V + b."""

    def __init__(self, vocab_cap: int, q_dims: int | None) -> None:
        self.count = np.zeros(vocab_cap * vocab_cap, dtype=np.int64)
        self.qsum = None if q_dims is None else np.zeros((vocab_cap * vocab_cap, q_dims))

    def add(self, corpus: _Corpus, tokens: IntArray, sign: int) -> None:
        """Add (sign +1) or remove (-1) the counted pairs among ``tokens``."""
        left, codes = corpus.pairs(tokens)
        if len(codes) == 0:
            return
        if self.qsum is None and len(codes) * 4 > len(self.count):
            self.count += sign * np.bincount(codes, minlength=len(self.count))
            return
        order = np.argsort(codes, kind="stable")
        codes = codes[order]
        first = np.flatnonzero(np.r_[True, codes[1:] != codes[:-1]])
        uniq = codes[first]
        self.count[uniq] += sign * np.diff(np.r_[first, len(codes)])
        if self.qsum is None:
            return
        # q in position order (sequential reads), summed per pair code in chunks (bounded temporaries)
        lengths = corpus.tlen[corpus.tok[left]] + corpus.tlen[corpus.tok[left + corpus.tlen[corpus.tok[left]]]]
        for lo in range(0, len(left), _CHUNK):
            hi = min(lo + _CHUNK, len(left))
            q = corpus.obs.q(left[lo:hi], lengths[lo:hi])
            chunk_codes = corpus.tok[left[lo:hi]] * corpus.V + corpus.tok[left[lo:hi] + corpus.tlen[corpus.tok[left[lo:hi]]]]
            sub = np.argsort(chunk_codes, kind="stable")
            chunk_codes = chunk_codes[sub]
            starts = np.flatnonzero(np.r_[True, chunk_codes[1:] != chunk_codes[:-1]])
            sums = np.add.reduceat(q[sub], starts, axis=0)
            if sign > 0:
                self.qsum[chunk_codes[starts]] += sums
            else:
                self.qsum[chunk_codes[starts]] -= sums


_CHUNK = 1 << 16


def train_merges(
    labels: IntArray,
    lengths: IntArray | Sequence[int],
    k: int,
    n_max: int,
    *,
    method: str = "freq",
    obs: FloatArray | ObsPrefix | None = None,
    epsilon: float = 1e-6,
    min_occurrences: int = 1,
    max_length: int | None = None,
    progress: ProgressFn | None = None,
) -> list[Merge]:
    """Merge pairs of tokens until the vocabulary (k primitives + merges) has ``n_max`` entries.

    Args:
        labels: primitive label (0..k-1) of every step, episodes concatenated.
        lengths: steps of each episode, in order.
        k: number of primitives; merged tokens get ids k, k+1, ...
        n_max: vocabulary size to reach.
        method: ``"freq"`` picks the pair with most occurrences, ``"dist"`` the pair whose
            mean occurrence q is farthest (Mahalanobis, covariance + epsilon I) from the q
            of the subwords merged so far (mean 0 and covariance I before the first merge).
        obs: (steps, D) observations feeding q, or their :class:`ObsPrefix`; None gives q of
            dimension 0.
        epsilon: ridge of the covariance (dist).
        min_occurrences: pairs occurring fewer times are never merged.
        max_length: pairs whose subword would exceed this many steps are never merged.
        progress: called as ``progress(merges_done, merges_wanted)`` after each merge.

    Returns:
        The merges in order; fewer than ``n_max - k`` when no pair qualifies any more.

    Ties are broken towards the smallest pair (left id, then right id); for dist, distances
    within ``TIE_TOLERANCE`` (relative) of the maximum count as tied. The result is a
    deterministic function of the input.
    """
    # The linear algebra here is on small matrices: BLAS threads only contend (10x slower on 2 busy cores).
    with threadpool_limits(limits=1, user_api="blas"):
        return _train_merges(
            labels, lengths, k, n_max, method, obs, epsilon, min_occurrences, max_length, progress
        )


def _train_merges(
    labels: IntArray,
    lengths: IntArray | Sequence[int],
    k: int,
    n_max: int,
    method: str,
    obs: FloatArray | ObsPrefix | None,
    epsilon: float,
    min_occurrences: int,
    max_length: int | None,
    progress: ProgressFn | None,
) -> list[Merge]:
    labels = np.asarray(labels, dtype=np.int64)
    lengths = np.asarray(lengths, dtype=np.int64)
    if n_max < k:
        msg = f"n_max={n_max} is smaller than the k={k} primitives"
        raise ConfigError(msg)
    if labels.ndim != 1 or (len(labels) and (labels.min() < 0 or labels.max() >= k)):
        msg = f"labels must be a 1-D array of primitive ids in [0, {k})"
        raise SkillVocabError(msg)
    if (lengths < 1).any() or int(lengths.sum()) != len(labels):
        msg = f"episode lengths must be >= 1 and sum to the {len(labels)} labels, got sum {int(lengths.sum())}"
        raise SkillVocabError(msg)
    prefix = obs if isinstance(obs, ObsPrefix) else ObsPrefix.from_array(obs, lengths)
    if len(prefix.shift) != len(labels):
        msg = f"observations cover {len(prefix.shift)} steps but there are {len(labels)} labels"
        raise SkillVocabError(msg)
    corpus = _Corpus(labels, lengths, n_max, prefix)
    corpus.tlen[:k] = 1
    q_dims = prefix.dims
    table = _PairTable(n_max, q_dims if method == "dist" else None)
    table.add(corpus, np.arange(len(labels), dtype=np.int64), +1)
    merged_q: list[FloatArray] = []
    q_mean, q_cov = np.zeros(q_dims), np.eye(q_dims)
    wanted = n_max - k
    merges: list[Merge] = []
    min_count = max(1, min_occurrences)
    for z in range(k, n_max):
        eligible = table.count >= min_count
        if max_length is not None:
            pair_len = (corpus.tlen[:, None] + corpus.tlen[None, :]).ravel()
            eligible &= pair_len <= max_length
        candidates = np.flatnonzero(eligible)
        if len(candidates) == 0:
            break
        if method == "freq":
            best = int(candidates[np.argmax(table.count[candidates])])  # first max = smallest pair
        else:
            assert table.qsum is not None  # noqa: S101
            cand_q = table.qsum[candidates] / table.count[candidates, None]
            d = mahalanobis(cand_q, q_mean, q_cov, epsilon)
            top = d.max()
            # first of the (near-)tied maxima = smallest pair; the tolerance absorbs summation order
            best = int(candidates[np.argmax(d >= top - TIE_TOLERANCE * max(1.0, abs(float(top))))])
        a, b = divmod(best, n_max)
        occ, gone_idx, touched = corpus.merge_plan(a, b)
        assert len(occ) == table.count[best], (a, b, len(occ), table.count[best])  # noqa: S101
        length = int(corpus.tlen[a] + corpus.tlen[b])
        if method == "freq":
            q = None  # not part of the criterion: computed later for the subwords that survive
            score = float(len(occ))
        else:
            q = corpus.obs.q(occ, length).mean(axis=0)
            score = float(mahalanobis(q[None, :], q_mean, q_cov, epsilon)[0])
        table.add(corpus, touched, -1)
        corpus.apply(a, b, z, occ, gone_idx)
        table.add(corpus, _remove_sorted(touched, occ + corpus.tlen[a]), +1)
        merges.append(Merge(a, b, z, len(occ), length, q, score, occ))
        if q is not None:
            merged_q.append(q)
            stacked = np.asarray(merged_q)
            q_mean, q_cov = stacked.mean(axis=0), population_cov(stacked)
        if progress is not None:
            progress(len(merges), wanted)
    return merges
