"""Several modules on one chip: ``ModuleArray(design, modules)``.

``modules`` machines of one ``machine.Design``, each with its own memories, behind one
command stream; the same ports as a ``Machine`` (``cmd``, ``rsp``, ``busy``, ``done``), so
what is built for a machine's ports (the serial link, the Verilator harness) takes either.

- ``MODULE k`` (``machine.protocol``) is answered by the array itself: the following commands
  go to module ``k`` (acknowledge ``OP_MODULE << 24 | K``); a ``k`` of ``K`` or more is
  refused (``OP_ERROR << 24 | K << 8 | OP_MODULE``) and changes nothing.  Module 0 is
  selected after reset.
- Every other command word and its data words (``machine.protocol.data_words``) go to the
  selected module unchanged and in the same cycles as they would to a lone machine, so each
  module's cycle counts (its STATUS) are those of the timing model.
- Responses leave in the order of the commands: a queue (``order``, ``order_depth``
  entries) records which module answers each accepted command (or that the array answers
  a MODULE itself), and its head passes that module's response packet through, up to its
  ``last`` word.  So a host may send a SIGNAL to module 0, ``MODULE 1`` and a SIGNAL to
  module 1 without waiting: the bursts run at the same time, and the answers still come
  in order.  A command for a module that is still busy waits (``cmd.ready`` low), and so do
  the commands behind it.
- ``resident=True`` adds the resident brain (``hdl.resident.BrainUnit``): BRAIN_TABLE,
  BRAIN_RUN and BRAIN_STATUS are answered by it, once every earlier command is answered;
  while it runs a command it drives the modules' streams.  Off (the default) the array is
  as before (a plain array answers them as unknown commands).
"""

from amaranth import *
from amaranth.lib import data, wiring
from amaranth.lib.fifo import SyncFIFO

from machine.checks import check_int
from machine.design import Design
from machine.errors import ConfigError

from machine import protocol as proto
from .host_port import machine_port
from .machine import Machine

__all__ = ["ModuleArray"]


class ModuleArray(wiring.Component):
    """``modules`` machines behind one command stream (see the module docstring).

    Parameters
    ----------
    design : ``machine.Design``, the same for every module
    modules : 1..``machine.protocol.MAX_MODULES``
    order_depth : commands accepted but not yet answered, at most (2..1024)
    resident : the resident brain's table and sequencer (``hdl.resident``) beside the routing
    """

    def __new__(cls, design, modules, order_depth=16, resident=False, *, src_loc_at=0):
        modules = proto.check_modules(modules)
        order_depth = check_int(order_depth, "order_depth", 2, 1024)
        if not isinstance(resident, bool):
            raise ConfigError(f"resident must be True or False, not {resident!r}")
        if resident and isinstance(design, Design):   # (a bad design: the machine's message)
            proto.check_resident(design.config, modules)
        machines = [Machine(design) for _ in range(modules)]     # refuses a bad design first
        brain = None
        if resident:
            from .resident import BrainUnit
            brain = BrainUnit(design, modules)
        self = super().__new__(cls, src_loc_at=src_loc_at + 1)
        self._machines = machines
        self._order_depth = order_depth
        self._brain = brain
        return self

    def __init__(self, design, modules, order_depth=16, resident=False, *, src_loc_at=0):
        super().__init__(machine_port())

    machines = property(lambda self: list(self._machines))
    modules = property(lambda self: len(self._machines))
    order_depth = property(lambda self: self._order_depth)
    design = property(lambda self: self._machines[0].design)
    config = property(lambda self: self._machines[0].config)
    lanes = property(lambda self: self._machines[0].lanes)
    timing = property(lambda self: self._machines[0].timing)
    resident = property(lambda self: self._brain is not None)
    #: for simulation testbenches: module 0's cycle counter (every module's counts alike)
    cycles = property(lambda self: self._machines[0].cycles)

    def elaborate(self, platform):
        m = Module()
        K = len(self._machines)
        cfg = self.config
        for k, mach in enumerate(self._machines):
            m.submodules[f"module{k}"] = mach
        idx_bits = max(1, (K - 1).bit_length())
        entry = data.StructLayout({"module": unsigned(idx_bits), "local": 1, "ok": 1})
        m.submodules.order = order = SyncFIFO(width=entry.size, depth=self._order_depth)

        # --- commands: the header decides where the command and its data words go -------
        most = max(cfg.n_cells, cfg.n_inputs)
        sel = Signal(idx_bits)                       # the selected module
        left = Signal(range(most + 1))               # data words still to pass on
        header = Signal()
        op = Signal(8)
        arg = Signal(24)
        is_module = Signal()
        arg_ok = Signal()
        n_data = Signal.like(left)
        m.d.comb += [
            header.eq(left == 0),
            op.eq(self.cmd.payload[24:32]),
            arg.eq(self.cmd.payload[:24]),
            is_module.eq(header & (op == proto.OP_MODULE)),
            arg_ok.eq(arg < K),
        ]
        with m.Switch(op):
            for code in (proto.OP_LOAD_GENOTYPE, proto.OP_WRITE_PHENOTYPE, proto.OP_SIGNAL):
                if proto.data_words(cfg, code):
                    with m.Case(code):
                        m.d.comb += n_data.eq(proto.data_words(cfg, code))
            with m.Default():
                m.d.comb += n_data.eq(0)

        target_ready = Signal()
        m.d.comb += target_ready.eq(Array(mach.cmd.ready for mach in self._machines)[sel])
        # a header needs a free entry in the order queue; a data word only its module
        room = Signal()
        m.d.comb += room.eq(~header | order.w_rdy)
        for k, mach in enumerate(self._machines):
            m.d.comb += [
                mach.cmd.payload.eq(self.cmd.payload),
                mach.cmd.valid.eq(self.cmd.valid & ~is_module & (sel == k) & room),
            ]
        m.d.comb += self.cmd.ready.eq(Mux(is_module, order.w_rdy, target_ready & room))
        taken = Signal()
        m.d.comb += taken.eq(self.cmd.valid & self.cmd.ready)
        new_entry = Signal(entry)
        m.d.comb += [
            new_entry.module.eq(Mux(is_module, arg[:idx_bits], sel)),
            new_entry.local.eq(is_module),
            new_entry.ok.eq(arg_ok),
            order.w_data.eq(new_entry.as_value()),
            order.w_en.eq(taken & header),
        ]
        with m.If(taken):
            with m.If(is_module):
                with m.If(arg_ok):
                    m.d.sync += sel.eq(arg[:idx_bits])
            with m.Elif(header):
                m.d.sync += left.eq(n_data)
            with m.Else():
                m.d.sync += left.eq(left - 1)

        # --- responses: the head of the order queue says whose packet comes next --------
        head = Signal(entry)
        m.d.comb += head.as_value().eq(order.r_data)
        ack_ok = Const(proto.OP_MODULE << 24 | K, 32)
        ack_bad = Const(proto.OP_ERROR << 24 | K << 8 | proto.OP_MODULE, 32)
        with m.If(order.r_rdy & head.local):
            m.d.comb += [
                self.rsp.valid.eq(1),
                self.rsp.payload.data.eq(Mux(head.ok, ack_ok, ack_bad)),
                self.rsp.payload.last.eq(1),
                order.r_en.eq(self.rsp.ready),
            ]
        with m.Elif(order.r_rdy):
            with m.Switch(head.module):
                for k, mach in enumerate(self._machines):
                    with m.Case(k):
                        m.d.comb += [
                            self.rsp.valid.eq(mach.rsp.valid),
                            self.rsp.payload.eq(mach.rsp.payload),
                            order.r_en.eq(mach.rsp.valid & self.rsp.ready & mach.rsp.payload.last),
                        ]
        for k, mach in enumerate(self._machines):
            m.d.comb += mach.rsp.ready.eq(order.r_rdy & ~head.local & (head.module == k)
                                          & self.rsp.ready)

        m.d.comb += [
            self.busy.eq(Cat(mach.busy for mach in self._machines).any() | order.r_rdy),
            self.done.eq(Cat(mach.done for mach in self._machines).any()),
        ]
        if self._brain is not None:
            self._resident(m, header, op, taken, order, sel, left)
        return m

    def _resident(self, m, header, op, taken, order, sel, left):
        """The resident brain: a BRAIN_* command word and, while the unit runs a command,
        every word and answer are its own (these assignments override the routing's)."""
        m.submodules.brain = brain = self._brain
        machines = self._machines
        is_brain = Signal()
        own = Signal()
        m.d.comb += [
            is_brain.eq(header & ((op == proto.OP_BRAIN_TABLE) | (op == proto.OP_BRAIN_RUN)
                                  | (op == proto.OP_BRAIN_STATUS))),
            own.eq(brain.active | is_brain),
            brain.can_start.eq(~order.r_rdy & ~Cat(mach.busy for mach in machines).any()),
            brain.cmd.payload.eq(self.cmd.payload),
            brain.cmd.valid.eq(self.cmd.valid & own),
            brain.rsp.ready.eq(self.rsp.ready),
            brain.m_ready.eq(Cat(mach.cmd.ready for mach in machines)),
            brain.r_valid.eq(Cat(mach.rsp.valid for mach in machines)),
            brain.r_last.eq(Cat(mach.rsp.payload.last for mach in machines)),
            brain.r_data.eq(Array(mach.rsp.payload.data for mach in machines)[brain.cur]),
            self.busy.eq(Cat(mach.busy for mach in machines).any() | order.r_rdy | brain.active),
        ]
        with m.If(own):
            m.d.comb += [self.cmd.ready.eq(brain.cmd.ready), order.w_en.eq(0)]
            m.d.comb += [mach.cmd.valid.eq(0) for mach in machines]
            with m.If(taken):                      # its data words change no selection
                m.d.sync += [sel.eq(sel), left.eq(left)]
        with m.If(brain.active):
            m.d.comb += [self.rsp.valid.eq(brain.rsp.valid), self.rsp.payload.eq(brain.rsp.payload),
                         order.r_en.eq(0), self.done.eq(brain.done)]
            for k, mach in enumerate(machines):
                m.d.comb += [mach.cmd.valid.eq(brain.m_valid[k]), mach.cmd.payload.eq(brain.m_payload),
                             mach.rsp.ready.eq(brain.r_ready[k])]
