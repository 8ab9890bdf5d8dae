"""Which vocabulary a node uses when any node of the graph may refuse one (ROS-free).

Every node that takes ``/skill_vocabulary`` (executor, policy, learner) checks that a new vocabulary
fits what it drives or trains. One that does not is refused by that node, which says so on
``/skill_vocabulary/refused`` (:func:`refusal_line`). The others then go back to the vocabulary they
used before it, so that the graph runs on one vocabulary or keeps the old one: never the executor
on one and the policy or the learner on another. A vocabulary is known by :func:`vocabulary_id`,
the same in every node for the same JSON text.
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass, field

from sas_ros.skills.vocabulary import Vocabulary

MAX_REFUSED = 256
"""Refused ids remembered (the oldest are forgotten first)."""
_REFUSAL = re.compile(r"^(\S+) refused vocabulary ([0-9a-f]{12})\b")


def vocabulary_id(text: str) -> str:
    """The first 12 hex digits of the sha256 of a vocabulary's JSON text.

    >>> vocabulary_id('{}')
    '44136fa355b3'
    """
    return hashlib.sha256(text.encode("utf-8", "surrogatepass")).hexdigest()[:12]


def describe(vocab: Vocabulary, vid: str) -> str:
    return f"{vid} ({len(vocab)} skills, action dim {vocab.action_dim})"


def refusal_line(node: str, vocab: Vocabulary, vid: str, reason: str) -> str:
    """What a node that refused a vocabulary publishes on ``/skill_vocabulary/refused``: one line."""
    return f"{node} refused vocabulary {describe(vocab, vid)}: {reason}"


def parse_refusal(line: str) -> tuple[str, str] | None:
    """``(node, vocabulary id)`` of a :func:`refusal_line`, or None for any other text."""
    match = _REFUSAL.match(line)
    return None if match is None else (match.group(1), match.group(2))


@dataclass
class VocabularySwitch:
    """The vocabulary in use, the ones used before it and the ids refused anywhere in the graph."""

    vocab: Vocabulary | None = None
    vid: str | None = None
    history: list[tuple[Vocabulary, str]] = field(default_factory=list)
    """Earlier vocabularies in use, the latest last."""
    refused: dict[str, str] = field(default_factory=dict)
    """Vocabulary id -> the refusal line."""

    def take(self, vocab: Vocabulary, vid: str) -> None:
        """Use ``vocab`` from now on."""
        if self.vocab is not None and self.vid is not None and self.vid != vid:
            self.history.append((self.vocab, self.vid))
            del self.history[:-MAX_REFUSED]
        self.vocab, self.vid = vocab, vid

    def refusal_of(self, vid: str) -> str | None:
        """The refusal line of ``vid``, if some node refused it."""
        return self.refused.get(vid)

    def refuse(self, vid: str, line: str) -> bool:
        """Note that ``vid`` was refused; True when it was the one in use, which is then the latest
        earlier vocabulary nobody refused (or none)."""
        self.refused[vid] = line
        while len(self.refused) > MAX_REFUSED:
            del self.refused[next(iter(self.refused))]
        if vid != self.vid:
            return False
        self.vocab = self.vid = None
        while self.history:
            vocab, earlier = self.history.pop()
            if earlier not in self.refused:
                self.vocab, self.vid = vocab, earlier
                break
        return True
