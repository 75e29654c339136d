"""hdl.link in Amaranth's simulator: the serial link's frames byte by byte
(machine.serial_format): good frames reach the machine and are acknowledged (only once the
machine has taken them), damaged, cut, late or repeated ones never do, responses are framed
and resent.  (The UART: tests/hdl/test_uart.py.)"""

import pytest
from amaranth.sim import Simulator

from machine import serial_format as fmt
from hdl.link import SerialLink


class LinkBench:
    """Bytes into the link, the machine's side played by the test bench.

    ``cmd_ready(cycle)``: whether the machine takes a command word in that cycle (always,
    by default); ``taken`` and ``sent`` record the cycle of each word the machine took and
    of each byte the link sent."""

    def __init__(self, frame_words=4, timeout=64, cmd_ready=None):
        self.link = SerialLink(frame_words, timeout)
        self.cmd_ready = cmd_ready or (lambda cycle: True)
        self.to_machine = []       # words the link handed to the machine
        self.from_link = bytearray()
        self.taken = []            # the cycle of each word in to_machine
        self.sent = []             # the cycle of each byte in from_link
        self.cycle = 0

    def run(self, script, cycles=4000):
        """``script``: a number of idle cycles, ``("bytes", data)`` (one byte every other
        cycle), ``("bytes", data, gaps)`` (``gaps[i]`` cycles from byte i to byte i + 1) or
        ``("rsp", [(word, last), ...])``; then ``cycles`` idle cycles."""
        link = self.link

        async def bench(ctx):
            ctx.set(link.cmd.ready, self.cmd_ready(0))
            ctx.set(link.tx.ready, 1)
            for step in script:
                if isinstance(step, int):
                    for _ in range(step):
                        await self._tick(ctx)
                    continue
                kind, value, *more = step
                if kind == "bytes":
                    gaps = more[0] if more else [2] * len(value)
                    for b, gap in zip(value, list(gaps) + [2]):
                        ctx.set(link.rx.payload, b)
                        ctx.set(link.rx.valid, 1)
                        await self._tick(ctx)
                        ctx.set(link.rx.valid, 0)
                        for _ in range(gap - 1):
                            await self._tick(ctx)
                elif kind == "rsp":
                    for w, last in value:
                        ctx.set(link.rsp.payload.data, w)
                        ctx.set(link.rsp.payload.last, last)
                        ctx.set(link.rsp.valid, 1)
                        while True:
                            ready = ctx.get(link.rsp.ready)
                            await self._tick(ctx)
                            if ready:
                                break
                        ctx.set(link.rsp.valid, 0)
            for _ in range(cycles):
                await self._tick(ctx)
            self.bad = ctx.get(link.bad_frames)

        sim = Simulator(link)
        sim.add_clock(1e-6)
        sim.add_testbench(bench)
        sim.run()
        return fmt.FrameDecoder(fmt.DEVICE_SYNC).feed(bytes(self.from_link))

    async def _tick(self, ctx):
        link = self.link
        _, _, cv, cr, cw, tv, tb = await ctx.tick().sample(
            link.cmd.valid, link.cmd.ready, link.cmd.payload, link.tx.valid, link.tx.payload)
        if cv and cr:
            self.to_machine.append(cw)
            self.taken.append(self.cycle)
        if tv:
            self.from_link.append(tb)
            self.sent.append(self.cycle)
        self.cycle += 1
        ctx.set(link.cmd.ready, self.cmd_ready(self.cycle))


def cmd(seq, words):
    return ("bytes", fmt.encode_frame(fmt.HOST_SYNC, fmt.CMD, seq, words))


def test_good_frames_reach_the_machine_once_and_are_acknowledged():
    b = LinkBench()
    frames = b.run([cmd(0, [1, 2, 3]), 50, cmd(1, [0xDEADBEEF]), 50, cmd(1, [0xDEADBEEF]), 50])
    assert b.to_machine == [1, 2, 3, 0xDEADBEEF]           # the repeat is not run again
    assert [(k, s, ok) for k, s, _, ok in frames] == [(fmt.CACK, 0, True), (fmt.CACK, 1, True),
                                                      (fmt.CACK, 1, True)]
    assert b.bad == 0


@pytest.mark.parametrize("where", [1, 2, 3, 4, 7, 16, 17])
def test_a_damaged_frame_never_reaches_the_machine(where):
    frame = bytearray(fmt.encode_frame(fmt.HOST_SYNC, fmt.CMD, 0, [0x11223344, 0x55667788, 9]))
    frame[where] ^= 0x04
    b = LinkBench()
    frames = b.run([("bytes", bytes(frame)), 200, cmd(0, [5]), 50])
    assert b.to_machine == [5]
    assert [(k, s) for k, s, _, ok in frames if ok] == [(fmt.CNAK, 0), (fmt.CACK, 0)]
    assert b.bad == 1


def test_a_frame_cut_short_times_out_with_a_nak():
    frame = fmt.encode_frame(fmt.HOST_SYNC, fmt.CMD, 0, [1, 2])
    b = LinkBench(timeout=64)
    frames = b.run([("bytes", frame[:7]), 300, cmd(0, [7]), 50])
    assert b.to_machine == [7]
    assert [(k, s) for k, s, _, ok in frames] == [(fmt.CNAK, 0), (fmt.CACK, 0)]


def test_responses_are_framed_and_resent_until_acknowledged():
    b = LinkBench(frame_words=4)
    rack = lambda s: ("bytes", fmt.encode_frame(fmt.HOST_SYNC, fmt.RACK, s))
    words = [(10 + i, 0) for i in range(5)] + [(99, 1)]
    frames = b.run([("rsp", words[:4]), 400, rack(0xFF), 400, rack(0), 400,
                    ("rsp", words[4:]), 400, rack(1), 200, ("rsp", [(7, 1)]), 400])
    got = [(k, s, w) for k, s, w, ok in frames if ok]
    assert got == [(fmt.DATA, 0, [10, 11, 12, 13]),
                   (fmt.DATA, 0, [10, 11, 12, 13]),         # resent on RACK(seq - 1)
                   (fmt.DATA_LAST, 1, [14, 99]),
                   (fmt.DATA_LAST, 2, [7])]


def test_reset_restarts_the_sequence_numbers():
    b = LinkBench()
    frames = b.run([cmd(0, [1]), 50, ("bytes", fmt.encode_frame(fmt.HOST_SYNC, fmt.RESET, 0)), 50,
                    cmd(0, [2]), 50])
    assert b.to_machine == [1, 2]
    assert [k for k, *_ in frames] == [fmt.CACK, fmt.RESET_ACK, fmt.CACK]


def test_the_ack_waits_until_the_machine_has_taken_the_last_word():
    """The machine takes the frame's words slowly (``ready`` low for 100 cycles between
    words): the CACK is sent only after it took the last one, and only once."""
    words = [0x01000000, 0xCAFE, 0xF00D]
    b = LinkBench(cmd_ready=lambda cycle: cycle % 100 == 99)
    frames = b.run([cmd(0, words)], cycles=600)
    assert b.to_machine == words
    assert [(k, s, ok) for k, s, _, ok in frames] == [(fmt.CACK, 0, True)]
    assert b.taken[-1] > b.taken[0] + 150                   # the words did wait
    assert len(b.sent) == 6 and b.sent[0] > b.taken[-1]     # nothing sent before the last word


T = 64                  # the bench's timeout


def _late_byte_case(where, gap):
    """A one-word CMD frame whose byte ``where`` comes ``gap`` cycles after the one before
    (the others two cycles apart), then a good frame."""
    frame = fmt.encode_frame(fmt.HOST_SYNC, fmt.CMD, 0, [0x11223344])
    assert fmt.HOST_SYNC not in frame[1:]          # the rest of a refused frame is no frame
    gaps = [2] * len(frame)
    gaps[where - 1] = gap
    b = LinkBench(timeout=T)
    frames = b.run([("bytes", frame, gaps), 50, cmd(0, [0x55]), 50, cmd(1, [0x66])], cycles=150)
    return b, [(k, s) for k, s, _, ok in frames if ok]


@pytest.mark.parametrize("where", [1, 4, 9])
@pytest.mark.parametrize("gap", [T - 1, T])
def test_a_byte_within_timeout_cycles_of_the_last_is_in_time(where, gap):
    """A frame's next byte ``timeout`` cycles (or fewer) after the one before is in time
    (after SYNC, inside the data, the CRC's last byte)."""
    b, frames = _late_byte_case(where, gap)
    assert b.to_machine == [0x11223344, 0x66] and b.bad == 0
    assert frames == [(fmt.CACK, 0), (fmt.CACK, 0), (fmt.CACK, 1)]   # 0x55: a repeat of seq 0


@pytest.mark.parametrize("where", [1, 4, 9])
def test_a_byte_timeout_plus_one_cycles_after_the_last_is_too_late(where):
    """``timeout + 1`` cycles: the frame is refused (CNAK 0, counted, never run), and the
    next frame with the same sequence number is taken."""
    b, frames = _late_byte_case(where, T + 1)
    assert b.to_machine == [0x55, 0x66] and b.bad == 1
    assert frames == [(fmt.CNAK, 0), (fmt.CACK, 0), (fmt.CACK, 1)]
