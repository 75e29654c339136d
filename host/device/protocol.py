"""The host side of the machine's protocol: commands encoded, responses decoded.

``Protocol(design)`` builds ``Request`` objects for a machine built for a ``machine.Design``:
the words to send, the number of response words to expect and a ``decode`` for the packet.
It is transport-free, so every back end (golden model, Amaranth simulation, Verilator)
drives the same encoding of the wire format in ``machine.protocol`` (which also defines the
decoded answers, ``GrowAck`` and ``Status``).
"""

from dataclasses import dataclass
from typing import Callable

import numpy as np

from machine.protocol import (BRAIN_STATUS_WORDS, INFO_WORDS, MAX_BRAIN_RUN, MAX_MODULES,
                              MAX_STEPS, OP_BRAIN_RUN, OP_BRAIN_STATUS, OP_BRAIN_TABLE, OP_GROW, OP_INFO, OP_LOAD_GENOTYPE, OP_MODULE,
                              OP_READ_OUTPUTS, OP_READ_PHENOTYPE, OP_SIGNAL, OP_STATUS,
                              OP_WRITE_PHENOTYPE, STATUS_WORDS, Feed, command_word, decode_grow,
                              decode_brain_status, decode_status, info_words, split_entry,
                              split_word)
from machine.checks import check_int
from machine.chromosome import validate_segments
from machine.config import check_drives
from machine.design import Design
from machine.errors import CbmError, ConfigError, InputError
from machine.phenotype import word_bits

__all__ = ["ProtocolError", "Request", "Protocol"]


class ProtocolError(CbmError):
    """A response packet that does not answer the request (wrong length or acknowledge)."""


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

    def __init__(self, design):
        if not isinstance(design, Design):
            raise ConfigError(f"the protocol needs a machine.Design, not {type(design).__name__}")
        self._design = design
        self._config = design.config

    design = property(lambda self: self._design)
    config = property(lambda self: self._config)
    lanes = property(lambda self: self._design.lanes)

    def info(self):
        def dec(words, _):
            return list(words)
        return Request("info", OP_INFO, [command_word(OP_INFO)], INFO_WORDS + 1, dec)

    def status(self):
        return Request("status", OP_STATUS, [command_word(OP_STATUS)], STATUS_WORDS + 1,
                       lambda words, _: decode_status(words))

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
        """Grow from the loaded genotype: ``machine.protocol.GrowAck(ticks, stable)``."""
        return Request("grow", OP_GROW, [command_word(OP_GROW)], 1,
                       lambda _, result: decode_grow(result))

    def signal(self, drives, steps):
        """A burst of ``steps`` signaling steps with ``drives`` (one per input cell)."""
        steps = check_int(steps, "burst steps", 0, MAX_STEPS, InputError)
        d = check_drives(self._config, drives, 1)[0]
        return Request("signal", OP_SIGNAL, [command_word(OP_SIGNAL, int(steps))]
                       + [int(v) for v in d], 1)

    def read_outputs(self):
        """The channel sums of the last burst: ``(n_channels,)`` int64."""
        def dec(words, _):
            return np.array([_signed32(w) for w in words], np.int64)
        return Request("read_outputs", OP_READ_OUTPUTS, [command_word(OP_READ_OUTPUTS)],
                       self._config.n_channels + 1, dec)

    def module(self, k):
        """Send the following commands to module ``k`` of a module array
        (``hdl.modules.ModuleArray``); the result is the array's number of modules."""
        k = check_int(k, "module", 0, MAX_MODULES - 1, InputError)
        return Request(f"module {k}", OP_MODULE, [command_word(OP_MODULE, k)], 1)

    def brain_table(self, modules, steps, entries, n_external):
        """Load a resident brain's table (a resident array of ``modules`` modules): ``steps``
        signaling steps a brain step, one entry word per input cell of every module
        (``machine.protocol.brain_entry``, module by module), ``n_external`` external inputs."""
        K = check_int(modules, "modules", 1, MAX_MODULES, InputError)
        steps = check_int(steps, "steps", 1, MAX_STEPS, InputError)
        cfg = self._config
        entries = [int(w) for w in entries]
        if len(entries) != K * cfg.n_inputs:
            raise InputError(f"a brain table of {K} modules of {cfg.n_inputs} input cells has "
                             f"{K * cfg.n_inputs} entries, not {len(entries)}")
        E = check_int(n_external, "external inputs", 0, K * cfg.n_inputs, InputError)
        for j, w in enumerate(entries):
            kind, source, level = split_entry(w)
            bound = E if kind is Feed.EXTERNAL else K * cfg.n_channels
            if (w & 0xFC or (kind is not Feed.NONE and source >= bound)
                    or (kind is Feed.SPIKE and level > cfg.drive_max)
                    or (kind is not Feed.SPIKE and level) or (kind is Feed.NONE and source)):
                raise InputError(f"brain table entry {j} ({w:#010x}) is not an entry of this "
                                 f"table ({kind.name.lower()}, source {source}, level {level})")
        return Request("brain_table", OP_BRAIN_TABLE,
                       [command_word(OP_BRAIN_TABLE, E), steps] + entries, 1)

    def brain_run(self, modules, drives):
        """Run a resident brain for ``len(drives)`` brain steps with ``drives`` ``(n, E)``
        (each step's external drives, ``0..drive_max``); the result is every module's channel
        values per brain step, ``(n, modules * n_channels)`` int64."""
        K = check_int(modules, "modules", 1, MAX_MODULES, InputError)
        d = np.asarray(drives)
        if d.ndim != 2 or not np.issubdtype(d.dtype, np.integer) and d.size:
            raise InputError(f"brain drives must be an integer array (brain steps, external "
                             f"inputs), not of shape {d.shape}")
        n = check_int(d.shape[0], "brain steps", 0, MAX_BRAIN_RUN, InputError)
        if d.size and (d.min() < 0 or d.max() > self._config.drive_max):
            raise InputError(f"brain drives must be in 0..{self._config.drive_max}")
        C = self._config.n_channels

        def dec(words, _):
            return np.array([_signed32(w) for w in words], np.int64).reshape(n, K * C)
        return Request("brain_run", OP_BRAIN_RUN, [command_word(OP_BRAIN_RUN, n)]
                       + [int(v) for v in d.reshape(-1)], n * K * C + 1, dec)

    def brain_status(self):
        """A resident array's cycles of its last BRAIN_TABLE or BRAIN_RUN:
        ``machine.protocol.BrainStatus``."""
        return Request("brain_status", OP_BRAIN_STATUS, [command_word(OP_BRAIN_STATUS)],
                       BRAIN_STATUS_WORDS + 1, lambda words, _: decode_brain_status(words))

    def raw(self, opcode, arg=0, data=(), n_response=1, ack_opcode=None):
        """Any command word (for tests of the machine's answer to an unknown opcode)."""
        return Request(f"raw {opcode:#04x}", opcode if ack_opcode is None else ack_opcode,
                       [command_word(opcode, arg)] + list(data), n_response)

    def expected_info(self):
        return info_words(self._design)
