from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from sas_ros.errors import ConfigError
from sas_ros.rl import smdp_return


def test_known_answer_discounted_sum_and_gamma_power() -> None:
    assert smdp_return([0.0, 0.0, 1.0], 0.9, False) == pytest.approx((0.81, 0.729))


def test_termination_does_not_bootstrap() -> None:
    reward, discount = smdp_return([0.0, 1.0], 0.9, True)
    assert reward == pytest.approx(0.9)
    assert discount == 0.0


def test_truncation_bootstraps_with_real_length() -> None:
    # a 10-step skill cut to 3 steps by the time limit: not terminal, and L = 3, not 10
    reward, discount = smdp_return(np.zeros(3), 0.99, False)
    assert reward == 0.0
    assert discount == pytest.approx(0.99**3)


def test_length_one_is_ordinary_td() -> None:
    assert smdp_return([0.5], 0.99, False) == pytest.approx((0.5, 0.99))


def test_authors_release_is_undiscounted_with_fixed_gamma() -> None:
    assert smdp_return([1.0, 1.0, 1.0], 0.9, False, authors_release=True) == pytest.approx((3.0, 0.9))
    assert smdp_return([1.0, 1.0], 0.9, True, authors_release=True) == pytest.approx((2.0, 0.0))


@given(st.lists(st.floats(-10, 10), min_size=1, max_size=30), st.floats(0.0, 1.0))
def test_matches_composed_one_step_backups(rewards: list[float], gamma: float) -> None:
    # R + γ^L V  equals  r_0 + γ (r_1 + γ (... + γ V))  for any V
    value = 3.7
    reward, discount = smdp_return(rewards, gamma, False)
    nested = value
    for r in reversed(rewards):
        nested = r + gamma * nested
    assert reward + discount * value == pytest.approx(nested, rel=1e-9, abs=1e-9)


@pytest.mark.parametrize(
    ("rewards", "gamma", "match"),
    [([], 0.9, "at least one"), ([1.0], 1.5, "gamma"), ([np.nan], 0.9, "finite")],
)
def test_rejects_bad_input(rewards: list[float], gamma: float, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        smdp_return(rewards, gamma, False)
