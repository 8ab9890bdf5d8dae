"""Rejections: counted per topic, logged once per cause and then once a period, lines bounded."""

from __future__ import annotations

import doctest

import sas_ros.data.rejections
from sas_ros.data.rejections import MAX_CAUSES, MAX_LINE_CHARS, Rejections, bounded


def test_doctests() -> None:
    assert doctest.testmod(sas_ros.data.rejections).failed == 0


def test_each_cause_is_logged_at_once_then_at_most_once_a_period_with_its_count() -> None:
    lines: list[str] = []
    now = [0.0]
    rejections = Rejections(lines.append, period_s=1.0, clock=lambda: now[0])
    for skill in range(10, 15):
        rejections.reject("skill_id", f"unknown skill id {skill} (vocabulary has 8 skills)")
    rejections.reject("task/state", "observation holds no values")
    assert lines == ["ignored skill_id: unknown skill id 10 (vocabulary has 8 skills)",
                     "ignored task/state: observation holds no values"]
    now[0] = 1.5
    rejections.reject("skill_id", "unknown skill id 99 (vocabulary has 8 skills)")
    assert lines[-1] == ("ignored skill_id: unknown skill id 99 (vocabulary has 8 skills) "
                         "(5 more like it since the last line, 6 in all)")
    assert rejections.total == 7
    assert rejections.summary() == "messages ignored: 7 (skill_id 6, task/state 1)"


def test_a_line_never_carries_a_huge_reason() -> None:
    lines: list[str] = []
    rejections = Rejections(lines.append)
    rejections.reject("command", f"got {list(range(10_000))}")
    assert len(lines[0]) <= len("ignored command: ") + MAX_LINE_CHARS
    assert lines[0].endswith(f"({len(str(list(range(10_000)))) + 4} characters)")
    assert "\n" not in bounded("a\n" * 10_000)


def test_causes_are_bounded_per_topic() -> None:
    lines: list[str] = []
    now = [0.0]
    rejections = Rejections(lines.append, clock=lambda: now[0])
    # words, not numbers (those are blanked in a cause)
    words = ["".join(chr(97 + i // 26**k % 26) for k in range(3)) for i in range(MAX_CAUSES + 50)]
    for word in words[: MAX_CAUSES + 50]:
        rejections.reject("/skill_vocabulary", f"reason {word}")
    rejections.reject("task/state", "a cause of another topic")
    assert len(rejections.causes) == MAX_CAUSES + 2
    assert len(lines) == MAX_CAUSES + 2  # the first of the rest, then one a period
    now[0] = 5.0
    rejections.reject("/skill_vocabulary", "reason zz")
    assert lines[-1] == "ignored /skill_vocabulary: reason zz (50 more of other causes since the last line, 51 in all)"
    assert rejections.summary() == f"messages ignored: {MAX_CAUSES + 52} (/skill_vocabulary {MAX_CAUSES + 51}, task/state 1)"
    assert Rejections(lines.append).summary() == "messages ignored: 0"
