"""k-means beyond kmeans_fit_max steps: fit on a seeded subset, then label every step by its nearest centroid."""

from __future__ import annotations

import numpy as np
import pytest

from sas_ros.errors import ConfigError
from sas_ros.skills import VocabConfig
from sas_ros.skills.discretize import discretize


def test_labels_are_nearest_centroids_and_deterministic() -> None:
    rng = np.random.default_rng(0)
    centres = np.array([[-1.0, -1.0], [1.0, 1.0], [1.0, -1.0], [-1.0, 1.0]])
    actions = centres[rng.integers(4, size=5000)] + rng.normal(scale=0.1, size=(5000, 2))
    capped = discretize(actions, 4, seed=3, sample=500, fit_max=1000)
    again = discretize(actions, 4, seed=3, sample=500, fit_max=1000)
    np.testing.assert_array_equal(capped.labels, again.labels)
    np.testing.assert_array_equal(capped.centroids, again.centroids)
    distances = ((actions[:, None, :] - capped.centroids[None]) ** 2).sum(axis=2)
    np.testing.assert_array_equal(capped.labels, distances.argmin(axis=1))
    assert capped.inertia == pytest.approx(distances.min(axis=1).sum())
    full = discretize(actions, 4, seed=3, sample=500, fit_max=None)
    assert capped.inertia == pytest.approx(full.inertia, rel=0.01)  # well-separated clusters: same solution


def test_fit_max_is_validated() -> None:
    with pytest.raises(ConfigError, match="kmeans_fit_max"):
        VocabConfig(kmeans_fit_max=0)
