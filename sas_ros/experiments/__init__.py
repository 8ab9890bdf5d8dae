"""Experiment grid of the Subwords-as-Skills reproduction: definition, runner, report (ROS-free)."""
