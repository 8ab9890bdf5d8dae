"""The learner's parameters as ROS declares them: SacConfig's fields, a preset's params file, "" as None."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from sas_ros.errors import ConfigError
from sas_ros.nodes.common import declare_params
from sas_ros.nodes.params import LearnerParams
from sas_ros.rl import SacConfig

REPO = Path(__file__).resolve().parents[2]


def _declared(overrides: dict[str, object]) -> tuple[LearnerParams, dict[str, object]]:
    import rclpy
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    rclpy.init()
    try:
        node = Node("learner_params", parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()])
        try:
            params = declare_params(node, LearnerParams)
            return params, {name: node.get_parameter(name).value for name in ("initial_alpha", "hidden", "checkpoint")}
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown()


def test_the_preset_params_file_gives_the_preset() -> None:
    preset = yaml.safe_load((REPO / "config" / "learner_sparse_maze.yaml").read_text())["/**"]["ros__parameters"]
    params, ros = _declared(preset)
    assert params.sac == SacConfig.from_preset("sparse_maze")
    assert list(ros["hidden"]) == [128, 128]  # what `ros2 param get` shows
    params, ros = _declared({**preset, "initial_alpha": 0.5})  # -p after --params-file
    assert params.sac == SacConfig.from_preset("sparse_maze", initial_alpha=0.5)


def test_the_defaults_are_sac_config_and_empty_is_none() -> None:
    params, ros = _declared({})
    assert params.sac == SacConfig() and params.checkpoint is None
    assert ros["checkpoint"] == ""
    params, _ = _declared({"checkpoint": "run/learner.ckpt", "stats_period_s": 0.0})
    assert params.checkpoint == "run/learner.ckpt" and params.stats_period_s is None


def test_a_bad_value_is_refused() -> None:
    with pytest.raises(ConfigError, match="parameter matmul_dtype must be one of"):
        _declared({"matmul_dtype": "float16"})
    with pytest.raises(ConfigError, match="node learner_params: gamma must be in"):
        _declared({"gamma": 2.0})
