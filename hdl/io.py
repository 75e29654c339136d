"""The I/O unit: input drives for the configured input cells, output-channel sums.

The input cells and the output channels' cells are fixed at elaboration.  The words of the
phenotype memory that hold any of them (``cell // L``) form a small constant table, sorted
in raster order, with one entry per such word: its address and, per lane, a bit mask of the
channels the cell belongs to.  Since a pass visits the words in raster order, a pointer into
that table, rewound at the start of every pass, finds each special word with a single
comparator: at the sweep's ``win_`` stage, when ``io_addr`` equals the current entry's
address, the entry matches and the pointer advances.  A sentinel entry whose address is the
number of words ends the table.

- Drives: a small memory beside the table holds, per entry and lane, the drive of the input
  cell there (0 for a cell that is not an input).  The controller writes drive ``i`` (input
  cells in configuration order) through ``host.set``/``set_index``/``set_value``; a constant
  table maps ``i`` to its entry and lane (a lane-granular write).  A matching entry presents
  its drives to the lanes (registered with the word into the ``cell_`` stage); all other
  words get 0.  The cell rule applies a drive only to a neuron.
- Channels: the matched entry's channel masks (``io_masks``, 0 for any other word) travel
  with the word through the sweep's pipeline, which hands them back at its ``wb_`` stage
  (``wb_masks``) with the word's channel contributions (``wb_act``); each channel
  accumulator adds the contributions of its cells: an axon's or dendrite's new ``sig``, 0
  for a blank, and for a neuron ``+1`` in a step where it fired (``neuron_activity =
  "fired"``) or its signed weighted input sum of the step (``"input"``).  ``host.clear``
  zeroes the sums (at the start of a burst).  Each sum is a signed ``chan_bits``-bit value,
  wide enough for a burst of ``MAX_STEPS`` (65535) steps of every cell of the largest
  channel at +-``cell_burst_max`` (``machine.protocol``).  A channel's adder takes only the lanes where one
  of its cells lies (a balanced tree of them), so a channel of a few cells costs a few
  small adders whatever the lane count.
"""

from amaranth import *
from amaranth.lib import data, wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out

from .cell import tree_sum
from machine.protocol import channel_bits
from .sweep import activity_shape

__all__ = ["IOControl", "IOUnit", "io_table", "channel_bits"]


class IOControl(wiring.Signature):
    """Controller -> I/O unit.

    Members (controller's view)
    ---------------------------
    clear : Out(1)                 zero the channel sums (a burst starts)
    set : Out(1)                   write drive ``set_index`` := ``set_value``
    set_index : Out(range(n_inputs)), set_value : Out(drive_bits)
    chan_index : Out(range(n_channels))
    chan_value : In(signed(chan_bits))   that channel's sum
    """

    def __init__(self, config):
        super().__init__({
            "clear": Out(1),
            "set": Out(1),
            "set_index": Out(range(max(config.n_inputs, 1))),
            "set_value": Out(config.drive_bits),
            "chan_index": Out(range(max(config.n_channels, 1))),
            "chan_value": In(signed(channel_bits(config))),
        })


def io_table(config, lanes):
    """The constant I/O table: ``(entries, input_map)``.

    ``entries``: list of ``(word address, [per-lane channel mask])`` in address order;
    ``input_map``: for each input cell (configuration order), ``(entry, lane)``.
    """
    L = lanes
    C = config.n_channels
    words = {}
    for idx in config.input_indices:
        words.setdefault(int(idx) // L, [0] * L)
    for k in range(C):
        for idx in config.channel_indices(k):
            masks = words.setdefault(int(idx) // L, [0] * L)
            masks[int(idx) % L] |= 1 << k
    order = sorted(words)
    entries = [(w, words[w]) for w in order]
    pos = {w: e for e, w in enumerate(order)}
    input_map = [(pos[int(idx) // L], int(idx) % L) for idx in config.input_indices]
    return entries, input_map


class IOUnit(wiring.Component):
    """Drive lookup and channel accumulation beside the sweep.

    Members
    -------
    start : In(1)                       a pass starts: rewind the table pointer
    io_valid, io_addr : In              the word at the sweep's ``win_`` stage
    io_drive : Out(ArrayLayout(drive_bits, L))   its lanes' drives
    io_masks : Out(L * C)               its channel masks (bit ``l * C + k``: lane l's cell is
                                        in channel k), 0 for a word not in the table
    wb_valid : In(1)                    a signaling result at the ``wb_`` stage
    wb_act : In(ArrayLayout(activity_shape, L))   its lanes' channel contributions
    wb_masks : In(L * C)                the masks that travelled with that word
    host : In(IOControl)                drive writes, clear, channel read-out
    """

    def __init__(self, design):
        config, lanes = design.config, design.lanes
        self._config = config
        self._lanes = lanes
        self._words = config.n_cells // lanes
        self._entries, self._input_map = io_table(config, lanes)
        self._chan_bits = channel_bits(config)
        db = config.drive_bits
        super().__init__({
            "start": In(1),
            "io_valid": In(1),
            "io_addr": In(range(self._words + 1)),
            "io_drive": Out(data.ArrayLayout(unsigned(db), lanes)),
            "io_masks": Out(lanes * config.n_channels),
            "wb_valid": In(1),
            "wb_act": In(data.ArrayLayout(activity_shape(config), lanes)),
            "wb_masks": In(lanes * config.n_channels),
            "host": In(IOControl(config)),
        })

    chan_bits = property(lambda self: self._chan_bits)
    entries = property(lambda self: list(self._entries))

    def elaborate(self, platform):
        m = Module()
        cfg = self._config
        L = self._lanes
        C = cfg.n_channels
        W = self._words
        E = len(self._entries)
        db = cfg.drive_bits
        aw = len(self.io_addr)
        mask_bits = L * C

        # the table (ROM): address | lane masks; a sentinel entry (address W) ends it
        rows = []
        for addr, masks in self._entries + [(W, [0] * L)]:
            v = addr
            for l, mk in enumerate(masks):
                v |= mk << (aw + l * C)
            rows.append(int(v))
        m.submodules.io_tab = tab = Memory(shape=aw + mask_bits, depth=E + 1, init=rows)
        tab_rd = tab.read_port(domain="comb")
        io_ptr = Signal(range(E + 1))
        m.d.comb += tab_rd.addr.eq(io_ptr)
        tab_addr = tab_rd.data[:aw]
        tab_masks = tab_rd.data[aw:]

        match = Signal()
        m.d.comb += match.eq(self.io_valid & (tab_addr == self.io_addr))
        with m.If(self.start):
            m.d.sync += io_ptr.eq(0)
        with m.Elif(match):
            m.d.sync += io_ptr.eq(io_ptr + 1)

        # drives
        if cfg.n_inputs:
            m.submodules.io_drv = drv = Memory(shape=L * db, depth=E + 1, init=[])
            drv_wr = drv.write_port(granularity=db)
            drv_rd = drv.read_port(domain="comb")
            # input i -> (entry, lane)
            ew = max(1, E.bit_length())
            lw = max(1, (L - 1).bit_length())
            imap_rows = [e | (l << ew) for e, l in self._input_map]
            m.submodules.io_imap = imap = Memory(shape=ew + lw, depth=len(imap_rows),
                                                 init=imap_rows)
            imap_rd = imap.read_port(domain="comb")
            m.d.comb += [
                imap_rd.addr.eq(self.host.set_index),
                drv_wr.addr.eq(imap_rd.data[:ew]),
                drv_wr.data.eq(self.host.set_value.replicate(L)),
                drv_wr.en.eq(Mux(self.host.set, (Const(1, L) << imap_rd.data[ew:])[:L], 0)),
                drv_rd.addr.eq(io_ptr),
            ]
            for l in range(L):
                m.d.comb += self.io_drive[l].eq(Mux(match, drv_rd.data[l * db:(l + 1) * db], 0))

        # channels
        if C:
            m.d.comb += self.io_masks.eq(Mux(match, tab_masks, 0))
            sums = [Signal(signed(self._chan_bits), name=f"chan{k}") for k in range(C)]
            for k in range(C):
                used = [l for l in range(L) if any(masks[l] >> k & 1 for _, masks in self._entries)]
                add = tree_sum(Mux(self.wb_masks[l * C + k], self.wb_act[l], 0) for l in used)
                with m.If(self.host.clear):
                    m.d.sync += sums[k].eq(0)
                with m.Elif(self.wb_valid):
                    m.d.sync += sums[k].eq(sums[k] + add)
            with m.Switch(self.host.chan_index):
                for k in range(C):
                    with m.Case(k):
                        m.d.comb += self.host.chan_value.eq(sums[k])
        return m
