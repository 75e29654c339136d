"""The CBM-style CoDi machine: memories, sweep, I/O unit and controller.

``Machine(design)`` is built for a ``machine.Design``: a ``MachineConfig`` (box, preset, input
cells, channels, growth tick limit, drive range, what a channel counts of its neurons:
``neuron_activity`` "fired" or "input") and a lane count ``L`` (cells updated per
clock; it divides X).  Its interface is two streams and two status signals:

- ``cmd``: ``In(stream.Signature(32))``: command and data words (``machine.protocol``);
- ``rsp``: ``Out(stream.Signature(RSP_LAYOUT))``: response words, ``last`` on each acknowledge;
- ``busy``: a command is running; ``done``: strobe, the acknowledge is valid this cycle.

Inside: the phenotype memory (``W = N / L`` rows of ``L`` packed state words) and the
genotype memory (``W`` rows of ``L`` segments), each with one read and one write port; the
sweep pipeline uses them during a pass, the controller otherwise (READ/WRITE_PHENOTYPE,
LOAD_GENOTYPE).  ``docs/machine.md`` describes the pipeline and the command encoding;
``machine.timing`` gives the cycles of every command.
"""

from amaranth import *
from amaranth.lib import data, wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import connect, flipped

from machine.design import Design
from machine.errors import ConfigError

from machine import protocol as proto
from .cell import state_layout
from .controller import Controller, check_counter_init
from .host_port import machine_port
from .io import IOUnit
from .sweep import Sweep

__all__ = ["Machine"]


class Machine(wiring.Component):
    """The whole machine for one configuration (see the module docstring).

    A ``Machine`` owns its memories and elaborates once: build a new one for every
    simulation or conversion.  ``counter_init`` (test-only): the cycle counter's value
    after reset (``Controller``); the default 0 is the shipped machine.
    """

    def __new__(cls, design, *, counter_init=0, src_loc_at=0):
        # checked before the object exists, so that a refused Machine is no Elaboratable
        # that Amaranth would later report as never elaborated
        if not isinstance(design, Design):
            raise ConfigError(f"the machine needs a machine.Design, not {type(design).__name__}")
        proto.check_channels(design.config)
        check_counter_init(counter_init)
        return super().__new__(cls, src_loc_at=src_loc_at + 1)

    def __init__(self, design, *, counter_init=0, src_loc_at=0):
        config = design.config
        self._design = design
        self._config = config
        self._lanes = design.lanes
        self._timing = design.timing
        L = self._lanes
        preset = config.preset
        self._words = config.n_cells // L
        self._pheno_row = data.ArrayLayout(state_layout(preset.acc_bits), L)
        self._geno_row = data.ArrayLayout(unsigned(preset.segment_bits), L)
        self._pheno_mem = Memory(shape=self._pheno_row, depth=self._words, init=[])
        self._geno_mem = Memory(shape=self._geno_row, depth=self._words, init=[])
        self._sweep = Sweep(design)
        self._io = IOUnit(design)
        self._ctrl = Controller(design, self._pheno_row, self._geno_row, counter_init=counter_init)
        self._elaborated = False
        super().__init__(machine_port())

    design = property(lambda self: self._design)
    config = property(lambda self: self._config)
    lanes = property(lambda self: self._lanes)
    words = property(lambda self: self._words)
    timing = property(lambda self: self._timing)
    #: for simulation testbenches: the memories (read rows with ``ctx.get``), the
    #: controller's cycle counter and the sweep's end-of-pass strobe (after the clock edge
    #: that ends a cycle with ``pass_done`` high, the phenotype memory holds the state after
    #: that growth tick or signaling step); ports of the submodules, not of the machine
    pheno_mem = property(lambda self: self._pheno_mem)
    geno_mem = property(lambda self: self._geno_mem)
    cycles = property(lambda self: self._ctrl.cycles)
    pass_done = property(lambda self: self._sweep.ctl.done)

    def elaborate(self, platform):
        if self._elaborated:
            raise RuntimeError("a Machine elaborates once (it owns its memories): build a new "
                               "Machine for every simulation or conversion")
        self._elaborated = True
        m = Module()

        m.submodules.pheno_mem = pmem = self._pheno_mem
        m.submodules.geno_mem = gmem = self._geno_mem
        p_rd, p_wr = pmem.read_port(), pmem.write_port()
        g_rd, g_wr = gmem.read_port(), gmem.write_port()

        m.submodules.sweep = sweep = self._sweep
        m.submodules.io = io = self._io
        m.submodules.ctrl = ctrl = self._ctrl

        # The wires between the parts are in three groups, by where they come from: the
        # memories' read data and the sweep (both change in every cycle of a pass, in
        # different delta cycles) are modules of their own, the controller's and the I/O
        # unit's wires stay here.  Amaranth's simulator runs a module's combinational logic
        # again in every delta cycle in which one of its inputs changes, so each group runs
        # about once per clock cycle (together they ran twice, copying all 43 wires each
        # time).  Wires only: the hardware is the same.
        m.submodules.from_memories = from_mem = Module()
        m.submodules.from_sweep = from_sweep = Module()

        connect(m, flipped(self.cmd), ctrl.cmd)
        connect(m, ctrl.rsp, flipped(self.rsp))
        m.d.comb += [self.busy.eq(ctrl.busy), self.done.eq(ctrl.done)]

        connect(m, ctrl.sweep, sweep.ctl)
        connect(m, ctrl.io, io.host)
        connect(m, ctrl.geno_wr, g_wr)
        from_sweep.d.comb += [g_rd.addr.eq(sweep.geno_rd.addr), g_rd.en.eq(sweep.geno_rd.en)]
        from_mem.d.comb += sweep.geno_rd.data.eq(g_rd.data)

        # the phenotype memory's ports: the sweep's during a pass, the controller's otherwise
        use_sweep = sweep.ctl.busy
        from_sweep.d.comb += [
            p_rd.addr.eq(Mux(use_sweep, sweep.pheno_rd.addr, ctrl.pheno_rd.addr)),
            p_rd.en.eq(Mux(use_sweep, sweep.pheno_rd.en, ctrl.pheno_rd.en)),
            p_wr.addr.eq(Mux(use_sweep, sweep.pheno_wr.addr, ctrl.pheno_wr.addr)),
            p_wr.data.eq(Mux(use_sweep, sweep.pheno_wr.data.as_value(), ctrl.pheno_wr.data.as_value())),
            p_wr.en.eq(Mux(use_sweep, sweep.pheno_wr.en, ctrl.pheno_wr.en)),
        ]
        from_mem.d.comb += [
            sweep.pheno_rd.data.eq(p_rd.data),
            ctrl.pheno_rd.data.eq(p_rd.data),
        ]

        # sweep <-> I/O unit
        from_sweep.d.comb += [
            io.start.eq(sweep.ctl.start),
            io.io_valid.eq(sweep.io_valid),
            io.io_addr.eq(sweep.io_addr),
            io.wb_valid.eq(sweep.wb_valid),
            io.wb_act.eq(sweep.wb_act),
            io.wb_masks.eq(sweep.wb_masks),
        ]
        m.d.comb += [
            sweep.io_drive.eq(io.io_drive),
            sweep.io_masks.eq(io.io_masks),
        ]
        return m
