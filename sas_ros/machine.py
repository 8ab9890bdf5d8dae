"""What a result records about the machine it ran on (benchmarks, experiment runs, datasets)."""

from __future__ import annotations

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
