"""The learner's torch thread count, chosen from the update times it measures.

A second torch thread speeds the authors' 4 × 256 agent's updates on idle cores, but when another process
keeps a core busy it makes them about 4× slower than one thread: the two threads wait on each other at
every matmul. :class:`ThreadTuner` keeps the count whose recent updates were faster, timing the other
count for a few updates now and then, so a learner follows what else runs on its machine.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from statistics import median

from sas_ros.errors import ConfigError


@dataclass
class ThreadTuner:
    """Which thread count the next update runs at (:attr:`threads`), from the durations fed to :meth:`record`.

    Example: ``ThreadTuner((2, 1))`` starts at 2; after ``probe_updates`` updates it times as many at 1 and
    keeps 1 if their median is at least ``margin`` shorter, then probes again every ``period_updates``.
    """

    choices: tuple[int, ...]
    """The counts it may pick; the first is where it starts."""
    probe_updates: int = 64
    """Updates timed at each count before comparing (medians of that many)."""
    period_updates: int = 4_096
    """Updates between probes (each probe of a slower count costs ~1 % of them)."""
    margin: float = 0.05
    """How much shorter the probed count's median update must be to switch to it."""
    current: int = field(init=False)
    """The count kept between probes."""
    switches: int = field(init=False, default=0)
    _recent: deque[float] = field(init=False, repr=False)
    _probe: int | None = field(init=False, default=None, repr=False)
    _probed: list[float] = field(init=False, default_factory=list, repr=False)
    _since_probe: int = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not self.choices or len(set(self.choices)) != len(self.choices) or min(self.choices) < 1:
            msg = f"choices must be distinct thread counts >= 1, got {self.choices}"
            raise ConfigError(msg)
        if not 1 <= self.probe_updates <= self.period_updates:
            msg = f"need 1 <= probe_updates <= period_updates, got {self.probe_updates} and {self.period_updates}"
            raise ConfigError(msg)
        self.current = self.choices[0]
        self._recent = deque(maxlen=self.probe_updates)
        self._since_probe = self.period_updates - self.probe_updates  # the first probe once a window is timed

    @property
    def threads(self) -> int:
        """The thread count for the next update."""
        return self.current if self._probe is None else self._probe

    def record(self, seconds: float) -> None:
        """One update took ``seconds`` at :attr:`threads`."""
        if self._probe is None:
            self._recent.append(seconds)
            self._since_probe += 1
            if len(self.choices) > 1 and self._since_probe >= self.period_updates and len(self._recent) == self.probe_updates:
                self._probe = self.choices[(self.choices.index(self.current) + 1) % len(self.choices)]
                self._probed = []
            return
        self._probed.append(seconds)
        if len(self._probed) < self.probe_updates:
            return
        if median(self._probed) < (1.0 - self.margin) * median(self._recent):
            self.current = self._probe
            self._recent = deque(self._probed, maxlen=self.probe_updates)
            self.switches += 1
        self._probe, self._since_probe = None, 0
