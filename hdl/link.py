"""The serial link: the machine's word streams over a byte stream, in CRC-checked frames.

``SerialLink(frame_words, timeout)`` sits between a UART's byte streams and the machine's
``cmd``/``rsp`` streams and implements the machine side of ``machine.serial_format``:

- receive: a host frame is parsed byte by byte into a frame buffer (``frame_words`` words,
  a memory) while its CRC is computed; only a complete frame with a good CRC, a valid
  length and the expected sequence number is handed to the machine (the words from the
  buffer, one by one, as the machine takes them), then acknowledged (``CACK``).  Anything
  else (bad CRC, bad length or type, a frame cut short) is answered ``CNAK`` with the
  expected sequence number, and its words never reach the machine; ``bad_frames`` counts
  such frames.  A frame is cut short when ``timeout`` cycles pass with no byte: each byte
  after SYNC must be taken at most ``timeout`` cycles after the one before (from the cycle
  one byte is taken to the cycle the next is: ``timeout`` is in time, ``timeout + 1`` is
  not; the frame is refused in that cycle, and a byte arriving in it is dropped).
- respond: the machine's response words are collected into a second buffer and sent as a
  ``DATA`` frame (``DATA_LAST`` when it ends with an acknowledge word) when the packet ends
  or the buffer is full; the frame is kept until the host acknowledges it (``RACK``) and
  sent again when the host asks; while a frame waits, the machine's ``rsp`` is held
  (back-pressure), so nothing is lost.
"""

from contextlib import contextmanager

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
        s = self._receive_registers(m)
        self._replies(m, s)
        self._frame_timeout(m, s)
        with m.FSM(name="rx_fsm"):
            self._parse_header(m, s)
            self._parse_data(m, s)
            self._check_frame(m, s)
            self._forward(m, s)
        self._collect_response(m, s)
        self._transmit_registers(s)
        with m.FSM(name="tx_fsm"):
            self._send_header(m, s)
            self._send_words(m, s)
            self._send_crc(m, s)
        return m

    # ================================================================ receive
    def _receive_registers(self, m):
        """The host frame's buffer (``cbuf``), the received byte and the frame's registers."""
        B, T = self._frame_words, self._timeout
        s = _Shared(m, self)
        m.submodules.cbuf = cbuf = Memory(shape=32, depth=B, init=[])
        s.cbuf_w = cbuf.write_port()
        s.cbuf_r = cbuf.read_port()
        m.d.comb += s.cbuf_r.en.eq(0)

        s.byte = self.rx.payload
        s.got = Signal()
        m.d.comb += [self.rx.ready.eq(1), s.got.eq(self.rx.valid)]

        s.rx_crc = Signal(16)
        s.r_type = Signal(8)
        s.r_seq = Signal(8)
        s.r_n = Signal(8)
        s.crc_hi = Signal(8)
        s.crc_ok = Signal()
        s.part = Signal(24)             # the first three bytes of a data word
        s.nbyte = Signal(2)
        s.widx = Signal(range(B + 1))
        s.exp_seq = Signal(8)
        s.timer = Signal(range(T + 1))
        s.fwd_word = Signal(32)
        return s

    def _replies(self, m, s):
        """The reply to the host (CACK / CNAK / RESET_ACK, one pending entry for the
        transmitter, set by ``s.reply``) and what a frame tells the response side."""
        s.reply_pending = Signal()
        s.reply_type = Signal(8)
        s.reply_seq = Signal(8)
        s.reply_taken = Signal()
        # a RACK or a RESET for the response side
        s.rack = Signal()
        s.rack_seq = Signal(8)
        s.link_reset = Signal()

        with m.If(s.reply_taken):
            m.d.sync += s.reply_pending.eq(0)

    def _frame_timeout(self, m, s):
        """``timed_out``: inside a frame, the last byte ``timeout + 1`` cycles ago and none
        since (``timer`` counts the cycles after it: 0 in the cycle after the byte)."""
        T = self._timeout
        timer = s.timer
        s.in_frame = Signal()
        with m.If(s.got | ~s.in_frame):
            m.d.sync += timer.eq(0)
        with m.Elif(timer != T):
            m.d.sync += timer.eq(timer + 1)
        s.timed_out = s.in_frame & (timer == T)

    def _parse_header(self, m, s):
        """SYNC, TYPE, SEQ, LEN: the frame's header bytes, into the CRC."""
        byte, rx_crc = s.byte, s.rx_crc
        with m.State("SYNC"):
            with m.If(s.got & (byte == fmt.HOST_SYNC)):
                m.d.sync += rx_crc.eq(0xFFFF)
                m.next = "TYPE"
        for state, target, nxt in (("TYPE", s.r_type, "SEQ"), ("SEQ", s.r_seq, "LEN")):
            with m.State(state), s.frame_byte():
                m.d.sync += [target.eq(byte), rx_crc.eq(crc16_next(rx_crc, byte))]
                m.next = nxt
        with m.State("LEN"), s.frame_byte():
            m.d.sync += [s.r_n.eq(byte), rx_crc.eq(crc16_next(rx_crc, byte)),
                         s.nbyte.eq(0), s.widx.eq(0)]
            with m.If(byte == 0):
                m.next = "CRC_HI"
            with m.Elif(byte > self._frame_words):
                s.refuse()                         # cannot be a frame of ours
                m.next = "SYNC"
            with m.Else():
                m.next = "DATA"

    def _parse_data(self, m, s):
        """DATA: the frame's data words, four bytes each, into the frame buffer and the CRC."""
        byte, rx_crc, nbyte, widx = s.byte, s.rx_crc, s.nbyte, s.widx
        with m.State("DATA"), s.frame_byte():
            m.d.sync += [rx_crc.eq(crc16_next(rx_crc, byte)), nbyte.eq(nbyte + 1),
                         s.part.eq(Cat(s.part[8:], byte))]
            with m.If(nbyte == 3):
                m.d.comb += [s.cbuf_w.addr.eq(widx), s.cbuf_w.data.eq(Cat(s.part, byte)),
                             s.cbuf_w.en.eq(1)]
                m.d.sync += widx.eq(widx + 1)
                with m.If(widx == s.r_n - 1):
                    m.next = "CRC_HI"

    def _check_frame(self, m, s):
        """CRC_HI, CRC_LO, CHECK: the CRC compared, then the frame run, acknowledged,
        refused or handed to the response side (RACK, RESET)."""
        byte, crc_hi, rx_crc = s.byte, s.crc_hi, s.rx_crc
        r_type, r_seq, r_n, exp_seq = s.r_type, s.r_seq, s.r_n, s.exp_seq
        with m.State("CRC_HI"), s.frame_byte():
            m.d.sync += crc_hi.eq(byte)
            m.next = "CRC_LO"
        with m.State("CRC_LO"), s.frame_byte():
            m.d.sync += s.crc_ok.eq(Cat(byte, crc_hi) == rx_crc)
            m.next = "CHECK"
        with m.State("CHECK"):
            m.next = "SYNC"
            with m.If(~s.crc_ok):
                s.refuse()
            with m.Elif((r_type == fmt.CMD) & (r_n != 0)):
                with m.If(r_seq == exp_seq):
                    m.d.sync += s.widx.eq(0)
                    m.next = "FWD_READ"
                with m.Elif(r_seq == (exp_seq - 1)[:8]):
                    s.reply(fmt.CACK, r_seq)       # a repeat: acknowledged, not run again
                with m.Else():
                    s.refuse()
            with m.Elif((r_type == fmt.RACK) & (r_n == 0)):
                m.d.comb += [s.rack.eq(1), s.rack_seq.eq(r_seq)]
            with m.Elif((r_type == fmt.RESET) & (r_n == 0)):
                m.d.comb += s.link_reset.eq(1)
                m.d.sync += exp_seq.eq(0)
                s.reply(fmt.RESET_ACK, 0)
            with m.Else():
                s.refuse()

    def _forward(self, m, s):
        """FWD_READ, FWD_LATCH, FWD_SEND: the frame's words to the machine, one by one, then
        the frame acknowledged."""
        # (the word goes through a register: no memory read data reaches the machine)
        widx = s.widx
        with m.State("FWD_READ"):
            m.d.comb += [s.cbuf_r.addr.eq(widx), s.cbuf_r.en.eq(1)]
            m.next = "FWD_LATCH"
        with m.State("FWD_LATCH"):
            m.d.sync += s.fwd_word.eq(s.cbuf_r.data)
            m.next = "FWD_SEND"
        with m.State("FWD_SEND"):
            m.d.comb += [self.cmd.valid.eq(1), self.cmd.payload.eq(s.fwd_word)]
            with m.If(self.cmd.ready):
                with m.If(widx == s.r_n - 1):
                    s.reply(fmt.CACK, s.r_seq)
                    m.d.sync += s.exp_seq.eq(s.exp_seq + 1)
                    m.next = "SYNC"
                with m.Else():
                    m.d.sync += widx.eq(widx + 1)
                    m.next = "FWD_READ"

    # ================================================================ respond
    def _collect_response(self, m, s):
        """The machine's response words into the response buffer (``rbuf``) until the packet
        ends or the buffer is full; the frame kept until its RACK, sent again on a repeated
        RACK."""
        B = self._frame_words
        rsp = self.rsp
        m.submodules.rbuf = rbuf = Memory(shape=32, depth=B, init=[])
        rbuf_w = rbuf.write_port()
        s.rbuf_r = rbuf.read_port()
        m.d.comb += s.rbuf_r.en.eq(0)
        s.r_count = r_count = Signal(range(B + 1))
        s.r_last = r_last = Signal()
        r_pending = Signal()            # a complete frame waits for its RACK
        s.r_send = r_send = Signal()    # ... and is to be sent (again)
        s.rsp_seq = rsp_seq = Signal(8)
        s.tx_data = Signal()            # the transmitter is sending the DATA frame

        with m.If(~r_pending & ~s.tx_data):
            m.d.comb += rsp.ready.eq(1)
            with m.If(rsp.valid):
                m.d.comb += [rbuf_w.addr.eq(r_count), rbuf_w.data.eq(rsp.payload.data),
                             rbuf_w.en.eq(1)]
                m.d.sync += r_count.eq(r_count + 1)
                with m.If(rsp.payload.last | (r_count == B - 1)):
                    m.d.sync += [r_pending.eq(1), r_send.eq(1), r_last.eq(rsp.payload.last)]
        with m.If(s.rack & r_pending):
            with m.If(s.rack_seq == rsp_seq):
                m.d.sync += [r_pending.eq(0), r_send.eq(0), r_count.eq(0),
                             rsp_seq.eq(rsp_seq + 1)]
            with m.Elif(s.rack_seq == (rsp_seq - 1)[:8]):
                m.d.sync += r_send.eq(1)
        with m.If(s.link_reset):
            m.d.sync += [r_pending.eq(0), r_send.eq(0), r_count.eq(0), rsp_seq.eq(0)]

    # ================================================================ transmit
    def _transmit_registers(self, s):
        """The frame being sent: its header fields, CRC and the word being sent."""
        s.t_type = Signal(8)
        s.t_seq = Signal(8)
        s.t_n = Signal(8)
        s.t_crc = Signal(16)
        s.t_word = Signal(32)
        s.t_widx = Signal(range(self._frame_words + 1))
        s.t_byte = Signal(2)

    def _send_header(self, m, s):
        """IDLE, H0..H3: a reply or a DATA frame taken, its header sent."""
        tx, t_n = self.tx, s.t_n
        with m.State("IDLE"):
            with m.If(s.reply_pending):
                m.d.comb += s.reply_taken.eq(1)
                m.d.sync += [s.t_type.eq(s.reply_type), s.t_seq.eq(s.reply_seq), t_n.eq(0)]
                m.next = "H0"
            with m.Elif(s.r_send & ~s.link_reset & ~s.rack):
                m.d.sync += [s.t_type.eq(Mux(s.r_last, fmt.DATA_LAST, fmt.DATA)),
                             s.t_seq.eq(s.rsp_seq), t_n.eq(s.r_count), s.r_send.eq(0),
                             s.tx_data.eq(1)]
                m.next = "H0"
        with m.State("H0"):
            m.d.sync += [s.t_crc.eq(0xFFFF), s.t_widx.eq(0)]
            s.send(fmt.DEVICE_SYNC, "H1", crc=False)
        with m.State("H1"):
            s.send(s.t_type, "H2")
        with m.State("H2"):
            s.send(s.t_seq, "H3")
        with m.State("H3"):
            m.d.comb += [tx.valid.eq(1), tx.payload.eq(t_n)]
            with m.If(tx.ready):
                m.d.sync += s.t_crc.eq(crc16_next(s.t_crc, t_n))
                with m.If(t_n == 0):
                    m.next = "C0"
                with m.Else():
                    m.next = "D_READ"

    def _send_words(self, m, s):
        """D_READ, D_LATCH, D_SEND: the frame's words from the response buffer, byte by
        byte."""
        tx, t_word, t_byte, t_widx = self.tx, s.t_word, s.t_byte, s.t_widx
        with m.State("D_READ"):
            m.d.comb += [s.rbuf_r.addr.eq(t_widx), s.rbuf_r.en.eq(1)]
            m.d.sync += t_byte.eq(0)
            m.next = "D_LATCH"
        with m.State("D_LATCH"):
            m.d.sync += t_word.eq(s.rbuf_r.data)
            m.next = "D_SEND"
        with m.State("D_SEND"):
            m.d.comb += [tx.valid.eq(1), tx.payload.eq(t_word[:8])]
            with m.If(tx.ready):
                m.d.sync += [s.t_crc.eq(crc16_next(s.t_crc, t_word[:8])),
                             t_word.eq(t_word >> 8), t_byte.eq(t_byte + 1)]
                with m.If(t_byte == 3):
                    m.d.sync += t_widx.eq(t_widx + 1)
                    with m.If(t_widx == s.t_n - 1):
                        m.next = "C0"
                    with m.Else():
                        m.next = "D_READ"

    def _send_crc(self, m, s):
        """C0, C1: the frame's CRC, then back to IDLE."""
        tx = self.tx
        with m.State("C0"):
            s.send(s.t_crc[8:], "C1", crc=False)
        with m.State("C1"):
            m.d.comb += [tx.valid.eq(1), tx.payload.eq(s.t_crc[:8])]
            with m.If(tx.ready):
                m.d.sync += s.tx_data.eq(0)
                m.next = "IDLE"


class _Shared:
    """What the stages of one ``SerialLink`` elaboration share: its registers (attributes)
    and the helpers that reply to the host, refuse a frame, take a frame's byte and send one."""

    def __init__(self, m, link):
        self._m, self._link = m, link

    def reply(self, kind, seq):
        """Queue a reply frame (CACK / CNAK / RESET_ACK) for the transmitter."""
        self._m.d.sync += [self.reply_pending.eq(1), self.reply_type.eq(kind),
                           self.reply_seq.eq(seq)]

    def refuse(self):
        """Refuse the host frame: CNAK with the expected sequence number, counted."""
        self.reply(fmt.CNAK, self.exp_seq)
        bad = self._link.bad_frames
        self._m.d.sync += bad.eq(bad + 1)

    @contextmanager
    def frame_byte(self):
        """Inside a frame: refused on a timeout, else the body runs when a byte is received."""
        m = self._m
        m.d.comb += self.in_frame.eq(1)
        with m.If(self.timed_out):
            self.refuse()
            m.next = "SYNC"
        with m.Elif(self.got):
            yield

    def send(self, value, next_state, crc=True):
        """Offer the byte ``value`` to the transmitter (into the CRC unless not ``crc``), then
        go to ``next_state``."""
        m, tx = self._m, self._link.tx
        m.d.comb += [tx.valid.eq(1), tx.payload.eq(value)]
        with m.If(tx.ready):
            if crc:
                m.d.sync += self.t_crc.eq(crc16_next(self.t_crc, value))
            m.next = next_state
