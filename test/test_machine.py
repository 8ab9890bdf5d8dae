"""What results record about their machine: one name for CPUs of different speed is told apart."""

from __future__ import annotations

import os
from pathlib import Path

from sas_ros.machine import busy_core_seconds, cpu_model

ZEN = ("processor\t: 0\nvendor_id\t: AuthenticAMD\ncpu family\t: {family}\nmodel\t\t: {model}\n"
       "model name\t: AMD EPYC\nflags\t\t: fpu sse2 {flags}\n\nprocessor\t: 1\nmodel name\t: other\n")


def test_a_cpu_model_names_its_family_and_widest_vector_unit() -> None:
    avx2 = cpu_model(ZEN.format(family=25, model=1, flags="avx avx2 fma"))
    avx512 = cpu_model(ZEN.format(family=26, model=2, flags="avx2 avx512f avx512_bf16"))
    assert avx2 == "AMD EPYC (family 25 model 1, AVX2)"
    assert avx512 == "AMD EPYC (family 26 model 2, AVX-512)"
    amx = "model name\t: Intel(R) Xeon(R) Platinum 8480+\nflags\t: avx2 avx512f amx_tile amx_bf16\n"
    assert cpu_model(amx) == "Intel(R) Xeon(R) Platinum 8480+ (AMX)"
    assert cpu_model("") == "unknown" and cpu_model("flags\t: avx2\n") == "unknown"


def test_this_machines_cpu_model_is_read_from_proc() -> None:
    assert cpu_model() == cpu_model(Path("/proc/cpuinfo").read_text()) != "unknown"


STAT = "cpu  {user} 0 {system} 90000 50 3 2 {steal} 0 0\ncpu0 1 2 3 4 5 6 7 8 0 0\nintr 1\n"


def test_busy_core_seconds_count_every_tick_but_idle_and_iowait() -> None:
    tick = os.sysconf("SC_CLK_TCK")
    assert busy_core_seconds(STAT.format(user=700, system=200, steal=95)) == (700 + 200 + 3 + 2 + 95) / tick
    assert busy_core_seconds("") is None and busy_core_seconds("intr 1\n") is None and busy_core_seconds("cpu 1 2\n") is None
    first, second = busy_core_seconds(), busy_core_seconds()
    assert first is not None and second is not None and 0 < first <= second  # this machine's, since boot
