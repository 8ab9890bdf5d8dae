"""die_with_parent: a child whose parent is killed gets SIGTERM instead of living on; GcPauses counts collections."""

from __future__ import annotations

import gc
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

PARENT = """
import subprocess, sys, time
from sas_ros.process import die_with_parent
child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"], preexec_fn=die_with_parent)
print(child.pid, flush=True)
time.sleep(60)
"""


def test_a_child_dies_with_its_killed_parent() -> None:
    parent = subprocess.Popen([sys.executable, "-c", PARENT], stdout=subprocess.PIPE, text=True)
    assert parent.stdout is not None
    child_pid = int(parent.stdout.readline())
    parent.send_signal(signal.SIGKILL)
    parent.wait(10)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        try:
            os.kill(child_pid, 0)
        except ProcessLookupError:
            return
        # reparented to init (or a subreaper) it may linger as a zombie until reaped: check its state
        stat = Path(f"/proc/{child_pid}/stat")
        if stat.exists() and stat.read_text().split(") ")[1].startswith("Z"):
            return
        time.sleep(0.05)
    os.kill(child_pid, signal.SIGKILL)
    msg = f"child {child_pid} outlived its killed parent"
    raise AssertionError(msg)


def test_child_setup_pins_the_child_before_it_runs() -> None:
    from sas_ros.process import child_setup

    cpu = min(os.sched_getaffinity(0))
    output = subprocess.run(
        [sys.executable, "-c", "import os, threading; t = threading.Thread(target=lambda: None); t.start(); "
                               "print(sorted(os.sched_getaffinity(0)))"],
        preexec_fn=child_setup((cpu,)), capture_output=True, text=True, check=True,  # noqa: PLW1509
    ).stdout
    assert output.strip() == f"[{cpu}]"


def test_check_cpus_names_what_is_wrong() -> None:
    import pytest

    from sas_ros.errors import ConfigError
    from sas_ros.process import check_cpus

    assert check_cpus([min(os.sched_getaffinity(0))] * 2, "x") == (min(os.sched_getaffinity(0)),)
    with pytest.raises(ConfigError, match=r"node a: cpus \[4096\] are not available here"):
        check_cpus([4096], "node a")
    with pytest.raises(ConfigError, match="node a: cpus must be a list of CPU numbers"):
        check_cpus([True], "node a")


def test_gc_pauses_counts_collections_until_stopped() -> None:
    from sas_ros.process import GcPauses

    pauses = GcPauses()
    garbage = [[i] for i in range(200_000)]  # a full collection walks these: a measurable pause
    gc.collect()
    gc.collect()
    assert pauses.count >= 2 and pauses.max_ms > 0.0
    del garbage
    pauses.stop()
    counted = pauses.count
    gc.collect()
    assert pauses.count == counted
