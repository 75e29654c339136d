"""The sweep pipeline: one growth tick or one signaling step per pass.

A pass reads the phenotype and genotype memories in raster order, one word of ``L`` cells
per clock, pushes the words through the ``Window`` (delay lines and boundary
multiplexers), updates the centre word in ``L`` ``Cell`` lanes and writes the new state
back in place.  Stages (signal prefixes), with ``k`` the pass cycle (0 = the cycle after
``start``), ``W = N/L`` words, ``R = X*Y/L`` the window's centre delay:

========  ===================  ===========================================================
stage     cycle of word ``w``  what happens
========  ===================  ===========================================================
``rd_``   ``w``                read address ``w`` issued to both memories (``k < W``)
(memory)  ``w + 1``            the memories' read data registers hold word ``w``
``fe_``   ``w + 2``            the window's input register holds word ``w``; on growth
                               tick 0 the seed state replaces the memory's state (a neuron
                               where NS is set on the seed lattice, else blank)
``win_``  ``w + 2 + R``        ``w`` is the window centre; neighbours muxed (blank outside
                               a closed face); the I/O unit looks up the drives
``cell_`` ``w + 3 + R``        the lanes' input registers; ``L`` combinational cell rules
``wb_``   ``w + 4 + R``        the results' registers, written back to address ``w``
========  ===================  ===========================================================

``done`` is asserted in cycle ``k = W + R + 3`` (the last write), so a pass takes
``W + R + 4`` cycles from the ``start`` strobe to ``done`` (``machine.timing``).
``changed`` (valid with ``done``) is set when any cell changed type during the pass.
"""

from amaranth import *
from amaranth.lib import data, wiring
from amaranth.lib.memory import ReadPort, WritePort
from amaranth.lib.wiring import In, Out
from amaranth.utils import ceil_log2

from machine.phenotype import BLANK, NEURON

from .cell import Cell, state_layout
from .window import Window

__all__ = ["SweepControl", "Sweep"]


class SweepControl(wiring.Signature):
    """Controller -> sweep: start a pass of a given kind; sweep -> controller: done.

    Members (controller's view)
    ---------------------------
    start : Out(1)   strobe: begin a pass (only while ``busy`` is low)
    signal : Out(1)  1: signaling step, 0: growth tick (sampled with ``start``)
    init : Out(1)    growth tick 0: start from the seed state, not the memory
    tick_a, tick_d : Out(1)   growth schedule of this tick (sampled with ``start``)
    busy : In(1)     a pass is running
    done : In(1)     strobe: the pass's last word is being written
    changed : In(1)  with ``done``: some cell changed type during the pass
    """

    def __init__(self):
        super().__init__({
            "start": Out(1), "signal": Out(1), "init": Out(1),
            "tick_a": Out(1), "tick_d": Out(1),
            "busy": In(1), "done": In(1), "changed": In(1),
        })


class Sweep(wiring.Component):
    """Address generation, window, ``L`` cell lanes and write-back for one machine.

    Parameters
    ----------
    config : ``machine.MachineConfig``
    lanes : cells per memory word (already validated by ``Machine``)

    Members
    -------
    ctl : In(SweepControl)                        from the controller
    pheno_rd : In(ReadPort.Signature)             phenotype memory read port
    pheno_wr : In(WritePort.Signature)            phenotype memory write port
    geno_rd : In(ReadPort.Signature)              genotype memory read port
    io_valid, io_addr : Out                       the word at the ``win_`` stage
    io_drive : In(ArrayLayout(drive_bits, L))     its drives (from the I/O unit), registered
                                                  with the word into the lanes
    wb_valid : Out(1)                             a signaling result at the ``wb_`` stage
    wb_sig : Out(ArrayLayout(signed(2), L))       its new sig per lane
    """

    def __init__(self, design):
        config, lanes = design.config, design.lanes
        self._config = config
        self._lanes = lanes
        preset = config.preset
        X, Y, Z = config.size
        self._words = config.n_cells // lanes
        self._centre = (X * Y) // lanes
        self._state = state_layout(preset.acc_bits)
        self._pheno_row = data.ArrayLayout(self._state, lanes)
        self._geno_row = data.ArrayLayout(unsigned(preset.segment_bits), lanes)
        aw = ceil_log2(self._words)
        super().__init__({
            "ctl": In(SweepControl()),
            "pheno_rd": In(ReadPort.Signature(addr_width=aw, shape=self._pheno_row)),
            "pheno_wr": In(WritePort.Signature(addr_width=aw, shape=self._pheno_row)),
            "geno_rd": In(ReadPort.Signature(addr_width=aw, shape=self._geno_row)),
            "io_valid": Out(1),
            "io_addr": Out(range(self._words + 1)),
            "io_drive": In(data.ArrayLayout(unsigned(config.drive_bits), lanes)),
            "wb_valid": Out(1),
            "wb_sig": Out(data.ArrayLayout(signed(2), lanes)),
        })

    pheno_row = property(lambda self: self._pheno_row)
    geno_row = property(lambda self: self._geno_row)
    words = property(lambda self: self._words)
    centre_delay = property(lambda self: self._centre)

    def elaborate(self, platform):
        m = Module()
        cfg = self._config
        preset = cfg.preset
        X, Y, Z = cfg.size
        L = self._lanes
        W = self._words
        R = self._centre
        P = X // L
        ctl = self.ctl
        last_k = W + R + 3

        # --- pass control ---------------------------------------------------------------
        active = Signal()
        k = Signal(range(last_k + 1))
        init = Signal()
        done = active & (k == last_k)
        m.d.comb += [ctl.done.eq(done), ctl.busy.eq(active)]
        with m.If(ctl.start):
            m.d.sync += [active.eq(1), k.eq(0), init.eq(ctl.init)]
        with m.Elif(active):
            m.d.sync += k.eq(k + 1)
            with m.If(done):
                m.d.sync += active.eq(0)

        # --- rd_: address generation ----------------------------------------------------
        rd_valid = active & (k < W)
        rd_addr = Mux(k < W, k, 0)
        m.d.comb += [
            self.pheno_rd.addr.eq(rd_addr), self.pheno_rd.en.eq(1),
            self.geno_rd.addr.eq(rd_addr), self.geno_rd.en.eq(1),
        ]

        # seed lattice of the word being read (only used on growth tick 0)
        sx, sy, sz = preset.seed_lattice
        on_lattice = Const((1 << L) - 1, L)
        if (sx, sy, sz) != (1, 1, 1):
            rd_xw = Signal(range(max(P, 2)))
            rd_y = Signal(range(max(Y, 2)))
            rd_xm = Signal(range(max(sx, 2)))
            rd_ym = Signal(range(max(sy, 2)))
            rd_zm = Signal(range(max(sz, 2)))
            with m.If(ctl.start):
                m.d.sync += [rd_xw.eq(0), rd_y.eq(0), rd_xm.eq(0), rd_ym.eq(0), rd_zm.eq(0)]
            with m.Elif(rd_valid):
                with m.If(rd_xw == P - 1):
                    m.d.sync += [rd_xw.eq(0), rd_xm.eq(0)]
                    with m.If(rd_y == Y - 1):
                        m.d.sync += [rd_y.eq(0), rd_ym.eq(0),
                                     rd_zm.eq(Mux(rd_zm == sz - 1, 0, rd_zm + 1))]
                    with m.Else():
                        m.d.sync += [rd_y.eq(rd_y + 1),
                                     rd_ym.eq(Mux(rd_ym == sy - 1, 0, rd_ym + 1))]
                with m.Else():
                    m.d.sync += rd_xw.eq(rd_xw + 1)
                    step = L % sx
                    if step:
                        m.d.sync += rd_xm.eq(Mux(rd_xm >= sx - step, rd_xm - (sx - step),
                                                 rd_xm + step))
            # lane l has x = xw*L + l: on the lattice when (xm + l) % sx == 0
            rd_lat = Cat(*((rd_xm == ((-l) % sx)) & (rd_ym == 0) & (rd_zm == 0)
                           for l in range(L)))
            on_lattice = Signal(L)
            m.d.sync += on_lattice.eq(rd_lat)            # aligned with the read data

        # --- fe_: fetched words, seed initialisation ------------------------------------
        # The window's input port is the fe_ register: the word read in the previous cycle,
        # or on growth tick 0 the seed state (neuron where NS is set on the lattice).
        m.submodules.window = window = Window(cfg.size, L, preset.wrap, self._state,
                                              preset.segment_bits)
        assert window.centre_delay == R
        for l in range(L):
            seg = self.geno_rd.data[l]
            fe = window.i[l]
            m.d.sync += fe.seg.eq(seg)
            with m.If(init):
                with m.If(seg[6] & on_lattice[l]):
                    m.d.sync += [fe.state.type.eq(NEURON), fe.state.gate.eq(seg[:6] % 6)]
                with m.Else():
                    m.d.sync += [fe.state.type.eq(BLANK), fe.state.gate.eq(0)]
                m.d.sync += [fe.state.acc.eq(0), fe.state.sig.eq(0)]
            with m.Else():
                m.d.sync += fe.state.eq(self.pheno_rd.data[l])

        # --- win_: the window centre, its neighbours; the I/O unit looks up the drives ----
        win_valid = Signal()
        win_addr = Signal(range(W + 1))
        m.d.comb += [
            window.start.eq(ctl.start),
            win_valid.eq(active & (k >= R + 2) & (k <= R + W + 1)),
            window.valid.eq(win_valid),
            self.io_valid.eq(win_valid),
            self.io_addr.eq(win_addr),
        ]
        with m.If(ctl.start):
            m.d.sync += win_addr.eq(0)
        with m.Elif(win_valid):
            m.d.sync += win_addr.eq(win_addr + 1)

        # --- cell_: the lanes; their input ports are this stage's registers ---------------
        cell_valid = Signal()
        cell_addr = Signal(range(W + 1))
        m.d.sync += [cell_valid.eq(win_valid), cell_addr.eq(win_addr)]
        wb_valid = Signal()
        wb_addr = Signal(range(W))
        wb_state = Signal(self._pheno_row)
        wb_changed = Signal()
        changed = []
        lanes = []
        for l in range(L):
            lane = Cell(preset, cfg.drive_bits)
            m.submodules[f"cell{l}"] = lane
            lanes.append(lane)
            own = window.own[l]
            m.d.sync += [
                lane.own.eq(own.state),
                lane.sign.eq(own.seg[7:13] if preset.sign_mask else 0),
                lane.nbr.eq(window.nbr[l]),
                lane.drive.eq(self.io_drive[l]),
            ]
            with m.If(ctl.start):
                m.d.sync += [lane.tick_a.eq(ctl.tick_a), lane.tick_d.eq(ctl.tick_d),
                             lane.signal.eq(ctl.signal)]
            m.d.sync += wb_state[l].eq(lane.next)
            changed.append(lane.changed)
        signal = lanes[0].signal

        # --- wb_: write-back ------------------------------------------------------------
        m.d.sync += [
            wb_valid.eq(cell_valid),
            wb_addr.eq(cell_addr),
            wb_changed.eq(cell_valid & ~signal & Cat(*changed).any()),
        ]
        m.d.comb += [
            self.pheno_wr.addr.eq(wb_addr),
            self.pheno_wr.data.eq(wb_state),
            self.pheno_wr.en.eq(wb_valid),
            self.wb_valid.eq(wb_valid & signal),
            self.wb_sig.eq(Cat(*(wb_state[l].sig for l in range(L)))),
        ]

        # growth-change detection over the pass
        changed_acc = Signal()
        with m.If(ctl.start):
            m.d.sync += changed_acc.eq(0)
        with m.Elif(wb_changed):
            m.d.sync += changed_acc.eq(1)
        m.d.comb += ctl.changed.eq(changed_acc | wb_changed)
        return m
