"""The Verilated serial top behind a TCP port: a serial line for tests without hardware.

``VerilatedSerial(design, divisor)`` compiles the machine behind its serial link and UART
(``hdl.serial_top``; ``modules`` and ``resident``: a module array there, as on a board built
with ``cbm build --modules K [--resident]``; ``host.device.verilator.build_library(..., serial=...)``), listens on
``127.0.0.1`` (an ephemeral port; ``url`` is ``socket://127.0.0.1:PORT``, which pyserial's
``serial_for_url`` opens) and, in a thread, bridges the one connection it accepts to the
model's UART: bytes from the socket are sent on the top's ``rx`` pin bit by bit, bytes the
top sends on ``tx`` go back to the socket.  The model's clock runs in steps of ``chunk``
cycles while the bridge serves (simulated time does not wait for the host).

``host_bit_cycles`` is the host's bit period in clock cycles (default ``divisor``, the
board's baud; to 1/256 of a cycle): a host whose baud is a few per cent off the board's clock
/ divisor, in both directions; ``framing_errors`` counts the bytes from the top the host's
end read with a bad stop bit.

``faults`` (a ``ByteFaults``) damages the byte streams on purpose: bytes dropped or with a
bit flipped, counted per direction, to test that the link detects and recovers from them.
Only the loopback address is used.
"""

import ctypes
import select
import socket
import threading

from .base import DeviceError
from .verilator import build_library

__all__ = ["VerilatedSerial", "ByteFaults"]

_LIBS = {}


def _load(path):
    lib = _LIBS.get(path)
    if lib is None:
        lib = ctypes.CDLL(path)
        lib.cbms_new.restype = ctypes.c_void_p
        lib.cbms_new.argtypes = [ctypes.c_int]
        lib.cbms_free.argtypes = [ctypes.c_void_p]
        lib.cbms_push.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int]
        lib.cbms_run.argtypes = [ctypes.c_void_p, ctypes.c_uint64, ctypes.c_char_p, ctypes.c_int]
        lib.cbms_run.restype = ctypes.c_int
        lib.cbms_pending.argtypes = [ctypes.c_void_p]
        lib.cbms_pending.restype = ctypes.c_int
        for name in ("cbms_cycle", "cbms_framing_errors"):
            getattr(lib, name).argtypes = [ctypes.c_void_p]
            getattr(lib, name).restype = ctypes.c_uint64
        lib.cbms_bad_frames.argtypes = [ctypes.c_void_p]
        lib.cbms_bad_frames.restype = ctypes.c_uint32
        _LIBS[path] = lib
    return lib


class ByteFaults:
    """Bytes to damage, by their index in each direction's stream (from 0).

    ``drop_to_device`` / ``flip_to_device``: host -> machine bytes to lose / to send with
    bit 0 inverted; ``drop_to_host`` / ``flip_to_host`` the same for machine -> host.
    ``done`` lists what was done, as ``(direction, index, "drop" | "flip")``.
    """

    def __init__(self, drop_to_device=(), flip_to_device=(), drop_to_host=(), flip_to_host=()):
        self._rules = {"to_device": (set(drop_to_device), set(flip_to_device)),
                       "to_host": (set(drop_to_host), set(flip_to_host))}
        self._count = {"to_device": 0, "to_host": 0}
        self.done = []

    def apply(self, direction, data):
        drop, flip = self._rules[direction]
        out = bytearray()
        for b in data:
            i = self._count[direction]
            self._count[direction] += 1
            if i in drop:
                self.done.append((direction, i, "drop"))
                continue
            if i in flip:
                self.done.append((direction, i, "flip"))
                b ^= 1
            out.append(b)
        return bytes(out)


class VerilatedSerial:
    """One Verilated serial machine served on a loopback TCP port (see the module docstring)."""

    def __init__(self, design, divisor=8, faults=None, chunk=4000, frame_words=None,
                 timeout_bits=None, host_bit_cycles=None, modules=1, resident=False):
        period = round(256 * (divisor if host_bit_cycles is None else host_bit_cycles))
        if not 4 * 256 <= period < 1 << 30:
            raise DeviceError(f"host_bit_cycles must be at least 4 clock cycles, not "
                              f"{host_bit_cycles!r}")
        opts = {"divisor": divisor}
        if frame_words is not None:
            opts["frame_words"] = frame_words
        if timeout_bits is not None:
            opts["timeout_bits"] = timeout_bits
        if modules != 1 or resident is not False:
            opts.update(modules=modules, resident=resident)
        self._lib = _load(build_library(design, serial=opts))
        self._h = self._lib.cbms_new(period)
        self.divisor = divisor
        self.host_bit_cycles = period / 256
        self.faults = faults
        self.chunk = chunk
        self._srv = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._srv.bind(("127.0.0.1", 0))
        self._srv.listen(1)
        self.port = self._srv.getsockname()[1]
        self.url = f"socket://127.0.0.1:{self.port}"
        self._stop = threading.Event()
        self.error = None
        self._thread = threading.Thread(target=self._serve, daemon=True, name="cbm-serial-bridge")
        self._thread.start()

    @property
    def cycle(self):
        return self._lib.cbms_cycle(self._h)

    @property
    def framing_errors(self):
        """Bytes from the top that the host's end read with a bad stop bit (and dropped)."""
        return self._lib.cbms_framing_errors(self._h)

    @property
    def bad_frames(self):
        """Host frames the machine refused so far (its ``bad_frames`` counter)."""
        return self._lib.cbms_bad_frames(self._h)

    def _serve(self):
        try:
            self._srv.settimeout(0.2)
            conn = None
            while conn is None and not self._stop.is_set():
                try:
                    conn, _ = self._srv.accept()
                except socket.timeout:
                    continue
            if conn is None:
                return
            conn.setblocking(False)
            buf = ctypes.create_string_buffer(1 << 16)
            idle = 0
            while not self._stop.is_set():
                ready, _, _ = select.select([conn], [], [], 0 if idle < 50 else 0.002)
                data = b""
                if ready:
                    data = conn.recv(1 << 16)
                    if not data:
                        break                                   # the host closed
                    if self.faults is not None:
                        data = self.faults.apply("to_device", data)
                    if data:
                        self._lib.cbms_push(self._h, data, len(data))
                n = self._lib.cbms_run(self._h, self.chunk, buf, len(buf))
                out = buf.raw[:n]
                if out and self.faults is not None:
                    out = self.faults.apply("to_host", out)
                if out:
                    conn.sendall(out)
                busy = data or out or self._lib.cbms_pending(self._h)
                idle = 0 if busy else idle + 1
            conn.close()
        except Exception as e:                                   # reported by close()
            self.error = e

    def close(self):
        if self._h is None:
            return
        self._stop.set()
        self._thread.join(timeout=30)
        self._srv.close()
        self._lib.cbms_free(self._h)
        self._h = None
        if self.error is not None:
            raise DeviceError(f"the serial bridge failed: {type(self.error).__name__}: {self.error}")

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
