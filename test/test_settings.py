"""The settings mechanism: a core config's fields become node parameters, train options and grid fields."""

from __future__ import annotations

import argparse
import dataclasses
import typing

import pytest

from sas_ros.config import SAC_PRESETS
from sas_ros.errors import ConfigError
from sas_ros.experiments.grid import AgentSpec
from sas_ros.nodes.common import defaults_of, from_ros, ros_description, to_ros
from sas_ros.nodes.params import LearnerParams, VocabBuilderParams
from sas_ros.rl import SacConfig
from sas_ros.config import TrainConfig
from sas_ros.settings import add_options, build, embed, given_options, param, settings_of
from sas_ros.skills import VocabConfig
from sas_ros.tools import train


@dataclasses.dataclass(frozen=True)
class _Core:
    period_s: float | None = param(2.0, "how often", off="never")
    path: str | None = param(None, "where", off="nowhere")
    widths: tuple[int, ...] = param((4, 4), "widths")
    mode: str = param("a", "mode", choices=("a", "b"))
    fast: bool = param(False, "go fast")


def test_a_field_added_to_a_core_config_is_a_node_parameter_and_a_train_option() -> None:
    grown = dataclasses.make_dataclass(
        "GrownSac", [("new_knob", int, param(3, "a knob no one had"))], bases=(SacConfig,), frozen=True)
    node_params = dataclasses.make_dataclass(
        "GrownParams", [("seed", int, param(0, "seed")), ("sac", grown, embed(grown, read_only=True))], frozen=True)
    knob = next(s for s in settings_of(node_params) if s.name == "new_knob")
    assert (knob.doc, knob.default, knob.read_only, knob.group) == ("a knob no one had", 3, True, "sac")
    assert defaults_of(node_params)["new_knob"] == 3
    parser = argparse.ArgumentParser()
    add_options(parser, grown)
    assert "a knob no one had" in parser.format_help()
    args = parser.parse_args(["--new-knob", "5", "--gamma", "0.5"])
    assert given_options(args, grown) == {"new_knob": 5, "gamma": 0.5}
    built = build(node_params, {"new_knob": 7})
    assert built.sac.new_knob == 7 and built.sac.gamma == SacConfig().gamma


def test_every_core_field_is_a_learner_parameter_and_a_train_option() -> None:
    learner = {s.name: s for s in settings_of(LearnerParams)}
    help_text = train.build_parser().format_help()
    for field in dataclasses.fields(SacConfig):
        assert learner[field.name].doc == field.metadata["doc"] and learner[field.name].read_only
        assert f"--{field.name.replace('_', '-')}" in help_text
    for field in dataclasses.fields(TrainConfig):
        if field.name != "progress_bar":  # --no-progress
            assert f"--{field.name.replace('_', '-')}" in help_text
    builder = {s.name for s in settings_of(VocabBuilderParams)}
    assert {f.name for f in dataclasses.fields(VocabConfig)} <= builder


def test_ros_reads_zero_and_empty_as_none() -> None:
    period, path, widths = settings_of(_Core)[:3]
    assert (to_ros(period, None), to_ros(path, None), to_ros(widths, (4, 4))) == (0.0, "", [4, 4])
    assert (from_ros(period, 0.0), from_ros(path, ""), from_ros(period, 1.5), from_ros(path, "x")) == (None, None, 1.5, "x")
    assert from_ros(widths, []) == []  # a list that cannot be off stays a list
    assert ros_description(period) == "how often; 0: never"
    assert ros_description(path) == "where; empty: nowhere"
    assert defaults_of(_Core) == {"period_s": 2.0, "path": "", "widths": [4, 4], "mode": "a", "fast": False}


def test_command_line_options_of_a_config() -> None:
    parser = argparse.ArgumentParser()
    add_options(parser, _Core)
    args = parser.parse_args(["--period-s", "none", "--widths", "8,16", "--fast"])
    assert given_options(args, _Core) == {"period_s": None, "widths": (8, 16), "fast": True}
    assert given_options(parser.parse_args([]), _Core) == {}
    assert "how often; none: never (default: 2.0)" in " ".join(parser.format_help().split())
    with pytest.raises(SystemExit):
        parser.parse_args(["--mode", "c"])
    with pytest.raises(SystemExit):
        parser.parse_args(["--widths", "none"])  # cannot be off


def test_build_refuses_unknown_settings() -> None:
    with pytest.raises(ConfigError, match="unknown setting"):
        build(_Core, {"perod_s": 1.0})


def test_train_takes_a_preset_under_the_options_given() -> None:
    args = train.build_parser().parse_args(["--preset", "sparse_maze", "--initial-alpha", "0.5",
                                            "--checkpoint-minutes", "none", "--no-tensorboard"])
    _, sac, config = train.configs(args)
    assert sac == SacConfig(**{**SAC_PRESETS["sparse_maze"], "initial_alpha": 0.5})
    assert config.checkpoint_minutes is None and not config.tensorboard and config.progress_bar
    _, sac, config = train.configs(train.build_parser().parse_args([]))
    assert sac == SacConfig() and config == TrainConfig()


def test_a_preset_under_the_changes_given() -> None:
    assert SacConfig.from_preset("sparse_maze", hidden=(64,)) == SacConfig(**{**SAC_PRESETS["sparse_maze"], "hidden": (64,)})
    assert SacConfig.from_preset(None) == SacConfig() == build(LearnerParams, {}).sac
    with pytest.raises(ConfigError, match="unknown preset"):
        SacConfig.from_preset("sparse")


def test_the_grid_agent_mirrors_sac_config() -> None:
    sac_types = typing.get_type_hints(SacConfig)
    for name, annotation in typing.get_type_hints(AgentSpec).items():
        assert sac_types[name] == annotation, name
    assert AgentSpec().sac_config() == SacConfig.from_preset("sparse_maze", learning_starts=100)
    assert AgentSpec(batch_size=32).sac_config(buffer_size=5_000).buffer_size == 5_000
