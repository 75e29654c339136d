"""The controller: runs the host's commands (``machine.protocol``) one after another.

It accepts a command word from the ``cmd`` stream, consumes the command's data words,
sequences sweep passes for GROW and SIGNAL, and answers with a response packet on ``rsp``:
data words, then the acknowledge word (``last = 1``).  ``done`` is a one-cycle strobe in the
first cycle the acknowledge is valid; ``busy`` is high from the cycle after a command word
is accepted until the acknowledge has been issued.  The response stream has a one-word
output register, so the host may hold ``rsp.ready`` low: the controller then waits.

Growth: ticks ``0, 1, ...`` run as sweep passes; tick ``t`` uses the preset's schedule entry
``t mod period`` (which of axon/dendrite growth signals are emitted) and tick 0 starts from
the seed state.  After each tick the controller updates the tick count and whether any cell
changed in the current period; at a period boundary with no change growth is stable and
stops, otherwise it stops at ``max_growth_ticks`` (exactly ``emulator.growth.grow``).
"""

from amaranth import *
from amaranth.lib import data, wiring
from amaranth.lib.memory import ReadPort, WritePort
from amaranth.lib.wiring import In, Out
from amaranth.utils import ceil_log2

from machine.phenotype import word_bits

from machine import protocol as proto
from .host_port import host_streams
from .io import IOControl
from .sweep import SweepControl

__all__ = ["Controller"]


class Controller(wiring.Component):
    """Command sequencer and host-interface state machine.

    Members
    -------
    cmd : In(stream.Signature(32))        command and data words from the host
    rsp : Out(stream.Signature(RSP_LAYOUT))   response words to the host
    busy, done : Out(1)
    cycles : Out(48)                      free-running cycle counter (cycles since reset)
    sweep : Out(SweepControl)
    io : Out(IOControl)
    geno_wr : In(WritePort.Signature)     genotype memory (LOAD_GENOTYPE)
    pheno_rd, pheno_wr : In(...)          phenotype memory (READ/WRITE_PHENOTYPE), used only
                                          while the sweep is idle
    """

    def __init__(self, design, pheno_row, geno_row):
        config, lanes = design.config, design.lanes
        self._design = design
        self._config = config
        self._lanes = lanes
        self._words = config.n_cells // lanes
        aw = ceil_log2(self._words)
        super().__init__({
            **host_streams(),
            "busy": Out(1),
            "done": Out(1),
            "cycles": Out(proto.CYCLE_BITS),
            "sweep": Out(SweepControl()),
            "io": Out(IOControl(config)),
            "geno_wr": In(WritePort.Signature(addr_width=aw, shape=geno_row)),
            "pheno_rd": In(ReadPort.Signature(addr_width=aw, shape=pheno_row)),
            "pheno_wr": In(WritePort.Signature(addr_width=aw, shape=pheno_row)),
        })

    def elaborate(self, platform):
        m = Module()
        cfg = self._config
        preset = cfg.preset
        L = self._lanes
        N = cfg.n_cells
        W = self._words
        n_in = cfg.n_inputs
        C = cfg.n_channels
        seg_bits = preset.segment_bits
        st_bits = word_bits(preset.acc_bits)
        period = preset.growth_period
        cmd, rsp = self.cmd, self.rsp

        m.d.sync += self.cycles.eq(self.cycles + 1)
        # a read port's enable defaults to 1: hold the read data unless a state reads.  The
        # memories' addresses are registers, whatever the state (only the enables depend on
        # the state), so that no state logic lies on a block RAM's address path.
        m.d.comb += self.pheno_rd.en.eq(0)

        opcode = Signal(8)
        arg = Signal(24)
        count = Signal(range(max(N, proto.INFO_WORDS, C, n_in, 1) + 1))
        lane = Signal(range(L))
        word = Signal(range(W + 1))
        buf_bits = max(seg_bits, st_bits)
        buf = Signal(data.ArrayLayout(unsigned(buf_bits), max(L - 1, 1)))
        ack_word = Signal(32)
        rd_row = Signal(self.pheno_rd.data.shape(), reset_less=True)
        rd_addr = Signal(range(max(W, 2)))
        status_cycles = Signal(proto.CYCLE_BITS)
        # the cycle counter when the last command word was accepted and when done last rose,
        # and (for STATUS) those of the command before the STATUS
        acc_cycles = Signal(proto.CYCLE_BITS)
        done_cycles = Signal(proto.CYCLE_BITS)
        prev_acc = Signal(proto.CYCLE_BITS)
        prev_done = Signal(proto.CYCLE_BITS)
        # cycles of the running command spent waiting on the host (a data word not offered,
        # a response word not taken): done - accepted - waits is what the timing model
        # predicts for any host, however slow its link
        waits = Signal(32)
        done_waits = Signal(32)
        prev_waits = Signal(32)
        wait_now = Signal()

        # growth state and results
        g_tick = Signal(16)
        g_tick1 = Signal(16)            # g_tick + 1 from GROW_START on: no adder after done
        g_phase = Signal(range(max(period, 2)))
        g_chg = Signal()
        g_ticks = Signal(16)
        g_at_limit = Signal()           # the tick now running is the last one allowed
        g_stable = Signal()
        grown = Signal()
        steps = Signal(16)
        sched_a = Const(sum(1 << i for i, (a, _) in enumerate(preset.growth_schedule) if a), period)
        sched_d = Const(sum(1 << i for i, (_, d) in enumerate(preset.growth_schedule) if d), period)

        # --- response register ----------------------------------------------------------
        can_emit = Signal()
        m.d.comb += can_emit.eq(~rsp.valid | rsp.ready)
        m.d.sync += self.done.eq(0)
        with m.If(rsp.valid & rsp.ready):
            m.d.sync += rsp.valid.eq(0)

        def emit(value, last):
            m.d.sync += [rsp.payload.data.eq(value), rsp.payload.last.eq(last),
                         rsp.valid.eq(1)]
            if last:
                m.d.sync += [self.done.eq(1), done_cycles.eq(self.cycles + 1),
                             done_waits.eq(waits)]

        def finish(ack):
            """Issue the acknowledge now if the output register is free, else wait in ACK."""
            with m.If(can_emit):
                emit(ack, 1)
                m.next = "IDLE"
            with m.Else():
                m.d.comb += wait_now.eq(1)
                m.d.sync += ack_word.eq(ack)
                m.next = "ACK"

        def ack_of(op, result=0):
            return Cat(Const(0, 24) | result, Const(op, 8))

        def pack_row(value_bits, current):
            """The memory row: lanes 0..L-2 from ``buf``, lane L-1 the current word."""
            parts = [buf[l][:value_bits] for l in range(L - 1)]
            return Cat(*parts, current[:value_bits])

        # --- response words of EMIT commands --------------------------------------------
        n_emit = Signal(range(max(C, proto.INFO_WORDS, proto.STATUS_WORDS) + 1))
        emit_word = Signal(32)
        emit_ack = Signal(32)
        info = proto.info_words(self._design)
        m.d.comb += [self.io.chan_index.eq(count), self.pheno_rd.addr.eq(rd_addr)]
        with m.Switch(opcode):
            with m.Case(proto.OP_READ_OUTPUTS):
                m.d.comb += [n_emit.eq(C), emit_word.eq(self.io.chan_value),
                             emit_ack.eq(ack_of(proto.OP_READ_OUTPUTS))]
            with m.Case(proto.OP_STATUS):
                m.d.comb += [n_emit.eq(proto.STATUS_WORDS),
                             emit_ack.eq(ack_of(proto.OP_STATUS))]
                with m.Switch(count):
                    with m.Case(0):
                        m.d.comb += emit_word.eq(Cat(g_ticks, g_stable, grown))
                    with m.Case(1):
                        m.d.comb += emit_word.eq(status_cycles[:32])
                    with m.Case(2):
                        m.d.comb += emit_word.eq(status_cycles[32:])
                    with m.Case(3):
                        m.d.comb += emit_word.eq(prev_acc[:32])
                    with m.Case(4):
                        m.d.comb += emit_word.eq(prev_done[:32])
                    with m.Case(5):
                        m.d.comb += emit_word.eq(Cat(prev_acc[32:], prev_done[32:]))
                    with m.Case(6):
                        m.d.comb += emit_word.eq(prev_waits)
            with m.Case(proto.OP_INFO):
                m.d.comb += [n_emit.eq(proto.INFO_WORDS), emit_ack.eq(ack_of(proto.OP_INFO))]
                with m.Switch(count):
                    for i, v in enumerate(info):
                        with m.Case(i):
                            m.d.comb += emit_word.eq(v)
            with m.Default():
                m.d.comb += [n_emit.eq(0), emit_ack.eq(Cat(opcode, Const(0, 16),
                                                           Const(proto.OP_ERROR, 8)))]

        # --- the command state machine --------------------------------------------------
        with m.FSM() as fsm:
            with m.State("IDLE"):
                m.d.comb += cmd.ready.eq(1)
                with m.If(cmd.valid):
                    op = cmd.payload[24:32]
                    m.d.sync += [opcode.eq(op), arg.eq(cmd.payload[:24]), count.eq(0),
                                 lane.eq(0), word.eq(0), rd_addr.eq(0),
                                 acc_cycles.eq(self.cycles), waits.eq(0)]
                    with m.Switch(op):
                        with m.Case(proto.OP_LOAD_GENOTYPE):
                            m.next = "LOAD"
                        with m.Case(proto.OP_WRITE_PHENOTYPE):
                            m.next = "WRITE"
                        with m.Case(proto.OP_READ_PHENOTYPE):
                            m.next = "READ_FETCH"
                        with m.Case(proto.OP_GROW):
                            m.d.sync += [g_tick.eq(0), g_phase.eq(0), g_chg.eq(0), grown.eq(0)]
                            m.next = "GROW_START"
                        with m.Case(proto.OP_SIGNAL):
                            m.d.comb += self.io.clear.eq(1)
                            m.d.sync += steps.eq(cmd.payload[:16])
                            m.next = "SIG_DRIVES" if n_in else "SIG_START"
                        with m.Case(proto.OP_STATUS):
                            # (a STATUS may be accepted in the very cycle done is high)
                            m.d.sync += [status_cycles.eq(self.cycles), prev_acc.eq(acc_cycles),
                                         prev_done.eq(done_cycles),
                                         prev_waits.eq(done_waits)]
                            m.next = "EMIT"
                        with m.Default():
                            m.next = "EMIT"

            for state, port, bits, op in (("LOAD", self.geno_wr, seg_bits, proto.OP_LOAD_GENOTYPE),
                                          ("WRITE", self.pheno_wr, st_bits, proto.OP_WRITE_PHENOTYPE)):
                with m.State(state):
                    m.d.comb += [cmd.ready.eq(1), wait_now.eq(~cmd.valid)]
                    m.d.comb += [port.addr.eq(word), port.data.eq(pack_row(bits, cmd.payload))]
                    with m.If(cmd.valid):
                        m.d.comb += port.en.eq(lane == L - 1)
                        if L > 1:
                            with m.Switch(lane):
                                for l in range(L - 1):
                                    with m.Case(l):
                                        m.d.sync += buf[l].eq(cmd.payload[:buf_bits])
                        with m.If(lane == L - 1):
                            m.d.sync += [lane.eq(0), word.eq(word + 1)]
                        with m.Else():
                            m.d.sync += lane.eq(lane + 1)
                        m.d.sync += count.eq(count + 1)
                        with m.If(count == N - 1):
                            if op == proto.OP_LOAD_GENOTYPE:
                                m.d.sync += grown.eq(0)
                            finish(ack_of(op))

            # READ_PHENOTYPE: a two-stage read pipeline, so that the memory's read data
            # (a block RAM's slow output) goes straight into a register (``rd_row``): the
            # memory holds the next row while ``rd_row`` is emitted lane by lane; both move
            # on when the row's last lane is emitted (the read port holds its data while
            # its enable is low, so a host that holds rsp.ready low loses nothing).
            # The read address is a register of its own (rd_addr), so that nothing but a
            # multiplexer lies between a register and the memory's address input.
            with m.State("READ_FETCH"):
                m.d.comb += self.pheno_rd.en.eq(1)
                m.d.sync += rd_addr.eq(1 if W > 1 else 0)
                m.next = "READ_FETCH2"

            with m.State("READ_FETCH2"):
                m.d.sync += [rd_row.eq(self.pheno_rd.data), rd_addr.eq(Mux(rd_addr == W - 1, 0, rd_addr + 1))]
                m.d.comb += self.pheno_rd.en.eq(1)
                m.next = "READ_EMIT"

            with m.State("READ_EMIT"):
                m.d.comb += wait_now.eq(~can_emit)
                with m.If(can_emit):
                    # rd_row shifts down by one cell per word emitted: lane 0 is the next
                    # (no L-to-1 multiplexer before the response register)
                    emit(rd_row[0].as_value(), 0)
                    m.d.sync += count.eq(count + 1)
                    with m.If(lane == L - 1):
                        m.d.sync += [lane.eq(0), word.eq(word + 1), rd_row.eq(self.pheno_rd.data),
                                     rd_addr.eq(Mux(rd_addr == W - 1, 0, rd_addr + 1))]
                        m.d.comb += self.pheno_rd.en.eq(1)
                    with m.Else():
                        m.d.sync += [lane.eq(lane + 1),
                                     rd_row.as_value().eq(rd_row.as_value() >> st_bits)]
                    with m.If(count == N - 1):
                        m.d.sync += ack_word.eq(ack_of(proto.OP_READ_PHENOTYPE))
                        m.next = "ACK"

            with m.State("GROW_START"):
                m.d.sync += [g_at_limit.eq(g_tick == cfg.max_growth_ticks - 1),
                             g_tick1.eq(g_tick + 1)]
                m.d.comb += [
                    self.sweep.start.eq(1), self.sweep.signal.eq(0),
                    self.sweep.init.eq(g_tick == 0),
                    self.sweep.tick_a.eq(sched_a.bit_select(g_phase, 1)),
                    self.sweep.tick_d.eq(sched_d.bit_select(g_phase, 1)),
                ]
                m.next = "GROW_WAIT"

            with m.State("GROW_WAIT"):
                with m.If(self.sweep.done):
                    t1 = g_tick1
                    chg1 = g_chg | self.sweep.changed
                    boundary = g_phase == period - 1
                    stable_now = Signal()
                    m.d.comb += stable_now.eq(boundary & ~chg1)
                    m.d.sync += [
                        g_tick.eq(t1),
                        g_phase.eq(Mux(boundary, 0, g_phase + 1)),
                        g_chg.eq(~boundary & chg1),
                    ]
                    with m.If(stable_now | g_at_limit):
                        m.d.sync += [g_ticks.eq(t1), g_stable.eq(stable_now), grown.eq(1)]
                        finish(ack_of(proto.OP_GROW, Cat(t1[:16], stable_now)))
                    with m.Else():
                        m.next = "GROW_START"

            with m.State("SIG_DRIVES"):
                m.d.comb += [cmd.ready.eq(1), wait_now.eq(~cmd.valid)]
                with m.If(cmd.valid):
                    m.d.comb += [self.io.set.eq(1), self.io.set_index.eq(count),
                                 self.io.set_value.eq(cmd.payload)]
                    m.d.sync += count.eq(count + 1)
                    with m.If(count == n_in - 1):
                        m.next = "SIG_START"

            with m.State("SIG_START"):
                with m.If(steps == 0):
                    finish(ack_of(proto.OP_SIGNAL, arg[:16]))
                with m.Else():
                    m.d.comb += [self.sweep.start.eq(1), self.sweep.signal.eq(1)]
                    m.next = "SIG_WAIT"

            with m.State("SIG_WAIT"):
                with m.If(self.sweep.done):
                    m.d.sync += steps.eq(steps - 1)
                    with m.If(steps == 1):
                        finish(ack_of(proto.OP_SIGNAL, arg[:16]))
                    with m.Else():
                        m.next = "SIG_START"

            with m.State("EMIT"):
                m.d.comb += wait_now.eq(~can_emit)
                with m.If(can_emit):
                    with m.If(count < n_emit):
                        emit(emit_word, 0)
                        m.d.sync += count.eq(count + 1)
                    with m.Else():
                        emit(emit_ack, 1)
                        m.next = "IDLE"

            with m.State("ACK"):
                m.d.comb += wait_now.eq(~can_emit)
                with m.If(can_emit):
                    emit(ack_word, 1)
                    m.next = "IDLE"

        # latched in the cycle done is high (from registers only: no state logic, no adder)
        m.d.comb += self.busy.eq(~fsm.ongoing("IDLE"))
        with m.If(self.busy & wait_now):
            m.d.sync += waits.eq(waits + 1)
        return m
