"""The archive's binned visits give the heatmap, the coverage and the goal cell's steps of every recorded
position."""

from __future__ import annotations

import numpy as np

from sas_ros.experiments.geometry import MazeGeometry, Visits
from sas_ros.experiments.grid import TASKS


def test_binned_visits_keep_histogram_and_coverage() -> None:
    geo = MazeGeometry(TASKS["pointmaze-medium"])
    x0, x1, y0, y1 = geo.extent
    rng = np.random.default_rng(0)
    walk = np.cumsum(rng.normal(0.0, 0.05, size=(20_000, 2)), axis=0)
    xy = np.clip(walk, [x0 + 1e-3, y0 + 1e-3], [x1 - 1e-3, y1 - 1e-3])
    visits = Visits.of(xy)
    binned = geo.binned(visits)
    assert len(binned.xy) < len(xy) and binned.steps == len(xy)
    np.testing.assert_array_equal(geo.histogram(binned), geo.histogram(visits))
    assert geo.coverage(binned) == geo.coverage(visits) > 0
    rows, cols = geo.cells(xy)
    in_goal = int(((rows == geo.goal_cell[0]) & (cols == geo.goal_cell[1])).sum())
    assert geo.steps_in_goal_cell(binned) == geo.steps_in_goal_cell(visits) == in_goal
    at_goal = Visits(np.array([geo.goal, geo.start]), np.array([3.0, 5.0]))
    assert geo.steps_in_goal_cell(at_goal) == 3 and geo.coverage(at_goal) == 2 / len(geo.free)
    pooled = Visits.pooled([binned, visits])
    assert pooled is not None and pooled.steps == 2 * len(xy)
    assert Visits.pooled([]) is None
