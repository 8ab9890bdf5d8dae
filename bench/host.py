"""What a benchmark records about the machine it ran on: one description for every bench/ script.

The CPU model is part of it because ratios move with it: with the same code, the headless/lockstep
ratio of bench/executor.py was 3.2-3.5x on the Intel Sapphire Rapids host of 2026-12-13 and about
2.1-2.2x on the AMD EPYC host of 2026-12-17 (docs/benchmarks.md).
"""

from __future__ import annotations

import os
import platform
from pathlib import Path


def cpu_model() -> str:
    """The CPU's model name as /proc/cpuinfo reports it, or "unknown"."""
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
    except OSError:
        return "unknown"
    return next((line.split(":", 1)[1].strip() for line in lines if line.startswith("model name")), "unknown")


def machine() -> str:
    """e.g. "Linux x86_64, AMD EPYC, 2 cores, Python 3.11.7"."""
    return (f"{platform.system()} {platform.machine()}, {cpu_model()}, {os.cpu_count()} cores, "
            f"Python {platform.python_version()}")


def cpu_pressure() -> float | None:
    """Share of the last 10 s in which some runnable task waited for a CPU (%), or None."""
    try:
        line = Path("/proc/pressure/cpu").read_text().splitlines()[0]
    except OSError:
        return None
    return float(line.split()[1].split("=")[1])


def cpu_steal_ms() -> float | None:
    """CPU time the hypervisor gave to others while this VM's vCPUs wanted it, summed over the vCPUs
    since boot (ms, in 1/CLK_TCK steps), or None: a difference over a window shows whether a stall
    there was the host's."""
    try:
        fields = Path("/proc/stat").read_text().splitlines()[0].split()
    except OSError:
        return None
    return int(fields[8]) * 1000 / os.sysconf("SC_CLK_TCK")  # cpu user nice system idle iowait irq softirq steal
