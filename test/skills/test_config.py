"""VocabConfig validation."""

from __future__ import annotations

import pytest

from sas_ros.errors import ConfigError
from sas_ros.skills import VocabConfig


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"method": "bpe"}, "method must be one of"),
        ({"n_max": 0}, "n_max must be an integer >= 1"),
        ({"n_min": 20, "n_max": 10}, "must not exceed n_max"),
        ({"k": 0}, "k must be None or an integer"),
        ({"k": 50, "n_max": 40}, "primitives alone overflow"),
        ({"epsilon": 0.0}, "epsilon must be"),
        ({"epsilon": float("nan")}, "epsilon must be"),
        ({"max_length": 1}, "max_length must be"),
        ({"obs_dims": ()}, "obs_dims must be"),
        ({"obs_dims": (1, 1)}, "duplicates"),
        ({"obs_dims": (-1,)}, "obs_dims must be"),
        ({"min_occurrences": 0}, "min_occurrences"),
        ({"n_max": 100_000, "n_min": 10}, "pair table"),
        ({"seed": 1.5}, "seed must be an integer"),
        ({"n_max": True}, "n_max must be an integer"),
        ({"kmeans_sample": 0}, "kmeans_sample"),
        ({"threads": 0}, "threads must be"),
    ],
)
def test_invalid_config_raises(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        VocabConfig(**kwargs)


def test_defaults_and_round_trip() -> None:
    cfg = VocabConfig(obs_dims=[0, 1])  # lists are accepted and frozen to tuples
    assert cfg.obs_dims == (0, 1)
    assert cfg.resolved_k(2) == 4
    assert VocabConfig.from_dict(cfg.to_dict()) == cfg
    with pytest.raises(ConfigError, match="unknown vocabulary config key"):
        VocabConfig.from_dict({"nmax": 3})
