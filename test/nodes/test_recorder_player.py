"""recorder and player over real DDS: nothing lost on SIGINT, latched topics, replay timing."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from ros_harness import NodeProcess, node_processes, publish_counter, spin_for, spin_until, test_node
from std_msgs.msg import Float64MultiArray, Int32, String

from sas_ros.data.bag import bag_topics, read_messages
from sas_ros.nodes.common import LATCHED_QOS, STREAM_QOS


def test_recorder_keeps_every_message_published_before_sigint(tmp_path: Path, log_dir: Path) -> None:
    recorder = NodeProcess(
        "recorder",
        log_dir,
        params={"output": str(tmp_path / "bag"), "topics": ["/counter:std_msgs/msg/Int32", "/latched"]},
    )
    with node_processes(recorder), test_node() as node:
        latched = node.create_publisher(String, "/latched", LATCHED_QOS)
        latched.publish(String(data="hello"))  # before the recorder even discovered the topic
        published_ns = time.time_ns()
        counter = node.create_publisher(Int32, "/counter", STREAM_QOS)
        spin_until(node, lambda: counter.get_subscription_count() > 0, 30, "the recorder to subscribe")
        spin_until(node, lambda: latched.get_subscription_count() > 0, 30, "the recorder to find /latched")
        sent = 2000
        publish_counter(node, counter, sent)
        code = recorder.stop()
    assert code == 0, recorder.log()
    counts = {topic: n for topic, (_, n) in bag_topics(tmp_path / "bag").items()}
    assert counts == {"/counter": sent, "/latched": 1}, recorder.log()
    values = [m.message.data for m in read_messages(tmp_path / "bag", ["/counter"])]
    assert values == list(range(sent))
    (latched_message,) = read_messages(tmp_path / "bag", ["/latched"])
    assert latched_message.message.data == "hello"
    assert latched_message.timestamp_ns > published_ns  # sent before the recording: stamped on arrival


def test_bag_times_follow_the_arrivals_across_topics(tmp_path: Path, log_dir: Path) -> None:
    """A burst on two topics, three messages on /a for each on /b, faster than the recorder's callbacks
    run: read back in bag-time order, the messages come in the order they were published (callback
    times would interleave the topics one by one, as the executor takes them), and the stop while
    the recorder lags behind loses none of them (it writes what is still queued)."""
    recorder = NodeProcess("recorder", log_dir, params={
        "output": str(tmp_path / "bag"), "topics": ["/a:std_msgs/msg/Int32", "/b:std_msgs/msg/Int32"]})
    with node_processes(recorder), test_node() as node:
        pubs = {name: node.create_publisher(Int32, name, STREAM_QOS) for name in ("/a", "/b")}
        spin_until(node, lambda: all(p.get_subscription_count() > 0 for p in pubs.values()), 30, "the recorder")
        spin_for(node, 0.5)  # the recorder's side of the match
        sent = 800
        for seq in range(sent):
            pubs["/b" if seq % 4 == 3 else "/a"].publish(Int32(data=seq))
        assert all(p.wait_for_all_acked() for p in pubs.values())
        code = recorder.stop()
    assert code == 0, recorder.log()
    seqs = [m.message.data for m in read_messages(tmp_path / "bag", ["/a", "/b"])]
    assert sorted(seqs) == list(range(sent))
    assert seqs == list(range(sent))


def test_recorder_writes_what_is_still_queued_when_it_stops(tmp_path: Path) -> None:
    """Messages the middleware received but no callback took yet (a recorder that lags behind when
    it is stopped) are written at close. The recorder runs in this process and is never spun, so
    all of them are still queued when it closes."""
    import rclpy
    from rclpy.duration import Duration

    from sas_ros.nodes.recorder import Recorder

    rclpy.init(args=["--ros-args", "-p", f"output:={tmp_path / 'bag'}", "-p", "topics:=['/queued:std_msgs/msg/Int32']"])
    try:
        recorder = Recorder()
        with test_node() as node:
            pub = node.create_publisher(Int32, "/queued", STREAM_QOS)
            spin_until(node, lambda: pub.get_subscription_count() > 0, 30, "the recorder")
            spin_for(node, 0.5)  # the recorder's side of the match
            for i in range(500):
                pub.publish(Int32(data=i))
            assert pub.wait_for_all_acked(Duration(seconds=10))
            recorder.close()
        recorder.destroy_node()
    finally:
        rclpy.try_shutdown()
    assert [m.message.data for m in read_messages(tmp_path / "bag", ["/queued"])] == list(range(500))


def test_recorder_refuses_an_existing_output(tmp_path: Path, log_dir: Path) -> None:
    (tmp_path / "bag").mkdir()
    recorder = NodeProcess("recorder", log_dir, params={"output": str(tmp_path / "bag")})
    assert recorder.wait(timeout=30) == 2
    assert f"recorder output {tmp_path / 'bag'} already exists" in recorder.log()


def test_player_replays_topics_with_their_timing(tmp_path: Path, log_dir: Path) -> None:
    from sas_ros.data.bag import BagWriter, typestore

    store = typestore()
    bag = tmp_path / "bag"
    with BagWriter(bag) as writer:
        writer.add_topic("/skill_id", "std_msgs/msg/Int32")
        writer.add_topic("/values", "std_msgs/msg/Float64MultiArray")
        layout = store.types["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)
        for i in range(20):
            t = 1_000_000_000 + i * 50_000_000  # 20 Hz for 1 s
            writer.write("/skill_id", t, store.types["std_msgs/msg/Int32"](data=i))
            writer.write("/values", t, store.types["std_msgs/msg/Float64MultiArray"](layout=layout, data=np.array([i, -i], dtype=np.float64)))
    received: list[tuple[float, int]] = []
    values: list[list[float]] = []
    with test_node() as node:
        node.create_subscription(Int32, "/remapped_skill_id", lambda m: received.append((time.monotonic(), m.data)), STREAM_QOS)
        node.create_subscription(Float64MultiArray, "/values", lambda m: values.append(list(m.data)), STREAM_QOS)
        player = NodeProcess(
            "player",
            log_dir,
            params={"bag": str(bag), "rate": 2.0, "wait_for_subscribers_s": 30.0},
            ros_args=["-r", "/skill_id:=/remapped_skill_id"],
        )
        with node_processes(player):
            spin_until(node, lambda: len(received) == 20 and len(values) == 20, 40, "20 replayed messages")
            assert player.wait(timeout=20) == 0, player.log()
    assert [v for _, v in received] == list(range(20))
    assert values[3] == [3.0, -3.0]
    span = received[-1][0] - received[0][0]
    assert 0.35 < span < 0.8, f"19 gaps of 25 ms at rate 2 should take ~0.475 s, took {span:.3f} s"


def test_player_names_a_missing_bag(tmp_path: Path, log_dir: Path) -> None:
    player = NodeProcess("player", log_dir, params={"bag": str(tmp_path / "missing")})
    assert player.wait(timeout=30) == 2
    assert f"bag not found: {tmp_path / 'missing'}" in player.log()
