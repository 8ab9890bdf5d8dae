"""The network-safety defaults: loopback-only discovery and a per-test domain."""

from __future__ import annotations

import os
import subprocess
import sys

from sas_ros.ros_env import apply_network_defaults


def test_sets_localhost_discovery_where_unset() -> None:
    env: dict[str, str] = {}
    apply_network_defaults(env)
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert env["RMW_IMPLEMENTATION"] == "rmw_fastrtps_cpp"


def test_keeps_user_choice() -> None:
    env = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "OFF", "RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"}
    apply_network_defaults(env)
    assert env == {"ROS_AUTOMATIC_DISCOVERY_RANGE": "OFF", "RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"}


def test_importing_nodes_sets_the_default_before_rclpy() -> None:
    env = {k: v for k, v in os.environ.items() if k != "ROS_AUTOMATIC_DISCOVERY_RANGE"}
    code = (
        "import os, sys; import sas_ros.nodes; "
        "print(os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'])"
    )
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "LOCALHOST"


def test_each_test_has_its_own_domain(ros_domain: int) -> None:
    assert os.environ["ROS_DOMAIN_ID"] == str(ros_domain)
    assert 1 <= ros_domain <= 100
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
