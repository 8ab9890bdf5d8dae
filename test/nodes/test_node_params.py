"""Every node parameter has its documented default in config/<node>.yaml and a row in docs/parameters.md."""

from __future__ import annotations

from pathlib import Path
from types import ModuleType

import pytest
import yaml

from sas_ros.config import SAC_PRESETS
from sas_ros.nodes.common import defaults_of
from sas_ros.nodes.params import NODE_PARAMS
from sas_ros.runtime.graph import NODE_EXECUTABLES, load_graph
from sas_ros.settings import settings_of

REPO = Path(__file__).resolve().parents[2]
PARAMETERS_DOC = REPO / "docs" / "parameters.md"


def test_every_node_has_a_parameter_class() -> None:
    assert set(NODE_PARAMS) == set(NODE_EXECUTABLES)


@pytest.mark.parametrize("node", sorted(NODE_PARAMS))
def test_config_file_matches_the_code(node: str) -> None:
    document = yaml.safe_load((REPO / "config" / f"{node}.yaml").read_text())
    assert document["/**"]["ros__parameters"] == defaults_of(NODE_PARAMS[node]), (
        f"config/{node}.yaml is stale: run .venv/bin/python scripts/write_node_configs.py"
    )


@pytest.mark.parametrize("node", sorted(NODE_PARAMS))
def test_every_parameter_is_described(node: str) -> None:
    for setting in settings_of(NODE_PARAMS[node]):
        assert setting.doc, f"{node}.{setting.name} has no description"


@pytest.mark.parametrize("node", sorted(NODE_PARAMS))
def test_parameters_doc_lists_every_parameter(node: str) -> None:
    doc = PARAMETERS_DOC.read_text()
    for setting in settings_of(NODE_PARAMS[node]):
        assert f"| {node} | `{setting.name}` |" in doc, f"docs/parameters.md has no row for {node} parameter {setting.name}"


def test_bringup_graph_is_valid() -> None:
    graph = load_graph(REPO / "config" / "bringup.yaml")
    assert [n.executable for n in graph.nodes][0] == "recorder"  # first up, last down
    for spec in graph.nodes:
        known = {s.name for s in settings_of(NODE_PARAMS[spec.executable])}
        assert set(spec.parameters) <= known, f"bringup.yaml: unknown parameters for {spec.name}"


def test_shipped_graphs_write_a_folder_per_start() -> None:
    """A fixed output path would stop a second start: the recorder never overwrites a bag."""
    for name in ("bringup.yaml", "bringup_workers.yaml"):
        first = load_graph(REPO / "config" / name, stamp="20261217-220000")
        second = load_graph(REPO / "config" / name, stamp="20261217-220100")
        paths = {spec.name: (spec.parameters.get("output"), spec.parameters.get("checkpoint")) for spec in first.nodes}
        assert paths["recorder"] == ("runs/20261217-220000/bag", None), name
        assert paths["learner"] == (None, "runs/20261217-220000/learner.ckpt"), name
        assert [s.parameters for s in first.nodes] != [s.parameters for s in second.nodes], name


def _generator() -> ModuleType:
    import importlib.util

    spec = importlib.util.spec_from_file_location("write_node_configs", REPO / "scripts" / "write_node_configs.py")
    assert spec is not None and spec.loader is not None
    generator = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(generator)
    return generator


def test_parameters_doc_table_is_current() -> None:
    doc = PARAMETERS_DOC.read_text()
    assert _generator().doc_with_table(doc) == doc, "run .venv/bin/python scripts/write_node_configs.py"


def test_preset_params_files_are_current() -> None:
    files = _generator().preset_files()
    assert set(files) == {f"learner_{name}.yaml" for name in SAC_PRESETS}
    for name, text in files.items():
        assert (REPO / "config" / name).read_text() == text, f"config/{name} is stale: run scripts/write_node_configs.py"


def test_readme_links_the_parameters_and_holds_no_table() -> None:
    readme = (REPO / "README.md").read_text()
    assert "docs/parameters.md" in readme
    assert "parameters:start" not in readme, "the generated table lives in docs/parameters.md"
