"""Process hygiene shared by ``bringup``, the nodes, the test harness, the benchmarks and the experiments
runner (Linux, ROS-free)."""

from __future__ import annotations

import ctypes
import gc
import os
import signal
import time
from collections.abc import Callable

from sas_ros.errors import ConfigError

_PR_SET_PDEATHSIG = 1


def die_with_parent() -> None:
    """Ask the kernel to SIGTERM this process when its parent dies, so no worker outlives a killed parent.

    Called in the child (``preexec_fn`` of a subprocess, ``initializer`` of a process pool).
    """
    libc = ctypes.CDLL("libc.so.6", use_errno=True)
    libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)


def allowed_cpus() -> set[int]:
    """The CPUs this process may run on (``os.sched_getaffinity``)."""
    return set(os.sched_getaffinity(0))


def check_cpus(cpus: object, what: str) -> tuple[int, ...]:
    """``cpus`` (a list or tuple) as a sorted tuple, each one a CPU this process may run on.

    Raises:
        ConfigError: not a list of integers, or one not among :func:`allowed_cpus`.
    """
    numbers = isinstance(cpus, list | tuple) and all(isinstance(c, int) and not isinstance(c, bool) for c in cpus)
    if not numbers:
        msg = f"{what}: cpus must be a list of CPU numbers, got {cpus!r}"
        raise ConfigError(msg)
    outside = sorted(set(cpus) - allowed_cpus())
    if outside:
        msg = f"{what}: cpus {outside} are not available here (this machine allows {sorted(allowed_cpus())})"
        raise ConfigError(msg)
    return tuple(sorted(set(cpus)))


def check_fifo_priority(priority: object, what: str) -> int:
    """``priority`` (absent: None) as a SCHED_FIFO priority 1-99, or 0 for normal scheduling."""
    if priority is None:
        return 0
    if isinstance(priority, bool) or not isinstance(priority, int) or not 0 <= priority <= 99:  # noqa: PLR2004
        msg = f"{what}: fifo_priority must be an integer 1-99 (0: normal scheduling), got {priority!r}"
        raise ConfigError(msg)
    return priority


def child_setup(cpus: tuple[int, ...] = (), fifo_priority: int = 0, name: str = "") -> Callable[[], None]:
    """The ``preexec_fn`` of a node process: :func:`die_with_parent`, with ``cpus`` pinned to them,
    and with ``fifo_priority`` under SCHED_FIFO at that priority.

    Both are set before ``exec``, so every thread the process starts later (DDS's included) inherits
    them, as ``taskset`` or ``chrt`` in a launch prefix would. Without the right to SCHED_FIFO
    (CAP_SYS_NICE) the process says so on stderr and runs with normal scheduling.
    """

    def setup() -> None:
        die_with_parent()
        if cpus:
            os.sched_setaffinity(0, cpus)
        if fifo_priority:
            try:
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(fifo_priority))
            except OSError as err:
                os.write(2, f"[{name}] fifo_priority {fifo_priority} not applied ({err}): normal scheduling\n".encode())

    return setup


class GcPauses:
    """This process's garbage-collection pauses from construction until ``stop()``: their count and
    the longest (ms). A pause in a real-time stream's sender or receiver shows as late messages that
    no timer caused. Constant memory, so a node can keep one for its whole life."""

    def __init__(self) -> None:
        self.count = 0
        self.max_ms = 0.0
        self._started = 0
        gc.callbacks.append(self._on_gc)

    def _on_gc(self, phase: str, _info: dict) -> None:
        if phase == "start":
            self._started = time.perf_counter_ns()
        else:
            self.count += 1
            self.max_ms = max(self.max_ms, (time.perf_counter_ns() - self._started) / 1e6)

    def stop(self) -> None:
        if self._on_gc in gc.callbacks:
            gc.callbacks.remove(self._on_gc)
