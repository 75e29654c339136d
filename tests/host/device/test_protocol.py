"""host.device.protocol: the host-side encoding and decoding of machine.protocol (no simulation)."""

import numpy as np
import pytest

from machine import protocol as proto
from host.device.protocol import Protocol, ProtocolError
from machine.protocol import GrowAck, Status
from machine import Design, MachineConfig, machine_config, timing
from machine.errors import ChromosomeError, ConfigError, InputError


@pytest.fixture
def p():
    return Protocol(Design(machine_config("4x2x2", "codi-1bit"), 2))


def test_command_words(p):
    assert p.grow().words == [0x20000000]
    assert p.info().words == [0x01000000]
    assert p.status().words == [0x02000000]
    assert p.read_outputs().words == [0x22000000]
    assert p.read_phenotype().words == [0x12000000]
    segs = np.arange(16) * 5
    assert p.load_genotype(segs).words == [0x10000000] + [int(v) for v in segs]
    r = p.signal([1, 0, 3, 2], 300)
    assert r.words == [0x21000000 | 300, 1, 0, 3, 2] and r.n_response == 1
    assert p.write_phenotype(np.arange(16)).words[0] == 0x11000000


def test_response_lengths(p):
    assert p.read_phenotype().n_response == 17
    assert p.read_outputs().n_response == 3
    assert p.status().n_response == proto.STATUS_WORDS + 1
    assert p.info().n_response == proto.INFO_WORDS + 1


def test_decoding(p):
    assert p.grow().decode([0x20000000 | 1 << 16 | 12]) == GrowAck(12, True)
    assert p.grow().decode([0x20000000 | 256]) == GrowAck(256, False)
    out = p.read_outputs().decode([5, 0xFFFFFFFD, 0x22000000])
    assert out.tolist() == [5, -3] and out.dtype == np.int64
    st = p.status().decode([7 | 1 << 16 | 1 << 17, 0x89ABCDEF, 0x1234, 0x11111111, 0x22222222,
                            0x00040003, 5, 0x02000000])
    assert st == Status(ticks=7, stable=True, grown=True, cycles=0x123489ABCDEF,
                        last_accepted=0x000311111111, last_done=0x000422222222, last_waits=5)
    ph = p.read_phenotype().decode(list(range(16)) + [0x12000000])
    assert ph.dtype == np.uint16 and ph.tolist() == list(range(16))


def test_decoding_checks_the_packet(p):
    with pytest.raises(ProtocolError, match="grow: acknowledge opcode 0x21, expected 0x20"):
        p.grow().decode([0x21000000])
    with pytest.raises(ProtocolError, match="read_outputs: expected 3 response words, got 2"):
        p.read_outputs().decode([1, 0x22000000])


def test_info_words():
    cfg = machine_config("8x6x4", "codi-1bit")
    w = proto.info_words(Design(cfg, 2))
    assert w[:5] == [proto.MAGIC, 8, 6, 4, 2]
    assert w[5] == 0b1110 | 4 << 8 | 13 << 16 | 12 << 24
    assert w[6] == 4 | 2 << 16
    assert w[7] == 256 | 4 << 16 | proto.channel_bits(cfg) << 24
    assert proto.channel_bits(cfg) == 17          # +-65535 * 1 cell, signed
    # neurons counted by their input: flag bit 4, +-65535 * 5 (codi-1bit: 5 dendrite directions)
    cfg = cfg.replace(neuron_activity="input")
    w = proto.info_words(Design(cfg, 2))
    assert w[5] == 0b1110 | 1 << proto.ACTIVITY_INPUT_BIT | 4 << 8 | 13 << 16 | 12 << 24
    assert proto.ACTIVITY_INPUT_BIT == 4
    assert w[7] == 256 | 4 << 16 | 20 << 24 and proto.channel_bits(cfg) == 20


def test_protocol_constants_agree_with_the_timing_model():
    assert timing.STATUS_WORDS == proto.STATUS_WORDS
    assert timing.INFO_WORDS == proto.INFO_WORDS


def test_bad_requests_are_refused(p):
    with pytest.raises(ChromosomeError, match="chromosome has 15 segments but the 4x2x2 box has 16 cells"):
        p.load_genotype(np.zeros(15, np.uint16))
    with pytest.raises(ChromosomeError, match="segment 3 has value 8192, wider than the segment width of 13 bits"):
        p.load_genotype([0, 0, 0, 8192] + [0] * 12)
    with pytest.raises(InputError, match="drives must lie in 0..drive_max"):
        p.signal([16, 0, 0, 0], 1)
    with pytest.raises(InputError, match=r"drives must have shape \(modules, inputs\) = \(1, 4\)"):
        p.signal([1, 2], 1)
    with pytest.raises(InputError, match="burst steps must be an integer in 0..65535, not 65536"):
        p.signal([0] * 4, 65536)
    with pytest.raises(InputError, match="phenotype state words must be 12-bit values"):
        p.write_phenotype(np.full(16, 4096))
    with pytest.raises(InputError, match="phenotype must be 16 integer state words"):
        p.write_phenotype(np.zeros(15, np.int64))


def test_protocol_refuses_bad_configurations():
    with pytest.raises(ConfigError, match=r"lanes \(3\) must divide the box's X size \(4\)"):
        Protocol(Design(MachineConfig("4x4x4"), 3))
    with pytest.raises(ConfigError, match="config must be a MachineConfig"):
        Protocol(Design("4x4x4", 1))


def test_command_word_range():
    with pytest.raises(InputError, match="8-bit opcode and a 24-bit argument"):
        proto.command_word(256)
    assert proto.split_word(0xFF000021) == (0xFF, 0x21)


def test_a_command_word_is_the_opcode_over_a_24_bit_argument():
    """opcode << 24 | argument, written out: the largest argument fills the low 24 bits and
    one more bit is refused (it would change the opcode); the ack splits back."""
    assert proto.command_word(0x21, 0xFFFFFF) == 0x21FFFFFF
    assert proto.command_word(0x30, 5) == 0x30000005
    assert proto.command_word(0xFF) == 0xFF000000
    for opcode, arg in [(0x21, 1 << 24), (0x21, -1), (-1, 0), (0x100, 0)]:
        with pytest.raises(InputError, match="8-bit opcode and a 24-bit argument"):
            proto.command_word(opcode, arg)
    assert proto.split_word(0x21ABCDEF) == (0x21, 0xABCDEF)
