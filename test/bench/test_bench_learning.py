"""bench/learning.py: its bfloat16 rows run only on CPUs with native bfloat16, and its last line keeps its keys."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "bench"


@pytest.fixture(scope="module")
def learning():  # noqa: ANN201
    sys.path.insert(0, str(BENCH))  # learning.py imports bench/host.py as a top-level module
    try:
        spec = importlib.util.spec_from_file_location("bench_learning", BENCH / "learning.py")
        module = sys.modules["bench_learning"] = importlib.util.module_from_spec(spec)  # dataclasses look it up
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(BENCH))
    return module


def _cpuinfo(flags: str) -> str:
    return f"processor\t: 0\nmodel name\t: Some CPU\nflags\t\t: fpu sse2 avx2 {flags}\n\n"


@pytest.mark.parametrize("flags", ["avx512f avx512_bf16", "amx_bf16 amx_tile", "amx_bf16 avx512_bf16"])
def test_bf16_runs_where_native(learning, flags: str) -> None:  # noqa: ANN001
    assert learning.bf16_skip_reason(_cpuinfo(flags)) is None


@pytest.mark.parametrize("flags", ["", "avx512f avx512_vnni", "amx_tile"])
def test_bf16_skipped_where_emulated(learning, flags: str) -> None:  # noqa: ANN001
    reason = learning.bf16_skip_reason(_cpuinfo(flags))
    assert reason is not None and reason.startswith("skipped: emulated")
    assert "avx512_bf16" in reason and "amx_bf16" in reason


@pytest.mark.parametrize("bf16", [False, True])
def test_update_keys(learning, monkeypatch: pytest.MonkeyPatch, bf16: bool) -> None:  # noqa: ANN001
    small = learning.SacConfig(hidden=(16, 16), batch_size=16)  # the keys, not the rates: keep it fast
    monkeypatch.setattr(learning, "SacConfig", lambda: small)
    out = learning.bench_updates(timed_s=0.02, window_s=0.02, bf16=bf16)
    assert tuple(out) == learning.UPDATE_KEYS  # skipped bfloat16 rows keep their keys, null
    assert out["updates_per_s"] > 0 and out["plain_updates_per_s"] > 0 and out["speedup"] > 0
    assert all((out[k] is not None) == bf16 for k in out if "bf16" in k)
    # torch's own matmuls are timed beside oneDNN's only where the default picked oneDNN's
    onednn = learning.onednn_matmuls("cpu", small.matmul_backend)
    assert all((out[k] is not None) == onednn for k in ("torch_matmul_updates_per_s", "onednn_over_torch_matmul"))
