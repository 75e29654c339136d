"""The serial link: the machine's word streams over a byte stream, in CRC-checked frames.

``SerialLink(frame_words, timeout)`` sits between a UART's byte streams and the machine's
``cmd``/``rsp`` streams and implements the machine side of ``machine.serial_format``:

- receive: a host frame is parsed byte by byte into a frame buffer (``frame_words`` words,
  a memory) while its CRC is computed; only a complete frame with a good CRC, a valid
  length and the expected sequence number is handed to the machine (the words from the
  buffer, one by one, as the machine takes them), then acknowledged (``CACK``).  Anything
  else (bad CRC, bad length or type, a frame cut short: no byte for ``timeout`` cycles) is
  answered ``CNAK`` with the expected sequence number, and its words never reach the
  machine; ``bad_frames`` counts such frames.
- respond: the machine's response words are collected into a second buffer and sent as a
  ``DATA`` frame (``DATA_LAST`` when it ends with an acknowledge word) when the packet ends
  or the buffer is full; the frame is kept until the host acknowledges it (``RACK``) and
  sent again when the host asks; while a frame waits, the machine's ``rsp`` is held
  (back-pressure), so nothing is lost.
"""

from amaranth import *
from amaranth.lib import stream, wiring
from amaranth.lib.memory import Memory
from amaranth.lib.wiring import In, Out

from machine.checks import check_int

from machine import serial_format as fmt
from .host_port import host_streams

__all__ = ["SerialLink", "crc16_next"]


def _crc16_matrix():
    """For each bit of the next CRC, the bits of ``Cat(crc, byte)`` it is the XOR of (the
    CRC is linear: worked out once on sets of input bits)."""
    state = [{i} ^ ({16 + i - 8} if i >= 8 else set()) for i in range(16)]
    for _ in range(8):
        top = state[15]
        new = [set() for _ in range(16)]
        for i in range(15, 0, -1):
            new[i] = set(state[i - 1])
        new[0] = set()
        for i in range(16):
            if 0x1021 >> i & 1:
                new[i] ^= top
        state = new
    return [sorted(s) for s in state]


_CRC16_MATRIX = _crc16_matrix()


def crc16_next(crc, byte):
    """CRC-16/CCITT-FALSE after one more byte (``fmt.crc16``), as a 16-bit expression: each
    bit an XOR of a few bits of ``crc`` and ``byte``."""
    bits = Cat(crc, byte)
    out = []
    for taps in _CRC16_MATRIX:
        v = Const(0, 1)
        for t in taps:
            v = v ^ bits[t]
        out.append(v)
    return Cat(*out)


class SerialLink(wiring.Component):
    """Machine side of the framed serial link.

    Members
    -------
    rx : In(stream.Signature(8))          bytes from the host (a UART receiver)
    tx : Out(stream.Signature(8))         bytes to the host (a UART transmitter)
    cmd : Out(stream.Signature(32))       to the machine's command stream
    rsp : In(stream.Signature(RSP_LAYOUT))   from the machine's response stream
    bad_frames : Out(16)                  host frames refused (bad CRC, length, type, cut short)
    """

    def __new__(cls, frame_words=fmt.FRAME_WORDS, timeout=10_000, *, src_loc_at=0):
        frame_words = check_int(frame_words, "frame_words", 1, 255)
        timeout = check_int(timeout, "timeout (clock cycles)", 16, 1 << 30)
        self = super().__new__(cls, src_loc_at=src_loc_at + 1)
        self._frame_words, self._timeout = frame_words, timeout
        return self

    def __init__(self, frame_words=fmt.FRAME_WORDS, timeout=10_000, *, src_loc_at=0):
        super().__init__({
            "rx": In(stream.Signature(8)),
            "tx": Out(stream.Signature(8)),
            **host_streams(flipped=True),
            "bad_frames": Out(16),
        })

    frame_words = property(lambda self: self._frame_words)
    timeout = property(lambda self: self._timeout)

    def elaborate(self, platform):
        m = Module()
        B = self._frame_words
        T = self._timeout

        # ================================================================ receive
        m.submodules.cbuf = cbuf = Memory(shape=32, depth=B, init=[])
        cbuf_w = cbuf.write_port()
        cbuf_r = cbuf.read_port()
        m.d.comb += cbuf_r.en.eq(0)

        byte = self.rx.payload
        got = Signal()
        m.d.comb += [self.rx.ready.eq(1), got.eq(self.rx.valid)]

        rx_crc = Signal(16)
        r_type = Signal(8)
        r_seq = Signal(8)
        r_n = Signal(8)
        crc_hi = Signal(8)
        crc_ok = Signal()
        part = Signal(24)               # the first three bytes of a data word
        nbyte = Signal(2)
        widx = Signal(range(B + 1))
        exp_seq = Signal(8)
        timer = Signal(range(T + 1))
        fwd_word = Signal(32)

        # reply to the host (CACK / CNAK / RESET_ACK): one pending entry for the transmitter
        reply_pending = Signal()
        reply_type = Signal(8)
        reply_seq = Signal(8)
        reply_taken = Signal()
        # a RACK or a RESET for the response side
        rack = Signal()
        rack_seq = Signal(8)
        link_reset = Signal()

        with m.If(reply_taken):
            m.d.sync += reply_pending.eq(0)

        def reply(kind, seq):
            m.d.sync += [reply_pending.eq(1), reply_type.eq(kind), reply_seq.eq(seq)]

        def refuse():
            reply(fmt.CNAK, exp_seq)
            m.d.sync += self.bad_frames.eq(self.bad_frames + 1)

        in_frame = Signal()
        with m.If(got | ~in_frame):
            m.d.sync += timer.eq(0)
        with m.Elif(timer != T):
            m.d.sync += timer.eq(timer + 1)
        timed_out = in_frame & (timer == T)

        with m.FSM(name="rx_fsm"):
            with m.State("SYNC"):
                with m.If(got & (byte == fmt.HOST_SYNC)):
                    m.d.sync += rx_crc.eq(0xFFFF)
                    m.next = "TYPE"
            for state, target, nxt in (("TYPE", r_type, "SEQ"), ("SEQ", r_seq, "LEN")):
                with m.State(state):
                    m.d.comb += in_frame.eq(1)
                    with m.If(timed_out):
                        refuse()
                        m.next = "SYNC"
                    with m.Elif(got):
                        m.d.sync += [target.eq(byte), rx_crc.eq(crc16_next(rx_crc, byte))]
                        m.next = nxt
            with m.State("LEN"):
                m.d.comb += in_frame.eq(1)
                with m.If(timed_out):
                    refuse()
                    m.next = "SYNC"
                with m.Elif(got):
                    m.d.sync += [r_n.eq(byte), rx_crc.eq(crc16_next(rx_crc, byte)),
                                 nbyte.eq(0), widx.eq(0)]
                    with m.If(byte == 0):
                        m.next = "CRC_HI"
                    with m.Elif(byte > B):
                        refuse()                       # cannot be a frame of ours
                        m.next = "SYNC"
                    with m.Else():
                        m.next = "DATA"
            with m.State("DATA"):
                m.d.comb += in_frame.eq(1)
                with m.If(timed_out):
                    refuse()
                    m.next = "SYNC"
                with m.Elif(got):
                    m.d.sync += [rx_crc.eq(crc16_next(rx_crc, byte)), nbyte.eq(nbyte + 1),
                                 part.eq(Cat(part[8:], byte))]
                    with m.If(nbyte == 3):
                        m.d.comb += [cbuf_w.addr.eq(widx), cbuf_w.data.eq(Cat(part, byte)),
                                     cbuf_w.en.eq(1)]
                        m.d.sync += widx.eq(widx + 1)
                        with m.If(widx == r_n - 1):
                            m.next = "CRC_HI"
            with m.State("CRC_HI"):
                m.d.comb += in_frame.eq(1)
                with m.If(timed_out):
                    refuse()
                    m.next = "SYNC"
                with m.Elif(got):
                    m.d.sync += crc_hi.eq(byte)
                    m.next = "CRC_LO"
            with m.State("CRC_LO"):
                m.d.comb += in_frame.eq(1)
                with m.If(timed_out):
                    refuse()
                    m.next = "SYNC"
                with m.Elif(got):
                    m.d.sync += crc_ok.eq(Cat(byte, crc_hi) == rx_crc)
                    m.next = "CHECK"
            with m.State("CHECK"):
                m.next = "SYNC"
                with m.If(~crc_ok):
                    refuse()
                with m.Elif((r_type == fmt.CMD) & (r_n != 0)):
                    with m.If(r_seq == exp_seq):
                        m.d.sync += widx.eq(0)
                        m.next = "FWD_READ"
                    with m.Elif(r_seq == (exp_seq - 1)[:8]):
                        reply(fmt.CACK, r_seq)         # a repeat: acknowledged, not run again
                    with m.Else():
                        refuse()
                with m.Elif((r_type == fmt.RACK) & (r_n == 0)):
                    m.d.comb += [rack.eq(1), rack_seq.eq(r_seq)]
                with m.Elif((r_type == fmt.RESET) & (r_n == 0)):
                    m.d.comb += link_reset.eq(1)
                    m.d.sync += exp_seq.eq(0)
                    reply(fmt.RESET_ACK, 0)
                with m.Else():
                    refuse()
            # the frame's words to the machine, one by one
            # (the word goes through a register: no memory read data reaches the machine)
            with m.State("FWD_READ"):
                m.d.comb += [cbuf_r.addr.eq(widx), cbuf_r.en.eq(1)]
                m.next = "FWD_LATCH"
            with m.State("FWD_LATCH"):
                m.d.sync += fwd_word.eq(cbuf_r.data)
                m.next = "FWD_SEND"
            with m.State("FWD_SEND"):
                m.d.comb += [self.cmd.valid.eq(1), self.cmd.payload.eq(fwd_word)]
                with m.If(self.cmd.ready):
                    with m.If(widx == r_n - 1):
                        reply(fmt.CACK, r_seq)
                        m.d.sync += exp_seq.eq(exp_seq + 1)
                        m.next = "SYNC"
                    with m.Else():
                        m.d.sync += widx.eq(widx + 1)
                        m.next = "FWD_READ"

        # ================================================================ respond
        m.submodules.rbuf = rbuf = Memory(shape=32, depth=B, init=[])
        rbuf_w = rbuf.write_port()
        rbuf_r = rbuf.read_port()
        m.d.comb += rbuf_r.en.eq(0)
        r_count = Signal(range(B + 1))
        r_last = Signal()
        r_pending = Signal()            # a complete frame waits for its RACK
        r_send = Signal()               # ... and is to be sent (again)
        rsp_seq = Signal(8)
        tx_data = Signal()              # the transmitter is sending the DATA frame

        with m.If(~r_pending & ~tx_data):
            m.d.comb += self.rsp.ready.eq(1)
            with m.If(self.rsp.valid):
                m.d.comb += [rbuf_w.addr.eq(r_count), rbuf_w.data.eq(self.rsp.payload.data),
                             rbuf_w.en.eq(1)]
                m.d.sync += r_count.eq(r_count + 1)
                with m.If(self.rsp.payload.last | (r_count == B - 1)):
                    m.d.sync += [r_pending.eq(1), r_send.eq(1), r_last.eq(self.rsp.payload.last)]
        with m.If(rack & r_pending):
            with m.If(rack_seq == rsp_seq):
                m.d.sync += [r_pending.eq(0), r_send.eq(0), r_count.eq(0),
                             rsp_seq.eq(rsp_seq + 1)]
            with m.Elif(rack_seq == (rsp_seq - 1)[:8]):
                m.d.sync += r_send.eq(1)
        with m.If(link_reset):
            m.d.sync += [r_pending.eq(0), r_send.eq(0), r_count.eq(0), rsp_seq.eq(0)]

        # ================================================================ transmit
        t_type = Signal(8)
        t_seq = Signal(8)
        t_n = Signal(8)
        t_crc = Signal(16)
        t_word = Signal(32)
        t_widx = Signal(range(B + 1))
        t_byte = Signal(2)
        tx = self.tx

        def send(value, next_state, crc=True):
            m.d.comb += [tx.valid.eq(1), tx.payload.eq(value)]
            with m.If(tx.ready):
                if crc:
                    m.d.sync += t_crc.eq(crc16_next(t_crc, value))
                m.next = next_state

        with m.FSM(name="tx_fsm"):
            with m.State("IDLE"):
                with m.If(reply_pending):
                    m.d.comb += reply_taken.eq(1)
                    m.d.sync += [t_type.eq(reply_type), t_seq.eq(reply_seq), t_n.eq(0)]
                    m.next = "H0"
                with m.Elif(r_send & ~link_reset & ~rack):
                    m.d.sync += [t_type.eq(Mux(r_last, fmt.DATA_LAST, fmt.DATA)),
                                 t_seq.eq(rsp_seq), t_n.eq(r_count), r_send.eq(0),
                                 tx_data.eq(1)]
                    m.next = "H0"
            with m.State("H0"):
                m.d.sync += [t_crc.eq(0xFFFF), t_widx.eq(0)]
                send(fmt.DEVICE_SYNC, "H1", crc=False)
            with m.State("H1"):
                send(t_type, "H2")
            with m.State("H2"):
                send(t_seq, "H3")
            with m.State("H3"):
                m.d.comb += [tx.valid.eq(1), tx.payload.eq(t_n)]
                with m.If(tx.ready):
                    m.d.sync += t_crc.eq(crc16_next(t_crc, t_n))
                    with m.If(t_n == 0):
                        m.next = "C0"
                    with m.Else():
                        m.next = "D_READ"
            with m.State("D_READ"):
                m.d.comb += [rbuf_r.addr.eq(t_widx), rbuf_r.en.eq(1)]
                m.d.sync += t_byte.eq(0)
                m.next = "D_LATCH"
            with m.State("D_LATCH"):
                m.d.sync += t_word.eq(rbuf_r.data)
                m.next = "D_SEND"
            with m.State("D_SEND"):
                m.d.comb += [tx.valid.eq(1), tx.payload.eq(t_word[:8])]
                with m.If(tx.ready):
                    m.d.sync += [t_crc.eq(crc16_next(t_crc, t_word[:8])),
                                 t_word.eq(t_word >> 8), t_byte.eq(t_byte + 1)]
                    with m.If(t_byte == 3):
                        m.d.sync += t_widx.eq(t_widx + 1)
                        with m.If(t_widx == t_n - 1):
                            m.next = "C0"
                        with m.Else():
                            m.next = "D_READ"
            with m.State("C0"):
                send(t_crc[8:], "C1", crc=False)
            with m.State("C1"):
                m.d.comb += [tx.valid.eq(1), tx.payload.eq(t_crc[:8])]
                with m.If(tx.ready):
                    m.d.sync += tx_data.eq(0)
                    m.next = "IDLE"
        return m
