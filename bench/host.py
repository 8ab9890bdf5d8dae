"""What a benchmark records about the machine it ran on: one description for every bench/ script.

The CPU model is part of it because ratios move with it: how fast MuJoCo steps next to a DDS hop differs
from host to host, and with it the headless/lockstep ratio of bench/executor.py (docs/benchmarks.md).
"""

from __future__ import annotations

import bisect
import json
import os
import platform
import subprocess
import sys
import threading
import time
from pathlib import Path

from sas_ros.machine import CPU_TIMES, cpu_model

__all__ = ["cpu_model"]  # re-exported: the bench scripts import it from here


def print_result(result: dict[str, object]) -> None:
    """A benchmark's figures one per line, then all of them as the one JSON line it ends with."""
    for key, value in result.items():
        print(f"{key:28s} {value:.3f}" if isinstance(value, float) else f"{key:28s} {value}")  # noqa: T201
    print(json.dumps({k: (round(v, 4) if isinstance(v, float) else v) for k, v in result.items()}))  # noqa: T201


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
    return int(fields[1 + CPU_TIMES.index("steal")]) * 1000 / os.sysconf("SC_CLK_TCK")


def _kernel_thread_runtimes() -> dict[int, tuple[str, int]]:
    """Every kernel thread (kthreadd's children) with its CPU time so far: pid -> (name, ns)."""
    found = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            fields = stat.rsplit(")", 1)[1].split()
            if fields[1] != "2":  # the parent pid: kthreadd's children are the kernel's threads
                continue
            found[int(entry.name)] = (stat[stat.index("(") + 1:stat.rindex(")")],
                                      int((entry / "schedstat").read_text().split()[0]))
        except (OSError, IndexError, ValueError):
            continue  # gone meanwhile, or not readable here
    return found


class HostSampler:
    """What the host did to this VM's vCPUs, sampled every ``period_s`` in a thread of its own.

    Scheduler traces of real-time runs on a 2-core VM (the history of docs/benchmarks.md) caught
    two things outside the measured processes holding the stream's threads off a CPU: steal (the
    hypervisor running others on our vCPUs) and kernel threads at normal priority, chiefly this
    VM's ``kdamond.0`` (DAMON's proactive reclaim), which preempted a normal-priority thread for
    up to 4 ms, about twice a second. (A third, vCPUs the host did not run and did not count as
    steal, takes :class:`VcpuProbe`.) Each sample holds the time (CLOCK_MONOTONIC, as
    ``time.monotonic_ns`` in any process), the vCPUs' steal (/proc/stat, in 1/CLK_TCK steps:
    10 ms here) and the CPU time of the busy kernel threads: those that used at least ``busy_ms``
    between two scans of all of them (a scan costs ~5 ms, so one runs every ``rescan_s``). A
    sample costs ~0.1 ms.
    """

    def __init__(self, period_s: float = 0.02, rescan_s: float = 5.0, busy_ms: float = 1.0) -> None:
        self.period_s, self.rescan_s, self.busy_ns = period_s, rescan_s, busy_ms * 1e6
        self.times: list[int] = []  # monotonic ns of each sample
        self.samples: list[tuple[float, dict[int, int]]] = []  # (steal ms, {pid: CPU ns}) of each sample
        self.names: dict[int, str] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="host-sampler", daemon=True)

    def __enter__(self) -> HostSampler:
        self._thread.start()
        return self

    def __exit__(self, *_exc: object) -> None:
        self._stop.set()
        self._thread.join()

    def _run(self) -> None:
        watched: dict[int, int] = {}  # pid -> open schedstat
        last_scan = _kernel_thread_runtimes()
        next_scan = time.monotonic() + min(2.0, self.rescan_s)  # the first soon: windows open seconds in
        try:
            while not self._stop.wait(self.period_s):
                if time.monotonic() >= next_scan:
                    scan = _kernel_thread_runtimes()
                    for pid, (name, ns) in scan.items():
                        if pid not in watched and pid in last_scan and ns - last_scan[pid][1] >= self.busy_ns:
                            try:
                                watched[pid] = os.open(f"/proc/{pid}/schedstat", os.O_RDONLY)
                            except OSError:
                                continue
                            self.names[pid] = name
                    last_scan, next_scan = scan, time.monotonic() + self.rescan_s
                runtimes = {}
                for pid, fd in watched.items():
                    try:
                        runtimes[pid] = int(os.pread(fd, 128, 0).split()[0])
                    except (OSError, IndexError, ValueError):
                        continue  # the thread is gone
                self.samples.append((cpu_steal_ms() or 0.0, runtimes))
                self.times.append(time.monotonic_ns())  # after the sample: readers bisect times
        finally:
            for fd in watched.values():
                os.close(fd)

    def during(self, start_ns: int, end_ns: int) -> dict[str, float | str | None]:
        """Steal and busy kernel threads' CPU time from the last sample before ``start_ns`` to the first
        after ``end_ns`` (a span up to two periods longer), and the busiest of those threads."""
        times = self.times
        first = max(bisect.bisect_right(times, start_ns) - 1, 0)
        last = min(bisect.bisect_left(times, end_ns), len(times) - 1)
        if last <= first:
            return {"span_ms": None, "steal_ms": None, "kthread_ms": None, "kthread": None}
        (steal0, rt0), (steal1, rt1) = self.samples[first], self.samples[last]
        used = {pid: ns - rt0[pid] for pid, ns in rt1.items() if pid in rt0}
        top = max(used, key=used.get, default=None)
        return {"span_ms": (times[last] - times[first]) / 1e6, "steal_ms": steal1 - steal0,
                "kthread_ms": sum(used.values()) / 1e6,
                "kthread": self.names[top] if top is not None and used[top] > 0 else None}


_PROBE = """
import json, os, sys, threading, time
period_ns, threshold_ns = int(sys.argv[1]), int(sys.argv[2])
stop, stalls, fifo = threading.Event(), {}, []
def probe(cpu):
    os.sched_setaffinity(0, {cpu})  # this thread only (Linux)
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(99))
        fifo.append(cpu)
    except PermissionError:
        return
    late_list = stalls[cpu] = []
    deadline = time.monotonic_ns() + period_ns
    while not stop.is_set():
        wait = deadline - time.monotonic_ns()
        if wait > 0:
            time.sleep(wait / 1e9)
        late = time.monotonic_ns() - deadline
        if late > threshold_ns:
            late_list.append((deadline, late))
        deadline = max(deadline + period_ns, time.monotonic_ns() + period_ns // 2)
threads = [threading.Thread(target=probe, args=(cpu,), daemon=True) for cpu in sorted(os.sched_getaffinity(0))]
for thread in threads:
    thread.start()
sys.stdin.read()  # until the parent closes it
stop.set()
for thread in threads:
    thread.join()
print(json.dumps({"fifo": len(fifo) == len(threads), "stalls": stalls}))
"""


class VcpuProbe:
    """Stalls of the vCPUs themselves: one thread pinned to each CPU under SCHED_FIFO 99, in a process
    of its own (no GIL shared with anything measured), wakes every ``period_ms`` and records each
    wake-up later than ``threshold_ms``.

    Nothing of ours can hold such a thread off, normal or FIFO (as cyclictest, it runs above the
    measured threads; below them, the benchmark's FIFO 50 runs would delay it), so a late wake-up is
    a vCPU the host did not run, which a nested guest's steal counter can miss. Without the right to
    SCHED_FIFO the probe measures nothing (``stalls`` None): at normal priority it would time our
    own threads instead.
    """

    def __init__(self, period_ms: float = 2.0, threshold_ms: float = 1.5) -> None:
        self.period_ms, self.threshold_ms = period_ms, threshold_ms
        self.stalls: dict[int, list[tuple[int, int]]] | None = None  # cpu -> [(due ns, late ns)]

    def __enter__(self) -> VcpuProbe:
        self._process = subprocess.Popen(  # noqa: S603 - this interpreter, our own code
            [sys.executable, "-c", _PROBE, str(round(self.period_ms * 1e6)), str(round(self.threshold_ms * 1e6))],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        return self

    def __exit__(self, *_exc: object) -> None:
        out, _err = self._process.communicate(timeout=30)
        found = json.loads(out)
        if found["fifo"]:
            self.stalls = {int(cpu): [tuple(s) for s in stalls] for cpu, stalls in found["stalls"].items()}

    def longest_ms(self, start_ns: int, end_ns: int) -> float | None:
        """The longest vCPU stall (ms) overlapping ``start_ns``-``end_ns``, 0 if none, None if not probed."""
        if self.stalls is None:
            return None
        overlaps = [min(due + late, end_ns) - max(due, start_ns)
                    for stalls in self.stalls.values() for due, late in stalls if due < end_ns and due + late > start_ns]
        return max(overlaps, default=0) / 1e6
