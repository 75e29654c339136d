"""A machine design: a configuration, its lane count and its pipeline depth, validated once.

``Design(config, lanes)`` is what one gateware build is made for, what its timing model
predicts and what every device and host protocol encoder takes: the golden model, the
gateware (``hdl.machine.Machine``), the timing model (``design.timing``, built once with the
design) and the host's devices all receive the same value; it is validated here, where it
is made, and is a value from then on (immutable, comparable, hashable).

The pipeline depth is part of the design: ``read_stages`` register stages from a memory
read address to the window's input (the memories' read data and one output register after
them, a block RAM's output register) and ``rule_stages`` pipeline register ranks inside the
cell rule (``hdl.cell.Cell(stages=...)``; the first holds what the neighbours send).  The
gateware builds its pipeline from these two numbers and the timing model counts them, so a
design with another depth is another machine with other cycle counts.
"""

from .checks import check_int
from .config import MachineConfig
from .errors import ConfigError
from .timing import Timing

__all__ = ["Design", "default_lanes", "READ_STAGES", "RULE_STAGES", "MAX_READ_STAGES",
           "MAX_RULE_STAGES"]

#: the default pipeline: two read stages, two ranks in the cell rule
READ_STAGES = 2
RULE_STAGES = 2
#: the depths the gateware can build (``hdl.cell.CUTS`` has a cut set for 0..3 ranks)
MAX_READ_STAGES = 4
MAX_RULE_STAGES = 3


def default_lanes(config: MachineConfig):
    """The lane count the hardware devices use unless told: 4, 2 or 1, whichever divides X."""
    X = config.size[0]
    return next(L for L in (4, 2, 1) if X % L == 0)


class Design:
    """``config`` swept through ``lanes`` cell-rule lanes (``lanes`` must divide X), with
    ``read_stages`` and ``rule_stages`` pipeline registers (the defaults: the shipped
    machine)."""

    def __init__(self, config, lanes=1, *, read_stages=READ_STAGES, rule_stages=RULE_STAGES):
        if not isinstance(config, MachineConfig):
            raise ConfigError(f"config must be a MachineConfig, not {type(config).__name__}")
        lanes = check_int(lanes, "lanes", lo=1)
        X = config.size[0]
        if X % lanes:
            raise ConfigError(f"lanes ({lanes}) must divide the box's X size ({X})")
        self._config = config
        self._lanes = lanes
        self._read_stages = check_int(read_stages, "read_stages", 1, MAX_READ_STAGES)
        self._rule_stages = check_int(rule_stages, "rule_stages", 0, MAX_RULE_STAGES)
        self._timing = Timing(self)

    @classmethod
    def of(cls, config, lanes=None, **stages):
        """``Design(config, lanes)``, with ``default_lanes(config)`` when ``lanes`` is None."""
        return cls(config, default_lanes(config) if lanes is None else lanes, **stages)

    config = property(lambda self: self._config)
    lanes = property(lambda self: self._lanes)
    read_stages = property(lambda self: self._read_stages)
    rule_stages = property(lambda self: self._rule_stages)
    #: the timing model of this design (``machine.timing.Timing``), built once
    timing = property(lambda self: self._timing)

    @property
    def pipeline_stages(self):
        """A pass's register stages besides the ``W`` reads and the window delay ``R``: the
        read stages, the window input (fetch), the rule's stages and the write-back."""
        return self._read_stages + 1 + self._rule_stages + 1

    @property
    def words(self):
        """Memory words: ``W = N / L`` (one word holds ``L`` cells)."""
        return self._config.n_cells // self._lanes

    def describe(self, modules=1):
        """The design in words: "8x8x8 cho-song with 4 lanes" (``modules`` of them)."""
        X, Y, Z = self._config.size
        L = self._lanes
        what = f"{X}x{Y}x{Z} {self._config.preset.name} with {L} lane{'s' if L != 1 else ''}"
        return what if modules == 1 else f"{modules} modules of {what}"

    def _key(self):
        return (self._lanes, self._read_stages, self._rule_stages)

    def __eq__(self, other):
        return isinstance(other, Design) and self._key() == other._key() \
            and self._config == other._config

    def __hash__(self):
        return hash((self._key(), tuple(self._config.size)))

    def __repr__(self):
        X, Y, Z = self._config.size
        stages = "" if (self._read_stages, self._rule_stages) == (READ_STAGES, RULE_STAGES) \
            else f", read_stages={self._read_stages}, rule_stages={self._rule_stages}"
        return (f"Design({X}x{Y}x{Z}, preset={self._config.preset.name!r}, "
                f"lanes={self._lanes}{stages})")
