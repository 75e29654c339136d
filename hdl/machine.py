"""The CBM-style CoDi machine: memories, sweep, I/O unit and controller.

``Machine(config, lanes)`` is built from an ``emulator.MachineConfig`` (box, preset, input
cells, channels, growth tick limit, drive range) and a lane count ``L`` (cells updated per
clock; it must divide X).  Its interface is two streams and two status signals:

- ``cmd``: ``In(stream.Signature(32))``: command and data words (``hdl.protocol``);
- ``rsp``: ``Out(stream.Signature(RSP_LAYOUT))``: response words, ``last`` on each acknowledge;
- ``busy``: a command is running; ``done``: strobe, the acknowledge is valid this cycle.

Inside: the phenotype memory (``W = N / L`` rows of ``L`` packed state words) and the
genotype memory (``W`` rows of ``L`` segments), each with one read and one write port; the
sweep pipeline uses them during a pass, the controller otherwise (READ/WRITE_PHENOTYPE,
LOAD_GENOTYPE).  ``docs/machine.md`` describes the pipeline and the command encoding;
``emulator.timing`` gives the cycles of every command.
"""

from amaranth import *
from amaranth.lib import data, stream, wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out, connect, flipped

from emulator.config import MachineConfig
from emulator.errors import ConfigError
from emulator.geometry import parse_size
from emulator.timing import Timing

from . import protocol as proto
from .cell import state_layout
from .controller import Controller, RSP_LAYOUT
from .io import IOUnit
from .sweep import Sweep

__all__ = ["Machine", "face_centre_io", "machine_config"]


def face_centre_io(size):
    """The robot experiment's layout, one cell per region (this toolkit's default).

    Input cells: the centres of the four side faces, in the order x = 0, x = X-1, y = 0,
    y = Y-1 (at z = Z // 2); output channels: the centre of the top face (z = Z-1, left
    motor) and of the bottom face (z = 0, right motor).  Coinciding cells (a box of width 1
    or 2) are listed once.
    """
    X, Y, Z = parse_size(size)
    xc, yc, zc = X // 2, Y // 2, Z // 2
    inputs = []
    for c in ((0, yc, zc), (X - 1, yc, zc), (xc, 0, zc), (xc, Y - 1, zc)):
        if c not in inputs:
            inputs.append(c)
    top, bottom = (xc, yc, Z - 1), (xc, yc, 0)
    channels = [[top], [bottom]] if top != bottom else [[top]]
    names = ["left", "right"] if top != bottom else ["left"]
    return inputs, channels, names


def machine_config(size="8x8x8", preset="cho-song", max_growth_ticks=256, drive_max=15,
                   input_cells=None, channels=None, channel_names=None):
    """A ``MachineConfig`` with the face-centre I/O layout unless cells are given."""
    inputs, chans, names = face_centre_io(size)
    if input_cells is not None:
        inputs = input_cells
    if channels is not None:
        chans, names = channels, channel_names
    return MachineConfig(size, preset, input_cells=inputs, channels=chans, channel_names=names,
                         max_growth_ticks=max_growth_ticks, drive_max=drive_max)


class Machine(wiring.Component):
    """The whole machine for one configuration (see the module docstring).

    A ``Machine`` owns its memories and elaborates once: build a new one for every
    simulation or conversion.
    """

    def __init__(self, config, lanes=1):
        try:
            if not isinstance(config, MachineConfig):
                raise ConfigError(f"config must be an emulator.MachineConfig, not "
                                  f"{type(config).__name__}")
            self._lanes = proto.check_lanes(config, lanes)
            proto.check_channels(config)
        except ConfigError:
            self._MustUse__silence = True        # refused: no "never elaborated" warning
            raise
        self._config = config
        self._timing = Timing(config, self._lanes)
        self._protocol = proto.Protocol(config, self._lanes)
        L = self._lanes
        preset = config.preset
        self._words = config.n_cells // L
        self._pheno_row = data.ArrayLayout(state_layout(preset.acc_bits), L)
        self._geno_row = data.ArrayLayout(unsigned(preset.segment_bits), L)
        self._pheno_mem = Memory(shape=self._pheno_row, depth=self._words, init=[])
        self._geno_mem = Memory(shape=self._geno_row, depth=self._words, init=[])
        self._elaborated = False
        super().__init__({
            "cmd": In(stream.Signature(proto.WORD_BITS)),
            "rsp": Out(stream.Signature(RSP_LAYOUT)),
            "busy": Out(1),
            "done": Out(1),
        })

    config = property(lambda self: self._config)
    lanes = property(lambda self: self._lanes)
    words = property(lambda self: self._words)
    timing = property(lambda self: self._timing)
    protocol = property(lambda self: self._protocol)
    #: the memories, for simulation testbenches (read rows with ``ctx.get``)
    pheno_mem = property(lambda self: self._pheno_mem)
    geno_mem = property(lambda self: self._geno_mem)

    def elaborate(self, platform):
        if self._elaborated:
            raise RuntimeError("a Machine elaborates once (it owns its memories): build a new "
                               "Machine for every simulation or conversion")
        self._elaborated = True
        m = Module()
        cfg, L = self._config, self._lanes

        m.submodules.pheno_mem = pmem = self._pheno_mem
        m.submodules.geno_mem = gmem = self._geno_mem
        p_rd, p_wr = pmem.read_port(), pmem.write_port()
        g_rd, g_wr = gmem.read_port(), gmem.write_port()

        m.submodules.sweep = sweep = Sweep(cfg, L)
        m.submodules.io = io = IOUnit(cfg, L)
        m.submodules.ctrl = ctrl = Controller(cfg, L, self._pheno_row, self._geno_row)
        # for simulation testbenches: the cycle counter, and the sweep's end-of-pass strobe
        # (after the clock edge that ends a cycle with ``pass_done`` high, the phenotype
        # memory holds the state after that growth tick or signaling step)
        self.cycles = ctrl.cycles
        self.pass_done = sweep.ctl.done

        connect(m, flipped(self.cmd), ctrl.cmd)
        connect(m, ctrl.rsp, flipped(self.rsp))
        m.d.comb += [self.busy.eq(ctrl.busy), self.done.eq(ctrl.done)]

        connect(m, ctrl.sweep, sweep.ctl)
        connect(m, ctrl.io, io.host)
        connect(m, sweep.geno_rd, g_rd)
        connect(m, ctrl.geno_wr, g_wr)

        # the phenotype memory's ports: the sweep's during a pass, the controller's otherwise
        use_sweep = sweep.ctl.busy
        m.d.comb += [
            p_rd.addr.eq(Mux(use_sweep, sweep.pheno_rd.addr, ctrl.pheno_rd.addr)),
            p_rd.en.eq(Mux(use_sweep, sweep.pheno_rd.en, ctrl.pheno_rd.en)),
            sweep.pheno_rd.data.eq(p_rd.data),
            ctrl.pheno_rd.data.eq(p_rd.data),
            p_wr.addr.eq(Mux(use_sweep, sweep.pheno_wr.addr, ctrl.pheno_wr.addr)),
            p_wr.data.eq(Mux(use_sweep, sweep.pheno_wr.data.as_value(), ctrl.pheno_wr.data.as_value())),
            p_wr.en.eq(Mux(use_sweep, sweep.pheno_wr.en, ctrl.pheno_wr.en)),
        ]

        # sweep <-> I/O unit
        m.d.comb += [
            io.start.eq(sweep.ctl.start),
            io.io_valid.eq(sweep.io_valid),
            io.io_addr.eq(sweep.io_addr),
            sweep.io_drive.eq(io.io_drive),
            io.wb_valid.eq(sweep.wb_valid),
            io.wb_sig.eq(sweep.wb_sig),
        ]
        return m
