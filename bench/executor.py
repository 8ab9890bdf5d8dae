"""Executor benchmark: lockstep throughput through DDS and real-time streaming jitter.

Run: ``.venv/bin/python bench/executor.py`` (about 8 minutes on 2 cores; ``--quick``: lockstep and
headless only, about 2 minutes). The last line printed is one JSON object. Every ROS process runs with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and its own
``ROS_DOMAIN_ID`` (``--domain``, default 91), so DDS never leaves loopback.

1. Lockstep: ``policy`` (uniform random over the vocabulary, seeded) → ``skill_executor`` →
   ``sim_bridge`` on PointMaze-Medium, each its own process over DDS, all with default parameters
   (a skill per ``command_batch``, its states per ``task/state_batch``; joint_states and /clock
   published): ``lockstep_steps_per_s``. Primitive steps/s is counted from ``skill_status`` (steps
   executed per finished skill) over a window after a warm-up. The same rollout without ROS — the
   plain gymnasium env wrapped in ``SkillEnv``, the same random policy — runs in this process, in
   the same run, for the headless figure: before each variant and after the last, each variant's
   ``headless_over_*`` taken against the mean of the runs just before and after it (the figure
   drifts by up to 20 % within minutes here); ``headless_steps_per_s`` is their median. Then the
   same graph with its processes pinned as bringup's ``cpus`` would (``PINNED_CPUS``: bridge and
   policy on CPU 0, executor on CPU 1): ``lockstep_pinned_steps_per_s``. Then, same vocabulary and
   seeded random policy, with the bridge's ``state_batch: false`` (command batches, every state its
   own ``task/state``): ``lockstep_command_batch_steps_per_s``; and the per-step protocol, a command
   and a state per primitive step (``lockstep_batch: false`` too, as for another simulator):
   ``lockstep_per_step_steps_per_s``. For each, the CPU time each node process used per
   primitive step over the window (``*_cpu_us_per_step``). The monitor also subscribes to the viewer
   topics (``odom``, ``maze/markers``, ``skill/markers``, as a recorder would), which every variant
   publishes at their default rates but ``lockstep_no_viewer`` (their rates 0, off):
   ``lockstep_no_viewer_over_lockstep``. The ``skill_status`` monitor in this
   process spins in the EventsExecutor, as the nodes do (``--monitor-executor single``: a
   SingleThreadedExecutor monitor, which takes ~10 % off the graph).
2. Real time: ``sim_bridge`` in ``realtime`` mode (physics at 100 Hz holding the last command) and
   ``skill_executor`` in ``timer`` mode at 100 Hz, then at 500 Hz, for ``--rt-s`` seconds each,
   ``on_new_skill: queue`` kept ``SKILLS_AHEAD`` random skill ids ahead, and the watchdog holding the
   last command on a tick that has none (half a period; an episode's end drops the queue). A fresh
   process of this script (``realtime_in_own_process``) stamps every ``command`` on arrival
   (steady clock, its own thread spinning): period error ``|Δt − 1/f|`` p50/p99 and missed ticks
   (a gap of n periods counts n − 1). The window opens ``--rt-settle-s`` (5) seconds after the
   stream began: that start-up, while Fast DDS's discovery traffic has not yet settled (it once held
   the stream ~330 ms there), is reported on its own as ``startup_missed`` and
   ``startup_delivery_max_ms``. The executor keeps its default ``tick_phase_after_state``
   (0.5: its tick half a period after the bridge's states arrive; ``--tick-phase`` sets another,
   -1: off, the phase then drawn at each start). Each rate runs once with normal scheduling and once with
   the executor's ``thread_priority`` and the receiving process both under SCHED_FIFO
   (``--priority``), as a robot's controller would run; the node processes themselves start at
   normal priority (``node_policies``: their scheduling policies, 0 for normal; spawned from the FIFO
   receiver they would inherit its FIFO, the whole bridge included). Under normal scheduling
   the executor keeps its default ``thread_slice_us`` (100 us EEVDF slices for its ticking threads;
   ``--slice-us`` sets another, 0: the kernel's) and the receiving thread asks for the same
   (``slice_us``). ``bridge_phase_ms``: how long after the
   bridge's physics tick (its ``task/state`` send) the executor's tick sends, a phase fixed for
   the run; near 0 the two collide on the 2 cores. A late
   arrival is attributed from each message's MessageInfo: the executor's own tick gaps
   (``sender_*``), the gaps between send times (``sent_missed``; more than ``sender_missed``: ticks
   that sent nothing), DDS's delivery (``delivery_*``: received − sent) and the receiver taking it
   late (``receiver_wait_max_ms``: callback − received; ``receiver_gc_max_ms``: its GC pauses);
   ``sender_gc_max_ms``: the executor's GC pauses and ``sender_tick_moves`` how often it moved its
   tick (its timer summary); ``steal_ms``: CPU time the
   hypervisor took from this VM during the window (/proc/stat, 10 ms steps). Meanwhile this
   process, which only waits for the run, samples the host every 20 ms (``host.HostSampler``):
   steal and the CPU time of busy kernel threads (``kthread_ms``: this VM's ``kdamond.0``
   preempted normal-priority threads for up to 4 ms), and a probe thread pinned to each CPU
   under SCHED_FIFO 99 (``host.VcpuProbe``, its own process) records every wake-up more than
   1.5 ms late: a vCPU the host did not run, which this guest's steal counter misses
   (``vcpu_stalls``, their count). ``missed_with_host``: the missed ticks whose gap (from the
   arrival before it to the late one) saw at least 1 ms of the three, ``missed_without_host`` the
   others (the ticks that no host event explains); ``host_span_share``: the
   share of all spans as long in the window that did, the chance of a coincidence;
   ``worst_gaps``: the five longest gaps, each with where it arose and what the host did then.
3. The floor of lockstep through DDS: an Int32 passed around a ring of three processes (this one
   and two relays) spinning the nodes' EventsExecutor and doing nothing else (``--ring-trips``
   round trips). One headless skill plus one ring round trip bounds what any three-process
   lockstep graph could reach here: ``lockstep_floor_steps_per_s``.
4. Controls, because the 2 cores may be shared: a bare Python loop sleeping to absolute deadlines at
   each rate (``--control-s``), the floor any Python timer could reach at that moment, and the CPU
   pressure (``/proc/pressure/cpu`` "some" avg10, %) at the start of each phase.
"""

from __future__ import annotations

import argparse
import array
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
from host import HostSampler, VcpuProbe, cpu_pressure, cpu_steal_ms, machine  # bench/host.py, next to this file

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "test"))  # the ROS test harness: NodeProcess, test_node, spin_until


def _args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--domain", type=int, default=91, help="ROS_DOMAIN_ID of every process (1..100)")
    parser.add_argument("--lockstep-s", type=float, default=30.0, help="lockstep measurement window")
    parser.add_argument("--headless-steps", type=int, default=100_000, help="primitive steps of the headless run")
    parser.add_argument("--rt-s", type=float, default=60.0, help="seconds of each real-time run")
    parser.add_argument("--rt-settle-s", type=float, default=5.0,
                        help="seconds of each real-time stream measured apart (startup_*) before its window")
    parser.add_argument("--rates", type=float, nargs="+", default=[100.0, 500.0], help="real-time rates (Hz)")
    parser.add_argument("--skip-rt", action="store_true", help="lockstep and headless only")
    parser.add_argument("--variants", nargs="+", choices=list(LOCKSTEP_VARIANTS), default=list(LOCKSTEP_VARIANTS),
                        help="lockstep variants to run")
    parser.add_argument("--ring-trips", type=int, default=3000, help="round trips of the DDS ring (0: skip)")
    parser.add_argument("--relay", type=int, help=argparse.SUPPRESS)  # internal: run one ring relay
    # internal: one real-time run (rate, priority, vocabulary, log dir), its result as JSON on stdout
    parser.add_argument("--rt-worker", nargs=4, help=argparse.SUPPRESS)
    parser.add_argument("--monitor-executor", choices=("events", "single"), default="events",
                        help="executor of this process's skill_status monitor")
    parser.add_argument("--tick-phase", type=float,
                        help="the executor's tick_phase_after_state in the real-time runs (default: its default; -1: off)")
    parser.add_argument("--slice-us", type=int,
                        help="under normal scheduling, the executor's thread_slice_us and the receiving thread's time "
                             "slice (default: the executor's default; 0: the kernel's)")
    parser.add_argument("--priority", type=int, default=50, help="SCHED_FIFO priority of the second runs (0: skip)")
    parser.add_argument("--control-s", type=float, default=15.0, help="seconds of each bare sleep-loop control")
    parser.add_argument("--quick", action="store_true",
                        help="lockstep (every variant) and headless only, 10 s windows, 20k headless steps")
    args = parser.parse_args()
    if args.quick:
        args.skip_rt = True
        args.lockstep_s = min(args.lockstep_s, 10.0)
        args.headless_steps = min(args.headless_steps, 20_000)
    return args


def build_vocab(path: Path) -> int:
    from sas_ros.data.reader import load_demonstrations  # noqa: PLC0415
    from sas_ros.skills import VocabConfig, build_vocabulary  # noqa: PLC0415

    vocab = build_vocabulary(load_demonstrations(REPO / "bags/point_maze_medium_diverse"), VocabConfig(method="freq"))
    vocab.save(path)
    return len(vocab)


def headless(vocab_path: Path, steps: int, seed: int = 0) -> dict[str, float]:
    """The lockstep rollout without ROS: plain env + SkillEnv, uniform random skills."""
    from sas_ros.rl import SkillEnv  # noqa: PLC0415
    from sas_ros.sim.mazes import MazeTask, flatten_observation, make_env, reset_options  # noqa: PLC0415
    from sas_ros.skills import Vocabulary  # noqa: PLC0415

    task = MazeTask()
    vocab = Vocabulary.load(vocab_path)
    env = SkillEnv(make_env(task), vocab, obs_fn=flatten_observation)
    rng = np.random.default_rng(seed)
    episodes = 0
    start = time.perf_counter()
    env.reset(seed=seed, options=reset_options(task))
    skills = 0
    while env.primitive_steps_total < steps:
        _, _, terminated, truncated, _ = env.step(int(rng.integers(len(vocab))))
        skills += 1
        if terminated or truncated:
            episodes += 1
            env.reset(options=reset_options(task))
    seconds = time.perf_counter() - start
    env.close()
    return {"steps_per_s": env.primitive_steps_total / seconds, "episodes": episodes,
            "mean_skill_length": env.primitive_steps_total / skills}


PINNED_CPUS = {"sim_bridge": (0,), "policy": (0,), "skill_executor": (1,)}
"""The pinned variant: the bridge and the policy share CPU 0, the executor has CPU 1 (bringup's ``cpus``).

On 2 cores this wakes the policy on the core the bridge has just finished on, and keeps the
executor, which takes the same state batch at the same moment, from competing with the policy."""

LOCKSTEP_VARIANTS: dict[str, tuple[dict[str, bool], dict[str, bool], dict[str, tuple[int, ...]]]] = {
    "lockstep": ({}, {}, {}),
    "lockstep_pinned": ({}, {}, PINNED_CPUS),
    "lockstep_command_batch": ({}, {"state_batch": False}, {}),
    "lockstep_per_step": ({"lockstep_batch": False}, {"state_batch": False}, {}),
    "lockstep_no_viewer": ({"marker_rate_hz": 0.0}, {"maze_rate_hz": 0.0, "odom_rate_hz": 0.0}, {}),
}
"""Result key prefix: (skill_executor parameters, sim_bridge parameters, CPUs per node) on top of the defaults
(``lockstep`` is the default graph: lockstep_batch and state_batch on)."""


def lockstep(vocab_path: Path, log_dir: Path, window_s: float, warmup_s: float = 5.0, *,
             variant: str = "lockstep", monitor_executor: str = "events") -> dict[str, float]:
    import psutil  # noqa: PLC0415
    from nav_msgs.msg import Odometry  # noqa: PLC0415
    from std_msgs.msg import Int32MultiArray  # noqa: PLC0415
    from visualization_msgs.msg import MarkerArray  # noqa: PLC0415

    from ros_harness import NodeProcess, node_processes, spin_for, spin_until, test_node  # noqa: PLC0415
    from sas_ros.nodes.common import LATCHED_QOS, STREAM_QOS  # noqa: PLC0415

    executor, bridge, cpus = LOCKSTEP_VARIANTS[variant]
    tag = variant.removeprefix("lockstep")
    with test_node(f"bench_lockstep{tag}", monitor_executor) as node:
        statuses: list[tuple[float, int]] = []
        node.create_subscription(
            Int32MultiArray, "skill_status", lambda m: statuses.append((time.monotonic(), int(m.data[1]))), STREAM_QOS,
        )
        viewer: list[float] = []  # delivered as to a recorder: the viewer topics' cost counts
        for kind, topic, qos in ((Odometry, "odom", STREAM_QOS), (MarkerArray, "maze/markers", LATCHED_QOS),
                                 (MarkerArray, "skill/markers", STREAM_QOS)):
            node.create_subscription(kind, topic, lambda _m: viewer.append(time.monotonic()), qos)
        vocab = str(vocab_path)
        with node_processes(
            NodeProcess("sim_bridge", log_dir, params={"wait_for_subscribers": 2, **bridge}, name=f"sim_bridge{tag}",
                        cpus=cpus.get("sim_bridge", ())),
            NodeProcess("skill_executor", log_dir, params={"vocabulary_file": vocab, **executor},
                        name=f"skill_executor{tag}", cpus=cpus.get("skill_executor", ())),
            NodeProcess("policy", log_dir, params={"vocabulary_file": vocab, "seed": 0}, name=f"policy{tag}",
                        cpus=cpus.get("policy", ())),
        ) as procs:
            spin_until(node, lambda: len(statuses) > 0, 60.0, "the first skill_status")
            spin_for(node, warmup_s)
            handles = [psutil.Process(proc.process.pid) for proc in procs]
            cpu0 = [sum(h.cpu_times()[:2]) for h in handles]
            t0 = time.monotonic()
            spin_for(node, window_s)
            t1 = time.monotonic()
            cpu1 = [sum(h.cpu_times()[:2]) for h in handles]
            for proc in procs:
                assert proc.alive(), proc.log()  # noqa: S101
        steps = sum(n for t, n in statuses if t0 <= t < t1)
        skills = sum(1 for t, _ in statuses if t0 <= t < t1)
        viewer_msgs = sum(1 for t in viewer if t0 <= t < t1)
    cpu = {proc.executable: round((b - a) / max(steps, 1) * 1e6, 1) for proc, a, b in zip(procs, cpu0, cpu1, strict=True)}
    return {"steps_per_s": steps / (t1 - t0), "skills_per_s": skills / (t1 - t0), "cpu_us_per_step": cpu,
            "viewer_msgs_per_s": viewer_msgs / (t1 - t0)}


RING_SIZE = 3
"""Processes in the DDS ring: as many as the lockstep graph has on its critical path."""


def ring_relay(index: int) -> None:
    """One relay of :func:`dds_ring`, in its own process: republish every Int32 from ring<i> on ring<i+1>."""
    from rclpy.node import Node  # noqa: PLC0415
    from std_msgs.msg import Int32  # noqa: PLC0415

    from sas_ros.nodes.common import STREAM_QOS, run_node  # noqa: PLC0415

    def relay() -> Node:
        node = Node(f"bench_ring_relay{index}")
        publisher = node.create_publisher(Int32, f"ring{(index + 1) % RING_SIZE}", STREAM_QOS)
        node.create_subscription(Int32, f"ring{index}", publisher.publish, STREAM_QOS)
        return node

    run_node(relay, [sys.argv[0]])  # the nodes' own lifecycle: their executor, SIGINT handling, shutdown


def dds_ring(round_trips: int, warmup: int = 200) -> dict[str, float]:
    """The floor of the lockstep graph: an Int32 passed around three processes (this one and two
    relays), each spinning the nodes' EventsExecutor and doing nothing else; µs per round trip."""

    from std_msgs.msg import Int32  # noqa: PLC0415

    from ros_harness import spin_until, test_node  # noqa: PLC0415
    from sas_ros.nodes.common import STREAM_QOS  # noqa: PLC0415
    from sas_ros.runtime.ros_env import apply_network_defaults  # noqa: PLC0415

    env = apply_network_defaults(dict(os.environ))
    relays = [subprocess.Popen([sys.executable, __file__, "--relay", str(i)], env=env)  # noqa: S603
              for i in range(1, RING_SIZE)]
    try:
        with test_node("bench_ring0", "events") as node:
            publisher = node.create_publisher(Int32, "ring1", STREAM_QOS)
            arrivals: list[float] = []

            def on_message(msg: Int32) -> None:
                arrivals.append(time.perf_counter())
                if len(arrivals) < warmup + round_trips:
                    publisher.publish(msg)

            node.create_subscription(Int32, "ring0", on_message, STREAM_QOS)
            spin_until(node, lambda: node.count_subscribers("ring1") > 0 and node.count_publishers("ring0") > 0
                       and node.count_subscribers("ring2") > 0, 60.0, "the ring relays")
            time.sleep(1.0)  # let every reader and writer of the ring match, not only discovery
            publisher.publish(Int32(data=0))
            spin_until(node, lambda: len(arrivals) >= warmup + round_trips, 120.0, "the ring round trips")
    finally:
        for relay in relays:
            relay.send_signal(signal.SIGINT)
        for relay in relays:
            relay.wait(timeout=20)
    seconds = arrivals[-1] - arrivals[warmup - 1]
    return {"round_trip_us": seconds / round_trips * 1e6}


def period_stats(stamps: np.ndarray, rate_hz: float) -> dict[str, float]:
    period_ns = 1e9 / rate_hz
    gaps = np.diff(stamps)
    error_ms = np.abs(gaps - period_ns) / 1e6
    return {
        "p50_ms": float(np.percentile(error_ms, 50)),
        "p99_ms": float(np.percentile(error_ms, 99)),
        "max_ms": float(error_ms.max()),
        "missed": int(np.maximum(np.rint(gaps / period_ns) - 1, 0).sum()),
    }


def sleep_loop(rate_hz: float, seconds: float) -> dict[str, float]:
    """The control: a bare loop sleeping to absolute deadlines (no ROS, no work)."""
    period = round(1e9 / rate_hz)
    stamps = []
    deadline = time.monotonic_ns() + period
    end = deadline + round(seconds * 1e9)
    while deadline < end:
        wait = deadline - time.monotonic_ns()
        if wait > 0:
            time.sleep(wait / 1e9)
        stamps.append(time.monotonic_ns())
        deadline += period
    return period_stats(np.asarray(stamps, dtype=np.int64), rate_hz)


SKILLS_AHEAD = 3  # skill ids the real-time stream is kept ahead by: one running, two queued


def realtime(vocab_path: Path, log_dir: Path, rate_hz: float, seconds: float, priority: int = 0,
             tick_phase: float | None = None, settle_s: float = 0.0,
             slice_us: int | None = None) -> dict[str, float]:

    import rclpy  # noqa: PLC0415
    from rclpy.subscription import MessageInfo  # noqa: PLC0415
    from std_msgs.msg import Float64MultiArray, Int32, Int32MultiArray  # noqa: PLC0415

    from ros_harness import NodeProcess, node_processes, spin_until, test_node  # noqa: PLC0415
    from sas_ros.nodes.common import STREAM_QOS  # noqa: PLC0415
    from sas_ros.nodes.params import SkillExecutorParams  # noqa: PLC0415
    from sas_ros.runtime.process import GcPauses, request_time_slice_for_process  # noqa: PLC0415
    from sas_ros.skills import Vocabulary  # noqa: PLC0415

    n_skills = len(Vocabulary.load(vocab_path))
    rng = np.random.default_rng(1)
    # Flat int64 arrays, not lists of tuples: a garbage collector walking 30,000 tuples paused this
    # process for up to 21 ms at 500 Hz. Sent, received by DDS and taken by the callback (system
    # clock ns) tell whether a late arrival was sent late, delivered late or taken late.
    arrivals, sent_ns, received_ns, taken_ns, state_sent_ns = (array.array("q") for _ in range(5))
    if priority:
        # The receiving controller under SCHED_FIFO as well, from before its DDS participant exists
        # so that DDS's threads inherit it: with only the executor raised, DDS delivery into a
        # normal-priority receiver has the worse p99 (docs/realtime.md).
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    with test_node(f"bench_rt{int(rate_hz)}") as node:
        skill_pub = node.create_publisher(Int32, "skill_id", STREAM_QOS)

        def send_skills(count: int) -> None:
            for _ in range(count):
                skill_pub.publish(Int32(data=int(rng.integers(n_skills))))

        def on_status(msg: Int32MultiArray) -> None:
            # One out, one in keeps SKILLS_AHEAD ids ahead of the stream; an interrupted skill means
            # the episode ended and the executor dropped its queue (as it must): refill it whole.
            # Otherwise the stream idles a tick whenever a refill takes longer than one period.
            interrupted = bool(msg.data[3])
            send_skills(SKILLS_AHEAD if interrupted else 1)

        def on_command(_msg: Float64MultiArray, info: MessageInfo) -> None:
            arrivals.append(time.monotonic_ns())
            sent_ns.append(info["source_timestamp"])
            received_ns.append(info["received_timestamp"])
            taken_ns.append(time.time_ns())

        node.create_subscription(Float64MultiArray, "command", on_command, STREAM_QOS)
        # The bridge's physics tick (its task/state send times): its phase against the executor's tick
        node.create_subscription(Float64MultiArray, "task/state",
                                 lambda _m, info: state_sent_ns.append(info["source_timestamp"]), STREAM_QOS,
                                 raw=True)  # its send time only: no deserialization
        node.create_subscription(Int32MultiArray, "skill_status", on_status, STREAM_QOS)
        # At an episode's end the executor must drop its stream at once, and the next skill can only
        # come after the new episode's first state: as a robot would be, it is configured to hold
        # the last command on such an idle tick (watchdog after half a period), so every tick sends.
        params = {"vocabulary_file": str(vocab_path), "mode": "timer", "control_rate_hz": rate_hz,
                  "on_new_skill": "queue", "thread_priority": priority,
                  "watchdog_action": "hold", "watchdog_timeout_s": 0.5 / rate_hz}
        if tick_phase is not None:
            params["tick_phase_after_state"] = tick_phase
        if slice_us is None:
            slice_us = SkillExecutorParams().thread_slice_us
        params["thread_slice_us"] = slice_us
        name = f"executor_{int(rate_hz)}_{priority}"
        if priority:
            # The nodes start at normal priority: spawned from this FIFO process they would inherit it, the
            # whole bridge and executor included. The executor's own thread_priority raises its
            # spinning thread; DDS's threads here, already started, keep FIFO.
            os.sched_setscheduler(0, os.SCHED_FIFO | os.SCHED_RESET_ON_FORK, os.sched_param(priority))
        with node_processes(
            NodeProcess("sim_bridge", log_dir, params={"mode": "realtime"}, name=f"bridge_{int(rate_hz)}_{priority}"),
            NodeProcess("skill_executor", log_dir, params=params, name=name),
        ) as procs:
            if priority:  # threads this process starts from now on (the spinning one) inherit FIFO again
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
            policies = {proc.name: os.sched_getscheduler(proc.process.pid) for proc in procs}
            spin_until(node, lambda: skill_pub.get_subscription_count() > 0 and node.count_publishers("command") > 0,
                       30.0, "the executor")
            send_skills(SKILLS_AHEAD)
            spin_until(node, lambda: len(arrivals) > rate_hz, 30.0, "the command stream")
            # Spin in a thread of its own, as a controller would: the main thread only waits.
            stop = threading.Event()

            receiver_slice = [slice_us]  # emptied where the kernel did not apply it

            def spin() -> None:
                # The receiving controller asks for the executor's slice too, as it takes FIFO with it.
                if not priority and slice_us:
                    why_not = request_time_slice_for_process(slice_us)
                    if why_not:
                        print(f"receiver: slice_us {slice_us} not applied ({why_not})", file=sys.stderr)  # noqa: T201
                        receiver_slice.clear()
                while not stop.is_set() and rclpy.ok(context=node.context):
                    node.executor_for_tests.spin_once(timeout_sec=0.05)

            thread = threading.Thread(target=spin, daemon=True)
            settle_start = len(arrivals)
            thread.start()
            # The graph's first seconds are still Fast DDS's discovery: a discovery completing
            # late there held the stream ~330 ms (docs/realtime.md, "Discovery"). That
            # start-up is measured on its own (startup_*), the window after it.
            time.sleep(settle_s)
            start = len(arrivals)
            gc_pauses = GcPauses()
            steal_before = cpu_steal_ms()
            time.sleep(seconds)
            stop.set()
            thread.join()
            gc_pauses.stop()
            steal_after = cpu_steal_ms()
            stamps, sent, received, taken = (np.asarray(a[start:], dtype=np.int64)
                                             for a in (arrivals, sent_ns, received_ns, taken_ns))
            startup_stamps, startup_sent, startup_received = (np.asarray(a[settle_start:start], dtype=np.int64)
                                                              for a in (arrivals, sent_ns, received_ns))
            states = np.asarray(state_sent_ns, dtype=np.int64)
            for proc in procs:
                assert proc.alive(), proc.log()  # noqa: S101
        executor_log = procs[1].log_path
    # The executor's own view of its timer (steady clock, whole run), logged at close.

    found = re.search(r"period error p50 ([\d.]+) ms p99 ([\d.]+) ms max ([\d.]+) ms, (\d+) missed; "
                      r"(\d+) GC pauses, longest ([\d.]+) ms; (\d+) tick moves", executor_log.read_text())
    sender = dict(zip(("sender_p50_ms", "sender_p99_ms", "sender_max_ms"), map(float, found.groups()[:3]), strict=True))
    sender["sender_missed"] = int(found.group(4))
    sender["sender_gc_collections"] = int(found.group(5))
    sender["sender_gc_max_ms"] = float(found.group(6))
    sender["sender_tick_moves"] = int(found.group(7))
    return {"commands": int(len(stamps)), "expected": round(seconds * rate_hz), **period_stats(stamps, rate_hz),
            "late_gaps": late_gaps(stamps, sent, received, taken, rate_hz),
            "window_ns": [int(stamps[0]), int(stamps[-1])],
            **sender, "sent_missed": period_stats(sent, rate_hz)["missed"],
            "delivery_p99_ms": float(np.percentile(received - sent, 99)) / 1e6,
            "delivery_max_ms": float((received - sent).max()) / 1e6,
            "receiver_wait_max_ms": float((taken - received).max()) / 1e6,
            # Where the worst of each happened (system clock ns): to line a trace of the run up with it
            "delivery_max_sent_ns": int(sent[np.argmax(received - sent)]),
            "receiver_wait_max_received_ns": int(received[np.argmax(taken - received)]),
            "startup_s": settle_s,
            "startup_missed": period_stats(startup_stamps, rate_hz)["missed"] if len(startup_stamps) > 1 else None,
            "startup_delivery_max_ms": (float((startup_received - startup_sent).max()) / 1e6
                                        if len(startup_stamps) else None),
            "receiver_gc_collections": gc_pauses.count, "receiver_gc_max_ms": gc_pauses.max_ms,
            "bridge_phase_ms": tick_phase_ms(sent, states),
            "slice_us": 0 if priority or not receiver_slice else slice_us,
            "node_policies": policies,
            "steal_ms": None if steal_before is None or steal_after is None else steal_after - steal_before}


def late_gaps(arrivals: np.ndarray, sent: np.ndarray, received: np.ndarray, taken: np.ndarray,
              rate_hz: float, limit: int = 2000) -> list[list[float]]:
    """Every gap between arrivals that missed a tick, as [previous arrival ns, arrival ns, ticks
    missed, gap ms, send gap ms, delivery ms, callback wait ms] (the last three of the late
    message): where its lateness arose, and when (CLOCK_MONOTONIC) to ask the host about it."""
    period_ns = 1e9 / rate_hz
    gaps = np.diff(arrivals)
    missed = np.maximum(np.rint(gaps / period_ns) - 1, 0).astype(int)
    return [[int(arrivals[i]), int(arrivals[i + 1]), int(missed[i]), gaps[i] / 1e6,
             (sent[i + 1] - sent[i]) / 1e6, (received[i + 1] - sent[i + 1]) / 1e6,
             (taken[i + 1] - received[i + 1]) / 1e6]
            for i in np.flatnonzero(missed)[:limit]]


def host_attribution(late: list[list[float]], window_ns: list[int], sampler: HostSampler, probe: VcpuProbe,
                     host_ms: float = 1.0) -> dict:
    """Which missed ticks (``late``: :func:`late_gaps`) came with the host's doing, at least ``host_ms``
    of it between the arrivals around the gap: steal and busy kernel threads' CPU time
    (``sampler``, over the samples around it) or a vCPU that did not run (``probe``). Against it,
    how often spans as long came with as much anywhere in the window: the chance of a coincidence."""
    def host_time(start_ns: int, end_ns: int) -> tuple[float, dict, float | None]:
        found, stall = sampler.during(start_ns, end_ns), probe.longest_ms(start_ns, end_ns)
        return (found["steal_ms"] or 0.0) + (found["kthread_ms"] or 0.0) + (stall or 0.0), found, stall

    gaps = [(gap, *host_time(gap[0], gap[1])) for gap in late]
    start_ns, end_ns = window_ns
    width_ns = int(np.median([gap[1] - gap[0] for gap in late])) if late else round(3e7)
    chance = [host_time(t, t + width_ns)[0] >= host_ms for t in range(start_ns, end_ns - width_ns, width_ns)]
    worst = sorted(gaps, key=lambda g: -g[0][3])[:5]
    window = sampler.during(start_ns, end_ns)
    return {"missed_with_host": sum(gap[2] for gap, total, _found, _stall in gaps if total >= host_ms),
            "host_span_share": round(float(np.mean(chance)), 3) if chance else None,
            "kthread_ms": None if window["kthread_ms"] is None else round(window["kthread_ms"], 1),
            "vcpu_stalls": None if probe.stalls is None else sum(map(len, probe.stalls.values())),
            "worst_gaps": [{"gap_ms": round(gap[3], 2), "send_gap_ms": round(gap[4], 2),
                            "delivery_ms": round(gap[5], 2), "wait_ms": round(gap[6], 2),
                            "span_ms": found["span_ms"] and round(found["span_ms"], 1), "steal_ms": found["steal_ms"],
                            "kthread_ms": found["kthread_ms"] and round(found["kthread_ms"], 2),
                            "kthread": found["kthread"], "vcpu_stall_ms": stall and round(stall, 2)}
                           for gap, _total, found, stall in worst]}


def tick_phase_ms(sent: np.ndarray, bridge_sent: np.ndarray) -> float:
    """Median time (ms) from the bridge's latest physics-tick publish to each command's send: two
    timers of one period on one clock keep a fixed phase for a whole run, near 0 they collide."""
    if len(bridge_sent) == 0 or len(sent) == 0:
        return float("nan")
    bridge_sent = np.sort(bridge_sent)
    latest = np.searchsorted(bridge_sent, sent, side="right") - 1
    valid = latest >= 0
    return float(np.median(sent[valid] - bridge_sent[latest[valid]])) / 1e6


def realtime_in_own_process(vocab_path: Path, log_dir: Path, rate_hz: float, seconds: float, priority: int,
                            tick_phase: float | None = None, settle_s: float = 0.0,
                            slice_us: int | None = None) -> dict:
    """:func:`realtime` with a fresh receiving process, as a robot's controller would be.

    A robot's controller is a fresh process, so the receiver is one: nothing of the lockstep phases'
    DDS participants, which came and went in this one, can reach it.
    """

    command = [sys.executable, __file__, "--rt-worker", str(rate_hz), str(priority), str(vocab_path), str(log_dir),
               "--rt-s", str(seconds), "--rt-settle-s", str(settle_s)]
    if tick_phase is not None:
        command += ["--tick-phase", str(tick_phase)]
    if slice_us is not None:
        command += ["--slice-us", str(slice_us)]
    # This process only waits meanwhile: it watches the host, from outside the measured processes.
    with HostSampler() as sampler, VcpuProbe() as probe:
        done = subprocess.run(command, capture_output=True, text=True, env=dict(os.environ), check=False)  # noqa: S603
    if done.returncode != 0:
        msg = f"real-time run at {rate_hz:g} Hz failed (exit {done.returncode}):\n{done.stderr[-4000:]}"
        raise RuntimeError(msg)
    rt = json.loads(done.stdout.strip().splitlines()[-1])
    late, window_ns = rt.pop("late_gaps"), rt.pop("window_ns")
    return {**rt, **host_attribution(late, window_ns, sampler, probe)}


def main() -> None:
    args = _args()
    if args.relay is not None:  # a ring relay process: its environment comes from the parent
        ring_relay(args.relay)
        return
    if args.rt_worker is not None:  # one real-time run: its domain comes from the parent
        from sas_ros.runtime.ros_env import apply_network_defaults  # noqa: PLC0415

        apply_network_defaults()
        rate, priority, vocab, log_dir = args.rt_worker
        print(json.dumps(realtime(Path(vocab), Path(log_dir), float(rate), args.rt_s, int(priority),  # noqa: T201
                                  args.tick_phase, args.rt_settle_s, args.slice_us)))
        return
    os.environ["ROS_DOMAIN_ID"] = str(args.domain)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    from sas_ros.runtime.ros_env import apply_network_defaults  # noqa: PLC0415

    apply_network_defaults()
    result: dict[str, object] = {
        "date": time.strftime("%Y-%m-%d"),
        "machine": machine(),
    }
    with tempfile.TemporaryDirectory(prefix="bench_executor_") as tmp:
        tmp_path = Path(tmp)
        vocab_path = tmp_path / "vocabulary.json"
        result["n_skills"] = build_vocab(vocab_path)
        result["cpu_pressure_lockstep_pct"] = cpu_pressure()
        # Headless runs before each lockstep variant and after the last: on this VM the headless
        # figure itself drifts by 20 % within minutes, so each variant is compared with the mean of
        # the runs just before and after it, not with one run minutes away.
        heads = [headless(vocab_path, args.headless_steps)]
        head = heads[0]
        print(f"headless: {head['steps_per_s']:.0f} primitive steps/s", flush=True)  # noqa: T201
        if args.ring_trips:
            result["cpu_pressure_ring_pct"] = cpu_pressure()
            ring = dds_ring(args.ring_trips)
            skill_s = head["mean_skill_length"] / head["steps_per_s"]
            floor = head["mean_skill_length"] / (skill_s + ring["round_trip_us"] / 1e6)
            print(f"DDS ring of {RING_SIZE} processes: {ring['round_trip_us']:.0f} us per round trip; "  # noqa: T201
                  f"with a headless skill ({skill_s * 1e3:.2f} ms) that bounds lockstep at {floor:.0f} steps/s",
                  flush=True)
            result["ring_round_trip_us"] = round(ring["round_trip_us"], 1)
            result["lockstep_floor_steps_per_s"] = round(floor)
            result["headless_over_lockstep_floor"] = round(head["steps_per_s"] / floor, 2)
        result["monitor_executor"] = args.monitor_executor
        for name in args.variants:
            if name != "lockstep":
                result[f"cpu_pressure_{name}_pct"] = cpu_pressure()
            lock = lockstep(vocab_path, tmp_path, args.lockstep_s, variant=name, monitor_executor=args.monitor_executor)
            heads.append(headless(vocab_path, args.headless_steps))
            adjacent = (heads[-2]["steps_per_s"] + heads[-1]["steps_per_s"]) / 2
            print(f"{name} over DDS: {lock['steps_per_s']:.0f} primitive steps/s, "  # noqa: T201
                  f"{lock['skills_per_s']:.0f} skills/s, CPU us per step {lock['cpu_us_per_step']}; "
                  f"headless just before and after: {heads[-2]['steps_per_s']:.0f}, {heads[-1]['steps_per_s']:.0f}",
                  flush=True)
            result[f"{name}_steps_per_s"] = round(lock["steps_per_s"])
            result[f"{name}_skills_per_s"] = round(lock["skills_per_s"], 1)
            result[f"headless_around_{name}_steps_per_s"] = round(adjacent)
            result[f"headless_over_{name}"] = round(adjacent / lock["steps_per_s"], 2)
            if name != "lockstep" and "lockstep_steps_per_s" in result:
                result[f"{name}_over_lockstep"] = round(lock["steps_per_s"] / result["lockstep_steps_per_s"], 2)  # type: ignore[operator]
            result[f"{name}_cpu_us_per_step"] = lock["cpu_us_per_step"]
            result[f"{name}_viewer_msgs_per_s"] = round(lock["viewer_msgs_per_s"], 1)
        result["headless_steps_per_s"] = round(float(np.median([h["steps_per_s"] for h in heads])))
        result["headless_runs_steps_per_s"] = [round(h["steps_per_s"]) for h in heads]
        if not args.skip_rt:
            for rate in args.rates:
                key = f"rt{int(rate)}"
                result[f"{key}_control_cpu_pressure_pct"] = cpu_pressure()
                control = sleep_loop(rate, args.control_s)
                print(f"control sleep loop {rate:.0f} Hz for {args.control_s:.0f} s: {control}", flush=True)  # noqa: T201
                result[f"{key}_control_p99_ms"] = round(control["p99_ms"], 3)
                result[f"{key}_control_missed_per_min"] = round(control["missed"] * 60 / args.control_s, 1)
                for priority in (0, args.priority) if args.priority else (0,):
                    suffix = f"_fifo{priority}" if priority else ""
                    result[f"{key}{suffix}_cpu_pressure_pct"] = cpu_pressure()
                    rt = realtime_in_own_process(vocab_path, tmp_path, rate, args.rt_s, priority, args.tick_phase,
                                                 args.rt_settle_s, args.slice_us)
                    print(f"real time {rate:.0f} Hz, priority {priority}, {args.rt_s:.0f} s: {rt}", flush=True)  # noqa: T201
                    result[f"{key}{suffix}_p50_ms"] = round(rt["p50_ms"], 3)
                    result[f"{key}{suffix}_p99_ms"] = round(rt["p99_ms"], 3)
                    result[f"{key}{suffix}_max_ms"] = round(rt["max_ms"], 3)
                    result[f"{key}{suffix}_missed"] = rt["missed"]
                    result[f"{key}{suffix}_commands"] = rt["commands"]
                    result[f"{key}{suffix}_sender_p99_ms"] = rt["sender_p99_ms"]
                    result[f"{key}{suffix}_sender_missed"] = rt["sender_missed"]
                    result[f"{key}{suffix}_sent_missed"] = rt["sent_missed"]
                    for part in ("delivery_p99_ms", "delivery_max_ms", "receiver_wait_max_ms", "receiver_gc_max_ms",
                                 "sender_gc_max_ms", "bridge_phase_ms", "sender_tick_moves"):
                        result[f"{key}{suffix}_{part}"] = round(rt[part], 3)
                    result[f"{key}{suffix}_startup_missed"] = rt["startup_missed"]
                    result[f"{key}{suffix}_startup_delivery_max_ms"] = (None if rt["startup_delivery_max_ms"] is None
                                                                        else round(rt["startup_delivery_max_ms"], 3))
                    result[f"{key}{suffix}_steal_ms"] = rt["steal_ms"]
                    for part in ("slice_us", "kthread_ms", "vcpu_stalls", "missed_with_host", "host_span_share"):
                        result[f"{key}{suffix}_{part}"] = rt[part]
                    result[f"{key}{suffix}_missed_without_host"] = rt["missed"] - rt["missed_with_host"]
    print(json.dumps(result))  # noqa: T201


if __name__ == "__main__":
    main()
