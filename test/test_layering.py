"""Only sas_ros.nodes may import rclpy or message packages: everything else is ROS-free."""

from __future__ import annotations

import pkgutil
import subprocess
import sys

import sas_ros

ROS_PACKAGES = ("rclpy", "std_msgs", "sensor_msgs", "geometry_msgs", "std_srvs", "rosgraph_msgs", "rcl_interfaces",
                "nav_msgs", "visualization_msgs")


def ros_free_modules() -> list[str]:
    names = [m.name for m in pkgutil.walk_packages(sas_ros.__path__, "sas_ros.")]
    return sorted(n for n in names if not n.startswith("sas_ros.nodes") and n != "sas_ros.tools.demo")


def test_there_are_modules_to_check() -> None:
    modules = ros_free_modules()
    for expected in ("sas_ros.skills", "sas_ros.rl", "sas_ros.sim.mazes", "sas_ros.data.bag", "sas_ros.data.reader"):
        assert expected in modules


def test_pure_modules_import_with_ros_blocked() -> None:
    blocked = "; ".join(f"sys.modules[{p!r}] = None" for p in ROS_PACKAGES)
    imports = "; ".join(f"importlib.import_module({m!r})" for m in ros_free_modules())
    code = f"import importlib, sys; {blocked}; {imports}"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=180, check=False)  # noqa: S603
    assert result.returncode == 0, result.stderr[-3000:]
