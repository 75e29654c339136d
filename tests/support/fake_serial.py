"""Stand-ins for what may be at the other end of a serial port, for tests without hardware.

``FakePort(mode)`` listens on a loopback TCP port; ``url`` (``socket://127.0.0.1:PORT``) is
what pyserial's ``serial_for_url`` opens, as for the Verilated serial top
(``host.device.verilator_serial``).  Each connection it accepts is answered by ``mode``:

- ``"silent"``: reads whatever comes and never answers (a port with nothing behind it);
- ``"garbage"``: answers with an endless stream of bytes that hold no frame;
- ``"close"``: closes the connection at once (the other end goes away);
- ``"machine"``: a machine of the link's frame format (``machine.serial_format``) that
  answers RESET, acknowledges command frames and answers INFO with ``info`` (a list of
  words: ``machine.protocol.info_words`` of some design, or anything else) and STATUS with the
  cycles an INFO takes (``machine.timing``): a machine built for another configuration,
  or one that is no CBM machine at all, that answers the protocol correctly otherwise.

It uses the format's frame encoder and decoder (``machine.serial_format``, whose CRC
``tests/host/device/test_serial.py`` checks against CRC-16/CCITT-FALSE) and none of the
host's transport.
"""

import os
import select
import socket
import threading

from machine import serial_format as fmt
from machine.protocol import INFO_WORDS, OP_INFO, OP_STATUS, split_word

__all__ = ["FakePort"]


class FakePort:
    def __init__(self, mode, info=None):
        if mode not in ("silent", "garbage", "close", "machine"):
            raise ValueError(mode)
        self.mode, self.info = mode, info
        self.connections = 0
        self._srv = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._srv.bind(("127.0.0.1", 0))
        self._srv.listen(4)
        self._srv.settimeout(0.1)
        self.url = f"socket://127.0.0.1:{self._srv.getsockname()[1]}"
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, daemon=True, name="fake-serial-port")
        self._thread.start()

    def _serve(self):
        while not self._stop.is_set():
            try:
                conn, _ = self._srv.accept()
            except (socket.timeout, OSError):
                continue
            self.connections += 1
            try:
                self._handle(conn)
            except OSError:
                pass
            finally:
                conn.close()

    def _handle(self, conn):
        if self.mode == "close":
            return
        conn.setblocking(False)
        dec = fmt.FrameDecoder(fmt.HOST_SYNC)
        rsp_seq = 0
        while not self._stop.is_set():
            if self.mode == "garbage":
                # bytes that never hold a device frame (no DEVICE_SYNC among them)
                junk = bytes(b for b in os.urandom(512) if b != fmt.DEVICE_SYNC)
                try:
                    conn.send(junk)
                except BlockingIOError:
                    pass
            ready, _, _ = select.select([conn], [], [], 0.01)
            if not ready:
                continue
            data = conn.recv(4096)
            if not data:
                return                                  # the host closed the port
            if self.mode != "machine":
                continue
            for kind, seq, words, ok in dec.feed(data):
                if not ok:
                    continue
                out = b""
                if kind == fmt.RESET:
                    rsp_seq = 0
                    out = fmt.encode_frame(fmt.DEVICE_SYNC, fmt.RESET_ACK, 0)
                elif kind == fmt.CMD:
                    out = fmt.encode_frame(fmt.DEVICE_SYNC, fmt.CACK, seq)
                    for w in words:
                        packet = self._answer(split_word(w)[0])
                        if packet is not None:
                            out += fmt.encode_frame(fmt.DEVICE_SYNC, fmt.DATA_LAST, rsp_seq, packet)
                            rsp_seq = (rsp_seq + 1) & 0xFF
                conn.sendall(out)                      # (RACKs need no answer here)

    def _answer(self, opcode):
        """The response packet (words and the acknowledge) to a command word."""
        if opcode == OP_INFO:
            return list(self.info) + [OP_INFO << 24]
        if opcode == OP_STATUS:
            # the command before took INFO_WORDS + 2 cycles (accepted at 100), no waits
            took = INFO_WORDS + 2
            return [0, 200, 0, 100, 100 + took, 0, 0, OP_STATUS << 24]
        return None

    def close(self):
        self._stop.set()
        self._thread.join(timeout=10)
        self._srv.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
