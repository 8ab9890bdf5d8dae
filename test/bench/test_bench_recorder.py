"""bench/recorder.py's bookkeeping, without ROS: where a message's numbers sit, and the loss-free rate."""

from __future__ import annotations

import argparse
import importlib.util
from pathlib import Path

import numpy as np

from sas_ros.data.bag import typestore

BENCH = Path(__file__).resolve().parents[2] / "bench" / "recorder.py"


def _bench():  # noqa: ANN202 - the module
    spec = importlib.util.spec_from_file_location("bench_recorder", BENCH)
    module = importlib.util.module_from_spec(spec)  # type: ignore[arg-type]
    spec.loader.exec_module(module)  # type: ignore[union-attr]
    return module


def test_seq_and_trial_are_read_from_the_end_of_the_cdr_bytes() -> None:
    bench = _bench()
    store = typestore()
    dim, layout = store.types["std_msgs/msg/MultiArrayDimension"], store.types["std_msgs/msg/MultiArrayLayout"]
    message = store.types["std_msgs/msg/Float64MultiArray"](
        layout=layout(dim=[dim(label="seq", size=1, stride=1), dim(label="trial", size=1, stride=1)], data_offset=0),
        data=np.array([12345.0, 7.0, *np.linspace(0, 1, bench.VALUES - 2)]),
    )
    assert bench.seq_and_trial(bytes(store.serialize_cdr(message, bench.TYPE))) == (12345, 7)


def test_the_loss_free_rate_stops_at_the_first_trial_that_lost_a_message() -> None:
    bench = _bench()
    trials = [{"achieved_hz": r, "recorder_lost": lost} for r, lost in ((2000, 0), (4000, 0), (8000, 3), (16000, 0))]
    assert bench.loss_free(trials, "recorder") == (4000, False)
    assert bench.loss_free(trials[:2], "recorder") == (4000, True)
    assert bench.loss_free(trials[2:], "recorder") == (None, False)
    args = argparse.Namespace(rate=None, rates="2000,max", trial_s=2.0, topics="1,10")
    assert bench.plan_of(args) == [{"topics": n, "rate_hz": r, "seconds": 2.0} for n in (1, 10) for r in (2000.0, None)]
