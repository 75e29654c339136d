"""A machine design: a configuration with its lane count, validated once.

``Design(config, lanes)`` is what one gateware build is made for, what its timing model
predicts and what every device and host protocol encoder takes: the golden model, the
gateware (``hdl.machine.Machine``), the timing model (``machine.timing.Timing``) and the
host's devices all receive the same value and never re-check it.
"""

from .checks import check_int
from .config import MachineConfig
from .errors import ConfigError

__all__ = ["Design", "default_lanes"]


def default_lanes(config: MachineConfig):
    """The lane count the hardware devices use unless told: 4, 2 or 1, whichever divides X."""
    X = config.size[0]
    return next(L for L in (4, 2, 1) if X % L == 0)


class Design:
    """``config`` swept through ``lanes`` cell-rule lanes (``lanes`` must divide X)."""

    def __init__(self, config, lanes=1):
        if not isinstance(config, MachineConfig):
            raise ConfigError(f"config must be a MachineConfig, not {type(config).__name__}")
        lanes = check_int(lanes, "lanes", lo=1)
        X = config.size[0]
        if X % lanes:
            raise ConfigError(f"lanes ({lanes}) must divide the box's X size ({X})")
        self._config = config
        self._lanes = lanes

    @classmethod
    def of(cls, config, lanes=None):
        """``Design(config, lanes)``, with ``default_lanes(config)`` when ``lanes`` is None."""
        return cls(config, default_lanes(config) if lanes is None else lanes)

    config = property(lambda self: self._config)
    lanes = property(lambda self: self._lanes)

    @property
    def words(self):
        """Memory words: ``W = N / L`` (one word holds ``L`` cells)."""
        return self._config.n_cells // self._lanes

    @property
    def timing(self):
        from .timing import Timing
        return Timing(self)

    def __eq__(self, other):
        return isinstance(other, Design) and self._lanes == other._lanes and self._config == other._config

    def __hash__(self):
        return hash((self._lanes, tuple(self._config.size)))

    def __repr__(self):
        X, Y, Z = self._config.size
        return f"Design({X}x{Y}x{Z}, preset={self._config.preset.name!r}, lanes={self._lanes})"
