"""Reading parameter dataclasses back from JSON mappings, with errors that name the field."""

from dataclasses import fields

from emulator.errors import ConfigError

__all__ = ["known_fields"]


def known_fields(cls, d, kind):
    """``d`` checked as keyword arguments of dataclass ``cls`` (``kind`` names it in errors)."""
    if not isinstance(d, dict):
        raise ConfigError(f"{kind} parameters must be a mapping")
    unknown = sorted(set(d) - {f.name for f in fields(cls)})
    if unknown:
        raise ConfigError(f"unknown {kind} parameter {unknown[0]!r}")
    return dict(d)
