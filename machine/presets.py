"""CoDi rule presets: named bundles of the parameters of one rule implementation.

The rule in ``shared/spec/codi-model.md`` has one implementation (``emulator.local_rule`` as
the reference, ``emulator.growth``/``emulator.signaling`` as the fast batched model, and
``hdl.cell`` as gateware); a ``Preset`` holds the numbers and switches that differ between
the paper's ``cho-song`` variant and the CBM's ``codi-1bit``.
"""

from dataclasses import dataclass, replace, asdict

from .checks import check_int, check_probability
from .errors import ConfigError

__all__ = ["Preset", "PRESETS", "EARLIER_SEED_PROBABILITY", "get_preset", "preset_names"]


@dataclass(frozen=True)
class Preset:
    """Parameters of the CoDi rule.

    ``growth_schedule`` lists, for each tick of the growth period, whether axon-growth (A)
    and dendrite-growth (D) signals are emitted on that tick: cho-song emits both every
    tick, codi-1bit has three axon ticks then one dendrite tick.
    """

    name: str
    #: a neuron grows a second (inhibitory) axon toward opp(gate) and fires -1 into it
    dual_axon: bool
    #: codi-1bit: chromosome bits 7..12 give each neuron input direction a sign
    sign_mask: bool
    growth_schedule: tuple = ((True, True),)
    wrap_x: bool = False
    wrap_y: bool = False
    #: neurons may be seeded only where x % sx == y % sy == z % sz == 0
    seed_lattice: tuple = (1, 1, 1)
    #: a neuron fires when acc > threshold
    threshold: int = 2
    #: acc < reset_below resets acc to 0
    reset_below: int = -8
    #: width of the signed saturating accumulator
    acc_bits: int = 5
    #: defaults for random chromosomes (cho-song's seed probability: docs/model.md)
    growth_bit_probability: float = 0.194
    seed_probability: float = 0.2
    excitatory_probability: float = 0.5

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise ConfigError("preset name must be a non-empty string")
        sched = tuple(tuple(bool(v) for v in p) for p in self.growth_schedule)
        if not sched or any(len(p) != 2 for p in sched):
            raise ConfigError("growth_schedule must be a non-empty list of (axon, dendrite) pairs")
        if not any(a for a, _ in sched) or not any(d for _, d in sched):
            raise ConfigError("growth_schedule must have at least one axon tick and one dendrite tick")
        object.__setattr__(self, "growth_schedule", sched)
        lat = tuple(self.seed_lattice)
        if len(lat) != 3 or any(isinstance(v, bool) or not isinstance(v, int) or v < 1 for v in lat):
            raise ConfigError("seed_lattice must be three positive integers")
        object.__setattr__(self, "seed_lattice", lat)
        object.__setattr__(self, "acc_bits", check_int(self.acc_bits, "acc_bits", 3, 8))
        lo, hi = self.acc_min, self.acc_max
        object.__setattr__(self, "threshold", check_int(self.threshold, "threshold", lo, hi - 1))
        if isinstance(self.reset_below, bool) or not isinstance(self.reset_below, int) \
                or not lo <= self.reset_below <= self.threshold:
            raise ConfigError(f"reset_below must be an integer in {lo}..threshold "
                              f"({self.threshold}), not {self.reset_below!r}")
        for pname in ("growth_bit_probability", "seed_probability", "excitatory_probability"):
            object.__setattr__(self, pname, check_probability(getattr(self, pname), pname))

    # derived values -------------------------------------------------------------------
    @property
    def segment_bits(self) -> int:
        """Chromosome segment width: 6 growth bits + NS (+ 6 sign bits)."""
        return 13 if self.sign_mask else 7

    @property
    def growth_period(self) -> int:
        return len(self.growth_schedule)

    @property
    def acc_min(self) -> int:
        return -(1 << (self.acc_bits - 1))

    @property
    def acc_max(self) -> int:
        return (1 << (self.acc_bits - 1)) - 1

    @property
    def wrap(self) -> tuple:
        """Wrap flags for x, y, z (z is always closed)."""
        return (self.wrap_x, self.wrap_y, False)

    def axon_mask(self, gate: int) -> int:
        """Directions (bit mask) of a neuron's axons for a given gate."""
        m = 1 << gate
        if self.dual_axon:
            m |= 1 << (gate ^ 1)
        return m

    def dendrite_mask(self, gate: int) -> int:
        return 0x3F & ~self.axon_mask(gate)

    def replace(self, **changes) -> "Preset":
        """A copy with some parameters changed (validated again)."""
        try:
            return replace(self, **changes)
        except TypeError as e:
            raise ConfigError(f"unknown preset parameter: {e}") from None

    def to_dict(self) -> dict:
        d = asdict(self)
        d["growth_schedule"] = [list(p) for p in self.growth_schedule]
        d["seed_lattice"] = list(self.seed_lattice)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "Preset":
        """Inverse of ``to_dict``; a known name with changed fields is that preset, replaced."""
        if not isinstance(d, dict) or not isinstance(d.get("name"), str):
            raise ConfigError("preset must be a name or a mapping with a 'name'")
        fields = dict(d)
        if "growth_schedule" in fields:
            fields["growth_schedule"] = tuple(tuple(p) for p in fields["growth_schedule"])
        if "seed_lattice" in fields:
            fields["seed_lattice"] = tuple(fields["seed_lattice"])
        base = PRESETS.get(fields["name"])
        if base is not None:
            return base.replace(**fields)
        try:
            return cls(**fields)
        except TypeError as e:
            raise ConfigError(f"invalid preset: {e}") from None


PRESETS = {
    "cho-song": Preset(
        name="cho-song", dual_axon=True, sign_mask=False,
        growth_schedule=((True, True),), wrap_x=False, wrap_y=False,
        seed_lattice=(1, 1, 1), threshold=2, reset_below=-8, acc_bits=5,
        growth_bit_probability=0.194, seed_probability=0.2,
    ),
    "codi-1bit": Preset(
        name="codi-1bit", dual_axon=False, sign_mask=True,
        growth_schedule=((True, False), (True, False), (True, False), (False, True)),
        wrap_x=True, wrap_y=True, seed_lattice=(4, 4, 2), threshold=2, reset_below=-8,
        acc_bits=5, growth_bit_probability=0.194, seed_probability=0.7,
    ),
}


#: a preset's neuron seed probability before docs/results.md measured today's (cho-song: 0.05
#: until 0.2): the workload of the published engine figures and of the fixed-workload speedup
#: of bench/speed/evolve_speed.py, the one the gateware tests were validated on, and what version-1 run
#: folders were run with (they resume with it)
EARLIER_SEED_PROBABILITY = {"cho-song": 0.05}


def preset_names():
    return sorted(PRESETS)


def get_preset(preset) -> Preset:
    """A ``Preset`` from a name, a mapping or a ``Preset``."""
    if isinstance(preset, Preset):
        return preset
    if isinstance(preset, dict):
        return Preset.from_dict(preset)
    if isinstance(preset, str):
        try:
            return PRESETS[preset]
        except KeyError:
            raise ConfigError(
                f"unknown preset {preset!r}; known presets: {', '.join(preset_names())}") from None
    raise ConfigError(f"preset must be a name such as 'cho-song', not {type(preset).__name__}")
