"""Experiment studies: the measurements behind docs/results.md."""
