"""Subwords as Skills: k-means primitives, BPE merging and pruning of demonstration actions (ROS-free)."""

from sas_ros.skills.bpe import Merge, get_stats, merge, train_merges
from sas_ros.skills.config import VocabConfig
from sas_ros.skills.discretize import Discretization, discretize
from sas_ros.skills.prune import Candidate, is_contained, prune_dist, prune_freq
from sas_ros.skills.vocabulary import FORMAT_VERSION, Skill, Vocabulary, build_vocabulary, vocabulary_from_labels

__all__ = [
    "FORMAT_VERSION",
    "Candidate",
    "Discretization",
    "Merge",
    "Skill",
    "VocabConfig",
    "Vocabulary",
    "build_vocabulary",
    "discretize",
    "get_stats",
    "is_contained",
    "merge",
    "prune_dist",
    "prune_freq",
    "train_merges",
    "vocabulary_from_labels",
]
