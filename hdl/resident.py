"""A resident brain: the connection table on the chip, brain steps without the host.

``BrainUnit(design, modules)`` sits inside a resident module array
(``hdl.modules.ModuleArray(design, K, resident=True)``) beside its command routing.  It
answers two commands of ``machine.protocol`` itself:

- ``BRAIN_TABLE`` (argument ``E``, the external inputs): a data word with the signaling
  steps ``s`` of a brain step, then one entry word per input cell of every module (entry
  ``k * n_in + i``: module ``k``'s input cell ``i``), each ``kind | level << 8 | source << 16``
  (``machine.protocol.brain_entry``).  Checked word by word; a bad one refuses the table
  (``OP_ERROR << 24 | index << 8 | OP_BRAIN_TABLE``).  A good table zeroes the previous
  channel values: the next brain step is a brain's step 0.
- ``BRAIN_RUN n``: ``n`` brain steps, each taking ``E`` external drive words from the host,
  then, for every module in turn, sending it a SIGNAL of ``s`` steps whose drives it
  computes from the table and the previous step's channel values (spike: ``level`` if the
  value is above 0; clamp: the value clamped to ``0..drive_max``; external: the host's
  drive; none: 0), so the modules' bursts overlap; then every module's READ_OUTPUTS, whose
  sums it keeps as the values the next step's drives come from; then it streams those
  values to the host (``K * C`` words a brain step, module by module).  The acknowledge
  ``OP_BRAIN_RUN << 24 | n`` ends the run.
- ``BRAIN_STATUS``: the cycle counter now, and when the last BRAIN_TABLE or BRAIN_RUN was
  accepted, when its ``done`` rose and the cycles it waited on the host
  (``machine.protocol.BRAIN_STATUS_WORDS``).  The host takes part in a brain step only
  while every module is idle (its drives first, the values last), so each cycle it keeps
  the unit waiting delays the step by exactly one: ``done - accepted - waits`` is the
  timing model's count however slow the host's link (a serial line).

The unit drives the modules' command and response streams only while it runs a command
(``active``); it starts one only when every earlier command has been answered
(``can_start``).  ``machine.timing`` gives both commands' cycles.
"""

from amaranth import *
from amaranth.lib import stream, wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out

from machine import protocol as proto
from .host_port import RSP_LAYOUT

__all__ = ["BrainUnit"]


def _cmd(op, arg=0):
    return Const(proto.command_word(op, arg), 32)


class BrainUnit(wiring.Component):
    """The resident brain's table, values and sequencer (see the module docstring).

    Members
    -------
    cmd : In(stream of words)      the array's commands: a BRAIN_* word, then its data words
    rsp : Out(stream of RSP_LAYOUT)  the answers while ``active``
    can_start : In(1)              no command outstanding (every module idle, answered)
    active, done : Out(1)          running a command; its acknowledge is valid (first cycle)
    m_payload, m_valid, m_ready    words to the modules (module ``k`` takes it on ``m_valid[k]``)
    r_valid, r_last : In(K)        each module's response stream; ``r_data`` is module ``cur``'s
    r_ready : Out(K)
    cur : Out(range(K))            the module being read out
    """

    def __init__(self, design, modules):
        cfg = design.config
        self._config = cfg
        self._modules = K = proto.check_resident(cfg, modules)
        self._chan_bits = proto.channel_bits(cfg)
        super().__init__({
            "cmd": In(stream.Signature(proto.WORD_BITS)),
            "rsp": Out(stream.Signature(RSP_LAYOUT)),
            "can_start": In(1),
            "active": Out(1),
            "done": Out(1),
            "m_payload": Out(proto.WORD_BITS),
            "m_valid": Out(K),
            "m_ready": In(K),
            "r_valid": In(K),
            "r_last": In(K),
            "r_data": In(proto.WORD_BITS),
            "r_ready": Out(K),
            "cur": Out(range(K)),
        })

    def elaborate(self, platform):
        m = Module()
        cfg, K = self._config, self._modules
        n_in, C, db = cfg.n_inputs, cfg.n_channels, cfg.drive_bits
        J, KC = K * n_in, K * C
        cmd, rsp = self.cmd, self.rsp

        # the table (one entry per module input cell), the previous step's channel values
        # and this step's external drives
        m.submodules.table = tab = Memory(shape=proto.ENTRY_BITS, depth=max(J, 1), init=[])
        m.submodules.values = vals = Memory(shape=signed(self._chan_bits), depth=max(KC, 1), init=[])
        m.submodules.external = ext = Memory(shape=unsigned(db), depth=max(J, 1), init=[])
        tab_wr, tab_rd = tab.write_port(), tab.read_port(domain="comb")
        val_wr, val_rd = vals.write_port(), vals.read_port(domain="comb")
        ext_wr, ext_rd = ext.write_port(), ext.read_port(domain="comb")

        # the cycle counter (cycles since reset, as every machine's) and the last
        # BRAIN_TABLE / BRAIN_RUN's accept and done cycles and waits (BRAIN_STATUS)
        cycles = Signal(proto.CYCLE_BITS)
        m.d.sync += cycles.eq(cycles + 1)
        acc_cycles = Signal(proto.CYCLE_BITS)
        done_cycles = Signal(proto.CYCLE_BITS)
        status_cycles = Signal(proto.CYCLE_BITS)
        waits = Signal(32)
        wait_now = Signal()
        with m.If(wait_now):
            m.d.sync += waits.eq(waits + 1)
        status_words = Array([status_cycles[:32], status_cycles[32:],
                              acc_cycles[:32], done_cycles[:32],
                              Cat(acc_cycles[32:], done_cycles[32:]), waits])
        w = Signal(range(proto.BRAIN_STATUS_WORDS))

        steps = Signal(16)                 # signaling steps of a brain step
        n_ext = Signal(16)                 # E: external drives a brain step
        table_ok = Signal()
        fresh = Signal()                   # no brain step since the table: values read as 0
        left = Signal(24)                  # brain steps still to run (this one included)
        run_arg = Signal(24)
        j = Signal(range(J + 1))           # table entry (load, dispatch)
        e = Signal(16)                     # external drive of this step
        i = Signal(range(n_in + 1))        # word of a module's SIGNAL: 0 the command, then drives
        k = self.cur                       # module
        va = Signal(range(KC + 1))         # value being written back
        sums = Signal()                    # SUMS: module k's sums are taken
        bad = Signal()
        bad_at = Signal(16)
        ack = Signal(32)

        # --- a drive from the table entry j ---------------------------------------------
        word = tab_rd.data
        kind, level, source = word[0:2], word[8:16], word[16:32]
        value = Signal(signed(self._chan_bits))
        drive = Signal(db)
        m.d.comb += [tab_rd.addr.eq(j), val_rd.addr.eq(source), ext_rd.addr.eq(source),
                     value.eq(Mux(fresh, 0, val_rd.data))]
        with m.Switch(kind):
            with m.Case(proto.Feed.SPIKE):
                m.d.comb += drive.eq(Mux(value > 0, level, 0))
            with m.Case(proto.Feed.CLAMP):
                m.d.comb += drive.eq(Mux(value < 0, 0, Mux(value > cfg.drive_max, cfg.drive_max,
                                                           value[:db])))
            with m.Case(proto.Feed.EXTERNAL):
                m.d.comb += drive.eq(ext_rd.data)

        # --- an entry word's check (BRAIN_TABLE) ----------------------------------------
        c_kind, c_level, c_src = cmd.payload[0:2], cmd.payload[8:16], cmd.payload[16:32]
        entry_bad = Signal()
        m.d.comb += entry_bad.eq(
            ((c_kind == proto.Feed.SPIKE) & ((c_level > cfg.drive_max) | (c_src >= KC)))
            | ((c_kind == proto.Feed.CLAMP) & (c_src >= KC))
            | ((c_kind == proto.Feed.EXTERNAL) & (c_src >= n_ext)))

        # --- the modules' streams: acknowledges dropped, module cur's sums passed on ------
        r_valid, r_last = self.r_valid.bit_select(k, 1), self.r_last.bit_select(k, 1)
        m.d.sync += self.done.eq(0)

        def to_ack(word, timed=True):
            """The acknowledge next; ``timed``: of a BRAIN_TABLE or BRAIN_RUN, whose done
            cycle BRAIN_STATUS reports."""
            m.d.sync += [ack.eq(word), self.done.eq(1)]
            if timed:
                m.d.sync += done_cycles.eq(cycles + 1)
            m.next = "ACK"

        def begin_step():
            """The next brain step's first state (from a run's start or a step's end)."""
            with m.If(n_ext != 0):
                m.next = "EXT"
            with m.Elif(table_ok):
                m.next = "DISPATCH"
            with m.Else():
                to_ack(_cmd(proto.OP_ERROR, proto.OP_BRAIN_RUN).value)

        def end_step():
            """After a step's values (or a refused step's drives)."""
            m.d.sync += left.eq(left - 1)
            with m.If(left == 1):
                with m.If(table_ok):
                    to_ack(Cat(run_arg, Const(proto.OP_BRAIN_RUN, 8)))
                with m.Else():
                    to_ack(_cmd(proto.OP_ERROR, proto.OP_BRAIN_RUN).value)
            with m.Else():
                begin_step()

        with m.FSM() as fsm:
            with m.State("IDLE"):
                m.d.comb += cmd.ready.eq(self.can_start)
                with m.If(cmd.valid & self.can_start):
                    arg, op = cmd.payload[:24], cmd.payload[24:32]
                    m.d.sync += [j.eq(0), e.eq(0), i.eq(0), k.eq(0), va.eq(0), w.eq(0)]
                    with m.If(op != proto.OP_BRAIN_STATUS):
                        m.d.sync += [acc_cycles.eq(cycles), waits.eq(0)]
                    with m.If(op == proto.OP_BRAIN_STATUS):
                        m.d.sync += status_cycles.eq(cycles)
                        m.next = "STATUS"
                    with m.Elif(op == proto.OP_BRAIN_TABLE):
                        too_many = arg[:16] > J
                        m.d.sync += [n_ext.eq(arg[:16]), table_ok.eq(0), bad.eq(too_many),
                                     bad_at.eq(Mux(too_many, 0xFFFF, 0))]
                        m.next = "STEPS"
                    with m.Else():                          # BRAIN_RUN
                        m.d.sync += [left.eq(arg), run_arg.eq(arg)]
                        with m.If(arg == 0):
                            to_ack(_cmd(proto.OP_BRAIN_RUN, 0).value)
                        with m.Else():
                            begin_step()

            with m.State("STATUS"):
                m.d.comb += [rsp.valid.eq(1), rsp.payload.data.eq(status_words[w])]
                with m.If(rsp.ready):
                    m.d.sync += w.eq(w + 1)
                    with m.If(w == proto.BRAIN_STATUS_WORDS - 1):
                        to_ack(_cmd(proto.OP_BRAIN_STATUS).value, timed=False)

            with m.State("STEPS"):
                m.d.comb += [cmd.ready.eq(1), wait_now.eq(~cmd.valid)]
                with m.If(cmd.valid):
                    zero = cmd.payload[:16] == 0
                    m.d.sync += steps.eq(cmd.payload[:16])
                    with m.If(zero & ~bad):
                        m.d.sync += [bad.eq(1), bad_at.eq(0)]
                    if J:
                        m.next = "ENTRIES"
                    else:
                        self._table_done(m, to_ack, bad | zero, bad_at, table_ok, fresh)

            with m.State("ENTRIES"):
                m.d.comb += [cmd.ready.eq(1), wait_now.eq(~cmd.valid),
                             tab_wr.addr.eq(j), tab_wr.data.eq(cmd.payload)]
                with m.If(cmd.valid):
                    m.d.comb += tab_wr.en.eq(1)
                    m.d.sync += j.eq(j + 1)
                    first = Signal(16)
                    m.d.comb += first.eq(Mux(bad, bad_at, j + 1))
                    with m.If(entry_bad & ~bad):
                        m.d.sync += [bad.eq(1), bad_at.eq(j + 1)]
                    with m.If(j == J - 1):
                        self._table_done(m, to_ack, bad | entry_bad, first, table_ok, fresh)

            with m.State("EXT"):
                m.d.comb += [cmd.ready.eq(1), wait_now.eq(~cmd.valid),
                             ext_wr.addr.eq(e), ext_wr.data.eq(cmd.payload[:db])]
                with m.If(cmd.valid):
                    m.d.comb += ext_wr.en.eq(1)
                    m.d.sync += e.eq(e + 1)
                    with m.If(e == n_ext - 1):
                        m.d.sync += e.eq(0)
                        with m.If(table_ok):
                            m.next = "DISPATCH"
                        with m.Else():                     # a refused run takes its words
                            end_step()

            with m.State("DISPATCH"):
                m.d.comb += [self.m_valid.eq(Const(1, K) << k),
                             self.m_payload.eq(Mux(i == 0, _cmd(proto.OP_SIGNAL) | steps, drive))]
                with m.If(self.m_ready.bit_select(k, 1)):
                    with m.If(i != 0):
                        m.d.sync += j.eq(j + 1)
                    with m.If(i == n_in):
                        m.d.sync += [i.eq(0), k.eq(Mux(k == K - 1, 0, k + 1))]
                        with m.If(k == K - 1):
                            m.next = "READ"
                    with m.Else():
                        m.d.sync += i.eq(i + 1)

            with m.State("READ"):
                m.d.comb += [self.m_valid.eq(Const(1, K) << k),
                             self.m_payload.eq(_cmd(proto.OP_READ_OUTPUTS))]
                with m.If(self.m_ready.bit_select(k, 1)):
                    m.next = "SUMS"

            with m.State("SUMS"):
                # module k's sums into the values, at full rate (the host waits for OUT)
                m.d.comb += [sums.eq(1), val_wr.addr.eq(va), val_wr.data.eq(self.r_data)]
                with m.If(r_valid & ~r_last):
                    m.d.comb += val_wr.en.eq(1)
                    m.d.sync += va.eq(va + 1)
                with m.If(r_valid & r_last):
                    with m.If(k == K - 1):
                        m.d.sync += [k.eq(0), j.eq(0), va.eq(0), fresh.eq(0)]
                        if KC:
                            m.next = "OUT"
                        else:
                            end_step()
                    with m.Else():
                        m.d.sync += k.eq(k + 1)
                        m.next = "READ"

            with m.State("OUT"):
                # every module idle: the step's values to the host, one a cycle it takes
                m.d.comb += [rsp.valid.eq(1), rsp.payload.data.eq(val_rd.data),
                             val_rd.addr.eq(va), wait_now.eq(~rsp.ready)]
                with m.If(rsp.ready):
                    m.d.sync += va.eq(va + 1)
                    with m.If(va == KC - 1):
                        m.d.sync += va.eq(0)
                        end_step()

            with m.State("ACK"):
                m.d.comb += [rsp.valid.eq(1), rsp.payload.data.eq(ack),
                             rsp.payload.last.eq(1)]
                with m.If(rsp.ready):
                    m.next = "IDLE"

        m.d.comb += self.active.eq(~fsm.ongoing("IDLE"))
        # acknowledges are dropped whenever they come; module cur's sums taken in SUMS
        m.d.comb += self.r_ready.eq(self.r_last | Mux(sums, Const(1, K) << k, 0))
        return m

    @staticmethod
    def _table_done(m, to_ack, refused, first_bad, table_ok, fresh):
        """BRAIN_TABLE's last data word: the table is taken (values zeroed) or refused."""
        m.d.sync += [table_ok.eq(~refused), fresh.eq(1)]
        with m.If(refused):
            to_ack(Cat(Const(proto.OP_BRAIN_TABLE, 8), first_bad, Const(proto.OP_ERROR, 8)))
        with m.Else():
            to_ack(_cmd(proto.OP_BRAIN_TABLE).value)
