"""The network-safety defaults: loopback-only discovery and a per-test domain."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from sas_ros.runtime.ros_env import DISCOVERY_PROFILE, apply_network_defaults


def test_sets_localhost_discovery_where_unset() -> None:
    env: dict[str, str] = {}
    apply_network_defaults(env)
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert env["RMW_IMPLEMENTATION"] == "rmw_fastrtps_cpp"
    assert env["FASTDDS_DEFAULT_PROFILES_FILE"] == str(DISCOVERY_PROFILE)


def test_keeps_user_choice() -> None:
    env = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "OFF", "RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"}
    apply_network_defaults(env)
    assert env == {"ROS_AUTOMATIC_DISCOVERY_RANGE": "OFF", "RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"}


@pytest.mark.parametrize("var", ["FASTDDS_DEFAULT_PROFILES_FILE", "FASTRTPS_DEFAULT_PROFILES_FILE"])
def test_keeps_the_users_fastdds_profile(var: str) -> None:
    env = {var: "/opt/robot/dds.xml"}
    apply_network_defaults(env)
    assert env[var] == "/opt/robot/dds.xml"
    assert set(env) == {var, "ROS_AUTOMATIC_DISCOVERY_RANGE", "RMW_IMPLEMENTATION"}


def test_keeps_a_fastdds_profile_in_the_working_directory(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # Fast DDS loads DEFAULT_FASTDDS_PROFILES.xml from the working directory when no variable names one.
    (tmp_path / "DEFAULT_FASTDDS_PROFILES.xml").write_text("<dds/>")
    monkeypatch.chdir(tmp_path)
    env: dict[str, str] = {}
    apply_network_defaults(env)
    assert "FASTDDS_DEFAULT_PROFILES_FILE" not in env


def test_discovery_profile_is_a_default_participant_profile() -> None:
    namespace = {"dds": "http://www.eprosima.com"}
    participant = ET.parse(DISCOVERY_PROFILE).getroot().find("dds:profiles/dds:participant", namespace)
    assert participant is not None
    assert participant.get("is_default_profile") == "true"
    announcements = participant.find("dds:rtps/dds:builtin/dds:discovery_config/dds:initialAnnouncements", namespace)
    assert announcements is not None
    assert int(announcements.findtext("dds:count", namespaces=namespace)) == 20


def spdp_datagrams(domain: int, env: dict[str, str], window_s: float = 2.0) -> int:
    """Participant announcements a fresh node process sends to an unused localhost participant port
    in its first ``window_s`` seconds. With LOCALHOST discovery, Fast DDS announces to the
    metatraffic port of each possible participant on this host (7400 + 250 d + 10 + 2 i)."""
    port = 7400 + 250 * domain + 10 + 2 * 20  # participant index 20: no process of this test has it
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", port))
        sock.settimeout(0.2)
        code = "import time, rclpy, sas_ros.nodes; rclpy.init(); node = rclpy.create_node('announcer'); time.sleep(3.0)"
        child = subprocess.Popen([sys.executable, "-c", code], env=env)  # noqa: S603
        try:
            first, count, deadline = None, 0, time.monotonic() + 20.0
            while time.monotonic() < deadline and (first is None or time.monotonic() < first + window_s):
                try:
                    data = sock.recv(65535)
                except TimeoutError:
                    continue
                if data.startswith(b"RTPS"):
                    first = first or time.monotonic()
                    count += 1
        finally:
            child.wait(timeout=30)
    assert first is not None, "the node sent no participant announcement to this host's ports"
    return count


def test_nodes_announce_for_longer_with_the_discovery_profile(ros_domain: int, tmp_path: Path) -> None:
    # The rmw honours the profile: 20 announcements 200 ms apart (11 in the first 2 s here), against
    # Fast DDS's own 6 in the first 0.5 s and then one each 3 s, with a profile of the user's that
    # leaves discovery alone.
    env = {k: v for k, v in os.environ.items() if k not in ("FASTDDS_DEFAULT_PROFILES_FILE", "FASTRTPS_DEFAULT_PROFILES_FILE")}
    assert spdp_datagrams(ros_domain, env) >= 9
    users = tmp_path / "users_profile.xml"
    users.write_text('<?xml version="1.0"?><dds xmlns="http://www.eprosima.com"><profiles><participant '
                     'profile_name="users" is_default_profile="true"><rtps/></participant></profiles></dds>')
    assert spdp_datagrams(ros_domain, dict(env, FASTDDS_DEFAULT_PROFILES_FILE=str(users))) <= 7


def test_importing_nodes_sets_the_default_before_rclpy() -> None:
    env = {k: v for k, v in os.environ.items() if k != "ROS_AUTOMATIC_DISCOVERY_RANGE"}
    code = (
        "import os, sys; import sas_ros.nodes; "
        "print(os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'])"
    )
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)  # noqa: S603
    assert out.stdout.strip() == "LOCALHOST"


def test_each_test_has_its_own_domain(ros_domain: int) -> None:
    assert os.environ["ROS_DOMAIN_ID"] == str(ros_domain)
    assert 1 <= ros_domain <= 100
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"


def test_a_held_domain_or_one_with_a_live_participant_is_not_handed_out(ros_domain: int) -> None:
    """Two workers (or runs) reaching one domain at once would see each other's nodes."""
    import itertools

    from ros_domains import claim_domain, domain_in_use

    first, first_fd = claim_domain()
    second, second_fd = claim_domain()
    try:
        assert len({ros_domain, first, second}) == 3
        # first is held (by this test), second gets a live participant: a cycle of the three gives neither
        os.close(second_fd)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as participant:  # its unicast discovery port
            participant.bind(("127.0.0.1", 7410 + 250 * second))
            assert domain_in_use(second)
            free = next(d for d in range(1, 101) if d not in (ros_domain, first, second) and not domain_in_use(d))
            domain, fd = claim_domain(itertools.cycle([first, second, free]), 3, timeout_s=5.0)
            os.close(fd)
            assert domain == free
            with pytest.raises(RuntimeError, match="held or in use"):
                claim_domain(itertools.cycle([first, second]), 2, timeout_s=0.0)
    finally:
        os.close(first_fd)
