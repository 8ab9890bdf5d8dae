"""Per-process trace of the lockstep graph's critical path (a diagnostic for bench/executor.py).

Active only with ``SAS_TRACE_DIR`` set and this folder on ``PYTHONPATH``: every process then
records, on the monotonic clock (shared by all processes), the start and end of each subscription
callback and each ``publish``, and writes them to ``$SAS_TRACE_DIR/<node>_<pid>.txt`` at exit.
``analyze.py`` turns them into the median time of each segment of a skill cycle. Usage::

    SAS_TRACE_DIR=/tmp/trace PYTHONPATH=bench/lockstep_trace \\
        .venv/bin/python bench/executor.py --quick --variants lockstep --ring-trips 0
    .venv/bin/python bench/lockstep_trace/analyze.py /tmp/trace

Recording costs ~1 µs per event, a few % of a cycle.
"""

from __future__ import annotations

import atexit
import importlib.abc
import os
import sys
import time

if os.environ.get("SAS_TRACE_DIR"):
    _events: list[tuple[int, int, str, str]] = []
    _now = time.monotonic_ns

    def _install() -> None:
        import rclpy.node  # noqa: PLC0415
        import rclpy.publisher  # noqa: PLC0415

        publish = rclpy.publisher.Publisher.publish

        def traced_publish(self, msg):  # noqa: ANN001, ANN202
            start = _now()
            publish(self, msg)
            _events.append((start, _now(), "pub", self.topic_name))

        create_subscription = rclpy.node.Node.create_subscription

        def traced_create_subscription(self, msg_type, topic, callback, *args, **kwargs):  # noqa: ANN001, ANN002, ANN003, ANN202
            def traced_callback(msg, _callback=callback, _topic=topic):  # noqa: ANN001, ANN202
                start = _now()
                _callback(msg)
                _events.append((start, _now(), "sub", _topic))

            return create_subscription(self, msg_type, topic, traced_callback, *args, **kwargs)

        rclpy.publisher.Publisher.publish = traced_publish
        rclpy.node.Node.create_subscription = traced_create_subscription

    class _InstallBeforeTheNodes(importlib.abc.MetaPathFinder):
        """Patch rclpy when sas_ros.nodes.common is first imported (before any node is built)."""

        done = False

        def find_spec(self, name, path, target=None) -> None:  # noqa: ANN001, ARG002 - finds nothing, it only watches
            if name == "sas_ros.nodes.common" and not self.done:
                type(self).done = True
                _install()
            return None

    sys.meta_path.insert(0, _InstallBeforeTheNodes())

    def _dump() -> None:
        cmdline = open("/proc/self/cmdline", "rb").read().split(b"\0")  # noqa: PTH123, SIM115
        node = next((arg.split(b":=")[1].decode() for arg in cmdline if arg.startswith(b"__node:=")), None)
        module = next((arg.decode().rsplit(".", 1)[1] for arg in cmdline if arg.startswith(b"sas_ros.nodes.")), None)
        name = node or module or "bench"
        path = os.path.join(os.environ["SAS_TRACE_DIR"], f"{name}_{os.getpid()}.txt")  # noqa: PTH118
        with open(path, "w") as out:  # noqa: PTH123
            out.writelines(f"{start} {end} {kind} {topic}\n" for start, end, kind, topic in _events)

    atexit.register(_dump)
