"""The machine's host protocol: command encoding and response decoding (no gateware here).

The machine (``hdl.machine.Machine``) has two 32-bit streams: ``cmd`` (host -> machine) and
``rsp`` (machine -> host, each word with a ``last`` flag).  The host sends a command word,
``opcode << 24 | argument``, followed by the command's data words; the machine answers every
command with a *response packet*: zero or more data words and then one *acknowledge* word
``opcode << 24 | result`` with ``last = 1``.  Commands run one after another.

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
(any other)            --      --              --                  -- (ack opcode 0xFF)
=====================  ======  ==============  ==================  ========================

Cells are in raster order, one per data word, in the low bits (a segment: ``segment_bits``;
a state word: the packed word of ``emulator.phenotype``, 12 bits by default; a drive:
``drive_bits``); higher bits are ignored by the machine and must be zero.  Channel sums are
two's complement, sign-extended to 32 bits.  ``docs/machine.md`` gives the full table,
including the INFO and STATUS words.

``Protocol(config, lanes)`` builds ``Request`` objects: the words to send, the number of
response words to expect and a ``decode`` for the packet.  It is transport-free, so every
back end (golden model, Amaranth simulation, Verilator) drives the same encoding.
"""

from dataclasses import dataclass
from typing import Callable

import numpy as np

from emulator.chromosome import validate_segments
from emulator.config import MachineConfig
from emulator.errors import CbmError, ConfigError, InputError
from emulator.phenotype import word_bits
from emulator.signaling import check_drives

__all__ = [
    "ProtocolError", "WORD_BITS", "PROTOCOL_VERSION", "MAGIC", "MAX_STEPS",
    "OP_INFO", "OP_STATUS", "OP_LOAD_GENOTYPE", "OP_WRITE_PHENOTYPE", "OP_READ_PHENOTYPE",
    "OP_GROW", "OP_SIGNAL", "OP_READ_OUTPUTS", "OP_ERROR", "OPCODES", "STATUS_WORDS",
    "INFO_WORDS", "MAX_CHANNEL_CELLS", "channel_bits", "check_channels", "command_word", "split_word", "info_words", "check_lanes", "GrowResult",
    "Status", "Request", "Protocol",
]


class ProtocolError(CbmError):
    """A response packet that does not answer the request (wrong length or acknowledge)."""


WORD_BITS = 32
PROTOCOL_VERSION = 1
#: first INFO word: "CBM" and the protocol version
MAGIC = 0x43424D00 | PROTOCOL_VERSION
#: the largest K of one SIGNAL command
MAX_STEPS = 0xFFFF

OP_INFO = 0x01
OP_STATUS = 0x02
OP_LOAD_GENOTYPE = 0x10
OP_WRITE_PHENOTYPE = 0x11
OP_READ_PHENOTYPE = 0x12
OP_GROW = 0x20
OP_SIGNAL = 0x21
OP_READ_OUTPUTS = 0x22
#: acknowledge opcode of an unknown command (its result is the unknown opcode)
OP_ERROR = 0xFF
OPCODES = {
    "info": OP_INFO, "status": OP_STATUS, "load_genotype": OP_LOAD_GENOTYPE,
    "write_phenotype": OP_WRITE_PHENOTYPE, "read_phenotype": OP_READ_PHENOTYPE,
    "grow": OP_GROW, "signal": OP_SIGNAL, "read_outputs": OP_READ_OUTPUTS,
}

#: STATUS: [ticks | stable << 16 | grown << 17, cycles[31:0], cycles[47:32]]
STATUS_WORDS = 3
#: INFO: see ``info_words``
INFO_WORDS = 8
STABLE_BIT = 16
GROWN_BIT = 17
CYCLE_BITS = 48


def channel_bits(config):
    """Width of the machine's signed channel sums: holds +-MAX_STEPS * (largest channel)."""
    n = max((len(ch) for ch in config.channels), default=1)
    return (MAX_STEPS * n).bit_length() + 1


#: most cells in one channel: its sum over MAX_STEPS steps fits a signed 32-bit word
MAX_CHANNEL_CELLS = ((1 << (WORD_BITS - 1)) - 1) // MAX_STEPS


def check_channels(config):
    """Refuse channels whose sums could overflow a 32-bit response word."""
    for k, ch in enumerate(config.channels):
        if len(ch) > MAX_CHANNEL_CELLS:
            raise ConfigError(f"channels[{k}] has {len(ch)} cells; a channel may have at most "
                              f"{MAX_CHANNEL_CELLS} so that its sum fits a 32-bit response word")


def command_word(opcode, arg=0):
    if not 0 <= opcode < 256 or not 0 <= arg < (1 << 24):
        raise InputError(f"command word needs an 8-bit opcode and a 24-bit argument, "
                         f"not {opcode!r}, {arg!r}")
    return (opcode << 24) | arg


def split_word(word):
    """``(opcode, result)`` of an acknowledge word."""
    return (word >> 24) & 0xFF, word & 0xFFFFFF


def check_lanes(config, lanes):
    """Validate the lane count for a configuration; returns it."""
    if isinstance(lanes, bool) or not isinstance(lanes, (int, np.integer)) or lanes < 1:
        raise ConfigError(f"lanes must be a positive integer, not {lanes!r}")
    lanes = int(lanes)
    X = config.size[0]
    if X % lanes:
        raise ConfigError(f"lanes ({lanes}) must divide the box's X size ({X})")
    return lanes


def info_words(config, lanes):
    """The INFO response of a machine built for ``config`` and ``lanes``.

    0: ``MAGIC``; 1..3: X, Y, Z; 4: lanes; 5: dual_axon | sign_mask << 1 | wrap_x << 2 |
    wrap_y << 3 | growth period << 8 | segment bits << 16 | state word bits << 24;
    6: n_inputs | n_channels << 16; 7: max_growth_ticks | drive_bits << 16 | channel bits << 24.
    """
    p = config.preset
    X, Y, Z = config.size
    w5 = (int(p.dual_axon) | int(p.sign_mask) << 1 | int(p.wrap_x) << 2 | int(p.wrap_y) << 3
          | p.growth_period << 8 | p.segment_bits << 16 | word_bits(p.acc_bits) << 24)
    w6 = config.n_inputs | config.n_channels << 16
    w7 = config.max_growth_ticks | config.drive_bits << 16 | channel_bits(config) << 24
    return [MAGIC, X, Y, Z, lanes, w5, w6, w7]


@dataclass(frozen=True)
class GrowResult:
    ticks: int
    stable: bool


@dataclass(frozen=True)
class Status:
    #: ticks the last GROW took, and whether it reached a fixed point
    ticks: int
    stable: bool
    #: a GROW has completed since the last LOAD_GENOTYPE
    grown: bool
    #: the machine's cycle counter when the STATUS command was accepted
    cycles: int


@dataclass
class Request:
    """One command: the words to send and how to read its response packet."""

    name: str
    opcode: int
    words: list
    #: response words including the final acknowledge
    n_response: int
    _decode: Callable = None

    def decode(self, packet):
        """The command's result from its response packet (a list of 32-bit words)."""
        packet = [int(w) for w in packet]
        if len(packet) != self.n_response:
            raise ProtocolError(f"{self.name}: expected {self.n_response} response words, "
                                f"got {len(packet)}")
        op, result = split_word(packet[-1])
        if op != self.opcode:
            raise ProtocolError(f"{self.name}: acknowledge opcode {op:#04x}, expected "
                                f"{self.opcode:#04x}")
        return self._decode(packet[:-1], result) if self._decode else result


def _signed32(v):
    v &= 0xFFFFFFFF
    return v - (1 << 32) if v >> 31 else v


class Protocol:
    """Encode commands and decode responses for a machine of a given configuration."""

    def __init__(self, config, lanes=1):
        if not isinstance(config, MachineConfig):
            raise ConfigError(f"config must be an emulator.MachineConfig, not {type(config).__name__}")
        self._config = config
        self._lanes = check_lanes(config, lanes)

    config = property(lambda self: self._config)
    lanes = property(lambda self: self._lanes)

    def info(self):
        def dec(words, _):
            return list(words)
        return Request("info", OP_INFO, [command_word(OP_INFO)], INFO_WORDS + 1, dec)

    def status(self):
        def dec(words, _):
            w0, lo, hi = words
            return Status(ticks=w0 & 0xFFFF, stable=bool(w0 >> STABLE_BIT & 1),
                          grown=bool(w0 >> GROWN_BIT & 1), cycles=lo | (hi & 0xFFFF) << 32)
        return Request("status", OP_STATUS, [command_word(OP_STATUS)], STATUS_WORDS + 1, dec)

    def load_genotype(self, segments):
        """Load a chromosome (``(N,)`` segments, raster order)."""
        segs = validate_segments(segments, self._config, batched=False)
        return Request("load_genotype", OP_LOAD_GENOTYPE,
                       [command_word(OP_LOAD_GENOTYPE)] + [int(v) for v in segs], 1)

    def write_phenotype(self, words):
        """Overwrite the phenotype memory with ``(N,)`` packed state words."""
        w = np.asarray(words)
        bits = word_bits(self._config.preset.acc_bits)
        if w.shape != (self._config.n_cells,) or not np.issubdtype(w.dtype, np.integer):
            raise InputError(f"phenotype must be {self._config.n_cells} integer state words, "
                             f"not an array of shape {w.shape}")
        if w.size and (w.min() < 0 or w.max() >= (1 << bits)):
            raise InputError(f"phenotype state words must be {bits}-bit values")
        return Request("write_phenotype", OP_WRITE_PHENOTYPE,
                       [command_word(OP_WRITE_PHENOTYPE)] + [int(v) for v in w], 1)

    def read_phenotype(self):
        """Read the phenotype: ``(N,)`` uint16 packed state words (``Phenotype.from_words``)."""
        def dec(words, _):
            return np.array(words, np.uint16)
        return Request("read_phenotype", OP_READ_PHENOTYPE, [command_word(OP_READ_PHENOTYPE)],
                       self._config.n_cells + 1, dec)

    def grow(self):
        """Grow from the loaded genotype: ``GrowResult(ticks, stable)``."""
        def dec(_, result):
            return GrowResult(ticks=result & 0xFFFF, stable=bool(result >> STABLE_BIT & 1))
        return Request("grow", OP_GROW, [command_word(OP_GROW)], 1, dec)

    def signal(self, drives, steps):
        """A burst of ``steps`` signaling steps with ``drives`` (one per input cell)."""
        if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) \
                or not 0 <= steps <= MAX_STEPS:
            raise InputError(f"burst steps must be an integer in 0..{MAX_STEPS}, not {steps!r}")
        d = check_drives(self._config, drives, 1)[0]
        return Request("signal", OP_SIGNAL, [command_word(OP_SIGNAL, int(steps))]
                       + [int(v) for v in d], 1)

    def read_outputs(self):
        """The channel sums of the last burst: ``(n_channels,)`` int64."""
        def dec(words, _):
            return np.array([_signed32(w) for w in words], np.int64)
        return Request("read_outputs", OP_READ_OUTPUTS, [command_word(OP_READ_OUTPUTS)],
                       self._config.n_channels + 1, dec)

    def raw(self, opcode, arg=0, data=(), n_response=1, ack_opcode=None):
        """Any command word (for tests of the machine's answer to an unknown opcode)."""
        return Request(f"raw {opcode:#04x}", opcode if ack_opcode is None else ack_opcode,
                       [command_word(opcode, arg)] + list(data), n_response)

    def expected_info(self):
        return info_words(self._config, self._lanes)
