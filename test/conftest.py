"""Shared fixtures. Every test gets its own ROS_DOMAIN_ID and loopback-only discovery."""

from __future__ import annotations

import fcntl
import itertools
import os
import random
import socket
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from sas_ros.runtime.ros_env import apply_network_defaults

# Spread domains over processes (pytest-xdist workers or parallel CI runs) and tests, from a random start.
# Valid ROS 2 domain ids for Fast DDS on one host: 0..101 and 215..232; use 1..100.
# SAS_ROS_TEST_DOMAINS=60-69 keeps a run to its own range, away from others' on a shared host.
_RANGE = os.environ.get("SAS_ROS_TEST_DOMAINS", "")
if _RANGE:
    _LOW, _, _HIGH = _RANGE.partition("-")
    _POOL = range(int(_LOW), int(_HIGH or _LOW) + 1)
else:
    _POOL = range(1, 101)
_START = random.SystemRandom().randrange(len(_POOL))  # not the pid: fresh containers repeat pids
_DOMAINS = itertools.cycle([*_POOL[_START:], *_POOL[:_START]])
# A domain is held by a lock file for its test's duration: two workers, or two runs sharing /tmp, that
# happen to reach the same domain at once would otherwise see each other's nodes.
_LOCKS = Path(tempfile.gettempdir()) / "sas_ros_test_domains"


def _domain_in_use(domain: int) -> bool:
    """Whether a DDS participant of ``domain`` lives in this network namespace: Fast DDS binds participant
    i's unicast discovery port, 7410 + 250·domain + 2·i, without address reuse."""
    for participant in range(4):
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
            try:
                probe.bind(("127.0.0.1", 7410 + 250 * domain + 2 * participant))
            except OSError:
                return True
    return False


apply_network_defaults()
assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
if "PYTEST_XDIST_WORKER" in os.environ:  # a worker per core: torch's second thread would only contend
    os.environ.setdefault("OMP_NUM_THREADS", "1")


def _claim_domain(order: Iterator[int] = _DOMAINS, size: int = len(_POOL), timeout_s: float = 600.0) -> tuple[int, int]:
    """The next domain of ``order`` (a cycle over ``size`` domains) that no other test holds and no
    participant uses, and the descriptor of its held lock."""
    _LOCKS.mkdir(exist_ok=True)
    deadline = time.monotonic() + timeout_s
    while True:
        for _ in range(size):
            domain = next(order)
            fd = os.open(_LOCKS / f"{domain}.lock", os.O_CREAT | os.O_RDWR, 0o666)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                continue
            if _domain_in_use(domain):  # a run that takes no locks (another checkout, a lingering node)
                os.close(fd)
                continue
            return domain, fd
        if time.monotonic() > deadline:
            raise RuntimeError(f"every ROS_DOMAIN_ID of the test pool stayed held or in use for {timeout_s:.0f} s")
        time.sleep(0.2)


@pytest.fixture(autouse=True)
def ros_domain(monkeypatch: pytest.MonkeyPatch) -> Iterator[int]:
    """A ROS_DOMAIN_ID for this test alone (child processes inherit it), held until the test ends."""
    domain, fd = _claim_domain()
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
