"""The machine on a serial line as a device: ``--device serial:PORT[@BAUD]``.

One machine per port (``PORT`` may list several, comma-separated, one per module), each a
board built by ``cbm build`` (or the Verilated serial top of ``host.device.verilator_serial``
behind pyserial's ``socket://``).  ``SerialTransport`` speaks the link of
``machine.serial_format``: a request's words go in CRC-checked frames, each resent until the
machine acknowledges it (a damaged or cut frame is answered with a NAK and never reaches the
machine); response frames are checked the same way and asked for again when damaged or
missing.  After every command a STATUS reads the machine's cycle counter latched when the
command was accepted and when its ``done`` rose, so ``ProtocolDevice`` checks every command
against the timing model exactly as for the simulated machines.  On a resident module
array (a board built with ``cbm build --resident``, ``host.device.resident``) a
BRAIN_STATUS follows BRAIN_TABLE and BRAIN_RUN instead, and MODULE, which the array answers
itself, is followed by nothing.  ``stats`` counts what the link had to repair.
"""

import time

from machine import serial_format as fmt
from machine.protocol import OP_BRAIN_RUN, OP_BRAIN_STATUS, OP_BRAIN_TABLE, OP_MODULE, split_word

from .base import DeviceError
from .protocol import Protocol
from .protocol_device import ProtocolDevice
from .spec import DEFAULT_BAUD

__all__ = ["SerialDevice", "SerialTransport", "RESET_WAIT_S"]

#: seconds the link reset that opens a port may take before the port is refused as having no
#: machine (a RESET frame is sent every ``timeout`` seconds meanwhile)
RESET_WAIT_S = 5.0


class SerialTransport:
    """The framed link to one machine (the host side of ``machine.serial_format``).

    ``timeout``: seconds without an answer before a frame is resent (or, for responses,
    asked for again); ``max_wait``: seconds a command may take in all before the device
    gives up; ``retries``: resends of one command frame before giving up; ``reset_wait``:
    seconds the link reset on opening may take (default ``RESET_WAIT_S``).  Every failure of
    the port (it cannot be opened, it closes, no machine answers) is a ``DeviceError``
    naming the port.
    """

    def __init__(self, port, design, baud=DEFAULT_BAUD, frame_words=fmt.FRAME_WORDS,
                 timeout=0.5, max_wait=120.0, retries=50, reset_wait=None):
        try:
            import serial
        except ImportError:
            raise DeviceError("the serial device needs pyserial; install it with: "
                              "pip install pyserial") from None
        try:
            self._ser = serial.serial_for_url(port, baudrate=baud, timeout=0.01)
        except (serial.SerialException, ValueError, OSError) as e:
            raise DeviceError(f"cannot open serial port {port!r}: {e}") from None
        self._link_errors = (serial.SerialException, OSError)
        self.port, self.baud = port, baud
        self.frame_words = frame_words
        self.timeout, self.max_wait, self.retries = timeout, max_wait, retries
        self.reset_wait = RESET_WAIT_S if reset_wait is None else float(reset_wait)
        self._dec = fmt.FrameDecoder(fmt.DEVICE_SYNC, max_words=255)
        self._cmd_seq = 0
        self._rsp_seq = 0               # the next response frame expected
        self._pending = []              # frames received before they were asked for
        self._protocol = Protocol(design)
        self._early = []
        self.stats = {"cmd_frames": 0, "cmd_naks": 0, "cmd_timeouts": 0, "rsp_frames": 0,
                      "rsp_bad": 0, "rsp_timeouts": 0, "rsp_duplicates": 0}
        try:
            self._reset()
        except BaseException:
            self.close()
            raise

    # ------------------------------------------------------------------ bytes and frames
    def _link_failed(self, e):
        return DeviceError(f"serial port {self.port}: the link failed "
                           f"({' '.join(str(e).split()) or type(e).__name__})")

    def _send(self, kind, seq, words=()):
        try:
            self._ser.write(fmt.encode_frame(fmt.HOST_SYNC, kind, seq, words))
            self._ser.flush()
        except self._link_errors as e:
            raise self._link_failed(e) from None

    def _next_frame(self, deadline):
        """The next frame from the machine, or None at ``deadline`` (also while bytes that
        hold no frame keep coming)."""
        while True:
            if self._pending:
                return self._pending.pop(0)
            try:
                data = self._ser.read(max(1, self._ser.in_waiting))
            except self._link_errors as e:
                raise self._link_failed(e) from None
            if data:
                self._pending.extend(self._dec.feed(data))
            if not self._pending and time.monotonic() >= deadline:
                return None

    def _reset(self):
        start = time.monotonic()
        for _ in range(self.retries):
            self._send(fmt.RESET, 0)
            deadline = time.monotonic() + self.timeout
            while True:
                f = self._next_frame(deadline)
                if f is None:
                    break
                kind, _, _, ok = f
                if ok and kind == fmt.RESET_ACK:
                    self._cmd_seq = self._rsp_seq = 0
                    self._pending.clear()
                    return
            if time.monotonic() - start >= self.reset_wait:
                break
        raise DeviceError(f"serial port {self.port}: no machine answered the link reset within "
                          f"{time.monotonic() - start:.1f} s (a board built by cbm build, at "
                          f"{self.baud} baud?)")

    def _send_command_frame(self, words, start):
        seq = self._cmd_seq
        for _ in range(self.retries):
            self._send(fmt.CMD, seq, words)
            self.stats["cmd_frames"] += 1
            deadline = time.monotonic() + self.timeout
            while True:
                f = self._next_frame(deadline)
                if f is None:
                    self.stats["cmd_timeouts"] += 1
                    self._dec.clear()
                    if self._early:                         # a response frame may wait for us
                        self._send(fmt.RACK, (self._rsp_seq - 1) & 0xFF)
                    break                                   # resend
                kind, fseq, fwords, ok = f
                if ok and kind == fmt.CACK and fseq == seq:
                    self._cmd_seq = (seq + 1) & 0xFF
                    return
                if ok and kind == fmt.CNAK:
                    self.stats["cmd_naks"] += 1
                    break                                   # resend
                if ok and kind in (fmt.DATA, fmt.DATA_LAST):
                    # a response while this frame's words are still being taken (a resident
                    # brain's values between its drives): taken and acknowledged now, or
                    # the machine, holding it, would never take the rest
                    self._take_early(kind, fseq, fwords)
                    continue
                if not ok:
                    self.stats["rsp_bad"] += 1
            if time.monotonic() - start > self.max_wait:
                break
        raise DeviceError(f"serial port {self.port}: command frame {seq} not acknowledged "
                          f"after {self.retries} tries")

    def _take_early(self, kind, seq, words):
        """A response frame that came while command frames were being sent: kept and
        acknowledged if it is the next one (a repeat of one taken is dropped; a time-out asks
        for what follows)."""
        if seq != self._rsp_seq:
            self.stats["rsp_duplicates"] += 1
            return
        self.stats["rsp_frames"] += 1
        self._early.append((kind, words))
        self._send(fmt.RACK, seq)
        self._rsp_seq = (seq + 1) & 0xFF

    def _words(self, request_words, n_response):
        """Send a request's words; its response packet (up to and with the acknowledge)."""
        start = time.monotonic()
        self._early = []
        B = self.frame_words
        for i in range(0, len(request_words), B):
            self._send_command_frame(request_words[i:i + B], start)
        packet = [w for _, words in self._early for w in words]
        if self._early and self._early[-1][0] == fmt.DATA_LAST:
            return packet
        if len(packet) > n_response:
            raise DeviceError(f"serial port {self.port}: response longer than {n_response} words")
        while True:
            f = self._next_frame(time.monotonic() + self.timeout)
            if f is None:
                # nothing (more) came: ask again for what follows the last frame received
                self.stats["rsp_timeouts"] += 1
                if time.monotonic() - start > self.max_wait:
                    raise DeviceError(f"serial port {self.port}: no response within "
                                      f"{self.max_wait:g} s")
                self._dec.clear()
                self._send(fmt.RACK, (self._rsp_seq - 1) & 0xFF)
                continue
            kind, seq, words, ok = f
            if not ok:
                self.stats["rsp_bad"] += 1
                self._dec.clear()
                self._send(fmt.RACK, (self._rsp_seq - 1) & 0xFF)
                continue
            if kind not in (fmt.DATA, fmt.DATA_LAST):
                continue                                    # a late CACK/CNAK
            if seq != self._rsp_seq:
                self.stats["rsp_duplicates"] += 1           # a repeat of one we have
                continue
            self.stats["rsp_frames"] += 1
            packet.extend(words)
            self._send(fmt.RACK, seq)
            self._rsp_seq = (seq + 1) & 0xFF
            if kind == fmt.DATA_LAST:
                return packet
            if len(packet) > n_response:
                raise DeviceError(f"serial port {self.port}: response longer than "
                                  f"{n_response} words")

    # ------------------------------------------------------------------ the transport
    def transact(self, request):
        """``(packet, accepted, done)``: the response and the cycles the machine latched, the
        accept cycle advanced by the cycles the command waited on this (slow) host, so that
        ``done - accepted`` is the count of a host at full rate (the timing model's).  A
        brain command is timed by BRAIN_STATUS (``None, None`` where it was refused);
        MODULE and BRAIN_STATUS are not timed (``None, None``)."""
        if self._ser is None:
            raise DeviceError("the serial device has been closed")
        packet = self._words(request.words, request.n_response)
        op = request.words[0] >> 24
        if op in (OP_MODULE, OP_BRAIN_STATUS):
            return packet, None, None
        if op in (OP_BRAIN_TABLE, OP_BRAIN_RUN):
            if not packet or split_word(packet[-1])[0] != op:   # refused: not resident, a bad table
                return packet, None, None
            status = self._protocol.brain_status()
        else:
            status = self._protocol.status()
        st = status.decode(self._words(status.words, status.n_response))
        return packet, st.last_accepted + st.last_waits, st.last_done

    def close(self):
        if self._ser is not None:
            self._ser.close()
            self._ser = None


class SerialDevice(ProtocolDevice):
    name = "serial"

    def __init__(self, design, n_modules, ports=(), baud=DEFAULT_BAUD, check_timing=True,
                 **options):
        if not ports:
            raise DeviceError("the serial device needs a port: --device serial:PORT[@BAUD]")
        if len(ports) != n_modules:
            raise DeviceError(f"the serial device has {len(ports)} machine(s) "
                              f"({','.join(ports)}); this run needs {n_modules} (one port per "
                              f"module, comma-separated)")
        transports = []
        try:
            for p in ports:
                transports.append(SerialTransport(p, design, baud, **options))
        except Exception:
            for t in transports:
                t.close()
            raise
        super().__init__(design, transports, check_timing)
        try:
            self.info()                             # every board is built for this design
        except BaseException:
            self.close()
            raise

    def where(self, b):
        return f"serial port {self._transports[b].port}"

    @property
    def stats(self):
        """The link's repairs, summed over the modules (kept after ``close``)."""
        out = dict(getattr(self, "_closed_stats", {}))
        for t in self._transports:
            for k, v in t.stats.items():
                out[k] = out.get(k, 0) + v
        return out

    def close(self):
        self._closed_stats = self.stats
        super().close()
