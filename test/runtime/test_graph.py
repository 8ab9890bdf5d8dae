"""The bringup graph's supervisor in process, over real child processes that stand in for nodes."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
import yaml

from sas_ros.errors import ConfigError
from sas_ros.files import config_file
from sas_ros.runtime.graph import GraphSpec, NodeSpec, Supervisor, default_graph, load_graph, parse_overrides

REPO = Path(__file__).resolve().parents[2]

# Each child says it is up (a file) once its signal handlers are in place, as a node joins the graph.
CHILD = """
import pathlib, signal, sys, time
ready, kind = pathlib.Path(sys.argv[1]), sys.argv[2]
if kind == "crash":
    sys.exit(3)
if kind == "stubborn":
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # SIGTERM still ends it, with -15
else:
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: sys.exit(0))
ready.touch()
time.sleep(60)
sys.exit(4)
"""


class ChildSupervisor(Supervisor):
    """Runs :data:`CHILD` (its kind: the node's name) where bringup runs a node."""

    def __init__(self, graph: GraphSpec, folder: Path) -> None:
        super().__init__(graph, log_prefix="[test]")
        self.folder = folder

    def command(self, spec: NodeSpec) -> list[str]:
        return [sys.executable, "-c", CHILD, str(self.ready(spec)), spec.name]

    def ready(self, spec: NodeSpec) -> Path:
        return self.folder / spec.fqn.strip("/").replace("/", "__")

    def node_names(self) -> set[str]:
        return {spec.fqn for spec in self.graph.nodes if self.ready(spec).exists()}


def _graph(*names: str, startup_timeout_s: float = 20.0, shutdown_timeout_s: float = 10.0) -> GraphSpec:
    nodes = tuple(NodeSpec(executable="recorder", name=name) for name in names)
    return GraphSpec(nodes, startup_timeout_s=startup_timeout_s, shutdown_timeout_s=shutdown_timeout_s)


def test_the_default_graph_is_the_source_trees_bringup_yaml() -> None:
    """bringup and the demo (the README's main job) start it when given no graph file."""
    assert default_graph() == REPO / "config" / "bringup.yaml"
    graph = load_graph(default_graph())
    assert {"recorder", "vocab_builder", "learner", "sim_bridge"} <= {node.name for node in graph.nodes}


def test_a_missing_config_file_names_where_it_was_looked_for() -> None:
    with pytest.raises(FileNotFoundError, match=r"nope\.yaml not found in .*config"):
        config_file("nope.yaml")


def test_command_names_the_node_its_parameter_files_and_remaps(tmp_path: Path) -> None:
    params = tmp_path / "learner.yaml"
    spec = NodeSpec(executable="learner", name="trainer", namespace="/w1", params_files=(params,),
                    parameters={"seed": 3}, remaps=("transitions:=/t",))
    supervisor = Supervisor(GraphSpec((spec,)))
    args = supervisor.command(spec)
    assert args[:7] == [sys.executable, "-m", "sas_ros.nodes.learner", "--ros-args", "-r", "__node:=trainer", "-r"]
    assert args[7] == "__ns:=/w1"
    files = [args[i + 1] for i, arg in enumerate(args) if arg == "--params-file"]
    assert files[0] == str(params)
    assert yaml.safe_load(Path(files[1]).read_text()) == {"/**": {"ros__parameters": {"seed": 3}}}
    assert args[-2:] == ["-r", "transitions:=/t"]
    supervisor.stop()
    assert not Path(files[1]).exists()


def test_nodes_up_and_stopped_cleanly(tmp_path: Path) -> None:
    supervisor = ChildSupervisor(_graph("a", "b"), tmp_path)
    supervisor.start()
    try:
        assert supervisor.wait_until_up(supervisor.node_names)
        assert supervisor.up == {"/a", "/b"}
        supervisor.watch(0.3)
    finally:
        supervisor.stop()
    assert supervisor.failed == []
    assert [p.returncode for p in supervisor.processes.values()] == [0, 0]


def test_a_node_that_exits_at_start_fails_the_start(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    supervisor = ChildSupervisor(_graph("a", "crash"), tmp_path)
    supervisor.start()
    try:
        assert not supervisor.wait_until_up(supervisor.node_names)
    finally:
        supervisor.stop()
    assert supervisor.failed == ["/crash"]
    assert "[test] node /crash exited with code 3 during start-up" in capsys.readouterr().out


def test_a_node_not_up_in_time_is_named_and_stopped(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    supervisor = ChildSupervisor(_graph("a", startup_timeout_s=0.5), tmp_path)
    supervisor.start()
    try:
        assert not supervisor.wait_until_up(set)  # never seen in the graph
    finally:
        supervisor.stop()  # SIGTERM: it never joined
    assert supervisor.failed == ["/a"]
    assert "node(s) ['/a'] not up after" in capsys.readouterr().out
    assert supervisor.processes["/a"].returncode == 0


def test_a_node_that_ignores_sigint_is_terminated(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    supervisor = ChildSupervisor(_graph("a", "stubborn", shutdown_timeout_s=0.5), tmp_path)
    supervisor.start()
    try:
        assert supervisor.wait_until_up(supervisor.node_names)
    finally:
        supervisor.stop()
    out = capsys.readouterr().out
    assert "node /stubborn ignored SIGINT; terminating" in out
    assert "node /stubborn exited with code -15 on shutdown" in out
    assert supervisor.failed == ["/stubborn"]
    assert supervisor.processes["/a"].returncode == 0


def test_watch_reports_a_node_that_dies(tmp_path: Path) -> None:
    supervisor = ChildSupervisor(_graph("a", "b"), tmp_path)
    supervisor.start()
    try:
        assert supervisor.wait_until_up(supervisor.node_names)
        supervisor.processes["/b"].kill()
        supervisor.watch(None)  # returns when a node dies
    finally:
        supervisor.stop()
    assert supervisor.failed == ["/b"]


def test_overrides_parse_as_yaml_values() -> None:
    assert parse_overrides(["learner.lr=0.001", "policy.seed=3", "learner.hidden=[8, 8]"]) == {
        "learner": {"lr": 0.001, "hidden": [8, 8]}, "policy": {"seed": 3}}
    with pytest.raises(ConfigError, match="expected node.param=value"):
        parse_overrides(["learner=3"])
