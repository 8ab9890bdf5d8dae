"""The `ros2 run` layout exists after a pip install and after a colcon build."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from sas_ros.runtime.graph import NODE_EXECUTABLES

REPO = Path(__file__).resolve().parents[1]
EXECUTABLES = (*NODE_EXECUTABLES, "bringup")


def check_layout(prefix: Path) -> None:
    for executable in EXECUTABLES:
        path = prefix / "lib" / "sas_ros" / executable
        assert path.is_file(), f"missing {path}"
        assert os.access(path, os.X_OK), f"{path} is not executable"
    assert (prefix / "share" / "ament_index" / "resource_index" / "packages" / "sas_ros").is_file()
    assert (prefix / "share" / "sas_ros" / "package.xml").is_file()
    for config in [*(REPO / "config").glob("*.yaml"), *(REPO / "config").glob("*.json")]:
        assert (prefix / "share" / "sas_ros" / "config" / config.name).is_file(), f"{config.name} not installed"
    # sas_ros/runtime/ros_env.py points Fast DDS at the profile next to itself
    assert list(prefix.glob("lib/python3*/site-packages/sas_ros/runtime/fastdds_discovery.xml")), "discovery profile not installed"


def check_finds_maze_tasks(prefix: Path, env: dict[str, str], cwd: Path) -> None:
    """The installed sas_ros reads the installed config/ files: maze_tasks.yaml (MazeTask's defaults) and
    bringup.yaml (bringup's and the demo's default graph)."""
    site = next((prefix / "lib").glob("python3*/site-packages"))
    code = ("import sas_ros.sim.mazes as m, sas_ros.runtime.graph as g; print(m.__file__); print(m.maze_tasks_path()); "
            "print(g.default_graph())")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,  # noqa: S603
                            env=dict(env, PYTHONPATH=str(site)), cwd=cwd, check=False)
    assert result.returncode == 0, result.stderr[-3000:]
    module, mazes, graph = result.stdout.split()
    assert Path(module).is_relative_to(site), module
    assert Path(mazes) == prefix / "share" / "sas_ros" / "config" / "maze_tasks.yaml"
    assert Path(graph) == prefix / "share" / "sas_ros" / "config" / "bringup.yaml"


def copy_source(tmp_path: Path) -> Path:
    """Build from a copy so that build artefacts never land in the work tree."""
    source = tmp_path / "src" / "sas_ros"
    by_name = shutil.ignore_patterns(".venv", ".git", "runs", "build", "install", "log", "*.egg-info", "__pycache__",
                                     ".mypy_cache")

    def ignore(folder: str, names: list[str]) -> set[str]:
        top = {"data"} if Path(folder) == REPO else set()  # the datasets folder, not the sas_ros/data package
        return set(by_name(folder, names)) | (top & set(names))

    shutil.copytree(REPO, source, ignore=ignore)
    return source


@pytest.mark.slow
def test_pip_install_gives_the_ros2_run_layout(tmp_path: Path) -> None:
    # --ignore-installed: without it pip uninstalls the venv's own (editable) sas_ros first.
    source = copy_source(tmp_path)
    prefix = tmp_path / "prefix"
    subprocess.run(  # noqa: S603
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation", "--ignore-installed", "--prefix", str(prefix), str(source)],
        check=True,
        capture_output=True,
        timeout=300,
    )
    check_layout(prefix)
    check_finds_maze_tasks(prefix, dict(os.environ), tmp_path)
    result = subprocess.run([prefix / "lib" / "sas_ros" / "bringup", "--help"], capture_output=True, text=True, timeout=60, check=False)  # noqa: S603
    assert result.returncode == 0, result.stderr
    assert "graph" in result.stdout


@pytest.mark.slow
def test_colcon_build_gives_the_ros2_run_layout(tmp_path: Path) -> None:
    # the README's two commands, with the colcon a ROS install has (colcon-common-extensions, pinned)
    colcon = Path(sys.executable).parent / "colcon"
    assert colcon.is_file(), "colcon-common-extensions is part of requirements.txt"
    source = copy_source(tmp_path)  # <workspace>/src/sas_ros, as in the README
    env = dict(os.environ, PATH=f"{colcon.parent}{os.pathsep}{os.environ['PATH']}")
    script = ("colcon --log-base log build --packages-select sas_ros && source install/setup.bash && "
              "python -c 'import os, sas_ros; print(sas_ros.__file__); print(os.environ[\"AMENT_PREFIX_PATH\"])'")
    result = subprocess.run(["bash", "-c", script], capture_output=True, text=True, timeout=300, env=env,  # noqa: S603
                            check=False, cwd=source.parents[1])
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    prefix = tmp_path / "install" / "sas_ros"
    module_file, ament_prefix = result.stdout.strip().splitlines()[-2:]
    assert Path(module_file).resolve().is_relative_to(prefix.resolve())  # setup.bash put the install first
    assert str(prefix) in ament_prefix.split(os.pathsep)
    check_layout(prefix)
    check_finds_maze_tasks(prefix, env, tmp_path)
    site = next((prefix / "lib").glob("python3*/site-packages"))
    run_env = dict(env, PYTHONPATH=str(site))
    result = subprocess.run([prefix / "lib" / "sas_ros" / "bringup", "--help"], capture_output=True, text=True, timeout=60, env=run_env, check=False)  # noqa: S603
    assert result.returncode == 0, result.stderr
