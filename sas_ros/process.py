"""Child-process hygiene shared by ``bringup``, the test harness and the experiments runner (Linux, ROS-free)."""

from __future__ import annotations

import ctypes
import os
import signal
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


def child_setup(cpus: tuple[int, ...] = ()) -> Callable[[], None]:
    """The ``preexec_fn`` of a node process: :func:`die_with_parent`, and with ``cpus`` pinned to them.

    Pinned before ``exec``, so every thread the process starts later (DDS's included) inherits it,
    as ``taskset`` in a launch prefix would.
    """

    def setup() -> None:
        die_with_parent()
        if cpus:
            os.sched_setaffinity(0, cpus)

    return setup
