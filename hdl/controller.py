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

from machine.checks import check_int
from machine.phenotype import word_bits

from machine import protocol as proto
from .host_port import host_streams
from .io import IOControl
from .sweep import SweepControl

__all__ = ["Controller", "check_counter_init"]


def check_counter_init(counter_init):
    """The test-only preset of the cycle counter: an integer in 0..2**48 - 1."""
    return check_int(counter_init, "counter_init", 0, (1 << proto.CYCLE_BITS) - 1)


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

    ``counter_init`` (test-only) is the cycle counter's value after reset, so that a
    simulation reaches STATUS's upper halves (2**32 cycles and more) in a few cycles; the
    default 0 builds the shipped machine (the same Verilog).
    """

    def __init__(self, design, pheno_row, geno_row, *, counter_init=0):
        config, lanes = design.config, design.lanes
        self._counter_init = check_counter_init(counter_init)
        self._design = design
        self._config = config
        self._lanes = lanes
        self._words = config.n_cells // lanes
        aw = ceil_log2(self._words)
        super().__init__({
            **host_streams(),
            "busy": Out(1),
            "done": Out(1),
            "cycles": Out(proto.CYCLE_BITS, init=self._counter_init),
            "sweep": Out(SweepControl()),
            "io": Out(IOControl(config)),
            "geno_wr": In(WritePort.Signature(addr_width=aw, shape=geno_row)),
            "pheno_rd": In(ReadPort.Signature(addr_width=aw, shape=pheno_row)),
            "pheno_wr": In(WritePort.Signature(addr_width=aw, shape=pheno_row)),
        })

    _seg_bits = property(lambda self: self._config.preset.segment_bits)     # a genotype word
    _st_bits = property(lambda self: word_bits(self._config.preset.acc_bits))  # a state word
    _buf_bits = property(lambda self: max(self._seg_bits, self._st_bits))

    def elaborate(self, platform):
        m = Module()
        m.d.sync += self.cycles.eq(self.cycles + 1)
        # a read port's enable defaults to 1: hold the read data unless a state reads.  The
        # memories' addresses are registers, whatever the state (only the enables depend on
        # the state), so that no state logic lies on a block RAM's address path.
        m.d.comb += self.pheno_rd.en.eq(0)
        s = self._registers(m)
        self._response_register(m, s)
        self._emit_table(m, s)
        with m.FSM() as fsm:
            self._accept(m, s)
            self._load_write(m, s)
            self._read_phenotype(m, s)
            self._grow(m, s)
            self._signal(m, s)
            self._emit_ack(m, s)
        self._busy_waits(m, s, fsm)
        return m

    def _registers(self, m):
        """The command's registers, the cycle and wait counts, the growth state."""
        cfg = self._config
        N = cfg.n_cells
        s = _Shared(m, self)
        s.opcode = Signal(8)
        s.arg = Signal(24)
        s.count = Signal(range(max(N, proto.INFO_WORDS, cfg.n_channels, cfg.n_inputs, 1) + 1))
        s.lane = Signal(range(self._lanes))
        s.word = Signal(range(self._words + 1))
        s.buf = Signal(data.ArrayLayout(unsigned(self._buf_bits), max(self._lanes - 1, 1)))
        s.ack_word = Signal(32)
        s.rd_row = Signal(self.pheno_rd.data.shape(), reset_less=True)
        s.rd_addr = Signal(range(max(self._words, 2)))
        s.status_cycles = Signal(proto.CYCLE_BITS)
        # the cycle counter when the last command word was accepted and when done last rose,
        # and (for STATUS) those of the command before the STATUS
        s.acc_cycles = Signal(proto.CYCLE_BITS)
        s.done_cycles = Signal(proto.CYCLE_BITS)
        s.prev_acc = Signal(proto.CYCLE_BITS)
        s.prev_done = Signal(proto.CYCLE_BITS)
        # cycles of the running command spent waiting on the host (a data word not offered,
        # a response word not taken): done - accepted - waits is what the timing model
        # predicts for any host, however slow its link
        s.waits = Signal(32)
        s.done_waits = Signal(32)
        s.prev_waits = Signal(32)
        s.wait_now = Signal()

        # growth state and results
        s.g_tick = Signal(16)
        s.g_tick1 = Signal(16)          # g_tick + 1 from GROW_START on: no adder after done
        s.g_phase = Signal(range(max(cfg.preset.growth_period, 2)))
        s.g_chg = Signal()
        s.g_ticks = Signal(16)
        s.g_at_limit = Signal()         # the tick now running is the last one allowed
        s.g_stable = Signal()
        s.grown = Signal()
        s.steps = Signal(16)
        return s

    def _response_register(self, m, s):
        """The response stream's output register: ``can_emit``, and ``valid`` cleared when
        the word is taken (``s.emit`` loads it)."""
        rsp = self.rsp
        s.can_emit = Signal()
        m.d.comb += s.can_emit.eq(~rsp.valid | rsp.ready)
        m.d.sync += self.done.eq(0)
        with m.If(rsp.valid & rsp.ready):
            m.d.sync += rsp.valid.eq(0)

    def _emit_table(self, m, s):
        """The response words of the EMIT commands (READ_OUTPUTS, STATUS, INFO, an unknown
        opcode's error): ``n_emit``, ``emit_word`` (word ``count``) and ``emit_ack``."""
        C = self._config.n_channels
        count = s.count
        s.n_emit = Signal(range(max(C, proto.INFO_WORDS, proto.STATUS_WORDS) + 1))
        s.emit_word = Signal(32)
        s.emit_ack = Signal(32)
        info = proto.info_words(self._design)
        # (and the phenotype read address, a register of its own: see _read_phenotype)
        m.d.comb += [self.io.chan_index.eq(count), self.pheno_rd.addr.eq(s.rd_addr)]
        with m.Switch(s.opcode):
            with m.Case(proto.OP_READ_OUTPUTS):
                m.d.comb += [s.n_emit.eq(C), s.emit_word.eq(self.io.chan_value),
                             s.emit_ack.eq(_ack(proto.OP_READ_OUTPUTS))]
            with m.Case(proto.OP_STATUS):
                m.d.comb += [s.n_emit.eq(proto.STATUS_WORDS),
                             s.emit_ack.eq(_ack(proto.OP_STATUS))]
                with m.Switch(count):
                    with m.Case(0):
                        m.d.comb += s.emit_word.eq(Cat(s.g_ticks, s.g_stable, s.grown))
                    with m.Case(1):
                        m.d.comb += s.emit_word.eq(s.status_cycles[:32])
                    with m.Case(2):
                        m.d.comb += s.emit_word.eq(s.status_cycles[32:])
                    with m.Case(3):
                        m.d.comb += s.emit_word.eq(s.prev_acc[:32])
                    with m.Case(4):
                        m.d.comb += s.emit_word.eq(s.prev_done[:32])
                    with m.Case(5):
                        m.d.comb += s.emit_word.eq(Cat(s.prev_acc[32:], s.prev_done[32:]))
                    with m.Case(6):
                        m.d.comb += s.emit_word.eq(s.prev_waits)
            with m.Case(proto.OP_INFO):
                m.d.comb += [s.n_emit.eq(proto.INFO_WORDS), s.emit_ack.eq(_ack(proto.OP_INFO))]
                with m.Switch(count):
                    for i, v in enumerate(info):
                        with m.Case(i):
                            m.d.comb += s.emit_word.eq(v)
            with m.Default():
                m.d.comb += [s.n_emit.eq(0), s.emit_ack.eq(Cat(s.opcode, Const(0, 16),
                                                               Const(proto.OP_ERROR, 8)))]

    def _accept(self, m, s):
        """IDLE: accept a command word, latch it and go to the command's first state."""
        cmd = self.cmd
        with m.State("IDLE"):
            m.d.comb += cmd.ready.eq(1)
            with m.If(cmd.valid):
                op = cmd.payload[24:32]
                m.d.sync += [s.opcode.eq(op), s.arg.eq(cmd.payload[:24]), s.count.eq(0),
                             s.lane.eq(0), s.word.eq(0), s.rd_addr.eq(0),
                             s.acc_cycles.eq(self.cycles), s.waits.eq(0)]
                with m.Switch(op):
                    with m.Case(proto.OP_LOAD_GENOTYPE):
                        m.next = "LOAD"
                    with m.Case(proto.OP_WRITE_PHENOTYPE):
                        m.next = "WRITE"
                    with m.Case(proto.OP_READ_PHENOTYPE):
                        m.next = "READ_FETCH"
                    with m.Case(proto.OP_GROW):
                        m.d.sync += [s.g_tick.eq(0), s.g_phase.eq(0), s.g_chg.eq(0),
                                     s.grown.eq(0)]
                        m.next = "GROW_START"
                    with m.Case(proto.OP_SIGNAL):
                        m.d.comb += self.io.clear.eq(1)
                        m.d.sync += s.steps.eq(cmd.payload[:16])
                        m.next = "SIG_DRIVES" if self._config.n_inputs else "SIG_START"
                    with m.Case(proto.OP_STATUS):
                        # (a STATUS may be accepted in the very cycle done is high)
                        m.d.sync += [s.status_cycles.eq(self.cycles),
                                     s.prev_acc.eq(s.acc_cycles), s.prev_done.eq(s.done_cycles),
                                     s.prev_waits.eq(s.done_waits)]
                        m.next = "EMIT"
                    with m.Default():
                        m.next = "EMIT"

    def _load_write(self, m, s):
        """LOAD, WRITE: the data words into the genotype / phenotype memory, a row of ``L``
        words at a time."""
        cmd = self.cmd
        L, N = self._lanes, self._config.n_cells
        lane, word, count = s.lane, s.word, s.count
        for state, port, bits, op in (
                ("LOAD", self.geno_wr, self._seg_bits, proto.OP_LOAD_GENOTYPE),
                ("WRITE", self.pheno_wr, self._st_bits, proto.OP_WRITE_PHENOTYPE)):
            with m.State(state):
                m.d.comb += [cmd.ready.eq(1), s.wait_now.eq(~cmd.valid)]
                m.d.comb += [port.addr.eq(word), port.data.eq(s.pack_row(bits, cmd.payload))]
                with m.If(cmd.valid):
                    m.d.comb += port.en.eq(lane == L - 1)
                    if L > 1:
                        with m.Switch(lane):
                            for l in range(L - 1):
                                with m.Case(l):
                                    m.d.sync += s.buf[l].eq(cmd.payload[:self._buf_bits])
                    with m.If(lane == L - 1):
                        m.d.sync += [lane.eq(0), word.eq(word + 1)]
                    with m.Else():
                        m.d.sync += lane.eq(lane + 1)
                    m.d.sync += count.eq(count + 1)
                    with m.If(count == N - 1):
                        if op == proto.OP_LOAD_GENOTYPE:
                            m.d.sync += s.grown.eq(0)
                        s.finish(_ack(op))

    def _read_phenotype(self, m, s):
        """READ_FETCH, READ_FETCH2, READ_EMIT: the phenotype memory read row by row, emitted
        word by word."""
        # A two-stage read pipeline, so that the memory's read data (a block RAM's slow
        # output) goes straight into a register (``rd_row``): the memory holds the next row
        # while ``rd_row`` is emitted lane by lane; both move on when the row's last lane is
        # emitted (the read port holds its data while its enable is low, so a host that
        # holds rsp.ready low loses nothing).  The read address is a register of its own
        # (rd_addr), so that nothing but a multiplexer lies between a register and the
        # memory's address input.
        L, N, W = self._lanes, self._config.n_cells, self._words
        rd = self.pheno_rd
        rd_row, rd_addr = s.rd_row, s.rd_addr
        with m.State("READ_FETCH"):
            m.d.comb += rd.en.eq(1)
            m.d.sync += rd_addr.eq(1 if W > 1 else 0)
            m.next = "READ_FETCH2"

        with m.State("READ_FETCH2"):
            m.d.sync += [rd_row.eq(rd.data), rd_addr.eq(Mux(rd_addr == W - 1, 0, rd_addr + 1))]
            m.d.comb += rd.en.eq(1)
            m.next = "READ_EMIT"

        with m.State("READ_EMIT"):
            m.d.comb += s.wait_now.eq(~s.can_emit)
            with m.If(s.can_emit):
                # rd_row shifts down by one cell per word emitted: lane 0 is the next
                # (no L-to-1 multiplexer before the response register)
                s.emit(rd_row[0].as_value(), 0)
                m.d.sync += s.count.eq(s.count + 1)
                with m.If(s.lane == L - 1):
                    m.d.sync += [s.lane.eq(0), s.word.eq(s.word + 1), rd_row.eq(rd.data),
                                 rd_addr.eq(Mux(rd_addr == W - 1, 0, rd_addr + 1))]
                    m.d.comb += rd.en.eq(1)
                with m.Else():
                    m.d.sync += [s.lane.eq(s.lane + 1),
                                 rd_row.as_value().eq(rd_row.as_value() >> self._st_bits)]
                with m.If(s.count == N - 1):
                    m.d.sync += s.ack_word.eq(_ack(proto.OP_READ_PHENOTYPE))
                    m.next = "ACK"

    def _grow(self, m, s):
        """GROW_START, GROW_WAIT: one sweep pass per growth tick, until stable or at the
        tick limit."""
        cfg = self._config
        preset = cfg.preset
        period = preset.growth_period
        sched_a = Const(sum(1 << i for i, (a, _) in enumerate(preset.growth_schedule) if a), period)
        sched_d = Const(sum(1 << i for i, (_, d) in enumerate(preset.growth_schedule) if d), period)
        g_tick, g_phase = s.g_tick, s.g_phase
        with m.State("GROW_START"):
            m.d.sync += [s.g_at_limit.eq(g_tick == cfg.max_growth_ticks - 1),
                         s.g_tick1.eq(g_tick + 1)]
            m.d.comb += [
                self.sweep.start.eq(1), self.sweep.signal.eq(0),
                self.sweep.init.eq(g_tick == 0),
                self.sweep.tick_a.eq(sched_a.bit_select(g_phase, 1)),
                self.sweep.tick_d.eq(sched_d.bit_select(g_phase, 1)),
            ]
            m.next = "GROW_WAIT"

        with m.State("GROW_WAIT"):
            with m.If(self.sweep.done):
                t1 = s.g_tick1
                chg1 = s.g_chg | self.sweep.changed
                boundary = g_phase == period - 1
                stable_now = Signal()
                m.d.comb += stable_now.eq(boundary & ~chg1)
                m.d.sync += [
                    g_tick.eq(t1),
                    g_phase.eq(Mux(boundary, 0, g_phase + 1)),
                    s.g_chg.eq(~boundary & chg1),
                ]
                with m.If(stable_now | s.g_at_limit):
                    m.d.sync += [s.g_ticks.eq(t1), s.g_stable.eq(stable_now), s.grown.eq(1)]
                    s.finish(_ack(proto.OP_GROW, Cat(t1[:16], stable_now)))
                with m.Else():
                    m.next = "GROW_START"

    def _signal(self, m, s):
        """SIG_DRIVES, SIG_START, SIG_WAIT: the input drives from the data words, then one
        sweep pass per signaling step."""
        cmd = self.cmd
        n_in = self._config.n_inputs
        with m.State("SIG_DRIVES"):
            m.d.comb += [cmd.ready.eq(1), s.wait_now.eq(~cmd.valid)]
            with m.If(cmd.valid):
                m.d.comb += [self.io.set.eq(1), self.io.set_index.eq(s.count),
                             self.io.set_value.eq(cmd.payload)]
                m.d.sync += s.count.eq(s.count + 1)
                with m.If(s.count == n_in - 1):
                    m.next = "SIG_START"

        with m.State("SIG_START"):
            with m.If(s.steps == 0):
                s.finish(_ack(proto.OP_SIGNAL, s.arg[:16]))
            with m.Else():
                m.d.comb += [self.sweep.start.eq(1), self.sweep.signal.eq(1)]
                m.next = "SIG_WAIT"

        with m.State("SIG_WAIT"):
            with m.If(self.sweep.done):
                m.d.sync += s.steps.eq(s.steps - 1)
                with m.If(s.steps == 1):
                    s.finish(_ack(proto.OP_SIGNAL, s.arg[:16]))
                with m.Else():
                    m.next = "SIG_START"

    def _emit_ack(self, m, s):
        """EMIT: the table's words, then its acknowledge; ACK: a pending acknowledge."""
        with m.State("EMIT"):
            m.d.comb += s.wait_now.eq(~s.can_emit)
            with m.If(s.can_emit):
                with m.If(s.count < s.n_emit):
                    s.emit(s.emit_word, 0)
                    m.d.sync += s.count.eq(s.count + 1)
                with m.Else():
                    s.emit(s.emit_ack, 1)
                    m.next = "IDLE"

        with m.State("ACK"):
            m.d.comb += s.wait_now.eq(~s.can_emit)
            with m.If(s.can_emit):
                s.emit(s.ack_word, 1)
                m.next = "IDLE"

    def _busy_waits(self, m, s, fsm):
        """``busy``, and the count of the command's cycles spent waiting on the host."""
        # latched in the cycle done is high (from registers only: no state logic, no adder)
        m.d.comb += self.busy.eq(~fsm.ongoing("IDLE"))
        with m.If(self.busy & s.wait_now):
            m.d.sync += s.waits.eq(s.waits + 1)


def _ack(op, result=0):
    """The acknowledge word of opcode ``op`` with a 24-bit ``result``."""
    return Cat(Const(0, 24) | result, Const(op, 8))


class _Shared:
    """What the stages of one ``Controller`` elaboration share: its registers (attributes)
    and the helpers that load the response register."""

    def __init__(self, m, ctrl):
        self._m, self._ctrl = m, ctrl

    def emit(self, value, last):
        """Load the response register; with ``last`` (the acknowledge), also ``done``."""
        m, c = self._m, self._ctrl
        m.d.sync += [c.rsp.payload.data.eq(value), c.rsp.payload.last.eq(last),
                     c.rsp.valid.eq(1)]
        if last:
            m.d.sync += [c.done.eq(1), self.done_cycles.eq(c.cycles + 1),
                         self.done_waits.eq(self.waits)]

    def finish(self, ack):
        """Issue the acknowledge now if the output register is free, else wait in ACK."""
        m = self._m
        with m.If(self.can_emit):
            self.emit(ack, 1)
            m.next = "IDLE"
        with m.Else():
            m.d.comb += self.wait_now.eq(1)
            m.d.sync += self.ack_word.eq(ack)
            m.next = "ACK"

    def pack_row(self, value_bits, current):
        """The memory row: lanes 0..L-2 from ``buf``, lane L-1 the current word."""
        L = self._ctrl._lanes
        parts = [self.buf[l][:value_bits] for l in range(L - 1)]
        return Cat(*parts, current[:value_bits])
