"""Messages lost on their way to a subscriber, counted from their publishers' sequence numbers (ROS-free)."""

from __future__ import annotations


class SequenceGaps:
    """The messages of one topic that never arrived between those that did, over all its publishers.

    Every DDS writer numbers what it sends 1, 2, 3...; rclpy hands that number with each message
    (``MessageInfo["publication_sequence_number"]``), with the writer's gid. A jump from n to
    n + k + 1 from one writer is k messages lost in between: dropped from a full queue (the
    subscriber's keep-last history, or the writer's before the subscriber acknowledged). What a
    writer sent before the first message received from it is not counted: the subscription did
    not exist yet, or a latched topic keeps only its last message. A number at or below the last
    one (a repeat, or a late arrival) neither counts nor moves the mark.

    Example::

        >>> gaps = SequenceGaps()
        >>> [gaps.add(b"writer", n) for n in (5, 6, 9, 10)], gaps.lost, gaps.gaps
        ([0, 0, 2, 0], 2, 1)
    """

    __slots__ = ("_last", "gaps", "lost")

    def __init__(self) -> None:
        self._last: dict[bytes, int] = {}
        self.lost = 0
        """Messages missing so far."""
        self.gaps = 0
        """Jumps in the sequence numbers so far (one may miss many messages)."""

    def add(self, publisher: bytes, sequence: int) -> int:
        """Count one received message of ``publisher`` (its gid); the messages lost right before it."""
        last = self._last.get(publisher)
        if last is None or sequence > last:
            self._last[publisher] = sequence
            if last is not None and sequence > last + 1:
                self.gaps += 1
                self.lost += sequence - last - 1
                return sequence - last - 1
        return 0

    @property
    def publishers(self) -> int:
        """Publishers heard from (with sequence numbers)."""
        return len(self._last)

    def summary(self) -> dict[str, int]:
        """``lost``, ``gaps`` and ``publishers``, for logs and a bag's metadata."""
        return {"lost": self.lost, "gaps": self.gaps, "publishers": self.publishers}
