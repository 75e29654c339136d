"""Parameter checks shared by every layer: integers, numbers and dataclass mappings.

Each check raises the caller's error class (``ConfigError`` by default) with a message that
names the parameter, and returns the value normalised (a plain ``int`` or ``float``), so a
fact is validated once where it enters and passed on as a value.
"""

import math
from dataclasses import fields

import numpy as np

from .errors import ConfigError

__all__ = ["check_int", "check_number", "check_finite", "check_positive", "check_probability",
           "check_choice", "known_fields"]


def check_int(value, name, lo=None, hi=None, error=ConfigError):
    """``value`` as an ``int`` if it is an integer (not a bool) in ``lo..hi`` (bounds optional).

    Messages: "NAME must be an integer in LO..HI", "a positive integer" (``lo=1``), "a
    non-negative integer" (``lo=0``), "an integer of at least LO", each followed by the value.
    """
    ok = not isinstance(value, bool) and isinstance(value, (int, np.integer)) \
        and (lo is None or value >= lo) and (hi is None or value <= hi)
    if not ok:
        if lo is not None and hi is not None:
            want = f"an integer in {lo}..{hi}"
        elif lo == 1:
            want = "a positive integer"
        elif lo == 0:
            want = "a non-negative integer"
        elif lo is not None:
            want = f"an integer of at least {lo}"
        elif hi is not None:
            want = f"an integer of at most {hi}"
        else:
            want = "an integer"
        raise error(f"{name} must be {want}, not {value!r}")
    return int(value)


def check_number(value, name, lo, hi, error=ConfigError):
    """``value`` as a ``float`` if it is a finite real number (not a bool) in ``lo..hi``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not math.isfinite(value) or not lo <= value <= hi:
        raise error(f"{name} must be a number in {lo:g}..{hi:g}, not {value!r}")
    return float(value)


def _real(value):
    return not isinstance(value, bool) and isinstance(value, (int, float, np.integer, np.floating)) \
        and math.isfinite(value)


def check_finite(value, name, error=ConfigError):
    """``value`` as a ``float`` if it is a finite real number (not a bool)."""
    if not _real(value):
        raise error(f"{name} must be a finite number, not {value!r}")
    return float(value)


def check_positive(value, name, unit=None, error=ConfigError, shown=None):
    """``value`` as a ``float`` if it is a finite real number above 0 (not a bool).

    Message: "NAME must be a positive number[ of UNIT], not VALUE" (``shown``: the value as
    the user gave it, a command-line text say).
    """
    if not _real(value) or not value > 0:
        raise error(f"{name} must be a positive number{' of ' + unit if unit else ''}, "
                    f"not {value if shown is None else shown!r}")
    return float(value)


def check_probability(value, name, error=ConfigError):
    """``value`` as a ``float`` if it is a real number (not a bool) in [0, 1].

    Message: "NAME must be a probability in [0, 1], not VALUE".
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not 0 <= value <= 1:
        raise error(f"{name} must be a probability in [0, 1], not {value!r}")
    return float(value)


def check_choice(value, choices, name, error=ConfigError):
    """The member of the ``enum.StrEnum`` ``choices`` that ``value`` is or names.

    Message: "NAME must be one of A, B, not VALUE".
    """
    try:
        return choices(value)
    except ValueError:
        raise error(f"{name} must be one of {', '.join(c.value for c in choices)}, "
                    f"not {value!r}") from None


def known_fields(cls, d, kind):
    """``d`` checked as keyword arguments of dataclass ``cls`` (``kind`` names it in errors)."""
    if not isinstance(d, dict):
        raise ConfigError(f"{kind} parameters must be a mapping")
    unknown = sorted(set(d) - {f.name for f in fields(cls)})
    if unknown:
        raise ConfigError(f"unknown {kind} parameter {unknown[0]!r}")
    return dict(d)
