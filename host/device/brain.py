"""A brain paged through the gateware: one machine per configuration, every module in turn.

The CBM's way of running more modules than the hardware holds (``shared/spec/brain.md``):
the modules of one configuration share one machine (a device of one module, opened for
that configuration's ``Design``), and every brain step pages each module through it with
the host protocol: LOAD_GENOTYPE of its chromosome where signaling reads it (codi-1bit's
sign masks) and the machine holds another module's, WRITE_PHENOTYPE of its saved state
(type, gate, acc, sig), SIGNAL with its drives, READ_OUTPUTS, and READ_PHENOTYPE to save
the state again.  Each module is grown once on its machine (LOAD_GENOTYPE, GROW,
READ_PHENOTYPE), so the grown phenotype is the device's own.  The drives follow
``machine.brain``'s semantics (the previous brain step's channel values), so outputs,
channels and states are ``emulator.brain``'s bit for bit (tested on Verilator and the
Amaranth simulator).  The same API as ``emulator.brain`` (``BrainState``, ``run_brain``),
with the device to page through.

``machine_cycles`` is the timing model's count of the cycles a machine spends on one brain
step (``docs/brain.md``, "Paged mode"); the device checks every command's count as it runs
and the tests check the whole against the machines' STATUS cycle counters.
"""

import numpy as np

from machine.brain import Brain, BrainTrace, DriveMode, config_groups
from machine.errors import ConfigError
from machine.phenotype import Phenotype
from machine.results import GrowthResult

from .registry import open_device
from .spec import DeviceKind, DeviceSpec

__all__ = ["BrainState", "run_brain", "machine_cycles", "growth_cycles", "command_period",
           "pages_genotype"]


def command_period(timing, name, **kw):
    """Cycles a command holds the machine, the host streaming at full rate: its timing-model
    count (command word accepted to ``done``) and the cycle its acknowledge is taken in (the
    next command word is accepted in the cycle after)."""
    return timing.command(name, **kw) + 1


def pages_genotype(config, n_modules):
    """Whether a machine shared by ``n_modules`` modules of ``config`` reloads each one's
    chromosome before its burst: only where signaling reads the genotype memory (the sign
    masks, ``preset.sign_mask``) and another module's chromosome may be loaded."""
    return bool(config.preset.sign_mask) and n_modules > 1


def machine_cycles(design, n_modules, steps):
    """Cycles one machine of ``design`` spends on one brain step of ``steps`` signaling
    steps paging ``n_modules`` modules: per module WRITE_PHENOTYPE, SIGNAL, READ_OUTPUTS,
    READ_PHENOTYPE (and LOAD_GENOTYPE where ``pages_genotype``), each ``command_period``::

        n * (2N + n_in + C + 12 + K * P)  [+ n * (N + 2) with LOAD_GENOTYPE]

    (``N`` cells, ``n_in`` input cells, ``C`` channels, ``K`` steps, ``P`` the pass period)."""
    t = design.timing
    per = (command_period(t, "write_phenotype") + command_period(t, "signal", steps=steps)
           + command_period(t, "read_outputs") + command_period(t, "read_phenotype"))
    if pages_genotype(design.config, n_modules):
        per += command_period(t, "load_genotype")
    return n_modules * per


def growth_cycles(design, ticks):
    """Cycles one module's growth takes on its machine: LOAD_GENOTYPE, GROW of ``ticks``
    ticks, READ_PHENOTYPE."""
    t = design.timing
    return (command_period(t, "load_genotype") + command_period(t, "grow", ticks=int(ticks))
            + command_period(t, "read_phenotype"))


def _specs(spec, n):
    """One device spec per machine: a serial device names one port (board) per
    configuration, in the order of each configuration's first module."""
    if spec.kind is not DeviceKind.SERIAL or not spec.ports:
        return [spec] * n
    if len(spec.ports) != n:
        raise ConfigError(f"--device {spec.name}: the brain pages through one board per "
                          f"configuration, {n} here, so name {n} port{'s' if n != 1 else ''}, "
                          f"not {len(spec.ports)}")
    return [DeviceSpec(spec.kind, spec.lanes, (p,), spec.baud) for p in spec.ports]


class _Machine:
    """One configuration's machine and the modules paged through it."""

    def __init__(self, device, members, steps):
        self.device = device
        self.members = list(members)
        self.genotype = pages_genotype(device.config, len(self.members))
        self.cycles = machine_cycles(device.design, len(self.members), steps)
        self.loaded = None                    # whose chromosome the genotype memory holds
        self.growth_cycles = 0                # its modules' growth (``growth_cycles``)


class BrainState:
    """A brain's modules, grown on the device ``device`` (a ``DeviceSpec`` or its text;
    ``lanes`` as ``--lanes``), their saved states and every channel's value of the last
    brain step.  Holds one open device per configuration: ``close()`` it (or use ``with``).

    ``growth``: each module's ``GrowthResult`` as its machine grew it; ``cycles``: the
    timing model's machine cycles per brain step, each machine's (``machine_cycles``);
    ``cycles_per_step``: their sum (the machines one after another, as one host runs them);
    ``growth_cycles``: the growth's, once.
    """

    def __init__(self, brain: Brain, device="verilator", lanes=None, **options):
        self.brain = brain
        spec = DeviceSpec.parse(device, lanes)
        self.spec = spec
        groups = config_groups(brain)
        self.machines = []
        self.growth = [None] * len(brain.modules)
        self._words = [None] * len(brain.modules)
        try:
            for s, (config, members) in zip(_specs(spec, len(groups)), groups):
                design = s.design(config)
                self.machines.append(_Machine(open_device(s, design, 1, **options), members,
                                              brain.steps))
            for mac in self.machines:
                for m in mac.members:
                    self._grow(mac, m)
        except BaseException:
            self.close()
            raise
        self._machine_of = {m: mac for mac in self.machines for m in mac.members}
        #: per module: the connections into it, and its external inputs' (input, cell)
        self._feeds = [[c for c in brain.connections if c.target == m] for m in range(len(brain.modules))]
        self._sensors = [[(k, i) for k, inp in enumerate(brain.inputs) for t, i in inp.targets if t == m]
                         for m in range(len(brain.modules))]
        self.values = np.zeros(brain.n_channels_total, np.int64)
        self.brain_steps = 0

    def _grow(self, mac, m):
        """Grow module ``m`` on its machine; its grown state is what the machine reads back."""
        dev, mod = mac.device, self.brain.modules[m]
        dev.load_genotype(mod.segments[None])
        mac.loaded = m
        ticks, stable = dev.grow()
        words = dev.read_phenotype()
        self._words[m] = words[0].copy()
        self.growth[m] = GrowthResult(Phenotype.from_words(words, mod.config.preset.acc_bits),
                                      ticks, stable)
        mac.growth_cycles += growth_cycles(dev.design, ticks[0])

    @property
    def growth_cycles(self):
        """The timing model's cycles of growing every module, on all machines."""
        return sum(mac.growth_cycles for mac in self.machines)

    @property
    def cycles(self):
        return tuple(mac.cycles for mac in self.machines)

    @property
    def cycles_per_step(self):
        return sum(self.cycles)

    def _drives(self, m, source, external):
        """Module ``m``'s drives: its connections' from the channel values ``source`` (the
        previous brain step's), its external inputs' from ``external``; 0 elsewhere."""
        brain = self.brain
        d = np.zeros(brain.modules[m].config.n_inputs, np.int64)
        for c in self._feeds[m]:
            v = int(source[brain.channel_offsets[c.source] + c.channel])
            if c.mode is DriveMode.SPIKE:
                d[c.input] = c.level if v > 0 else 0
            else:
                d[c.input] = min(max(v, 0), brain.modules[m].config.drive_max)
        for k, i in self._sensors[m]:
            d[i] = external[k]
        return d

    def step(self, external):
        """One brain step (see ``emulator.brain.BrainState.step``): every module paged
        through its machine; every channel's value, flat in module order."""
        brain = self.brain
        source = self.values
        new = np.zeros_like(source)
        for m, mod in enumerate(brain.modules):
            mac = self._machine_of[m]
            dev = mac.device
            if mac.genotype and mac.loaded != m:
                dev.load_genotype(mod.segments[None])
                mac.loaded = m
            dev.write_phenotype(self._words[m][None])
            dev.signal(self._drives(m, source, external)[None], brain.steps)
            o = brain.channel_offsets[m]
            new[o:o + mod.config.n_channels] = dev.read_outputs()[0]
            self._words[m] = dev.read_phenotype()[0].copy()
        self.values = new
        self.brain_steps += 1
        return new.copy()

    def phenotypes(self):
        """Every module's current state (as saved from its machine), one ``Phenotype`` each."""
        return [Phenotype.from_words(w[None], m.config.preset.acc_bits)
                for w, m in zip(self._words, self.brain.modules)]

    def counters(self):
        """Each machine's cycle counter (STATUS: the cycle the STATUS word was accepted)."""
        return [int(mac.device.status().cycles[0]) for mac in self.machines]

    def close(self):
        """Close every machine's device (the cycle counts stay readable)."""
        for mac in self.machines:
            mac.device.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def run_brain(brain: Brain, inputs=None, n_steps=1, channels=False, progress=None, state=None,
              device="verilator", lanes=None):
    """Run ``n_steps`` brain steps paged through ``device`` (see ``emulator.brain.run_brain``);
    a ``BrainTrace``.  A ``state`` given is continued and left open; one made here is closed."""
    ext = brain.check_inputs(inputs, n_steps)
    own = state is None
    state = BrainState(brain, device, lanes) if own else state
    try:
        flat = np.zeros((ext.shape[0], brain.n_channels_total), np.int64)
        for t in range(ext.shape[0]):
            flat[t] = state.step(ext[t])
            if progress is not None:
                progress(t + 1)
    finally:
        if own:
            state.close()
    return BrainTrace.of(brain, flat, channels)
