"""The machine's host protocol: the wire format between host and gateware.

The one definition of the contract both sides take: opcodes, word layouts, the INFO and
STATUS words and their decoding, how many data words a command carries.  The gateware
(``hdl``) emits and parses these words; the host's encoder (``host.device.protocol``), the
golden-model devices and the timing model (``machine.timing``) read them from here.

The machine (``hdl.machine.Machine``) has two 32-bit streams: ``cmd`` (host -> machine) and
``rsp`` (machine -> host, each word with a ``last`` flag).  The host sends a command word,
``opcode << 24 | argument``, followed by the command's data words; the machine answers every
command with a *response packet*: zero or more data words and then one *acknowledge* word
``opcode << 24 | result`` with ``last = 1``.  A machine runs its commands one after
another (a module array, ``hdl.modules``, overlaps those of different modules).

=====================  ======  ==============  ==================  ========================
command                opcode  argument        data words (host)   response before the ack
=====================  ======  ==============  ==================  ========================
``INFO``               0x01    --              --                  ``INFO_WORDS`` words
``STATUS``             0x02    --              --                  ``STATUS_WORDS`` words
``LOAD_GENOTYPE``      0x10    --              N segments          --
``WRITE_PHENOTYPE``    0x11    --              N state words       --
``READ_PHENOTYPE``     0x12    --              --                  N state words
``GROW``               0x20    --              --                  -- (ack: ticks, stable)
``SIGNAL``             0x21    K (16 bits)     n_inputs drives     -- (ack: K)
``READ_OUTPUTS``       0x22    --              --                  n_channels sums
``MODULE``             0x30    k               --                  -- (ack: the module count)
``BRAIN_TABLE``        0x31    E               1 + K * n_inputs    -- (a resident array only)
``BRAIN_RUN``          0x32    n               n * E drives        n * K * n_channels values
``BRAIN_STATUS``       0x33    --              --                  ``BRAIN_STATUS_WORDS`` words
(any other)            --      --              --                  -- (ack opcode 0xFF)
=====================  ======  ==============  ==================  ========================

``MODULE`` is answered by a module array (``hdl.modules.ModuleArray``: several machines
behind one command stream), which sends the following commands to module ``k`` and
answers every command in the order sent, so that commands to different modules overlap;
a plain ``Machine`` answers it as an unknown command (``OP_ERROR << 24 | 0x30``), and an
array answers a ``k`` beyond its modules ``OP_ERROR << 24 | K << 8 | 0x30``.

``BRAIN_TABLE`` and ``BRAIN_RUN`` are answered by a *resident* module array (``ModuleArray(...,
resident=True)``, ``hdl.resident``): a brain of ``K`` modules with its connection table on the
chip, run for ``n`` brain steps without a host round trip (``brain_entry`` gives a table
word's layout, ``docs/machine.md`` the whole); ``BRAIN_STATUS`` gives the cycles of the last
of them as STATUS gives a machine's command's, so a host at the end of a serial line checks
the brain's timing too (``decode_brain_status``).

Cells are in raster order, one per data word, in the low bits (a segment: ``segment_bits``;
a state word: the packed word of ``machine.phenotype``, 12 bits by default; a drive:
``drive_bits``); higher bits are ignored by the machine and must be zero.  Channel sums are
two's complement, sign-extended to 32 bits: the sum over the burst's steps of the
channel's cells' activity (an axon's or dendrite's ``sig``; a neuron's firing, +1, or under
``neuron_activity = "input"`` its signed input sum, up to ``activity_max`` in magnitude).  ``docs/machine.md`` gives the full table,
including the INFO and STATUS words.

"""

from dataclasses import dataclass
from enum import IntEnum

from .checks import check_int
from .config import NeuronActivity
from .errors import ConfigError, InputError
from .phenotype import word_bits

__all__ = [
    "WORD_BITS", "PROTOCOL_VERSION", "MAGIC", "MAX_STEPS",
    "OP_INFO", "OP_STATUS", "OP_LOAD_GENOTYPE", "OP_WRITE_PHENOTYPE", "OP_READ_PHENOTYPE",
    "OP_GROW", "OP_SIGNAL", "OP_READ_OUTPUTS", "OP_MODULE", "OP_ERROR", "MAX_MODULES", "Opcode", "STATUS_WORDS",
    "INFO_WORDS", "STABLE_BIT", "GROWN_BIT", "CYCLE_BITS", "MAX_CHANNEL_CELLS", "channel_bits",
    "activity_max", "cell_burst_max", "max_channel_cells", "check_channels", "ACTIVITY_INPUT_BIT",
    "check_modules", "data_words", "command_word", "split_word", "info_words", "GrowAck",
    "decode_grow", "Status", "decode_status", "OP_BRAIN_TABLE", "OP_BRAIN_RUN", "Feed",
    "brain_entry", "split_entry", "check_resident", "MAX_BRAIN_RUN", "ENTRY_BITS",
    "OP_BRAIN_STATUS", "BRAIN_STATUS_WORDS", "BrainStatus", "decode_brain_status",
]


WORD_BITS = 32
PROTOCOL_VERSION = 2
#: first INFO word: "CBM" and the protocol version
MAGIC = 0x43424D00 | PROTOCOL_VERSION
#: the largest K of one SIGNAL command
MAX_STEPS = 0xFFFF

class Opcode(IntEnum):
    """The command opcodes (the top byte of a command word and of its acknowledge)."""

    INFO = 0x01
    STATUS = 0x02
    LOAD_GENOTYPE = 0x10
    WRITE_PHENOTYPE = 0x11
    READ_PHENOTYPE = 0x12
    GROW = 0x20
    SIGNAL = 0x21
    READ_OUTPUTS = 0x22
    MODULE = 0x30
    BRAIN_TABLE = 0x31
    BRAIN_RUN = 0x32
    BRAIN_STATUS = 0x33
    #: acknowledge opcode of an unknown command (its result is the unknown opcode)
    ERROR = 0xFF


#: the opcodes as plain ints, for the gateware's case patterns
OP_INFO, OP_STATUS, OP_LOAD_GENOTYPE, OP_WRITE_PHENOTYPE, OP_READ_PHENOTYPE, OP_GROW, \
    OP_SIGNAL, OP_READ_OUTPUTS, OP_MODULE, OP_BRAIN_TABLE, OP_BRAIN_RUN, OP_BRAIN_STATUS, \
    OP_ERROR = \
    (int(op) for op in Opcode)
#: most modules of one module array (``MODULE``'s argument and the error ack's count field)
MAX_MODULES = 256

#: STATUS: [ticks | stable << 16 | grown << 17, cycles[31:0], cycles[47:32],
#: accepted[31:0], done[31:0], accepted[47:32] | done[47:32] << 16, waits]: the cycle
#: counter when the STATUS word was accepted, then when the previous command's word was
#: accepted and when its ``done`` rose, and the cycles that command waited on the host (a
#: data word not offered, a response word not taken); so a host at the end of a serial line
#: checks the timing model: ``done - accepted - waits`` is the model's count
STATUS_WORDS = 7
#: BRAIN_STATUS: [cycles[31:0], cycles[47:32], accepted[31:0], done[31:0],
#: accepted[47:32] | done[47:32] << 16, waits]: STATUS's words 1..6, of the last BRAIN_TABLE
#: or BRAIN_RUN (whatever commands came between): ``done - accepted - waits`` is the timing
#: model's count
BRAIN_STATUS_WORDS = 6
#: INFO: see ``info_words``
INFO_WORDS = 8
#: INFO word 5: the machine counts a channel's neurons by their input
#: (``neuron_activity = "input"``), not by their firing
ACTIVITY_INPUT_BIT = 4
STABLE_BIT = 16
GROWN_BIT = 17
CYCLE_BITS = 48


def activity_max(config):
    """The largest magnitude of one cell's contribution to a channel sum in one step.

    1 under ``neuron_activity = "fired"`` (a sig, a firing); under ``"input"`` a neuron adds
    its weighted input sum, at most its number of dendrite directions: 4 with two axon
    directions (``dual_axon``), 5 with one.
    """
    if config.neuron_activity is NeuronActivity.INPUT:
        return 6 - (2 if config.preset.dual_axon else 1)
    return 1


def cell_burst_max(config):
    """The largest magnitude of one cell's contribution to a channel sum over one burst of
    ``MAX_STEPS`` steps.

    ``MAX_STEPS * activity_max``, and under ``"input"`` one ``activity_max`` more: the rule
    leaves a sig in -1..1, but a state written by WRITE_PHENOTYPE may hold the 2-bit sig -2,
    so in the first step after it a neuron's input sum can reach twice ``activity_max``.
    """
    extra = activity_max(config) if config.neuron_activity is NeuronActivity.INPUT else 0
    return MAX_STEPS * activity_max(config) + extra


def channel_bits(config):
    """Width of the machine's signed channel sums: holds
    +-``cell_burst_max`` * (largest channel)."""
    n = max((len(ch) for ch in config.channels), default=1)
    return (cell_burst_max(config) * n).bit_length() + 1


#: most cells in one channel under ``neuron_activity = "fired"``: its sum over MAX_STEPS
#: steps fits a signed 32-bit word (``max_channel_cells`` for any configuration)
MAX_CHANNEL_CELLS = ((1 << (WORD_BITS - 1)) - 1) // MAX_STEPS


def max_channel_cells(config):
    """Most cells in one channel of ``config``: a burst's sum (``cell_burst_max`` a cell)
    fits a signed 32-bit response word."""
    return ((1 << (WORD_BITS - 1)) - 1) // cell_burst_max(config)


def check_channels(config):
    """Refuse channels whose sums could overflow a 32-bit response word."""
    limit = max_channel_cells(config)
    a = activity_max(config)
    why = (f" (neuron_activity {config.neuron_activity.value!r}: a cell adds up to +-{a} a step, "
           f"+-{2 * a} in the first after WRITE_PHENOTYPE)") if a > 1 else ""
    for k, ch in enumerate(config.channels):
        if len(ch) > limit:
            raise ConfigError(f"channels[{k}] has {len(ch)} cells; a channel may have at most "
                              f"{limit} so that its sum fits a 32-bit response word{why}")


def check_modules(value, name="modules"):
    """A module array's number of modules, ``1..MAX_MODULES`` (``ConfigError`` otherwise)."""
    return check_int(value, name, 1, MAX_MODULES)


class Feed(IntEnum):
    """What feeds an input cell of a resident brain (a ``BRAIN_TABLE`` entry's kind)."""

    NONE = 0          # nothing: drive 0
    SPIKE = 1         # a connection: ``level`` if its source channel's value was above 0
    CLAMP = 2         # a connection: the source channel's value clamped to 0..drive_max
    EXTERNAL = 3      # external input ``source``: the drive the host gives each brain step


#: a ``BRAIN_TABLE`` entry's bits: kind 0..1, level 8..15, source 16..31
ENTRY_BITS = 32
#: the most brain steps of one ``BRAIN_RUN`` (its 24-bit argument)
MAX_BRAIN_RUN = (1 << 24) - 1


def brain_entry(kind, source=0, level=0):
    """A ``BRAIN_TABLE`` entry word: ``kind | level << 8 | source << 16`` (``Feed``; for a
    connection ``source`` is the flat channel index ``module * n_channels + channel`` of
    the previous brain step's value, for an external input its index)."""
    kind = Feed(kind)
    if not 0 <= level < 256 or not 0 <= source < (1 << 16):
        raise InputError(f"a brain table entry needs an 8-bit level and a 16-bit source, "
                         f"not {level!r}, {source!r}")
    return int(kind) | level << 8 | source << 16


def split_entry(word):
    """``(Feed, source, level)`` of a ``BRAIN_TABLE`` entry word."""
    return Feed(word & 3), word >> 16 & 0xFFFF, word >> 8 & 0xFF


def check_resident(config, modules):
    """Refuse a resident array whose table indices would not fit their fields: the flat
    channel index (16 bits) and the data word index of BRAIN_TABLE's error result."""
    modules = check_modules(modules)
    if modules * config.n_channels > 1 << 16:
        raise ConfigError(f"a resident array of {modules} modules of {config.n_channels} channels "
                          f"has {modules * config.n_channels} channels; at most 65536")
    if modules * config.n_inputs > 0xFFFE:
        raise ConfigError(f"a resident array of {modules} modules of {config.n_inputs} input cells "
                          f"has {modules * config.n_inputs} table entries; at most 65534")
    return modules


def data_words(config, opcode):
    """How many data words follow a command word of ``opcode`` on ``cmd`` (0 for a command
    without data and for an unknown one)."""
    return {OP_LOAD_GENOTYPE: config.n_cells, OP_WRITE_PHENOTYPE: config.n_cells,
            OP_SIGNAL: config.n_inputs}.get(opcode, 0)


def command_word(opcode, arg=0):
    if not 0 <= opcode < 256 or not 0 <= arg < (1 << 24):
        raise InputError(f"command word needs an 8-bit opcode and a 24-bit argument, "
                         f"not {opcode!r}, {arg!r}")
    return (opcode << 24) | arg


def split_word(word):
    """``(opcode, result)`` of an acknowledge word."""
    return (word >> 24) & 0xFF, word & 0xFFFFFF


def info_words(design):
    """The INFO response of a machine built for a ``machine.Design``.

    0: ``MAGIC``; 1..3: X, Y, Z; 4: lanes; 5: dual_axon | sign_mask << 1 | wrap_x << 2 |
    wrap_y << 3 | (neuron_activity == "input") << 4 | growth period << 8 | segment bits << 16 |
    state word bits << 24;
    6: n_inputs | n_channels << 16; 7: max_growth_ticks | drive_bits << 16 | channel bits << 24.
    """
    config, lanes = design.config, design.lanes
    p = config.preset
    X, Y, Z = config.size
    w5 = (int(p.dual_axon) | int(p.sign_mask) << 1 | int(p.wrap_x) << 2 | int(p.wrap_y) << 3
          | int(config.neuron_activity is NeuronActivity.INPUT) << ACTIVITY_INPUT_BIT
          | p.growth_period << 8 | p.segment_bits << 16 | word_bits(p.acc_bits) << 24)
    w6 = config.n_inputs | config.n_channels << 16
    w7 = config.max_growth_ticks | config.drive_bits << 16 | channel_bits(config) << 24
    return [MAGIC, X, Y, Z, lanes, w5, w6, w7]


@dataclass(frozen=True)
class GrowAck:
    """GROW's acknowledge: the ticks growth took, and whether it reached a fixed point."""

    ticks: int
    stable: bool


def decode_grow(result):
    """The ``GrowAck`` in GROW's acknowledge ``result`` (its low 24 bits)."""
    return GrowAck(ticks=result & 0xFFFF, stable=bool(result >> STABLE_BIT & 1))


@dataclass(frozen=True)
class Status:
    """One machine's STATUS answer."""

    #: ticks the last GROW took, and whether it reached a fixed point
    ticks: int
    stable: bool
    #: a GROW has completed since the last LOAD_GENOTYPE
    grown: bool
    #: the machine's cycle counter when the STATUS command was accepted
    cycles: int
    #: ... when the command before the STATUS was accepted and when its done rose
    last_accepted: int = None
    last_done: int = None
    #: ... and the cycles it waited on the host (``last_done - last_accepted - last_waits``
    #: is the timing model's count whatever the host's speed)
    last_waits: int = None


def decode_status(words):
    """The ``Status`` in STATUS's ``STATUS_WORDS`` response words (before the ack)."""
    w0, lo, hi, acc_lo, done_lo, his, waits = words
    return Status(ticks=w0 & 0xFFFF, stable=bool(w0 >> STABLE_BIT & 1),
                  grown=bool(w0 >> GROWN_BIT & 1), cycles=lo | (hi & 0xFFFF) << 32,
                  last_accepted=acc_lo | (his & 0xFFFF) << 32,
                  last_done=done_lo | (his >> 16 & 0xFFFF) << 32, last_waits=waits)


@dataclass(frozen=True)
class BrainStatus:
    """A resident array's BRAIN_STATUS answer: its cycle counter when the BRAIN_STATUS was
    accepted, and when the last BRAIN_TABLE or BRAIN_RUN was accepted, when its ``done`` rose
    and the cycles it waited on the host (a drive or table word not offered, a value not
    taken): ``last_done - last_accepted - last_waits`` is the timing model's count."""

    cycles: int
    last_accepted: int
    last_done: int
    last_waits: int


def decode_brain_status(words):
    """The ``BrainStatus`` in BRAIN_STATUS's ``BRAIN_STATUS_WORDS`` response words."""
    lo, hi, acc_lo, done_lo, his, waits = words
    return BrainStatus(cycles=lo | (hi & 0xFFFF) << 32,
                       last_accepted=acc_lo | (his & 0xFFFF) << 32,
                       last_done=done_lo | (his >> 16 & 0xFFFF) << 32, last_waits=waits)
