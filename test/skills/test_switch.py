"""VocabularySwitch: a vocabulary refused anywhere is given up everywhere, back to the one before."""

from __future__ import annotations

import doctest

from typing import Any

import sas_ros.skills.switch
from sas_ros.skills.switch import VocabularySwitch, parse_refusal, refusal_line, vocabulary_id


class _Vocab:
    """What the switch reads of a vocabulary: its size and action dimension."""

    def __init__(self, n_skills: int, action_dim: int = 2) -> None:
        self.n_skills, self.action_dim = n_skills, action_dim

    def __len__(self) -> int:
        return self.n_skills


def _vocab(n_skills: int) -> Any:  # noqa: ANN401
    return _Vocab(n_skills)


def test_doctests() -> None:
    assert doctest.testmod(sas_ros.skills.switch).failed == 0


def test_a_refusal_line_names_the_node_and_the_vocabulary_and_parses_back() -> None:
    line = refusal_line("/learner", _vocab(3), "0123456789ab", "it has 3 skills, the agent was built for 8")
    assert line == ("/learner refused vocabulary 0123456789ab (3 skills, action dim 2): it has 3 skills, the agent "
                    "was built for 8")
    assert parse_refusal(line) == ("/learner", "0123456789ab")
    for other in ("", "refused vocabulary 0123456789ab", "/learner refused vocabulary XYZ", "{" * 10_000):
        assert parse_refusal(other) is None


def test_refusing_the_vocabulary_in_use_goes_back_to_the_last_one_nobody_refused() -> None:
    switch = VocabularySwitch()
    a, b, c = _vocab(2), _vocab(3), _vocab(4)
    switch.take(a, "a")
    switch.take(b, "b")
    switch.take(c, "c")
    assert not switch.refuse("x", "/learner refused vocabulary x")  # not in use: nothing changes
    assert switch.vid == "c"
    switch.refuse("b", "/policy refused vocabulary b")
    assert switch.refuse("c", "/learner refused vocabulary c")
    assert (switch.vocab, switch.vid) == (a, "a")  # b was refused too
    assert switch.refusal_of("c") == "/learner refused vocabulary c"
    assert switch.refuse("a", "...")
    assert (switch.vocab, switch.vid) == (None, None)


def test_the_id_is_the_texts() -> None:
    assert vocabulary_id('{"a": 1}') == vocabulary_id('{"a": 1}') != vocabulary_id('{"a": 2}')
    assert len(vocabulary_id("\udcff")) == 12  # text of any code points, lone surrogates too
