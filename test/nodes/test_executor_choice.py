"""Which rclpy executor the nodes spin in (SAS_ROS_EXECUTOR), and a wrong choice named at start-up."""

from __future__ import annotations

from pathlib import Path

import pytest
from ros_harness import NodeProcess

from sas_ros.errors import ConfigError
from sas_ros.nodes.common import EXECUTOR_ENV, make_executor


@pytest.mark.parametrize(("value", "expected"), [(None, "EventsExecutor"), ("events", "EventsExecutor"),
                                                 ("single", "SingleThreadedExecutor")])
def test_the_variable_picks_the_executor(monkeypatch: pytest.MonkeyPatch, value: str | None, expected: str) -> None:
    import rclpy

    if value is None:
        monkeypatch.delenv(EXECUTOR_ENV, raising=False)
    else:
        monkeypatch.setenv(EXECUTOR_ENV, value)
    rclpy.init()
    try:
        executor = make_executor()
        assert type(executor).__name__ == expected
        executor.shutdown()
    finally:
        rclpy.try_shutdown()


def test_a_node_that_needs_the_single_threaded_executor_gets_it(monkeypatch: pytest.MonkeyPatch) -> None:
    """The recorder's callbacks take a MessageInfo, which the EventsExecutor cannot call (SystemError)."""
    import rclpy

    from sas_ros.nodes.recorder import Recorder

    monkeypatch.setenv(EXECUTOR_ENV, "events")
    rclpy.init()
    try:
        executor = make_executor(Recorder.required_executor)
        assert type(executor).__name__ == "SingleThreadedExecutor"
        executor.shutdown()
    finally:
        rclpy.try_shutdown()


def test_an_unknown_executor_is_one_clear_error(monkeypatch: pytest.MonkeyPatch, log_dir: Path) -> None:
    monkeypatch.setenv(EXECUTOR_ENV, "multi")
    with pytest.raises(ConfigError, match="SAS_ROS_EXECUTOR='multi': expected 'events' or 'single'"):
        make_executor()
    node = NodeProcess("sim_bridge", log_dir)
    assert node.wait(timeout=30) == 2
    assert "SAS_ROS_EXECUTOR='multi': expected 'events' or 'single'" in node.log()
    assert "Traceback" not in node.log()
