"""Shared fixtures. Every test gets its own ROS_DOMAIN_ID and loopback-only discovery."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest
from ros_domains import claim_domain

from sas_ros.runtime.ros_env import apply_network_defaults

apply_network_defaults()
assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
if "PYTEST_XDIST_WORKER" in os.environ:  # a worker per core: torch's second thread would only contend
    os.environ.setdefault("OMP_NUM_THREADS", "1")


@pytest.fixture(autouse=True)
def ros_domain(monkeypatch: pytest.MonkeyPatch) -> Iterator[int]:
    """A ROS_DOMAIN_ID for this test alone (child processes inherit it), held until the test ends."""
    domain, fd = claim_domain()
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    try:
        yield domain
    finally:
        os.close(fd)  # closing the only descriptor releases the lock


@pytest.fixture
def log_dir(tmp_path):  # noqa: ANN001, ANN201
    """Where node processes of a test write their logs (shown on failure via the path)."""
    path = tmp_path / "logs"
    path.mkdir()
    return path


# Node tests start DDS participants (node processes, bringup, an in-test rclpy node); so do these
# tests elsewhere, and these node tests do not.
ROS_FOLDERS = ("nodes",)
ROS_TESTS = frozenset({"runtime/test_ros_env.py::test_nodes_announce_for_longer_with_the_discovery_profile"})
DDS_FREE = frozenset({"nodes/test_viewer_msgs.py", "nodes/test_node_params.py"})
# Tests whose assertions hold a wall-clock window (rates, phases, pacing): a loaded host can fail them.
TIMING_TESTS = frozenset({
    "runtime/test_ros_env.py::test_nodes_announce_for_longer_with_the_discovery_profile",
    "nodes/test_skill_executor.py::test_timer_mode_moves_its_tick_off_the_state_stream",
    "nodes/test_skill_executor.py::test_timer_mode_reset_stops_the_stream_then_the_watchdog_zeroes",
    "nodes/test_skill_executor.py::test_timer_mode_on_sim_time_ticks_with_clock",
    "nodes/test_sim_bridge.py::test_realtime_mode_holds_the_command_and_publishes_sim_time",
    "nodes/test_sim_bridge.py::test_viewer_topics_come_at_their_rates_and_the_maze_is_latched",
    "nodes/test_learner_policy.py::test_policy_paced_to_the_learner_waits_for_weights_of_enough_updates",
    "nodes/test_skill_executor.py::test_a_remap_to_a_forward_command_controllers_topic_is_all_it_takes",
})
_TEST_ROOT = Path(__file__).resolve().parent


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Mark the DDS tests ``ros`` and the wall-clock window tests ``timing`` (pytest.ini declares both)."""
    for item in items:
        module = Path(item.path).resolve().relative_to(_TEST_ROOT).as_posix()
        test = f"{module}::{getattr(item, 'originalname', item.name)}"
        if (module.split("/")[0] in ROS_FOLDERS and module not in DDS_FREE) or test in ROS_TESTS:
            item.add_marker(pytest.mark.ros)
        if test in TIMING_TESTS:
            item.add_marker(pytest.mark.timing)
