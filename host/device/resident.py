"""A brain resident on one chip: its connection table on a resident module array.

A brain whose modules all share one configuration fits a resident module array of that
configuration's ``Design`` (``hdl.modules.ModuleArray(design, K, resident=True)``), one
module per machine.  Each module is grown on its machine (MODULE k, LOAD_GENOTYPE, GROW,
READ_PHENOTYPE), the connection table is loaded once (BRAIN_TABLE: ``brain_table``), and
BRAIN_RUN runs any number of brain steps on the chip: the host streams the external drives
and gets every channel's value per brain step back, with no round trip per step
(``docs/brain.md``, "Resident mode").  Every command's cycles are checked against the
timing model.  The same API as ``emulator.brain`` (``BrainState``, ``run_brain``) on the
devices ``sim`` (the Amaranth simulation), ``verilator`` and ``serial:PORT`` (a board built
by ``cbm build --resident --modules K``, or the Verilated serial top: the array's size is
the board's, and every brain command is timed through BRAIN_STATUS, so the timing model is
checked whatever the line's speed); a brain of several configurations, or of more modules
than the array, is refused in one line (the paged mode, ``host.device.brain``, runs those).
"""

import numpy as np

from machine.brain import Brain, BrainTrace, DriveMode, config_groups
from machine.errors import ConfigError
from machine.phenotype import Phenotype
from machine.protocol import MAX_STEPS, Feed, brain_entry, check_resident
from machine.results import GrowthResult

from .base import DeviceError
from .protocol import Protocol
from .spec import DeviceKind, DeviceSpec

__all__ = ["BrainState", "run_brain", "brain_table", "resident_config", "open_chip", "Chip",
           "DEVICES", "RUN_CHUNK", "run_cycles", "line_run_steps"]

#: the devices a resident brain runs on
DEVICES = (DeviceKind.SIM, DeviceKind.VERILATOR, DeviceKind.SERIAL)
#: brain steps per BRAIN_RUN (the progress shown between them; the values carry over)
RUN_CHUNK = 256


def line_run_steps(frame_words, values, external):
    """The most brain steps one BRAIN_RUN may take over a serial link of ``frame_words``-word
    frames (``machine.serial_format``), ``values`` channel values and ``external`` drives a
    brain step; None for any number.  The link forwards a command frame's words without
    reading the line, so it takes no RACK meanwhile, and it holds the machine's responses
    once a full response frame waits for its RACK: every drive word of a run must be taken
    before more than one frame of values is out, ``frame_words // values + 1`` steps (with
    no external inputs the run's one word is taken at once: any number)."""
    return None if external == 0 else frame_words // values + 1


def resident_config(brain: Brain, modules=None):
    """The one configuration of a brain that can be resident on an array of ``modules``
    modules (default: the brain's own count); ``ConfigError`` in one line otherwise."""
    groups = config_groups(brain)
    if len(groups) != 1:
        raise ConfigError(f"resident mode needs every module of one configuration; this brain "
                          f"has {len(groups)} (the paged mode runs it)")
    K = len(brain.modules) if modules is None else modules
    if K < len(brain.modules):
        raise ConfigError(f"resident mode needs a module a machine; the brain has "
                          f"{len(brain.modules)} modules, the array {K} (the paged mode runs it)")
    if brain.steps > MAX_STEPS:
        raise ConfigError(f"resident mode runs at most {MAX_STEPS} signaling steps a brain step, "
                          f"not {brain.steps}")
    config = groups[0][0]
    check_resident(config, K)
    return config


def brain_table(brain: Brain, modules=None):
    """The BRAIN_TABLE entries of ``brain`` on an array of ``modules`` modules: one word per
    input cell of every module (module ``k``'s input ``i`` at ``k * n_in + i``; the modules
    beyond the brain's fed by nothing)."""
    config = resident_config(brain, modules)
    K = len(brain.modules) if modules is None else modules
    n_in, C = config.n_inputs, config.n_channels
    table = [brain_entry(Feed.NONE)] * (K * n_in)
    for c in brain.connections:
        src = c.source * C + c.channel
        table[c.target * n_in + c.input] = (brain_entry(Feed.SPIKE, src, c.level)
                                            if c.mode is DriveMode.SPIKE else
                                            brain_entry(Feed.CLAMP, src))
    for x, inp in enumerate(brain.inputs):
        for m, i in inp.targets:
            table[m * n_in + i] = brain_entry(Feed.EXTERNAL, x)
    return table


class Chip:
    """A resident module array reached through a transport (``transact(request) ->
    (packet, accepted, done)``): ``run(request, cycles)`` decodes the answer and checks the
    command took the timing model's ``cycles`` (a count, or a function of the result; None
    for MODULE, which the array answers itself without ``done``)."""

    def __init__(self, transport, design, modules, name):
        self.transport, self.design, self.modules, self.name = transport, design, modules, name
        self.protocol = Protocol(design)
        self.timing = design.timing

    def run(self, request, cycles=None):
        packet, accepted, done = self.transport.transact(request)
        try:
            result = request.decode(packet)
        except Exception as e:
            raise DeviceError(f"{self.name}: {e}") from None
        if cycles is None:                    # MODULE: answered by the array, no done
            return result
        if done is None or accepted is None:
            raise DeviceError(f"{self.name}: {request.name} never raised done")
        want = cycles(result) if callable(cycles) else cycles
        if done - accepted != want:
            raise DeviceError(f"{self.name}: {request.name} took {done - accepted} cycles, the "
                              f"timing model says {want}")
        return result

    def close(self):
        self.transport.close()


def _devices():
    return ", ".join(d.value for d in DEVICES[:-1]) + f" or {DEVICES[-1].value}:PORT"


def open_chip(spec, design, modules):
    """A resident array of ``modules`` modules of ``design`` on ``spec`` (sim or verilator);
    on a serial port the board's array, whatever its size (``Chip.modules``; ``modules``
    is then the least it must have), once its INFO describes ``design``."""
    if spec.kind is DeviceKind.SIM:
        from .sim import SimTransport
        transport = SimTransport(design, modules=modules, resident=True)
    elif spec.kind is DeviceKind.VERILATOR:
        from .verilator import verilator_transport
        transport = verilator_transport(design, modules, resident=True)
    elif spec.kind is DeviceKind.SERIAL:
        return _serial_chip(spec, design, modules)
    else:
        raise ConfigError(f"--device {spec.name}: a resident brain runs on {_devices()}")
    return Chip(transport, design, modules, f"{spec.kind.value} resident array")


def _serial_chip(spec, design, modules):
    """The resident array of the board on ``spec``'s one port: its INFO must describe
    ``design`` and MODULE's acknowledge gives its size, at least ``modules``."""
    from machine.protocol import OP_MODULE, split_word
    from .protocol_device import info_difference
    from .serial import SerialTransport
    if len(spec.ports) != 1:
        raise ConfigError(f"--device {spec.name}: a resident brain runs on one board, so name "
                          f"one port, not {len(spec.ports)}")
    transport = SerialTransport(spec.ports[0], design, spec.baud)
    name = f"resident array on serial port {spec.ports[0]}"
    try:
        chip = Chip(transport, design, modules, name)
        p, t = chip.protocol, chip.timing
        words = chip.run(p.info(), t.info())
        if list(words) != list(p.expected_info()):
            raise DeviceError(f"{name}: INFO does not describe this configuration: "
                              f"{info_difference(list(words), list(p.expected_info()))}")
        op, size = split_word(transport.transact(p.module(0))[0][-1])
        if op != OP_MODULE:
            raise DeviceError(f"{name}: MODULE refused (a board of one machine, not a resident "
                              f"array: cbm build --resident --modules K)")
        if size < modules:
            raise ConfigError(f"--device {spec.name}: the board's array has {size} modules, the "
                              f"brain {modules} (the paged mode runs it)")
        chip.modules = size
    except BaseException:
        transport.close()
        raise
    return chip


class BrainState:
    """A brain resident on a chip (``device``: a ``DeviceSpec`` or its text, sim or
    verilator; ``lanes`` as ``--lanes``; ``modules``: the array's size, default the brain's):
    grown on it, its table loaded.  ``growth``, ``values``, ``step``, ``phenotypes`` as in
    ``emulator.brain``; ``cycles_per_step``: the timing model's cycles of a brain step;
    ``growth_cycles``: the growth's.  Close it (or use ``with``)."""

    def __init__(self, brain: Brain, device="verilator", lanes=None, modules=None):
        self.brain = brain
        config = resident_config(brain, modules)
        K = len(brain.modules) if modules is None else modules
        self.spec = DeviceSpec.parse(device, lanes)
        if self.spec.kind not in DEVICES:
            raise ConfigError(f"--device {self.spec.name}: a resident brain runs on {_devices()}")
        self.design = design = self.spec.design(config)
        brain_table(brain, K)                       # refuses a brain that does not fit first
        self.chip = chip = open_chip(self.spec, design, K)
        p, t = chip.protocol, chip.timing
        try:
            K = self.modules = chip.modules         # a board's array may be larger
            table = brain_table(brain, K)
            # a resident array answers a run of no steps; any other machine refuses it
            probe = p.brain_run(K, np.zeros((0, 0), np.int64))
            if chip.transport.transact(probe)[0] != probe.words:
                raise DeviceError(f"{chip.name}: BRAIN_RUN refused (not a resident array)")
            self.growth, self._grow_cycles = [], 0
            for k, mod in enumerate(brain.modules):
                chip.run(p.module(k))
                chip.run(p.load_genotype(mod.segments), t.load_genotype())
                g = chip.run(p.grow(), lambda r: t.grow(r.ticks))
                words = chip.run(p.read_phenotype(), t.read_phenotype())
                self.growth.append(GrowthResult(
                    Phenotype.from_words(words[None], config.preset.acc_bits),
                    np.array([g.ticks], np.int64), np.array([g.stable], bool)))
                self._grow_cycles += t.grow(g.ticks)
            self.n_external = len(brain.inputs)
            chip.run(p.brain_table(K, brain.steps, table, self.n_external), t.brain_table(K))
            #: brain steps a BRAIN_RUN at most (None: any), the link's limit on a serial line
            self.max_run = (line_run_steps(chip.transport.frame_words, K * config.n_channels,
                                           self.n_external)
                            if self.spec.kind is DeviceKind.SERIAL else None)
        except BaseException:
            chip.close()
            raise
        self.values = np.zeros(brain.n_channels_total, np.int64)
        self.brain_steps = 0

    @property
    def cycles_per_step(self):
        """The timing model's cycles of one brain step on the chip (``Timing.brain_step``)."""
        return self.chip.timing.brain_step(self.modules, self.n_external, self.brain.steps)

    @property
    def growth_cycles(self):
        """The GROW commands' cycles by the timing model (every module, one after another)."""
        return self._grow_cycles

    def run(self, external):
        """``len(external)`` brain steps in one BRAIN_RUN (``external``: ``(n, inputs)``
        checked drives; on a serial line in runs of ``max_run`` steps at most); every
        channel's value per step, ``(n, channels)`` flat."""
        ext = np.asarray(external, np.int64).reshape(-1, self.n_external)
        t, n = self.chip.timing, ext.shape[0]
        step = n if self.max_run is None else self.max_run
        parts = []
        for a in range(0, n, max(step, 1)):
            e = ext[a:a + step]
            parts.append(self.chip.run(self.chip.protocol.brain_run(self.modules, e),
                                       t.brain_run(e.shape[0], self.modules, self.n_external,
                                                   self.brain.steps)))
        got = (np.concatenate(parts) if parts else
               np.zeros((0, self.modules * self.design.config.n_channels), np.int64))
        flat = got[:, :self.brain.n_channels_total]
        if flat.shape[0]:
            self.values = flat[-1].copy()
        self.brain_steps += flat.shape[0]
        return flat

    def step(self, external):
        """One brain step (one BRAIN_RUN of one step): every channel's value."""
        return self.run(np.asarray(external, np.int64)[None])[0].copy()

    def phenotypes(self):
        """Every module's current state, read from its machine (MODULE k, READ_PHENOTYPE)."""
        p, t, out = self.chip.protocol, self.chip.timing, []
        for k, mod in enumerate(self.brain.modules):
            self.chip.run(p.module(k))
            words = self.chip.run(p.read_phenotype(), t.read_phenotype())
            out.append(Phenotype.from_words(words[None], mod.config.preset.acc_bits))
        return out

    def counter(self):
        """Module 0's cycle counter (STATUS: the cycle its command word was accepted)."""
        p = self.chip.protocol
        self.chip.run(p.module(0))
        return int(self.chip.run(p.status(), self.chip.timing.status()).cycles)

    def close(self):
        self.chip.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def run_cycles(state, n_steps):
    """The cycles ``run_brain`` holds the chip for ``n_steps`` brain steps: each BRAIN_RUN of
    ``RUN_CHUNK`` steps at most, its timing-model count and the cycle its acknowledge is
    taken in (what module 0's cycle counter counts)."""
    runs = -(-int(n_steps) // RUN_CHUNK)
    return n_steps * state.cycles_per_step + 2 * runs


def run_brain(brain: Brain, inputs=None, n_steps=1, channels=False, progress=None, state=None,
              device="verilator", lanes=None):
    """Run ``n_steps`` brain steps resident on ``device`` (see ``emulator.brain.run_brain``),
    ``RUN_CHUNK`` brain steps a BRAIN_RUN; a ``BrainTrace``.  A ``state`` given is continued
    and left open; one made here is closed."""
    ext = brain.check_inputs(inputs, n_steps)
    own = state is None
    state = BrainState(brain, device, lanes) if own else state
    try:
        flat = np.zeros((ext.shape[0], brain.n_channels_total), np.int64)
        for a in range(0, ext.shape[0], RUN_CHUNK):
            b = min(a + RUN_CHUNK, ext.shape[0])
            flat[a:b] = state.run(ext[a:b])
            if progress is not None:
                progress(b)
    finally:
        if own:
            state.close()
    return BrainTrace.of(brain, flat, channels)
