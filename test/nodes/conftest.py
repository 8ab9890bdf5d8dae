"""Fixtures of the node tests: a small vocabulary built from the bundled demonstrations."""

from __future__ import annotations

from pathlib import Path

import pytest

from sas_ros.data.reader import load_demonstrations
from sas_ros.skills import VocabConfig, Vocabulary, build_vocabulary

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def small_vocabulary(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Vocabulary]:
    """An 8-skill SaS-freq vocabulary of the bundled PointMaze bag, saved to a file."""
    demos = load_demonstrations(REPO / "bags" / "point_maze_medium_diverse")
    vocab = build_vocabulary(demos, VocabConfig(method="freq", n_max=24, n_min=8, seed=0))
    path = tmp_path_factory.mktemp("vocab") / "vocabulary.json"
    vocab.save(path)
    return path, vocab
