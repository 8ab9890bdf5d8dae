"""What a result records about the machine it ran on (benchmarks, experiment runs, datasets)."""

from __future__ import annotations

import os
from pathlib import Path

VECTOR_UNITS = (("amx_tile", "AMX"), ("avx512f", "AVX-512"), ("avx2", "AVX2"))
"""The widest matrix or vector unit, first found wins: what sets the learner's matmul speed."""


def cpu_fields(cpuinfo: str | None = None) -> dict[str, str]:
    """The first processor's fields in /proc/cpuinfo (``cpuinfo``: its text, read when None); empty where
    there is none (not Linux)."""
    if cpuinfo is None:
        try:
            cpuinfo = Path("/proc/cpuinfo").read_text()
        except OSError:
            return {}
    first = cpuinfo.split("\n\n", 1)[0]
    return {key.strip(): value.strip() for key, sep, value in (line.partition(":") for line in first.splitlines()) if sep}


def cpu_model(cpuinfo: str | None = None) -> str:
    """The CPU's model name as /proc/cpuinfo reports it, with its family, model and widest vector unit
    (virtual machines often report one name, such as "AMD EPYC", for CPUs of different speed), or "unknown"."""
    fields = cpu_fields(cpuinfo)
    name = fields.get("model name", "unknown")
    flags = set(fields.get("flags", "").split())
    detail = [f"family {fields['cpu family']} model {fields['model']}"] if "cpu family" in fields and "model" in fields else []
    detail += [label for flag, label in VECTOR_UNITS if flag in flags][:1]
    return f"{name} ({', '.join(detail)})" if detail and name != "unknown" else name


CPU_TIMES = ("user", "nice", "system", "idle", "iowait", "irq", "softirq", "steal")
"""The first columns of /proc/stat's cpu line, in clock ticks (guest time is counted in user already)."""


def busy_core_seconds(stat: str | None = None) -> float | None:
    """Seconds the cores have been busy since boot, summed over them: every process's CPU time, the kernel's
    and the hypervisor's steal (/proc/stat's first line, less idle and iowait; ``stat``: its text, read when
    None), or None where there is none (not Linux)."""
    if stat is None:
        try:
            stat = Path("/proc/stat").read_text()
        except OSError:
            return None
    first = stat.splitlines()[0].split() if stat.strip() else []
    if len(first) <= len(CPU_TIMES) or first[0] != "cpu":
        return None
    spent = dict(zip(CPU_TIMES, map(int, first[1:])))
    return sum(v for k, v in spent.items() if k not in ("idle", "iowait")) / os.sysconf("SC_CLK_TCK")
