"""What a result records about the machine it ran on (benchmarks, experiment runs, datasets)."""

from __future__ import annotations

from pathlib import Path


def cpu_model() -> str:
    """The CPU's model name as /proc/cpuinfo reports it, or "unknown"."""
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
    except OSError:
        return "unknown"
    return next((line.split(":", 1)[1].strip() for line in lines if line.startswith("model name")), "unknown")
