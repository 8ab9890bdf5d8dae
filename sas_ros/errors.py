"""Exceptions raised by sas_ros; every message names the offending input."""

from __future__ import annotations


class SasError(Exception):
    """Base class of every sas_ros error."""


class ConfigError(SasError, ValueError):
    """A parameter, parameter file or task definition is invalid."""


class DemonstrationError(SasError, ValueError):
    """Demonstration data is malformed (NaN, wrong dimensions, too short...)."""


class BagError(SasError):
    """A bag cannot be read or written (missing, corrupt, missing topic...)."""


class SkillVocabError(SasError, ValueError):
    """A skill vocabulary is malformed, of the wrong version, or unusable."""


class CheckpointError(SasError):
    """A checkpoint or weight blob is malformed or incompatible."""


class RunFileError(SasError, ValueError):
    """A file an experiment grid keeps (a run's result, its snapshot, a kept walk, build statistics) is not
    readable JSON of its kind."""


class TrainingStoppedError(SasError):
    """Training stopped at a checkpoint because its stop file appeared; a resumed run goes on from there."""
