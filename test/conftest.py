"""Shared fixtures. Every test gets its own ROS_DOMAIN_ID and loopback-only discovery."""

from __future__ import annotations

import itertools
import os

import pytest

from sas_ros.ros_env import apply_network_defaults

# Spread domains over processes (pytest-xdist workers or parallel CI runs) and tests.
# Valid ROS 2 domain ids for Fast DDS on one host: 0..101 and 215..232; use 1..100.
_DOMAINS = itertools.cycle(range(1 + (os.getpid() * 7) % 50, 101))

apply_network_defaults()
assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"


@pytest.fixture(autouse=True)
def ros_domain(monkeypatch: pytest.MonkeyPatch) -> int:
    """A ROS_DOMAIN_ID for this test alone (child processes inherit it)."""
    domain = next(_DOMAINS)
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    return domain


@pytest.fixture
def log_dir(tmp_path):  # noqa: ANN001, ANN201
    """Where node processes of a test write their logs (shown on failure via the path)."""
    path = tmp_path / "logs"
    path.mkdir()
    return path
