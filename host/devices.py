"""CoDi back ends the host can run the robot loop on, by name.

Every back end offers ``grow(config, segments)`` returning modules with ``ticks``,
``stable``, ``burst(drives, steps)`` and ``select(keep)`` (see ``host.episode``), and must
give exactly the emulator's results.
"""

from emulator.errors import ConfigError
from .episode import EmulatorBackend

__all__ = ["DEVICES", "get_backend"]

#: name -> (module, class) of each back end, imported on first use
DEVICES = {
    "emulator": ("host.episode", "EmulatorBackend"),
}


def get_backend(name="emulator", **options):
    """The back end called ``name``; unknown names are refused with the list of known ones."""
    if name not in DEVICES:
        raise ConfigError(f"unknown device {name!r}; devices: {', '.join(DEVICES)}")
    if name == "emulator":
        return EmulatorBackend()
    import importlib
    modname, cls = DEVICES[name]
    return getattr(importlib.import_module(modname), cls)(**options)
