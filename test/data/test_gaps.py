"""SequenceGaps: messages lost between those received, from their publishers' sequence numbers."""

from __future__ import annotations

import doctest

import sas_ros.data.gaps
from sas_ros.data.gaps import SequenceGaps


def test_doctest() -> None:
    assert doctest.testmod(sas_ros.data.gaps).failed == 0


def test_each_publisher_counts_from_its_first_message_and_repeats_count_nothing() -> None:
    gaps = SequenceGaps()
    received = [(b"a", 100), (b"b", 1), (b"a", 101), (b"b", 4), (b"a", 101), (b"a", 99), (b"a", 105), (b"b", 5)]
    assert [gaps.add(gid, n) for gid, n in received] == [0, 0, 0, 2, 0, 0, 3, 0]
    assert gaps.summary() == {"lost": 5, "gaps": 2, "publishers": 2}
