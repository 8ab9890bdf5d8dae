"""The layering of sas_ros: the package graph follows an explicit table, has no cycles, and only
sas_ros.nodes may import rclpy or message packages (everything else, and sas_ros.nodes.params, is ROS-free)."""

from __future__ import annotations

import ast
import graphlib
import pkgutil
import subprocess
import sys
from pathlib import Path

import sas_ros

ROS_PACKAGES = ("rclpy", "std_msgs", "sensor_msgs", "geometry_msgs", "std_srvs", "rosgraph_msgs", "rcl_interfaces",
                "nav_msgs", "visualization_msgs")

PACKAGE_ROOT = Path(sas_ros.__file__).resolve().parent

BASE = frozenset({"errors", "config", "files", "machine", "integrity", "interfaces", "settings"})
"""The modules at the top of sas_ros that everything may use; they import nothing of sas_ros but errors (and
config, SacConfig's module, the settings it is declared with)."""
ALLOWED: dict[str, frozenset[str]] = {
    "errors": frozenset(),
    "config": frozenset({"errors", "settings"}),
    "files": frozenset(),
    "machine": frozenset(),
    "integrity": frozenset(),
    "interfaces": frozenset({"errors"}),
    "settings": frozenset({"errors"}),
    "runtime": frozenset({"errors", "config", "files"}),
    "data": BASE,
    "skills": BASE | {"data"},
    "sim": BASE | {"skills"},
    "collection": BASE | {"runtime", "data", "sim"},
    "rl": BASE | {"runtime", "data", "skills", "sim"},
    "experiments": BASE | {"runtime", "data", "skills", "sim", "collection", "rl"},
    "nodes": BASE | {"runtime", "data", "skills", "sim", "rl"},
    "tools": BASE | {"runtime", "data", "skills", "sim", "collection", "rl", "experiments", "nodes"},
}
"""Which parts of sas_ros (its subpackages and top-level modules) each part may import, at module level,
in a function or for type checking alike. Nothing but the tools imports the nodes."""


def module_name(path: Path) -> str:
    parts = ["sas_ros", *path.relative_to(PACKAGE_ROOT).with_suffix("").parts]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported_names(path: Path) -> set[str]:
    """Every sas_ros name the file imports, wherever the import statement is (``from a import b``: a and a.b)."""
    name = module_name(path)
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            package = name if path.name == "__init__.py" else name.rpartition(".")[0]
            base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1]) if node.level else ""
            module = ".".join(p for p in (base, node.module or "") if p)
            names.add(module)
            names.update(f"{module}.{alias.name}" for alias in node.names)
    return {n for n in names if n == "sas_ros" or n.startswith("sas_ros.")}


def module_graph() -> dict[str, set[str]]:
    """module -> the sas_ros modules it imports (a name resolves to the longest module it starts with)."""
    files = {module_name(p): p for p in sorted(PACKAGE_ROOT.rglob("*.py"))}

    def resolve(name: str) -> str:
        while name not in files:
            name = name.rpartition(".")[0]
        return name

    graph: dict[str, set[str]] = {}
    for name, path in files.items():
        targets = {resolve(n) for n in imported_names(path)}
        graph[name] = {t for t in targets if t != name and not name.startswith(f"{t}.")}  # its own packages: inside
    return graph


def part(module: str) -> str:
    return module.split(".")[1] if "." in module else ""


def package_graph() -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {}
    for module, targets in module_graph().items():
        if part(module):
            graph.setdefault(part(module), set()).update(part(t) for t in targets if part(t) != part(module))
    return graph


def test_the_graph_sees_function_level_and_type_checking_imports() -> None:
    graph = module_graph()
    assert "sas_ros.sim.mazes" in graph["sas_ros.sim.skill_render"]  # module level
    assert "sas_ros.skills" in graph["sas_ros.sim.skill_render"]  # under TYPE_CHECKING
    assert "sas_ros.rl" in graph["sas_ros.experiments.plan"]  # in a function (torch is heavy)
    assert "sas_ros.interfaces" in graph["sas_ros.nodes.convert"]


def test_every_part_is_in_the_table() -> None:
    assert set(package_graph()) == set(ALLOWED)


def test_packages_import_only_what_the_table_allows() -> None:
    graph = module_graph()
    wrong = sorted(f"{module} imports {target}" for module, targets in graph.items() for target in targets
                   if part(target) != part(module) and part(target) not in ALLOWED[part(module)])
    assert not wrong, "\n".join(wrong)


def test_no_cycles_between_packages_or_modules() -> None:
    graphlib.TopologicalSorter(ALLOWED).prepare()  # raises CycleError
    graphlib.TopologicalSorter(package_graph()).prepare()
    graphlib.TopologicalSorter(module_graph()).prepare()


def ros_free_modules() -> list[str]:
    names = [m.name for m in pkgutil.walk_packages(sas_ros.__path__, "sas_ros.")]
    ros_free_nodes = ("sas_ros.nodes", "sas_ros.nodes.params")  # the parameters: read by config/, docs and tests
    return sorted(n for n in names
                  if (n in ros_free_nodes or not n.startswith("sas_ros.nodes")) and n != "sas_ros.tools.demo")


def test_there_are_modules_to_check() -> None:
    modules = ros_free_modules()
    for expected in ("sas_ros.skills", "sas_ros.rl", "sas_ros.sim.mazes", "sas_ros.data.bag", "sas_ros.data.reader",
                     "sas_ros.nodes.params"):
        assert expected in modules


def test_pure_modules_import_with_ros_blocked() -> None:
    blocked = "; ".join(f"sys.modules[{p!r}] = None" for p in ROS_PACKAGES)
    imports = "; ".join(f"importlib.import_module({m!r})" for m in ros_free_modules())
    code = f"import importlib, sys; {blocked}; {imports}"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=180, check=False)  # noqa: S603
    assert result.returncode == 0, result.stderr[-3000:]


ACTING = ("sas_ros.nodes.policy", "sas_ros.nodes.skill_executor", "sas_ros.nodes.sim_bridge", "sas_ros.rl.actor")
"""What acts and never trains (the nodes, and the pipelined loop's actor process): it starts without torch,
seconds of imports and hundreds of MB."""


def test_what_acts_imports_without_torch() -> None:
    code = ("import importlib, sys; "
            f"[importlib.import_module(m) for m in {ACTING!r}]; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('torch', 'stable_baselines3')))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=180, check=True)  # noqa: S603
    assert result.stdout.strip() == "[]", result.stdout[:500]
