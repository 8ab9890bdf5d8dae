"""Messages a node refused: counted by topic and cause, logged once per cause and then at most once a
period, every line bounded in length (ROS-free; the nodes pass their logger's ``error``).

A publisher gone wrong may send thousands of bad messages a second, each as big as a message can
be: the log gets the first of each kind at once, then one line a period with the count, and never
a 10,000-value array.
"""

from __future__ import annotations

import re
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass

MAX_LINE_CHARS = 300
"""A reason longer than this is cut, its full length named."""
MAX_CAUSES = 64
"""Causes told apart per topic; further ones share one entry, 'other causes', of their topic."""
LOG_PERIOD_S = 1.0
"""Repeats of one cause are logged at most this often."""

_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|nan|inf", re.IGNORECASE)


def bounded(text: object, limit: int = MAX_LINE_CHARS) -> str:
    """``text`` on one line, at most ``limit`` characters (and a note of its full length).

    >>> bounded("a\\nb")
    'a b'
    >>> bounded("x" * 50, limit=30)
    'xxxxxxxxxxx... (50 characters)'
    """
    raw = str(text)
    # Only the head is ever shown: a reason of megabytes is not split as a whole.
    one = " ".join(raw[: limit * 4].split())
    if len(raw) <= limit and len(one) <= limit:
        return one
    note = f"... ({len(raw)} characters)"
    return one[: max(limit - len(note), 0)] + note


def cause_of(reason: object) -> str:
    """What rejections of one kind share: the reason with its numbers blanked.

    >>> cause_of("skill 12 not in [0, 8)")
    'skill # not in [#, #)'
    """
    return _NUMBER.sub("#", bounded(reason, 120))


@dataclass
class _Cause:
    count: int = 0
    logged: int = 0
    """The count when its last line was logged."""
    logged_at: float = float("-inf")


class Rejections:
    """A node's refused messages: :meth:`reject` counts and logs one, :meth:`summary` is its shutdown line.

    Args:
        log: where a line goes (a ROS logger's ``error``).
        period_s: repeats of one cause are logged at most this often.
        clock: seconds, monotonic (for tests).
    """

    def __init__(self, log: Callable[[str], object], *, period_s: float = LOG_PERIOD_S,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.log = log
        self.period_s = period_s
        self.clock = clock
        self.by_topic: Counter[str] = Counter()
        self.causes: dict[tuple[str, str | None], _Cause] = {}
        self.causes_of: dict[str, int] = {}
        """Topic -> its entries in ``causes``."""

    @property
    def total(self) -> int:
        return sum(self.by_topic.values())

    def reject(self, topic: str, reason: object) -> None:
        """Count a message of ``topic`` refused for ``reason``; log it if its cause is new or was
        last logged a period ago (``ignored <topic>: <reason>``, with the count of repeats)."""
        self.by_topic[topic] += 1
        key: tuple[str, str | None] = (topic, cause_of(reason))
        if key not in self.causes and self.causes_of.get(topic, 0) >= MAX_CAUSES:
            key = (topic, None)  # one entry for the rest: a fuzzer's endless variety must not grow this
        if key not in self.causes:
            self.causes[key] = _Cause()
            self.causes_of[topic] = self.causes_of.get(topic, 0) + 1
        cause = self.causes[key]
        cause.count += 1
        now = self.clock()
        if cause.count > 1 and now - cause.logged_at < self.period_s:
            return
        repeats = ""
        if cause.count > 1:
            like = "like it" if key[1] is not None else "of other causes"
            repeats = f" ({cause.count - cause.logged} more {like} since the last line, {cause.count} in all)"
        self.log(f"ignored {topic}: {bounded(reason)}{repeats}")
        cause.logged, cause.logged_at = cause.count, now

    def summary(self) -> str:
        """``messages ignored: 3 (/skill_vocabulary 2, task/state 1)``, or ``messages ignored: 0``."""
        if not self.by_topic:
            return "messages ignored: 0"
        topics = ", ".join(f"{topic} {n}" for topic, n in sorted(self.by_topic.items()))
        return f"messages ignored: {self.total} ({topics})"
