"""The sweep pipeline: one growth tick or one signaling step per pass.

A pass reads the phenotype and genotype memories in raster order, one word of ``L`` cells
per clock, pushes the words through the ``Window`` (delay lines and boundary
multiplexers), updates the centre word in ``L`` pipelined ``Cell`` lanes and writes the new
state back in place.  Every word carries a valid bit from the read address on; from the
window's centre on it also carries its address and its I/O unit channel masks, through the
same number of register stages as its data, so the pipeline's depth is two parameters of
the ``machine.Design`` (``read_stages``, ``rule_stages``) and nothing else depends on it.
Stages (signal prefixes), with ``k`` the pass cycle (0 = the cycle after ``start``),
``W = N/L`` words, ``R = X*Y/L`` the window's centre delay, ``F = design.read_stages`` (2 by
default) and ``S = design.rule_stages`` (2):

==========  ======================  ===========================================================
stage       cycle of word ``w``     what happens
==========  ======================  ===========================================================
``rd_``     ``w``                   read address ``w`` issued to both memories
``mem_``    ``w + 1``               the memories' read data registers hold word ``w``
``rdr_``    ``w + F``               the read data's output register(s)
``fe_``     ``w + F + 1``           the window's input register holds word ``w``; on growth
                                    tick 0 the seed state replaces the memory's state (a
                                    neuron, gate ``G mod 6`` from a table, where NS is set on
                                    the seed lattice, else blank)
``win_``    ``w + F + 1 + R``       ``w`` is the window centre; neighbours muxed (blank
                                    outside a closed face); the I/O unit looks up the drives
                                    and channel masks
``cell_``   ``w + F + 2 + R`` ...   the ``S`` pipeline ranks of the cell rule (the first holds
                                    what the neighbours send and the weighted terms)
``wb_``     ``w + F + S + 2 + R``   the results' registers, written back to address ``w``;
                                    the lanes' channel contributions go to the I/O unit
==========  ======================  ===========================================================

A lane's channel contribution (``wb_act``, what the I/O unit adds to the channels its cell
belongs to) is, under ``neuron_activity = "fired"``, the cell's new ``sig`` (+1 for a neuron
that fired); under ``"input"`` the neuron's weighted input sum of the step (the cell's
``inp_sum``, registered beside ``wb_state``) where the cell is a neuron, else its new
``sig``.  Either way it is valid in the same cycle as ``wb_state``: the timing is the same.

``done`` is the write-back of the word whose address is ``W - 1`` (``k = W + R + F + S + 1``;
a ``last`` flag set at ``win_`` travels with the word),
so a pass takes ``W + R + design.pipeline_stages`` cycles from the ``start`` strobe to
``done`` (``pipeline_stages = F + S + 2``, ``machine.timing``).  ``changed`` (valid with ``done``) is
set when any cell changed type during the pass.
"""

from types import SimpleNamespace

from amaranth import *
from amaranth.lib import data, wiring
from amaranth.lib.memory import Memory, ReadPort, WritePort
from amaranth.lib.wiring import In, Out
from amaranth.utils import ceil_log2

from machine.config import NeuronActivity
from machine.phenotype import BLANK, NEURON

from .cell import INP_SUM_BITS, Cell, state_layout
from .window import Window

__all__ = ["SweepControl", "Sweep", "delay", "activity_shape", "lane_activity"]


def lane_activity(activity, state, inp_sum):
    """A lane's channel contribution in a signaling step: the cell's new ``sig`` (an axon's
    or dendrite's value, +1 for a neuron that fired), or under ``NeuronActivity.INPUT`` a
    neuron's input sum ``inp_sum`` (unused otherwise; ``None`` will do)."""
    if activity is NeuronActivity.INPUT:
        return Mux(state.type == NEURON, inp_sum, state.sig)
    return state.sig


def activity_shape(config):
    """Shape of one lane's channel contribution (``wb_act``) under ``config.neuron_activity``:
    a sig (``signed(2)``) for ``"fired"``, a neuron's input sum for ``"input"``."""
    return signed(INP_SUM_BITS) if config.neuron_activity is NeuronActivity.INPUT else signed(2)


def delay(m, value, n, name, reset_less=True):
    """``value`` through ``n`` registers (``n = 0``: ``value`` itself)."""
    for i in range(n):
        reg = Signal(len(value), name=f"{name}_d{i + 1}", reset_less=reset_less)
        m.d.sync += reg.eq(value)
        value = reg
    return value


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
    design : ``machine.Design`` (already validated)

    Members
    -------
    ctl : In(SweepControl)                        from the controller
    pheno_rd : In(ReadPort.Signature)             phenotype memory read port
    pheno_wr : In(WritePort.Signature)            phenotype memory write port
    geno_rd : In(ReadPort.Signature)              genotype memory read port
    io_valid, io_addr : Out                       the word at the ``win_`` stage
    io_drive : In(ArrayLayout(drive_bits, L))     its drives (from the I/O unit), registered
                                                  with the word into the lanes
    io_masks : In(L * C)                          its channel masks (lane-major), which travel
                                                  with the word to ``wb_``
    wb_valid : Out(1)                             a signaling result at the ``wb_`` stage
    wb_act : Out(ArrayLayout(activity_shape, L))  its channel contribution per lane: the new
                                                  sig, or (``neuron_activity = "input"``) a
                                                  neuron's input sum
    wb_masks : Out(L * C)                         the channel masks that came with it
    """

    def __init__(self, design):
        config, lanes = design.config, design.lanes
        self._config = config
        self._lanes = lanes
        self._read_stages = design.read_stages
        self._rule_stages = design.rule_stages
        preset = config.preset
        X, Y, Z = config.size
        self._words = config.n_cells // lanes
        self._centre = (X * Y) // lanes
        self._state = state_layout(preset.acc_bits)
        self._pheno_row = data.ArrayLayout(self._state, lanes)
        self._geno_row = data.ArrayLayout(unsigned(preset.segment_bits), lanes)
        self._mask_bits = lanes * config.n_channels
        aw = ceil_log2(self._words)
        super().__init__({
            "ctl": In(SweepControl()),
            "pheno_rd": In(ReadPort.Signature(addr_width=aw, shape=self._pheno_row)),
            "pheno_wr": In(WritePort.Signature(addr_width=aw, shape=self._pheno_row)),
            "geno_rd": In(ReadPort.Signature(addr_width=aw, shape=self._geno_row)),
            "io_valid": Out(1),
            "io_addr": Out(range(self._words + 1)),
            "io_drive": In(data.ArrayLayout(unsigned(config.drive_bits), lanes)),
            "io_masks": In(self._mask_bits),
            "wb_valid": Out(1),
            "wb_act": Out(data.ArrayLayout(activity_shape(config), lanes)),
            "wb_masks": Out(self._mask_bits),
        })

    pheno_row = property(lambda self: self._pheno_row)
    geno_row = property(lambda self: self._geno_row)
    words = property(lambda self: self._words)
    centre_delay = property(lambda self: self._centre)

    def elaborate(self, platform):
        # the stages of the module's table, in pipeline order (``p``: the pass's parameters)
        m = Module()
        p = self._pass_control(m)
        rd_valid = self._addresses(m)
        rdr_valid, rdr_pheno, rdr_geno = self._read_data(m, rd_valid)
        on_lattice = self._seed_lattice(m, rdr_valid)
        window = self._fetch(m, p, rdr_valid, rdr_pheno, rdr_geno, on_lattice)
        from_window, win_addr = self._window_io(m, window)
        lanes, out_tag = self._cell_lanes(m, p, window, from_window, win_addr)
        wb_changed = self._write_back(m, p, lanes, out_tag)
        self._change_detection(m, wb_changed)
        return m

    def _pass_control(self, m):
        """The pass's parameters (``p_``), latched at its start, and ``active`` (``ctl.busy``)."""
        ctl = self.ctl
        active = Signal()
        p_init, p_signal, p_tick_a, p_tick_d = Signal(), Signal(), Signal(), Signal()
        with m.If(ctl.start):
            m.d.sync += [active.eq(1), p_init.eq(ctl.init), p_signal.eq(ctl.signal),
                         p_tick_a.eq(ctl.tick_a), p_tick_d.eq(ctl.tick_d)]
        m.d.comb += ctl.busy.eq(active)
        return SimpleNamespace(active=active, init=p_init, signal=p_signal,
                               tick_a=p_tick_a, tick_d=p_tick_d)

    def _addresses(self, m):
        """``rd_``: the read address, issued to both memories; returns its valid bit."""
        ctl, W = self.ctl, self._words
        rd_valid = Signal()
        rd_addr = Signal(range(W))
        with m.If(ctl.start):
            m.d.sync += [rd_valid.eq(1), rd_addr.eq(0)]
        with m.Elif(rd_valid):
            m.d.sync += rd_addr.eq(rd_addr + 1)
            with m.If(rd_addr == W - 1):
                m.d.sync += [rd_valid.eq(0), rd_addr.eq(0)]
        m.d.comb += [
            self.pheno_rd.addr.eq(rd_addr), self.pheno_rd.en.eq(1),
            self.geno_rd.addr.eq(rd_addr), self.geno_rd.en.eq(1),
        ]
        return rd_valid

    def _read_data(self, m, rd_valid):
        """``mem_``, ``rdr_``: the read data and its output register(s), with the valid bit."""
        mem_valid = Signal()
        m.d.sync += mem_valid.eq(rd_valid)
        rdr_pheno = delay(m, self.pheno_rd.data.as_value(), self._read_stages - 1, "rdr_pheno")
        rdr_geno = delay(m, self.geno_rd.data.as_value(), self._read_stages - 1, "rdr_geno")
        rdr_valid = delay(m, mem_valid, self._read_stages - 1, "rdr_valid", reset_less=False)
        return rdr_valid, self._pheno_row(rdr_pheno), self._geno_row(rdr_geno)

    def _seed_lattice(self, m, rdr_valid):
        """Which lanes of the word at ``rdr_`` lie on the seed lattice (used only on growth
        tick 0): counters of x, y, z modulo the lattice, advanced by the word's valid bit."""
        ctl = self.ctl
        X, Y, _ = self._config.size
        L = self._lanes
        P = X // L
        sx, sy, sz = self._config.preset.seed_lattice
        on_lattice = Const((1 << L) - 1, L)
        if (sx, sy, sz) != (1, 1, 1):
            fe_xw = Signal(range(max(P, 2)))
            fe_y = Signal(range(max(Y, 2)))
            fe_xm = Signal(range(max(sx, 2)))
            fe_ym = Signal(range(max(sy, 2)))
            fe_zm = Signal(range(max(sz, 2)))
            with m.If(ctl.start):
                m.d.sync += [fe_xw.eq(0), fe_y.eq(0), fe_xm.eq(0), fe_ym.eq(0), fe_zm.eq(0)]
            with m.Elif(rdr_valid):
                with m.If(fe_xw == P - 1):
                    m.d.sync += [fe_xw.eq(0), fe_xm.eq(0)]
                    with m.If(fe_y == Y - 1):
                        m.d.sync += [fe_y.eq(0), fe_ym.eq(0),
                                     fe_zm.eq(Mux(fe_zm == sz - 1, 0, fe_zm + 1))]
                    with m.Else():
                        m.d.sync += [fe_y.eq(fe_y + 1),
                                     fe_ym.eq(Mux(fe_ym == sy - 1, 0, fe_ym + 1))]
                with m.Else():
                    m.d.sync += fe_xw.eq(fe_xw + 1)
                    step = L % sx
                    if step:
                        m.d.sync += fe_xm.eq(Mux(fe_xm >= sx - step, fe_xm - (sx - step),
                                                 fe_xm + step))
            # lane l has x = xw*L + l: on the lattice when (xm + l) % sx == 0
            on_lattice = Cat(*((fe_xm == ((-l) % sx)) & (fe_ym == 0) & (fe_zm == 0)
                               for l in range(L)))
        return on_lattice

    def _fetch(self, m, p, rdr_valid, rdr_pheno, rdr_geno, on_lattice):
        """``fe_``: the window, whose input port is the fe_ register: the word read, or on
        growth tick 0 the seed state (a neuron where NS is set on the lattice, gate G mod 6
        from a table)."""
        cfg = self._config
        preset = cfg.preset
        L = self._lanes
        m.submodules.window = window = Window(cfg.size, L, preset.wrap, self._state,
                                              preset.segment_bits)
        assert window.centre_delay == self._centre
        fe_valid = Signal()
        m.d.sync += fe_valid.eq(rdr_valid)
        m.d.comb += window.i_valid.eq(fe_valid)
        for l in range(L):
            seg = rdr_geno[l]
            fe = window.i[l]
            mod6 = Memory(shape=3, depth=64, init=[g % 6 for g in range(64)])
            m.submodules[f"fe_mod6_{l}"] = mod6
            mod6_rd = mod6.read_port(domain="comb")
            m.d.comb += mod6_rd.addr.eq(seg[:6])
            m.d.sync += fe.seg.eq(seg)
            with m.If(p.init):
                with m.If(seg[6] & on_lattice[l]):
                    m.d.sync += [fe.state.type.eq(NEURON), fe.state.gate.eq(mod6_rd.data)]
                with m.Else():
                    m.d.sync += [fe.state.type.eq(BLANK), fe.state.gate.eq(0)]
                m.d.sync += [fe.state.acc.eq(0), fe.state.sig.eq(0)]
            with m.Else():
                m.d.sync += fe.state.eq(rdr_pheno[l])
        return window

    def _window_io(self, m, window):
        """``win_``: the centre word's address, and the I/O unit's view of it (``io_valid``,
        ``io_addr``); returns the wires' module and the address."""
        ctl = self.ctl
        win_valid = window.valid
        win_addr = Signal(range(self._words + 1))
        # what the window's outputs feed (the lanes' inputs, io_valid) are wires of a module
        # of their own: Amaranth's simulator runs a module's combinational logic again in
        # every delta cycle in which one of its inputs changes, and the window's outputs
        # settle a delta cycle after the registers the rest reads (wires only: the hardware
        # is the same)
        m.submodules.from_window = from_window = Module()
        from_window.d.comb += self.io_valid.eq(win_valid)
        m.d.comb += [
            window.start.eq(ctl.start),
            self.io_addr.eq(win_addr),
        ]
        with m.If(ctl.start):
            m.d.sync += win_addr.eq(0)
        with m.Elif(win_valid):
            m.d.sync += win_addr.eq(win_addr + 1)
        return from_window, win_addr

    def _cell_lanes(self, m, p, window, from_window, win_addr):
        """``cell_``: the ``L`` lanes, fed from the window's multiplexers, and the tag (the
        word's address, last flag and channel masks) through as many registers."""
        preset = self._config.preset
        W = self._words
        win_valid = window.valid
        lanes = []
        for l in range(self._lanes):
            lane = Cell(preset, self._config.drive_bits, self._rule_stages)
            m.submodules[f"cell{l}"] = lane
            lanes.append(lane)
            own = window.own[l]
            from_window.d.comb += [
                lane.valid.eq(win_valid),
                lane.own.eq(own.state),
                lane.sign.eq(own.seg[7:13] if preset.sign_mask else 0),
                lane.nbr.eq(window.nbr[l]),
            ]
            m.d.comb += [
                lane.drive.eq(self.io_drive[l]),
                lane.tick_a.eq(p.tick_a), lane.tick_d.eq(p.tick_d), lane.signal.eq(p.signal),
            ]
        win_last = Signal()
        m.d.comb += win_last.eq(win_addr == W - 1)
        out_tag = delay(m, Cat(win_addr, win_last, self.io_masks), lanes[0].latency, "cell_tag")
        return lanes, out_tag

    def _write_back(self, m, p, lanes, out_tag):
        """``wb_``: the results' registers, written back; the channel contributions; ``done``
        (which ends the pass).  Returns the word's growth-change flag."""
        ctl = self.ctl
        cfg = self._config
        L = self._lanes
        wb_valid = Signal()
        wb_addr = Signal(range(self._words + 1))
        wb_last = Signal()
        wb_masks = Signal(self._mask_bits)
        wb_state = Signal(self._pheno_row)
        wb_changed = Signal()
        m.d.sync += [
            wb_valid.eq(lanes[0].out_valid),
            Cat(wb_addr, wb_last, wb_masks).eq(out_tag),
            wb_changed.eq(~p.signal & Cat(*(lane.changed for lane in lanes)).any()),
        ]
        for l, lane in enumerate(lanes):
            m.d.sync += wb_state[l].eq(lane.next)
        # the lanes' channel contributions: the new sig, or a neuron's input sum
        wb_inp = [None] * L
        if cfg.neuron_activity is NeuronActivity.INPUT:
            wb_inp = Signal(data.ArrayLayout(signed(INP_SUM_BITS), L))
            for l, lane in enumerate(lanes):
                m.d.sync += wb_inp[l].eq(lane.inp_sum)
        for l in range(L):
            m.d.comb += self.wb_act[l].eq(lane_activity(cfg.neuron_activity, wb_state[l], wb_inp[l]))
        done = wb_valid & wb_last
        m.d.comb += [
            ctl.done.eq(done),
            self.pheno_wr.addr.eq(wb_addr),
            self.pheno_wr.data.eq(wb_state),
            self.pheno_wr.en.eq(wb_valid),
            self.wb_valid.eq(wb_valid & p.signal),
            self.wb_masks.eq(wb_masks),
        ]
        with m.If(done):
            m.d.sync += p.active.eq(0)
        return wb_changed

    def _change_detection(self, m, wb_changed):
        """``ctl.changed``: whether any word of the pass changed a cell's type (growth)."""
        ctl = self.ctl
        changed_acc = Signal()
        with m.If(ctl.start):
            m.d.sync += changed_acc.eq(0)
        with m.Elif(wb_changed):
            m.d.sync += changed_acc.eq(1)
        m.d.comb += ctl.changed.eq(changed_acc | wb_changed)
