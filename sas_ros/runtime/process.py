"""Process hygiene shared by ``bringup``, the nodes, the test harness, the benchmarks and the experiments
runner (Linux, ROS-free)."""

from __future__ import annotations

import ctypes
import functools
import gc
import os
import platform
import signal
import time
from collections.abc import Callable

from sas_ros.errors import ConfigError

_PR_SET_PDEATHSIG = 1


@functools.cache
def _libc() -> ctypes.CDLL:
    """The C library, for the calls Python's os module lacks (prctl, sched_setattr/getattr)."""
    return ctypes.CDLL("libc.so.6", use_errno=True)


def die_with_parent() -> None:
    """Ask the kernel to SIGTERM this process when its parent dies, so no worker outlives a killed parent.

    Called in the child (``preexec_fn`` of a subprocess, ``initializer`` of a process pool).
    """
    _libc().prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)


def allowed_cpus() -> set[int]:
    """The CPUs this process may run on (``os.sched_getaffinity``)."""
    return set(os.sched_getaffinity(0))


def check_cpus(cpus: object, what: str) -> tuple[int, ...]:
    """``cpus`` (a list or tuple) as a sorted tuple, each one a CPU this process may run on.

    Raises:
        ConfigError: not a list of integers, or one not among :func:`allowed_cpus`.
    """
    if not isinstance(cpus, list | tuple) or not all(isinstance(c, int) and not isinstance(c, bool) for c in cpus):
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


# sched_setattr/sched_getattr, which Python's os module lacks: (set, get) syscall numbers.
_SCHED_ATTR_SYSCALLS = {"x86_64": (314, 315), "aarch64": (274, 275)}
TIME_SLICE_US_RANGE = (100, 100_000)  # the kernel's bounds on a requested slice


class _SchedAttr(ctypes.Structure):
    _fields_ = [("size", ctypes.c_uint32), ("sched_policy", ctypes.c_uint32), ("sched_flags", ctypes.c_uint64),
                ("sched_nice", ctypes.c_int32), ("sched_priority", ctypes.c_uint32),
                ("sched_runtime", ctypes.c_uint64), ("sched_deadline", ctypes.c_uint64),
                ("sched_period", ctypes.c_uint64), ("sched_util_min", ctypes.c_uint32),
                ("sched_util_max", ctypes.c_uint32)]


def _sched_attr_syscalls() -> tuple[int, int] | None:
    return _SCHED_ATTR_SYSCALLS.get(platform.machine())


def _get_sched_attr(tid: int) -> _SchedAttr | None:
    numbers = _sched_attr_syscalls()
    if numbers is None:
        return None
    attr = _SchedAttr()
    return attr if _libc().syscall(numbers[1], tid, ctypes.byref(attr), ctypes.sizeof(attr), 0) == 0 else None


def time_slice_us(tid: int = 0) -> float | None:
    """The time slice (us) thread ``tid`` (0: the calling one) has under normal scheduling, or None
    where sched_getattr is not wired or fails. Kernels before 6.12 report 0."""
    attr = _get_sched_attr(tid)
    return None if attr is None else attr.sched_runtime / 1000


def request_time_slice(slice_us: int, tid: int = 0) -> str | None:
    """Ask the kernel for a ``slice_us`` time slice for thread ``tid`` (0: the calling one) under normal
    scheduling (EEVDF's custom slices, Linux >= 6.12; no privileges needed for one's own threads);
    threads it starts later inherit it.

    A thread with a shorter slice than the one running preempts it when it wakes, rather than
    waiting out the other's slice (1.4 ms by default here, several when a kernel thread runs):
    what a light periodic thread, such as a control tick, wants. Its nice value is kept.

    Returns None when applied, else why not (another architecture, an older kernel that ignores
    the request, or the kernel's refusal).

    Raises:
        ConfigError: ``slice_us`` outside the kernel's bounds, :data:`TIME_SLICE_US_RANGE`.
    """
    low, high = TIME_SLICE_US_RANGE
    if not low <= slice_us <= high:
        msg = f"a time slice must be {low}-{high} us, got {slice_us}"
        raise ConfigError(msg)
    numbers = _sched_attr_syscalls()
    attr = _get_sched_attr(tid)
    if numbers is None or attr is None:
        return "sched_getattr is not available on this machine"
    if attr.sched_policy not in (os.SCHED_OTHER, os.SCHED_BATCH):
        return "the thread is not under normal scheduling"
    attr.size, attr.sched_flags, attr.sched_runtime = ctypes.sizeof(attr), 0, slice_us * 1000
    if _libc().syscall(numbers[0], tid, ctypes.byref(attr), 0) != 0:
        return f"sched_setattr failed: {os.strerror(ctypes.get_errno())}"
    if time_slice_us(tid) != slice_us:
        return "this kernel ignores a requested slice (it needs Linux 6.12 or later)"
    return None


def run_fifo(priority: int) -> str | None:
    """Run the calling thread under SCHED_FIFO ``priority`` (1-99), as ros2_control's controller manager
    does. Returns None when applied, else why not (it needs CAP_SYS_NICE)."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (OSError, AttributeError) as err:
        return str(err)
    return None


def request_time_slice_for_process(slice_us: int) -> str | None:
    """:func:`request_time_slice` for every thread this process has (DDS's included) and, through
    them, every thread it starts later. Returns None when applied to all, else why not."""
    for task in os.listdir("/proc/self/task"):
        why_not = request_time_slice(slice_us, int(task))
        if why_not and os.path.exists(f"/proc/self/task/{task}"):  # not merely a thread that ended meanwhile
            return why_not
    return None


def apply_thread_scheduling(priority: int, slice_us: int) -> tuple[bool, str] | None:
    """SCHED_FIFO ``priority`` for the calling thread or, with none, ``slice_us`` time slices for the process's
    threads (a waking tick then preempts a running thread sooner; docs/realtime.md). Returns (applied, one line
    saying what was done or why not), or None when neither was asked for."""
    if priority:
        why_not = run_fifo(priority)
        setting, instead = f"thread_priority {priority}", "normal scheduling"
        done = f"the calling thread runs SCHED_FIFO priority {priority}"
    elif slice_us:
        why_not = request_time_slice_for_process(slice_us)
        setting, instead = f"thread_slice_us {slice_us}", "the kernel's slice"
        done = f"its threads ask for {slice_us} us time slices"
    else:
        return None
    return (True, done) if why_not is None else (False, f"{setting} not applied ({why_not}): {instead}")
