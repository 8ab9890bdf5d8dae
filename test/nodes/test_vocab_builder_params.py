"""vocab_builder's parameters are checked before any bag is read."""

from __future__ import annotations

import pytest

from sas_ros.errors import ConfigError
from sas_ros.nodes.params import VocabBuilderParams
from sas_ros.settings import build


@pytest.mark.parametrize(("values", "message"), [
    ({"method": "bpe"}, "method must be one of"),
    ({"n_min": 50, "n_max": 10}, "n_min"),
    ({"kmeans_n_init": -1}, "kmeans_n_init must be an integer >= 1"),
    ({"observation_fields": ["/joint_states:position"]}, "observation_fields needs action_field too"),
    ({"action_field": ":position"}, "field spec ':position'"),
])
def test_a_bad_value_is_refused_on_construction(values: dict[str, object], message: str) -> None:
    # the bag does not exist: a check after loading would fail on it instead
    with pytest.raises(ConfigError, match=message):
        build(VocabBuilderParams, {"bag": ["/no/such/bag"], **values})
