"""What results record about their machine: one name for CPUs of different speed is told apart."""

from __future__ import annotations

from pathlib import Path

from sas_ros.machine import cpu_model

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
