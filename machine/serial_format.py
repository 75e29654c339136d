"""The serial link's wire format (no gateware here): frames, CRC-16, the retry rules.

The serial top (``hdl.serial_top``) puts the machine's two word streams on one UART (8N1).
Words travel in *frames*, each checked by a CRC, so that a corrupted or lost byte is
detected: a damaged command frame is answered with a NAK and its words never reach the
machine; the host resends it.

Frame: ``SYNC, type, seq, n, n x 4 data bytes (each word little-endian), crc_hi, crc_lo``,
the CRC (CRC-16/CCITT-FALSE: polynomial 0x1021, initial value 0xFFFF, no reflection) over
``type, seq, n`` and the data bytes.

Host -> machine (``SYNC = HOST_SYNC``, 0x5A):

- ``CMD`` (n = 1 .. ``frame_words``): command and data words in order (a long command is
  split over several frames; a frame may hold several commands).  The machine checks the
  whole frame first; then, if ``seq`` is the one it expects, it hands the words to the
  machine and answers ``CACK(seq)`` once the machine has taken them all (the expected
  ``seq`` advances); if ``seq`` is the previous one (the host did not hear the ACK) it
  answers ``CACK(seq)`` again and drops the words; otherwise, and for a frame with a bad
  CRC, a bad length, or one cut short (a byte more than ``timeout`` bit times after the one
  before), ``CNAK(expected seq)``.
- ``RACK`` (n = 0): the host received response frame ``seq`` (or, sent again after a
  timeout or a damaged response frame: "resend what follows ``seq``").  If the machine's
  pending response frame is ``seq`` it is released (the next one is collected); if it is
  ``seq + 1`` it is sent again; otherwise the RACK is ignored.
- ``RESET`` (n = 0): both sequence numbers to 0, any pending response frame dropped;
  answered ``RESET_ACK``.

Machine -> host (``SYNC = DEVICE_SYNC``, 0xA5):

- ``DATA`` / ``DATA_LAST`` (n = 1 .. ``frame_words``): response words; ``DATA_LAST`` ends
  with an acknowledge word (``last = 1``).  A response packet is cut into frames at its
  acknowledge and every ``frame_words`` words; each frame waits for its ``RACK``.
- ``CACK``, ``CNAK``, ``RESET_ACK`` (n = 0), as above.

Sequence numbers count frames modulo 256, separately for each direction, from 0.
"""

from enum import IntEnum

__all__ = ["HOST_SYNC", "DEVICE_SYNC", "HostFrame", "DeviceFrame", "CMD", "RACK", "RESET",
           "DATA", "DATA_LAST", "CACK",
           "CNAK", "RESET_ACK", "FRAME_WORDS", "TIMEOUT_BITS", "crc16", "encode_frame",
           "FrameDecoder"]

HOST_SYNC = 0x5A
DEVICE_SYNC = 0xA5


class HostFrame(IntEnum):
    """The frame types the host sends."""

    CMD = 0x01
    RACK = 0x02
    RESET = 0x03


class DeviceFrame(IntEnum):
    """The frame types the machine sends."""

    DATA = 0x10
    DATA_LAST = 0x11
    CACK = 0x20
    CNAK = 0x21
    RESET_ACK = 0x22


#: the frame types as plain ints, for the gateware's case patterns
CMD, RACK, RESET = (int(k) for k in HostFrame)
DATA, DATA_LAST, CACK, CNAK, RESET_ACK = (int(k) for k in DeviceFrame)
#: words per frame at most (a parameter of the gateware; this is its default)
FRAME_WORDS = 16
#: a frame whose next byte comes more than this many bit times after the one before is
#: abandoned (NAK)
TIMEOUT_BITS = 200


def crc16(data, crc=0xFFFF):
    """CRC-16/CCITT-FALSE of ``data`` (bytes), continuing from ``crc``."""
    for b in data:
        crc ^= b << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else crc << 1
            crc &= 0xFFFF
    return crc


def encode_frame(sync, kind, seq, words=()):
    """The bytes of one frame."""
    body = bytes([kind, seq & 0xFF, len(words)])
    for w in words:
        body += int(w & 0xFFFFFFFF).to_bytes(4, "little")
    c = crc16(body)
    return bytes([sync]) + body + bytes([c >> 8, c & 0xFF])


class FrameDecoder:
    """Incremental frame parser: ``feed(bytes)`` returns the complete frames found, each
    ``(kind, seq, words, ok)`` (``ok``: the CRC matched).  Bytes outside a frame (before a
    ``sync`` byte) are skipped; ``skipped`` counts them."""

    def __init__(self, sync, max_words=255):
        self.sync = sync
        self.max_words = max_words
        self._buf = bytearray()
        self.skipped = 0

    def feed(self, data):
        self._buf += data
        out = []
        while True:
            i = self._buf.find(bytes([self.sync]))
            if i < 0:
                self.skipped += len(self._buf)
                self._buf.clear()
                return out
            if i:
                self.skipped += i
                del self._buf[:i]
            if len(self._buf) < 4:
                return out
            n = self._buf[3]
            if n > self.max_words:
                self.skipped += 1
                del self._buf[:1]                 # not a frame start: look further
                continue
            size = 4 + 4 * n + 2
            if len(self._buf) < size:
                return out
            frame = bytes(self._buf[:size])
            del self._buf[:size]
            body = frame[1:4 + 4 * n]
            ok = crc16(body) == (frame[-2] << 8 | frame[-1])
            words = [int.from_bytes(frame[4 + 4 * k:8 + 4 * k], "little") for k in range(n)]
            out.append((frame[1], frame[2], words, ok))

    def clear(self):
        self._buf.clear()
