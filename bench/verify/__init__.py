"""Checks of the test suite itself (planted bugs)."""
