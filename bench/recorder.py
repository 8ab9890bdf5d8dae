"""Recorder benchmark: does the recorder keep every message of a 1 kHz stream, against a bare subscriber?

Run: ``.venv/bin/python bench/recorder.py`` (60 s of publishing, about 1.5 minutes in all;
``--quick``: 5 s). The last line printed is one JSON object. Every ROS process runs with
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and its own ``ROS_DOMAIN_ID`` (``--domain``, default
93), so DDS never leaves loopback.

Three processes over DDS, all with the stream QoS (reliable, volatile, keep last 1000):

1. A publisher sends ``std_msgs/Float64MultiArray`` records at ``--rate`` Hz for ``--duration``
   seconds (sleeping to absolute deadlines, publishing at once when late): fields ``seq`` (1, the
   sequence number), ``position``, ``velocity``, ``effort`` (9 joints each), 28 doubles. It starts
   once both subscribers matched and, at the end, waits until every message was acknowledged.
2. The ``recorder`` node records the topic (``/bench/joints:std_msgs/msg/Float64MultiArray``,
   subscribed at start-up; ``--storage``, ``--split-max-bytes``) and is stopped with SIGINT
   after the publisher finished, closing its bag.
3. The anchor, a bare rclpy subscriber (raw, same QoS, no disk), reads each message's ``seq``.

The bag is read back afterwards. For the recorder and the anchor: messages, lost (sequence
numbers that never arrived), duplicates; ``recorded_over_anchor`` = recorded / received by the
anchor; plus the publish rate achieved, the bag's size, the recorder's CPU seconds and the CPU
pressure (``/proc/pressure/cpu`` "some" avg10, %) at the start and the end.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "test"))  # the ROS test harness: NodeProcess

TOPIC = "/bench/joints"
JOINTS = 9


def _args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--domain", type=int, default=93, help="ROS_DOMAIN_ID of every process (1..100)")
    parser.add_argument("--rate", type=float, default=1000.0, help="messages per second")
    parser.add_argument("--duration", type=float, default=60.0, help="seconds of publishing")
    parser.add_argument("--quick", action="store_true", help="a 5 s smoke run (overrides --duration)")
    parser.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap", help="the recorder's storage")
    parser.add_argument("--split-max-bytes", type=int, default=0, help="the recorder's split_max_bytes (0: one file)")
    parser.add_argument("--role", choices=("main", "publisher", "anchor"), default="main", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.quick:
        args.duration = 5.0
    return args


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a running process."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def sequence_stats(seqs: list[int], published: int) -> dict[str, int]:
    """Messages, sequence numbers in [0, published) that never arrived, and repeated ones."""
    unique = set(seqs)
    return {
        "messages": len(seqs),
        "lost": published - len(unique & set(range(published))),
        "duplicates": len(seqs) - len(unique),
    }


def publisher(args: argparse.Namespace) -> None:
    import rclpy
    from rclpy.duration import Duration
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    from sas_ros.nodes.common import STREAM_QOS

    rclpy.init()
    node = rclpy.create_node("bench_publisher")
    pub = node.create_publisher(Float64MultiArray, TOPIC, STREAM_QOS)
    deadline = time.monotonic() + 60.0
    while pub.get_subscription_count() < 2:  # the recorder and the anchor
        if time.monotonic() > deadline:
            raise SystemExit("publisher: the recorder and the anchor did not both subscribe within 60 s")
        time.sleep(0.05)
    message = Float64MultiArray()
    message.layout.dim = [
        MultiArrayDimension(label=label, size=size, stride=size)
        for label, size in (("seq", 1), ("position", JOINTS), ("velocity", JOINTS), ("effort", JOINTS))
    ]
    message.data = [0.0] + [0.1 * j for j in range(3 * JOINTS)]
    total = round(args.rate * args.duration)
    period = 1.0 / args.rate
    start = time.monotonic()
    for seq in range(total):
        wait = start + seq * period - time.monotonic()
        if wait > 0:
            time.sleep(wait)
        message.data[0] = float(seq)
        pub.publish(message)
    seconds = time.monotonic() - start
    acked = pub.wait_for_all_acked(Duration(seconds=30.0))
    print(json.dumps({"published": total, "seconds": seconds, "acked": bool(acked)}), flush=True)  # noqa: T201
    node.destroy_node()
    rclpy.shutdown()


def anchor(_args: argparse.Namespace) -> None:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions
    from std_msgs.msg import Float64MultiArray

    from sas_ros.data.bag import MultiArrayDecoder
    from sas_ros.nodes.common import STREAM_QOS

    stop = False

    def request_stop(_signum: int, _frame: object) -> None:
        nonlocal stop
        stop = True

    signal.signal(signal.SIGINT, request_stop)
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("bench_anchor")
    decoder = MultiArrayDecoder()
    seqs: list[int] = []

    def receive(data: bytes) -> None:
        decoded = decoder.decode(data, "std_msgs/msg/Float64MultiArray", TOPIC)
        seqs.append(int(decoded.data[0]) if decoded is not None else -1)

    node.create_subscription(Float64MultiArray, TOPIC, receive, STREAM_QOS, raw=True)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    while not stop:
        executor.spin_once(timeout_sec=0.1)
    print(json.dumps({"seqs": seqs}), flush=True)  # noqa: T201
    executor.shutdown()
    node.destroy_node()
    rclpy.shutdown()


def _role(role: str, args: argparse.Namespace, log_dir: Path) -> subprocess.Popen[str]:
    command = [sys.executable, __file__, "--role", role, "--rate", str(args.rate), "--duration", str(args.duration)]
    with (log_dir / f"{role}.log").open("w") as log:  # the child keeps its own copy of the descriptor
        return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=log, text=True, env=dict(os.environ))  # noqa: S603


def _last_json(process: subprocess.Popen[str], role: str, timeout: float, log_dir: Path) -> dict[str, object]:
    try:
        out, _ = process.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        process.kill()
        raise SystemExit(f"{role} did not finish within {timeout:.0f} s; see {log_dir / (role + '.log')}") from None
    lines = out.strip().splitlines()
    if process.returncode != 0 or not lines:
        log = (log_dir / f"{role}.log").read_text()
        raise SystemExit(f"{role} failed (exit {process.returncode}):\n{log[-3000:]}")
    return dict(json.loads(lines[-1]))


def main() -> None:
    args = _args()
    os.environ["ROS_DOMAIN_ID"] = str(args.domain)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    from sas_ros.ros_env import apply_network_defaults

    apply_network_defaults()
    if args.role == "publisher":
        publisher(args)
        return
    if args.role == "anchor":
        anchor(args)
        return

    from host import cpu_pressure, machine  # bench/host.py, next to this file
    from ros_harness import NodeProcess
    from sas_ros.data.bag import read_messages

    result: dict[str, object] = {
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "machine": machine(),
        "rate_hz": args.rate,
        "duration_s": args.duration,
        "storage": args.storage,
        "split_max_bytes": args.split_max_bytes,
        "cpu_pressure_start_pct": cpu_pressure(),
    }
    with tempfile.TemporaryDirectory(prefix="bench_recorder_") as tmp:
        log_dir = Path(tmp)
        bag = log_dir / "bag"
        recorder = NodeProcess("recorder", log_dir, params={
            "output": str(bag), "topics": [f"{TOPIC}:std_msgs/msg/Float64MultiArray"],
            "storage": args.storage, "split_max_bytes": args.split_max_bytes,
        })
        anchor_process = _role("anchor", args, log_dir)
        publisher_process = _role("publisher", args, log_dir)
        try:
            published = _last_json(publisher_process, "publisher", args.duration + 120.0, log_dir)
            time.sleep(1.0)  # acknowledged is not yet processed: let both subscribers' callbacks finish
            recorder_cpu_s = cpu_seconds(recorder.process.pid)
            anchor_process.send_signal(signal.SIGINT)
            anchored = _last_json(anchor_process, "anchor", 30.0, log_dir)
            code = recorder.stop()
        finally:
            for process in (publisher_process, anchor_process):
                if process.poll() is None:
                    process.kill()
            if recorder.alive():
                recorder.stop(signal.SIGKILL)
        if code != 0:
            raise SystemExit(f"recorder exited {code}:\n{recorder.log()[-3000:]}")
        recorded = [int(m.message.data[0]) for m in read_messages(bag)]
        bag_bytes = sum(f.stat().st_size for f in bag.rglob("*") if f.is_file())
        files = sum(1 for f in bag.iterdir() if f.name != "metadata.yaml")
    total = int(published["published"])
    seqs = [int(s) for s in anchored["seqs"]]  # type: ignore[union-attr]
    rec = sequence_stats(recorded, total)
    anc = sequence_stats(seqs, total)
    result.update({
        "published": total,
        "publish_rate_hz": round(total / float(published["seconds"]), 1),
        "publisher_acked": published["acked"],
        "recorded": rec["messages"],
        "recorded_lost": rec["lost"],
        "recorded_duplicates": rec["duplicates"],
        "recorded_in_order": recorded == sorted(recorded),
        "anchor_received": anc["messages"],
        "anchor_lost": anc["lost"],
        "anchor_duplicates": anc["duplicates"],
        "recorded_over_anchor": round(rec["messages"] / anc["messages"], 4) if anc["messages"] else None,
        "bag_bytes": bag_bytes,
        "bag_files": files,
        "recorder_cpu_s": round(recorder_cpu_s, 2),
        "cpu_pressure_end_pct": cpu_pressure(),
    })
    print(  # noqa: T201
        f"published {total} at {result['publish_rate_hz']} Hz; recorded {rec['messages']} (lost {rec['lost']}, "
        f"duplicates {rec['duplicates']}); anchor {anc['messages']} (lost {anc['lost']}, duplicates {anc['duplicates']}); "
        f"bag {bag_bytes / 1e6:.2f} MB",
        flush=True,
    )
    print(json.dumps(result))  # noqa: T201


if __name__ == "__main__":
    main()
