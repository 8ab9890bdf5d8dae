"""die_with_parent: a child whose parent is killed gets SIGTERM instead of living on; GcPauses counts collections;
request_time_slice asks the kernel for a thread's EEVDF slice."""

from __future__ import annotations

import gc
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

PARENT = """
import subprocess, sys, time
from sas_ros.runtime.process import die_with_parent
child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"], preexec_fn=die_with_parent)
print(child.pid, flush=True)
time.sleep(60)
"""


def test_a_child_dies_with_its_killed_parent() -> None:
    parent = subprocess.Popen([sys.executable, "-c", PARENT], stdout=subprocess.PIPE, text=True)  # noqa: S603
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
    from sas_ros.runtime.process import child_setup

    cpu = min(os.sched_getaffinity(0))
    output = subprocess.run(
        [sys.executable, "-c", "import os, threading; t = threading.Thread(target=lambda: None); t.start(); "
                               "print(sorted(os.sched_getaffinity(0)))"],
        preexec_fn=child_setup((cpu,)), capture_output=True, text=True, check=True,
    ).stdout
    assert output.strip() == f"[{cpu}]"


def test_check_cpus_names_what_is_wrong() -> None:
    import pytest

    from sas_ros.errors import ConfigError
    from sas_ros.runtime.process import check_cpus

    assert check_cpus([min(os.sched_getaffinity(0))] * 2, "x") == (min(os.sched_getaffinity(0)),)
    with pytest.raises(ConfigError, match=r"node a: cpus \[4096\] are not available here"):
        check_cpus([4096], "node a")
    with pytest.raises(ConfigError, match="node a: cpus must be a list of CPU numbers"):
        check_cpus([True], "node a")


def test_gc_pauses_counts_collections_until_stopped() -> None:
    from sas_ros.runtime.process import GcPauses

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


def _kernel_has_custom_slices() -> bool:
    import platform

    return tuple(int(part) for part in platform.release().split(".")[:2]) >= (6, 12)


def _in_a_thread(work: object) -> object:
    """``work()`` in a fresh thread: a slice or nice value set there leaves the test process's own alone."""
    import threading

    result: list[object] = []
    thread = threading.Thread(target=lambda: result.append(work()))
    thread.start()
    thread.join()
    return result[0]


def test_a_requested_time_slice_is_the_threads_and_its_new_threads_and_keeps_its_nice() -> None:
    import threading

    from sas_ros.runtime.process import request_time_slice, time_slice_us

    def work() -> tuple[object, ...]:
        os.nice(3)  # per thread on Linux
        why_not = request_time_slice(250)
        child: list[float | None] = []
        thread = threading.Thread(target=lambda: child.append(time_slice_us()))
        thread.start()
        thread.join()
        return why_not, time_slice_us(), child[0], os.getpriority(os.PRIO_PROCESS, threading.get_native_id())

    why_not, mine, childs, nice = _in_a_thread(work)
    main_slice = time_slice_us()
    if not _kernel_has_custom_slices():
        assert why_not == "this kernel ignores a requested slice (it needs Linux 6.12 or later)"
        return
    assert why_not is None
    assert mine == childs == 250.0  # a thread started after the request inherits it
    assert nice == 3
    assert main_slice != 250.0  # the test process's own thread kept the kernel's


def test_a_time_slice_outside_the_kernels_bounds_is_refused_by_name() -> None:
    import pytest

    from sas_ros.errors import ConfigError
    from sas_ros.runtime.process import request_time_slice

    for slice_us in (50, 200_000):
        with pytest.raises(ConfigError, match=f"a time slice must be 100-100000 us, got {slice_us}"):
            request_time_slice(slice_us)


def test_a_thread_off_normal_scheduling_is_told_a_slice_does_not_apply() -> None:
    from sas_ros.runtime.process import request_time_slice

    def work() -> str | None:
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))  # lowering needs no privilege
        return request_time_slice(250)

    assert _in_a_thread(work) == "the thread is not under normal scheduling"


PROCESS_SLICES = """
import os, threading
from sas_ros.runtime.process import request_time_slice_for_process, time_slice_us
started = threading.Event(); release = threading.Event()
def before():
    started.set(); release.wait()
early = threading.Thread(target=before, daemon=True); early.start(); started.wait()  # daemon: an error cannot hang us
print(request_time_slice_for_process(300))
late = []
after = threading.Thread(target=lambda: late.append(time_slice_us())); after.start(); after.join()
slices = {t: time_slice_us(int(t)) for t in os.listdir("/proc/self/task")}
# a joined thread can stay listed a moment after it ends, with no slice to read
print(sorted({v for t, v in slices.items() if v is not None or os.path.exists(f"/proc/self/task/{t}")} | set(late)))
release.set(); early.join()
"""


def test_a_time_slice_for_the_process_is_every_threads_before_and_after() -> None:
    done = subprocess.run([sys.executable, "-c", PROCESS_SLICES], capture_output=True, text=True, timeout=60, check=True)  # noqa: S603
    why_not, slices = done.stdout.splitlines()
    if not _kernel_has_custom_slices():
        assert why_not == "this kernel ignores a requested slice (it needs Linux 6.12 or later)"
        return
    assert why_not == "None"
    assert slices == "[300.0]"  # the main thread, one started before the request, one after


def test_thread_scheduling_says_in_one_line_what_it_did_or_why_not() -> None:
    from sas_ros.runtime.process import apply_thread_scheduling

    assert apply_thread_scheduling(0, 0) is None
    said: list[tuple[bool, str] | None] = []
    thread = threading.Thread(target=lambda: said.append(apply_thread_scheduling(1, 100)))  # its own thread only
    thread.start()
    thread.join()
    applied, line = said[0]  # type: ignore[misc]
    if applied:
        assert line == "the calling thread runs SCHED_FIFO priority 1"
    else:  # without CAP_SYS_NICE
        assert line.startswith("thread_priority 1 not applied (") and line.endswith("): normal scheduling"), line
