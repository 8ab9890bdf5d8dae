"""ROS_DOMAIN_IDs for tests: each test holds its own until it ends, one that no other test holds and no
DDS participant in this network namespace uses."""

from __future__ import annotations

import fcntl
import itertools
import os
import random
import socket
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

# Spread domains over processes (pytest-xdist workers or parallel CI runs) and tests, from a random start.
# Valid ROS 2 domain ids for Fast DDS on one host: 0..101 and 215..232; use 1..100.
# SAS_ROS_TEST_DOMAINS=60-69 keeps a run to its own range, away from others' on a shared host.
RANGE_ENV = os.environ.get("SAS_ROS_TEST_DOMAINS", "")
if RANGE_ENV:
    LOW, _, HIGH = RANGE_ENV.partition("-")
    POOL = range(int(LOW), int(HIGH or LOW) + 1)
else:
    POOL = range(1, 101)
START = random.SystemRandom().randrange(len(POOL))  # not the pid: fresh containers repeat pids
ORDER = itertools.cycle([*POOL[START:], *POOL[:START]])
# A domain is held by a lock file for its test's duration: two workers, or two runs sharing /tmp, that
# happen to reach the same domain at once would otherwise see each other's nodes. Per user, so that
# another user's files never refuse ours (the port probe still sees their participants).
LOCKS = Path(tempfile.gettempdir()) / f"sas_ros_test_domains-{os.getuid()}"


def domain_in_use(domain: int) -> bool:
    """Whether a DDS participant of ``domain`` lives in this network namespace: Fast DDS binds participant
    i's unicast discovery port, 7410 + 250·domain + 2·i, without address reuse."""
    for participant in range(4):
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
            try:
                probe.bind(("127.0.0.1", 7410 + 250 * domain + 2 * participant))
            except OSError:
                return True
    return False


def claim_domain(order: Iterator[int] = ORDER, size: int = len(POOL), timeout_s: float = 600.0) -> tuple[int, int]:
    """The next domain of ``order`` (a cycle over ``size`` domains) that no other test holds and no
    participant uses, and the descriptor of its held lock."""
    LOCKS.mkdir(exist_ok=True)
    deadline = time.monotonic() + timeout_s
    while True:
        for _ in range(size):
            domain = next(order)
            fd = os.open(LOCKS / f"{domain}.lock", os.O_CREAT | os.O_RDWR, 0o666)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                continue
            if domain_in_use(domain):  # a run that takes no locks (another checkout, a lingering node)
                os.close(fd)
                continue
            return domain, fd
        if time.monotonic() > deadline:
            raise RuntimeError(f"every ROS_DOMAIN_ID of the test pool stayed held or in use for {timeout_s:.0f} s")
        time.sleep(0.2)
