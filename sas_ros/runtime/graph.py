"""Bringup's graph, ROS-free: the graph file read into node specs, and the supervisor of their processes.

Graph file (``config/bringup.yaml``)::

    bringup:
      startup_timeout_s: 60.0
      shutdown_timeout_s: 10.0
      nodes:
        - executable: sim_bridge        # a sas_ros node
          name: sim_bridge              # node name (default: the executable)
          namespace: ""                 # e.g. /worker1
          params_file: sim_bridge.yaml  # relative to the graph file's folder
          parameters: {seed: 1}         # overrides on top of params_file
          remaps: ["command:=/effort_controller/commands"]
          cpus: [0]                     # pin the process to these CPUs (default: any)
          fifo_priority: 50             # the whole process under SCHED_FIFO 1-99 (default: normal)

``{run}`` in a parameter's value (a string, or a string in a list) stands for the UTC time the
graph was loaded, ``20261217-223459``: ``output: runs/{run}/bag`` gives each start a folder of its
own, where a fixed path would stop the second start (the recorder never overwrites a bag).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from sas_ros.config import run_stamp
from sas_ros.errors import ConfigError
from sas_ros.files import config_file
from sas_ros.runtime.process import check_cpus, check_fifo_priority, child_setup
from sas_ros.runtime.ros_env import apply_network_defaults

NODE_EXECUTABLES = ("vocab_builder", "policy", "skill_executor", "sim_bridge", "learner", "recorder", "player")
GRAPH_KEYS = {"startup_timeout_s", "shutdown_timeout_s", "nodes"}
NODE_KEYS = {"executable", "name", "namespace", "params_file", "parameters", "remaps", "cpus", "fifo_priority"}


@dataclass(frozen=True)
class NodeSpec:
    executable: str
    name: str
    namespace: str = ""
    params_files: tuple[Path, ...] = ()
    parameters: dict[str, Any] = field(default_factory=dict)
    remaps: tuple[str, ...] = ()
    cpus: tuple[int, ...] = ()
    """CPUs the process is pinned to (all its threads); empty: wherever the kernel schedules it."""
    fifo_priority: int = 0
    """SCHED_FIFO priority of the process (all its threads); 0: normal scheduling."""

    @property
    def fqn(self) -> str:
        namespace = self.namespace.rstrip("/")
        return f"{namespace}/{self.name}" if namespace else f"/{self.name}"


@dataclass(frozen=True)
class GraphSpec:
    nodes: tuple[NodeSpec, ...]
    startup_timeout_s: float = 60.0
    shutdown_timeout_s: float = 10.0


RUN_PLACEHOLDER = "{run}"


def _with_run(value: Any, stamp: str) -> Any:  # noqa: ANN401 - any parameter value
    if isinstance(value, str):
        return value.replace(RUN_PLACEHOLDER, stamp)
    if isinstance(value, list):
        return [_with_run(item, stamp) for item in value]
    return value


def load_graph(path: Path | str, overrides: dict[str, dict[str, Any]] | None = None,
               stamp: str | None = None) -> GraphSpec:
    """Read and validate a graph file; ``overrides`` maps node name -> extra parameters. ``{run}``
    in any parameter value becomes ``stamp`` (default: now, :func:`~sas_ros.config.run_stamp`)."""
    stamp = stamp or run_stamp()
    path = Path(path)
    if not path.is_file():
        msg = f"bringup graph file not found: {path}"
        raise ConfigError(msg)
    try:
        document = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as err:
        msg = f"{path}: not valid YAML: {err}"
        raise ConfigError(msg) from err
    root = document.get("bringup")
    if not isinstance(root, dict):
        msg = f"{path}: expected a top-level 'bringup:' mapping"
        raise ConfigError(msg)
    unknown = sorted(set(root) - GRAPH_KEYS)
    if unknown:
        msg = f"{path}: unknown key(s) {unknown} under bringup; known: {sorted(GRAPH_KEYS)}"
        raise ConfigError(msg)
    overrides = dict(overrides or {})
    nodes = []
    for index, entry in enumerate(root.get("nodes") or []):
        unknown = sorted(set(entry) - NODE_KEYS)
        if unknown:
            msg = f"{path}: node {index}: unknown key(s) {unknown}; known: {sorted(NODE_KEYS)}"
            raise ConfigError(msg)
        executable = entry.get("executable")
        if executable not in NODE_EXECUTABLES:
            msg = f"{path}: node {index}: executable {executable!r} is not one of {list(NODE_EXECUTABLES)}"
            raise ConfigError(msg)
        name = entry.get("name") or executable
        params_files = []
        if entry.get("params_file"):
            params_file = (path.parent / entry["params_file"]).resolve()
            if not params_file.is_file():
                msg = f"{path}: node {name}: params_file not found: {params_file}"
                raise ConfigError(msg)
            params_files.append(params_file)
        parameters = dict(entry.get("parameters") or {})
        parameters.update(overrides.pop(name, {}))
        parameters = {key: _with_run(value, stamp) for key, value in parameters.items()}
        cpus = entry.get("cpus")  # absent or null: any CPU; 0 or "0" is an error, not "any"
        nodes.append(
            NodeSpec(
                executable=executable,
                name=name,
                namespace=entry.get("namespace") or "",
                params_files=tuple(params_files),
                parameters=parameters,
                remaps=tuple(entry.get("remaps") or ()),
                cpus=check_cpus([] if cpus is None else cpus, f"{path}: node {name}"),
                fifo_priority=check_fifo_priority(entry.get("fifo_priority"), f"{path}: node {name}"),
            ),
        )
    if overrides:
        msg = f"overrides for unknown node(s) {sorted(overrides)}; the graph has {[n.name for n in nodes]}"
        raise ConfigError(msg)
    if not nodes:
        msg = f"{path}: the graph has no nodes"
        raise ConfigError(msg)
    return GraphSpec(
        nodes=tuple(nodes),
        startup_timeout_s=float(root.get("startup_timeout_s", 60.0)),
        shutdown_timeout_s=float(root.get("shutdown_timeout_s", 10.0)),
    )


class Supervisor:
    """Starts, watches and stops the processes of a graph."""

    def __init__(self, graph: GraphSpec, *, log_prefix: str = "[bringup]") -> None:
        self.graph = graph
        self.prefix = log_prefix
        self.processes: dict[str, subprocess.Popen[bytes]] = {}
        self._tmp = tempfile.TemporaryDirectory(prefix="sas_ros_bringup_")
        self.stop_requested = False
        self.failed: list[str] = []
        self.up: set[str] = set()  # the nodes seen in the ROS graph

    def log(self, text: str) -> None:
        print(f"{self.prefix} {text}", flush=True)  # noqa: T201 - a launcher talks on stdout

    def command(self, spec: NodeSpec) -> list[str]:
        args = [sys.executable, "-m", f"sas_ros.nodes.{spec.executable}", "--ros-args", "-r", f"__node:={spec.name}"]
        if spec.namespace:
            args += ["-r", f"__ns:={spec.namespace}"]
        for params_file in spec.params_files:
            args += ["--params-file", str(params_file)]
        if spec.parameters:
            extra = Path(self._tmp.name) / f"{spec.fqn.strip('/').replace('/', '__')}.yaml"
            extra.write_text(yaml.safe_dump({"/**": {"ros__parameters": spec.parameters}}))
            args += ["--params-file", str(extra)]
        for remap in spec.remaps:
            args += ["-r", remap]
        return args

    def start(self) -> None:
        env = apply_network_defaults(dict(os.environ))
        env["PYTHONUNBUFFERED"] = "1"
        env.setdefault("RCUTILS_COLORIZED_OUTPUT", "0")
        for spec in self.graph.nodes:
            self.processes[spec.fqn] = subprocess.Popen(  # noqa: S603 - our own interpreter and module
                self.command(spec),
                env=env,
                start_new_session=True,  # signals come from us, in order, not from the terminal
                preexec_fn=child_setup(spec.cpus, spec.fifo_priority, spec.fqn),  # noqa: PLW1509 - no threads started yet in the child
            )

    def dead(self) -> list[tuple[str, int]]:
        return [(fqn, p.returncode) for fqn, p in self.processes.items() if p.poll() is not None]

    def wait_until_up(self, node_names: Callable[[], set[str]]) -> bool:
        """Poll until every node is in the graph; False if one died or the timeout passed."""
        deadline = time.monotonic() + self.graph.startup_timeout_s
        expected = {spec.fqn for spec in self.graph.nodes}
        while time.monotonic() < deadline and not self.stop_requested:
            dead = self.dead()
            if dead:
                for fqn, code in dead:
                    self.log(f"node {fqn} exited with code {code} during start-up")
                    self.failed.append(fqn)
                return False
            self.up = expected & node_names()
            missing = expected - self.up
            if not missing:
                return True
            time.sleep(0.1)
        if not self.stop_requested:
            late = sorted(expected - node_names())
            self.log(f"node(s) {late} not up after {self.graph.startup_timeout_s:.0f} s")
            self.failed.extend(late)
        return False

    def watch(self, duration_s: float | None) -> None:
        """Run until the duration ends, a stop is requested, or a node dies."""
        deadline = None if duration_s is None else time.monotonic() + duration_s
        while not self.stop_requested and (deadline is None or time.monotonic() < deadline):
            dead = self.dead()
            if dead:
                for fqn, code in dead:
                    self.log(f"node {fqn} died with exit code {code}")
                    self.failed.append(fqn)
                return
            time.sleep(0.1)

    def stop(self) -> None:
        """SIGINT in reverse start order, then SIGTERM, then SIGKILL for stragglers.

        A node not yet in the ROS graph gets SIGTERM first: it may still be importing its modules,
        where SIGINT would print a KeyboardInterrupt traceback; once its node runs, both signals
        stop it the same way (:func:`~sas_ros.nodes.common.run_node`)."""
        for fqn, process in reversed(list(self.processes.items())):
            if process.poll() is not None:
                continue
            first = signal.SIGINT if fqn in self.up else signal.SIGTERM
            process.send_signal(first)
            try:
                process.wait(timeout=self.graph.shutdown_timeout_s)
            except subprocess.TimeoutExpired:
                self.log(f"node {fqn} ignored {first.name}; terminating")
                process.terminate()
                try:
                    process.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    process.kill()
                    process.wait()
            if process.returncode not in (0, -first) and fqn not in self.failed:
                self.log(f"node {fqn} exited with code {process.returncode} on shutdown")
                self.failed.append(fqn)
        self._tmp.cleanup()


def parse_overrides(items: list[str]) -> dict[str, dict[str, Any]]:
    """``node.param=value`` (value parsed as YAML) -> {node: {param: value}}."""
    overrides: dict[str, dict[str, Any]] = {}
    for item in items:
        key, sep, value = item.partition("=")
        node, dot, name = key.partition(".")
        if not sep or not dot or not node or not name:
            msg = f"--set {item!r}: expected node.param=value"
            raise ConfigError(msg)
        overrides.setdefault(node, {})[name] = yaml.safe_load(value)
    return overrides


def default_graph() -> Path:
    """config/bringup.yaml of the source tree or of the installed package (share/sas_ros/config)."""
    try:
        return config_file("bringup.yaml")
    except FileNotFoundError as err:
        raise ConfigError(f"no default bringup graph: {err}") from None
