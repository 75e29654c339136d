"""Exceptions shared by the whole toolkit.

Every error a user can cause (bad configuration, bad file, bad option) is a ``CbmError``
subclass whose message names the offending parameter; the ``cbm`` command prints it as one
line and exits with status 2.
"""


class CbmError(Exception):
    """Base class of all user-facing errors."""


class ConfigError(CbmError, ValueError):
    """An impossible or invalid configuration (box size, preset, cell lists, parameters)."""


class ChromosomeError(CbmError, ValueError):
    """A malformed chromosome (wrong length, width or values) or chromosome file."""


class FileFormatError(CbmError, ValueError):
    """A file that is missing, corrupt, foreign or of an unsupported format version."""


class InputError(CbmError, ValueError):
    """Bad run-time input: drives out of range, wrong array shapes."""
