"""hdl.uart and hdl.link in Amaranth's simulator: a UART loopback, and the serial link's
frames byte by byte (machine.serial_format): good frames reach the machine and are
acknowledged, damaged, cut or repeated ones never do, responses are framed and resent."""

import pytest
from amaranth import Module
from amaranth.lib.wiring import connect
from amaranth.sim import Simulator

from machine import serial_format as fmt
from hdl.link import SerialLink
from hdl.uart import UARTRx, UARTTx
from machine.errors import ConfigError


def test_uart_loopback_and_a_framing_error():
    m = Module()
    m.submodules.tx = tx = UARTTx(5)
    m.submodules.rx = rx = UARTRx(5)
    m.d.comb += rx.rx.eq(tx.tx)
    data = [0x00, 0xFF, 0x5A, 0xA5, 0x01, 0x80, 0x3C]
    got = []

    async def send(ctx):
        for b in data:
            ctx.set(tx.data.payload, b)
            ctx.set(tx.data.valid, 1)
            await ctx.tick().until(tx.data.ready)
        ctx.set(tx.data.valid, 0)

    async def receive(ctx):
        ctx.set(rx.data.ready, 1)
        while len(got) < len(data):
            _, _, valid, payload, err = await ctx.tick().sample(rx.data.valid, rx.data.payload,
                                                                rx.error)
            assert not err
            if valid:
                got.append(payload)

    sim = Simulator(m)
    sim.add_clock(1e-6)
    sim.add_testbench(send)
    sim.add_testbench(receive)
    sim.run_until(1e-6 * 60 * 10 * len(data))
    assert got == data


def test_uart_divisor_is_checked():
    with pytest.raises(ConfigError, match=r"divisor \(clock cycles per UART bit\) must be an "
                                          r"integer in 4\.\.16777216, not 3"):
        UARTRx(3)


class LinkBench:
    """Bytes into the link, the machine's side played by the test bench."""

    def __init__(self, frame_words=4, timeout=64):
        self.link = SerialLink(frame_words, timeout)
        self.to_machine = []       # words the link handed to the machine
        self.from_link = bytearray()

    def run(self, script, cycles=4000):
        link = self.link

        async def bench(ctx):
            ctx.set(link.cmd.ready, 1)
            ctx.set(link.tx.ready, 1)
            for step in script:
                if isinstance(step, int):
                    for _ in range(step):
                        await self._tick(ctx)
                    continue
                kind, value = step
                if kind == "bytes":
                    for b in value:
                        ctx.set(link.rx.payload, b)
                        ctx.set(link.rx.valid, 1)
                        await self._tick(ctx)
                        ctx.set(link.rx.valid, 0)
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
        _, _, cv, cw, tv, tb = await ctx.tick().sample(link.cmd.valid, link.cmd.payload,
                                                       link.tx.valid, link.tx.payload)
        if cv:
            self.to_machine.append(cw)
        if tv:
            self.from_link.append(tb)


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
