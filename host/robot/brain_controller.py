"""The robot driven by a whole brain: one module evolved in place, the rest fixed.

How the Khepera meets a ``cbm-brain`` (docs/brain.md, "Evolution in place"):

- **Inputs.**  The controller interface (``interface.py``) drives, per used sensor, three
  nested squares of one side face: square 0 (the smallest) always, square 1 when the
  scaled sensor value is at least ``thresholds[0]``, square 2 when it is above
  ``thresholds[1]``.  A brain meets the robot through external inputs named after these
  regions, ``<face>_<square>`` (``west_0`` .. ``east_2`` for the default faces): each one's
  drive in a brain step is the interface's ``drive`` when its square is driven, else 0,
  into whatever input cells the brain wires it to.  The brain must have every one of them
  and no other external input.
- **Outputs.**  The external outputs ``left`` and ``right`` are the motor channels: the sign
  of each one's value in a brain step gives ``+motor_speed``, 0 or ``-motor_speed``, as a
  module's channel sum does today.  Other external outputs are allowed (probes) and unused.
- **A sample is one brain step** (``brain.steps`` signaling steps), so the interface's
  ``burst_steps`` is the brain's ``steps``.

The motors are the current brain step's values, and a module fed only by external inputs
gets this sample's sensors in this brain step, so a one-module brain whose module has the
interface's configuration, wired square by square (``interface_brain``), gives each robot
exactly the drives, bursts and motor commands of the plain ``cbm evolve``.  ``BrainSite`` is the brain and the evolved module's name, validated once
against the interface; ``BrainBackend`` is the robot loop's back end that grows and runs B
such brains, one per robot, on the compiled engine (modules of one configuration batched:
B robots x M modules).
"""

from dataclasses import dataclass

import numpy as np

import engine
from machine import validate_segments
from machine.brain import (Brain, BrainModule, DriveMode, ExternalInput, ExternalOutput,
                           config_groups)
from machine.brain_state import brain_digest
from machine.errors import ConfigError
from machine.phenotype import NEURON, Phenotype
from .interface import BrainInterface, InterfaceParams

__all__ = ["MOTOR_OUTPUTS", "robot_inputs", "interface_brain", "BrainSite", "BrainBackend",
           "BrainModules"]

#: the brain's external outputs that drive the wheels
MOTOR_OUTPUTS = ("left", "right")


def robot_inputs(params: InterfaceParams):
    """``[(name, sensor position, square)]``: the external inputs the robot feeds, in the
    interface's sensor order, squares from the smallest."""
    return [(f"{face}_{r}", k, r) for k, face in enumerate(params.faces) for r in range(3)]


def interface_brain(params: InterfaceParams, segments, name="m"):
    """The one-module brain of today's controller: module ``name`` with the interface's
    configuration and the chromosome ``segments``, each robot input wired to the cells of its
    square that no smaller square holds, ``left`` and ``right`` its channels."""
    iface = BrainInterface(params)
    cfg = iface.config
    inputs = []
    for n, k, r in robot_inputs(params):
        cells = [j for j in range(cfg.n_inputs)
                 if iface.input_sensor[j] == k and iface.input_ring[j] == r]
        inputs.append(ExternalInput(n, tuple((0, j) for j in cells)))
    outputs = [ExternalOutput(n, 0, cfg.channel_names.index(n)) for n in MOTOR_OUTPUTS]
    return Brain([BrainModule(name, cfg, np.asarray(segments))], (), inputs, outputs,
                 steps=params.burst_steps)


#: the option (or, for one that is not an option, the parameter) of each interface field a
#: brain run takes from its module (``BrainSite.interface_fields``)
_FIELD_OPTION = {"size": "--size", "preset": "--preset", "neuron_activity": "--neuron-activity",
                 "max_growth_ticks": "max_growth_ticks", "burst_steps": "--burst-steps"}


def _shown(name, v):
    if name == "size":
        return "x".join(map(str, v))
    return v.value if hasattr(v, "value") else v


@dataclass(frozen=True, eq=False)
class BrainSite:
    """A brain and the name of its module evolved in place (the ``brain`` field of an
    evolution configuration).  ``check(params)`` is the one validation against the robot's
    interface; the JSON form holds the module's name, the brain with every chromosome
    inline and the brain's digest (``machine.brain_state.brain_digest``)."""

    brain: Brain
    module: str

    def __post_init__(self):
        if not isinstance(self.brain, Brain):
            raise ConfigError("brain must be a Brain")
        if self.module not in self.brain.module_names:
            raise ConfigError(f"--module {self.module}: the brain has no such module (its modules: "
                              f"{', '.join(self.brain.module_names)})")

    @property
    def index(self):
        return self.brain.module_names.index(self.module)

    @property
    def config(self):
        """The evolved module's configuration: the GA's chromosomes are its box and preset."""
        return self.brain.modules[self.index].config

    @property
    def digest(self):
        return brain_digest(self.brain)

    def interface_fields(self):
        """``{InterfaceParams field: value}`` a brain run takes from the evolved module: its
        size, preset, neuron_activity and max_growth_ticks, and the brain's steps as
        ``burst_steps`` (a robot sample is one brain step)."""
        cfg = self.config
        return {"size": tuple(cfg.size), "preset": cfg.preset.name,
                "neuron_activity": cfg.neuron_activity, "max_growth_ticks": cfg.max_growth_ticks,
                "burst_steps": self.brain.steps}

    def check(self, params: InterfaceParams):
        """Refuse (one ``ConfigError`` line) a brain the robot cannot drive through
        ``params``: an interface that disagrees with the module (``interface_fields``), a
        robot input missing or an external input the robot does not feed, a motor output
        missing, an input whose modules take less than the interface's drive."""
        b = self.brain
        for name, want in self.interface_fields().items():
            have = getattr(params, name)
            if have != want:
                raise ConfigError(
                    f"module {self.module} has {name} {_shown(name, want)}, the evolution "
                    f"{_shown(name, have)}: leave {_FIELD_OPTION[name]} out (a brain run takes it "
                    f"from the module)" if name != "burst_steps" else
                    f"the brain runs {want} signaling steps a brain step, not --burst-steps "
                    f"{have}: a robot sample is one brain step; leave --burst-steps out")
        wanted = [n for n, _, _ in robot_inputs(params)]
        missing = [n for n in wanted if n not in b.input_names]
        if missing:
            raise ConfigError(f"the brain lacks the robot's external input {missing[0]!r} (the "
                              f"robot feeds {', '.join(wanted)})")
        extra = [n for n in b.input_names if n not in wanted]
        if extra:
            raise ConfigError(f"the brain's external input {extra[0]!r} is not one the robot "
                              f"feeds ({', '.join(wanted)})")
        for n in MOTOR_OUTPUTS:
            if n not in b.output_names:
                raise ConfigError(f"the brain lacks the external output {n!r} (the robot's motors "
                                  f"are the outputs {' and '.join(MOTOR_OUTPUTS)})")
        for k, inp in enumerate(b.inputs):
            if b.input_drive_max(k) < params.drive:
                raise ConfigError(f"external input {inp.name!r} feeds a module whose drive_max is "
                                  f"{b.input_drive_max(k)}, below the interface's drive {params.drive}")

    def to_dict(self):
        return {"module": self.module, "digest": self.digest, "brain": self.brain.to_dict(inline=True)}

    @classmethod
    def from_dict(cls, d, source="brain"):
        """The site from its JSON form; the brain is validated again and its digest must be
        the recorded one (a record edited by hand is refused)."""
        if not isinstance(d, dict) or set(d) != {"module", "digest", "brain"}:
            raise ConfigError(f"{source} must hold exactly module, digest and brain")
        if not isinstance(d["module"], str):
            raise ConfigError(f"{source}: module must be a name")
        site = cls(Brain.from_dict(d["brain"], source=source), d["module"])
        if site.digest != d["digest"]:
            raise ConfigError(f"{source}: the brain's digest is not the recorded one (edited?)")
        return site

    def __eq__(self, other):
        return isinstance(other, BrainSite) and (self.module, self.brain) == (other.module, other.brain)

    __hash__ = None


class BrainBackend:
    """The robot loop's back end (``episode.evaluate``'s ``backend``) for a brain: ``grow``
    makes one brain per chromosome, the chromosome in the evolved module, the other modules
    as the brain file has them; the compiled engine runs them."""

    def __init__(self, site: BrainSite, params: InterfaceParams):
        site.check(params)
        self.site, self.params = site, params
        iface = BrainInterface(params)
        # each robot input's drive is that of any input cell of the interface in its sensor's
        # square (all of them get the same): here the first such cell
        rep = {}
        for j, (k, r) in enumerate(zip(iface.input_sensor.tolist(), iface.input_ring.tolist())):
            rep.setdefault((k, r), j)
        by_name = {n: rep[(k, r)] for n, k, r in robot_inputs(params)}
        self.input_cells = np.array([by_name[n] for n in site.brain.input_names], np.int64)
        self._fixed = {}

    def fixed_growth(self, m):
        """Fixed module ``m``'s growth (once per back end)."""
        if m not in self._fixed:
            mod = self.site.brain.modules[m]
            self._fixed[m] = engine.grow(mod.config, mod.segments[None])
        return self._fixed[m]

    def grow(self, config, segments):
        """B brains for the ``(B, N)`` chromosomes ``segments`` (``config``, the interface's,
        only names the box and preset, which ``check`` found equal to the module's)."""
        segments = validate_segments(segments, self.site.config, batched=True)
        return BrainModules.grow(self, segments)


class _Group:
    """The modules of one configuration in all B brains: one ``engine.SignalState`` of
    ``members x B`` rows (member-major), and where their drives come from."""

    def __init__(self, brain, config, members, B, growth, segments):
        self.config, self.members, self.B = config, list(members), B
        ph = Phenotype.concat([growth[m] for m in members])
        self.state = engine.SignalState(config, ph, np.concatenate([segments[m] for m in members]))
        blk = {m: i for i, m in enumerate(members)}
        conns = [c for c in brain.connections if c.target in blk]
        self.c_blk = np.array([blk[c.target] for c in conns], np.int64)
        self.c_inp = np.array([c.input for c in conns], np.int64)
        self.c_src = np.array([brain.channel_offsets[c.source] + c.channel for c in conns], np.int64)
        self.c_spike = np.array([c.mode is DriveMode.SPIKE for c in conns], bool)[:, None]
        self.c_level = np.array([c.level for c in conns], np.int64)[:, None]
        ext = [(k, blk[m], i) for k, inp in enumerate(brain.inputs) for m, i in inp.targets if m in blk]
        self.e_idx, self.e_blk, self.e_inp = (np.array([e[j] for e in ext], np.int64) for j in range(3))
        C = config.n_channels
        self.out_idx = np.array([[brain.channel_offsets[m] + k for k in range(C)] for m in members],
                                np.int64).reshape(-1)

    def burst(self, values, external, steps):
        """The members' channel values ``(B, members x C)`` (in ``out_idx`` order) of one
        brain step, from the previous values ``(B, total)`` and the external drives
        ``(B, n_inputs)``."""
        M, B, C = len(self.members), self.B, self.config.n_channels
        d = np.zeros((M, B, self.config.n_inputs), np.int16)
        if self.c_blk.size:
            v = values[:, self.c_src].T                                     # (n_conn, B)
            d[self.c_blk, :, self.c_inp] = np.where(self.c_spike, np.where(v > 0, self.c_level, 0),
                                                    np.clip(v, 0, self.config.drive_max))
        if self.e_blk.size:
            d[self.e_blk, :, self.e_inp] = external[:, self.e_idx].T
        out = self.state.burst(d.reshape(M * B, -1), steps)                 # (M*B, C)
        return out.reshape(M, B, C).transpose(1, 0, 2).reshape(B, M * C)

    def select(self, idx):
        new = object.__new__(_Group)
        new.__dict__.update(self.__dict__)
        M, B = len(self.members), self.B
        new.B = idx.size
        new.state = self.state.select((np.arange(M)[:, None] * B + idx[None, :]).reshape(-1))
        return new


class BrainModules:
    """B brains on the engine, one per robot, as the robot loop sees its modules:
    ``ticks``, ``stable``, ``neurons`` and ``phenotype`` are the evolved module's;
    ``burst(drives, steps)`` is one brain step of every brain, driven by the interface's
    per-cell drives, giving the ``(B, 2)`` values of the outputs ``left`` and ``right``."""

    @classmethod
    def grow(cls, backend, segments):
        site = backend.site
        brain, e, B = site.brain, site.index, segments.shape[0]
        res = engine.grow(site.config, segments)
        growth, segs = {}, {}
        for m, mod in enumerate(brain.modules):
            if m == e:
                growth[m], segs[m] = res.phenotype, segments
            else:
                growth[m] = backend.fixed_growth(m).phenotype.select(np.zeros(B, np.int64))
                segs[m] = np.repeat(mod.segments[None], B, axis=0)
        self = object.__new__(cls)
        self.steps = brain.steps
        self.ticks, self.stable = np.asarray(res.ticks).copy(), np.asarray(res.stable).copy()
        self.phenotype = res.phenotype
        self.neurons = (res.phenotype.type == NEURON).sum(axis=1)
        self.groups = [_Group(brain, cfg, members, B, growth, segs)
                       for cfg, members in config_groups(brain)]
        self.values = np.zeros((B, brain.n_channels_total), np.int64)
        outs = dict(zip(brain.output_names, brain.output_channels))
        self.motor_idx = np.array([outs[n] for n in MOTOR_OUTPUTS], np.int64)
        self.input_cells = backend.input_cells
        return self

    @property
    def n_modules(self):
        return self.values.shape[0]

    def burst(self, drives, steps):
        """One brain step (``steps`` is the interface's ``burst_steps``, the brain's steps)."""
        ext = np.asarray(drives)[:, self.input_cells]
        new = np.zeros_like(self.values)
        for g in self.groups:
            new[:, g.out_idx] = g.burst(self.values, ext, steps)
        self.values = new
        return new[:, self.motor_idx].copy()

    def select(self, keep):
        idx = np.arange(self.n_modules)[keep]
        new = object.__new__(BrainModules)
        new.__dict__.update(self.__dict__)
        new.groups = [g.select(idx) for g in self.groups]
        new.values = self.values[idx].copy()
        new.ticks, new.stable, new.neurons = self.ticks[idx], self.stable[idx], self.neurons[idx]
        new.phenotype = self.phenotype.select(idx)
        return new
