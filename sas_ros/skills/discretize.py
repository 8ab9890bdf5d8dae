"""Step 1 of Algorithm 1: k-means discretisation of demonstration actions (paper Section 3, Algorithm 1)."""

from __future__ import annotations

import contextlib
import warnings
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from threadpoolctl import threadpool_limits

from sas_ros.errors import SkillVocabError

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True)
class Discretization:
    """The primitives (centroids) and the label of every step."""

    centroids: FloatArray
    """(k, action_dim) cluster centres in the original action scale: primitive ``i`` is ``centroids[i]``."""
    labels: IntArray
    """(total_steps,) cluster label of every step, episodes concatenated in order."""
    inertia: float
    """k-means objective (sum of squared distances, in the fitted, possibly standardised, scale)."""


def discretize(
    actions: FloatArray,
    k: int,
    *,
    seed: int,
    standardize: bool = False,
    n_init: int = 10,
    max_iter: int = 300,
    sample: int | None = 20_000,
    fit_max: int | None = 1_000_000,
    threads: int | None = 1,
) -> Discretization:
    """Cluster ``actions`` into ``k`` primitives with scikit-learn's KMeans.

    The ``n_init`` k-means++ restarts run on a seeded random subset of ``sample`` steps
    (all steps when there are fewer, or when ``sample`` is None); one Lloyd run on all
    steps (or, beyond ``fit_max`` steps, on a seeded subset of ``fit_max``; every step is
    then labelled by its nearest centroid) starts from the best of them. Restarts matter (a single k-means++ run on
    the bundled PointMaze bag has a 37 % worse inertia) and on a 20k subset they cost a
    fraction of one full run, which also converges in a few iterations from there.

    With ``standardize`` each dimension is scaled to zero mean and unit variance
    before clustering (a constant dimension is only centred) and the centroids are
    mapped back, so ``centroids[labels]`` always lives in action units.

    ``threads`` caps scikit-learn's OpenMP and BLAS threads (None: the libraries' default,
    all cores). One thread is the default: on 2 cores it was faster than two (1.3 s against
    2.4 s for 1M x 8 steps, k=16) and does not collapse when the cores are shared (10 s).

    Example:
        >>> acts = np.array([[0.0, 0.0], [0.1, 0.0], [5.0, 5.0], [5.1, 5.0]])
        >>> d = discretize(acts, 2, seed=0)
        >>> bool(d.labels[0] == d.labels[1] != d.labels[2] == d.labels[3])
        True

    Raises:
        SkillVocabError: fewer steps than ``k`` or fewer than ``k`` distinct labels found.
    """
    from sklearn.cluster import KMeans  # noqa: PLC0415 - keeps `import sas_ros.skills` light
    from sklearn.exceptions import ConvergenceWarning  # noqa: PLC0415

    x = np.ascontiguousarray(actions, dtype=np.float64)
    if len(x) < k:
        msg = f"{len(x)} demonstration steps cannot form k={k} clusters"
        raise SkillVocabError(msg)
    if standardize:
        mean = x.mean(axis=0)
        std = x.std(axis=0)
        std[std == 0] = 1.0
        fit_x = (x - mean) / std
    else:
        fit_x = x
    limits = contextlib.nullcontext() if threads is None else threadpool_limits(limits=threads)
    with warnings.catch_warnings(), limits:
        warnings.simplefilter("ignore", ConvergenceWarning)  # checked below with a clearer message
        rng = np.random.default_rng(seed)
        if sample is not None and len(fit_x) > sample:
            subset = fit_x[np.sort(rng.choice(len(fit_x), size=sample, replace=False))]
            init = KMeans(n_clusters=k, n_init=n_init, max_iter=max_iter, random_state=seed).fit(subset)
            km = KMeans(n_clusters=k, init=init.cluster_centers_, n_init=1, max_iter=max_iter, random_state=seed)
        else:
            km = KMeans(n_clusters=k, n_init=n_init, max_iter=max_iter, random_state=seed)
        if fit_max is not None and len(fit_x) > fit_max:
            km.fit(fit_x[np.sort(rng.choice(len(fit_x), size=fit_max, replace=False))])
            labels = km.predict(fit_x).astype(np.int64)
            inertia = -float(km.score(fit_x))
        else:
            labels = km.fit_predict(fit_x).astype(np.int64)
            inertia = float(km.inertia_)
    used = np.bincount(labels, minlength=k)
    if (used == 0).any():
        msg = (
            f"k-means found only {int((used > 0).sum())} distinct clusters for k={k}: the demonstrations "
            f"have too few distinct actions; lower k"
        )
        raise SkillVocabError(msg)
    centroids = np.asarray(km.cluster_centers_, dtype=np.float64)
    if standardize:
        centroids = centroids * std + mean
    return Discretization(centroids=centroids, labels=labels, inertia=inertia)
