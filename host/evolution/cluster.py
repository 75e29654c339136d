"""Evaluation on an existing Dask cluster, with bounded waits.

``DaskEvaluator(address)`` first checks, with a plain socket, that a Dask scheduler answers
at a ``tcp://`` address: a scheduler sends its handshake as soon as a connection opens, so
an address where nothing listens, nothing answers within ``timeout`` seconds, an HTTP
server answers (the dashboard, port 8787, is an easy typo for the scheduler's 8786) or
another protocol answers is one ``CbmError`` naming the address and what answered, never a
hang or a ``distributed`` traceback.  While the cluster has no workers it prints "no
workers for N s" every ``note_every`` seconds and keeps waiting.
"""

import importlib.util
import re
import socket
import struct
import sys
import threading
import time

from machine.errors import CbmError

__all__ = ["DaskEvaluator", "DaskError", "probe_scheduler", "parse_tcp_address",
           "DEFAULT_TIMEOUT", "DEFAULT_PORT"]

DEFAULT_TIMEOUT = 10.0
DEFAULT_PORT = 8786
#: the largest first message a Dask scheduler's handshake can plausibly be
_MAX_HANDSHAKE = 1 << 20


class DaskError(CbmError):
    """A Dask scheduler that cannot be reached or is not one."""


def parse_tcp_address(address):
    """``(host, port)`` of a ``tcp://HOST:PORT`` (or bare ``HOST[:PORT]``) address; ``None``
    for another scheme (``tls://``, ``ws://``, ...), which is left to ``distributed``."""
    text = str(address).strip()
    scheme, sep, rest = text.partition("://")
    if not sep:
        scheme, rest = "tcp", text
    if scheme != "tcp":
        return None
    m = re.fullmatch(r"\[([0-9A-Fa-f:.]+)\](?::(\d+))?|([^:\[\]/\s]+)(?::(\d+))?", rest)
    if not m:
        raise DaskError(f"--dask {address}: not an address like tcp://HOST:{DEFAULT_PORT}")
    host = m.group(1) or m.group(3)
    port = int(m.group(2) or m.group(4) or DEFAULT_PORT)
    if not 0 < port < 65536:
        raise DaskError(f"--dask {address}: port {port} is not in 1..65535")
    return host, port


def _recv(sock, n, deadline):
    """Up to ``n`` bytes, until ``deadline``; returns ``(data, closed)``."""
    data = b""
    while len(data) < n:
        left = deadline - time.monotonic()
        if left <= 0:
            return data, False
        sock.settimeout(left)
        try:
            chunk = sock.recv(n - len(data))
        except (socket.timeout, TimeoutError):
            return data, False
        except OSError:
            return data, True
        if not chunk:
            return data, True
        data += chunk
    return data, False


def _what(data):
    shown = data[:16]
    return f"{len(data)} byte{'s' if len(data) != 1 else ''} starting {shown!r}"


def probe_scheduler(address, timeout=DEFAULT_TIMEOUT):
    """Refuse (``DaskError``) a ``tcp://`` address where no Dask scheduler answers within
    ``timeout`` seconds; other schemes are not probed."""
    hp = parse_tcp_address(address)
    if hp is None:
        return
    host, port = hp
    where = f"--dask {address}"
    try:
        sock = socket.create_connection((host, port), timeout=timeout)
    except (socket.timeout, TimeoutError):
        raise DaskError(f"{where}: no answer to the connection within {timeout:g} s") from None
    except ConnectionRefusedError:
        raise DaskError(f"{where}: nothing is listening at {host}:{port} (connection refused)") from None
    except socket.gaierror as e:
        raise DaskError(f"{where}: unknown host {host!r} ({e.strerror})") from None
    except OSError as e:
        raise DaskError(f"{where}: cannot connect to {host}:{port} ({e.strerror or e})") from None
    with sock:
        deadline = time.monotonic() + timeout
        head, closed = _recv(sock, 8, deadline)
        not_dask = f"{where} is not a Dask scheduler"
        if head.startswith(b"HTTP/"):
            raise DaskError(f"{not_dask}: an HTTP server answered (the dashboard? the "
                            f"scheduler's port is usually {DEFAULT_PORT})")
        if len(head) < 8:
            if head:
                raise DaskError(f"{not_dask}: it answered {_what(head)}, not the Dask protocol")
            if closed:
                raise DaskError(f"{not_dask}: it closed the connection without a Dask handshake")
            # silent: perhaps a server waiting for a request, such as HTTP
            try:
                sock.sendall(b"GET / HTTP/1.0\r\nHost: " + host.encode("ascii", "replace") + b"\r\n\r\n")
            except OSError:
                pass
            reply, _ = _recv(sock, 5, time.monotonic() + min(2.0, timeout))
            if reply.startswith(b"HTTP/"):
                raise DaskError(f"{not_dask}: an HTTP server answered, with no Dask handshake "
                                f"within {timeout:g} s (the dashboard? the scheduler's port is "
                                f"usually {DEFAULT_PORT})")
            raise DaskError(f"{where}: nothing answered within {timeout:g} s (no Dask handshake; "
                            f"--dask-timeout sets the wait)")
        (n,) = struct.unpack("<Q", head)
        if not 8 <= n <= _MAX_HANDSHAKE:
            raise DaskError(f"{not_dask}: it answered {_what(head)}, not the Dask protocol")
        body, _ = _recv(sock, n, deadline)
        if len(body) < n or b"compression" not in body:
            raise DaskError(f"{not_dask}: it answered {_what(head + body)}, not a Dask handshake")


def _client_class():
    """``distributed.Client``; a package that is installed but does not import is one
    ``CbmError`` that says why (a broken install, a missing shared library, ...)."""
    try:
        from distributed import Client
    except ImportError as e:
        text = " ".join(str(e).split())[:300] or type(e).__name__
        raise CbmError(f"--dask: the installed 'distributed' package does not import: {text}") from None
    return Client


def _note(text):
    print(f"cbm: {text}", file=sys.stderr, flush=True)


class DaskEvaluator:
    """An existing Dask cluster (``distributed`` scheduler at ``address``).

    ``timeout`` bounds the connection and its handshake; while there are no workers,
    ``notify`` (default: a line on stderr) is told every ``note_every`` seconds.
    """

    def __init__(self, address, timeout=DEFAULT_TIMEOUT, note_every=10.0, notify=_note):
        if importlib.util.find_spec("distributed") is None:
            raise CbmError("--dask needs the 'distributed' package: pip install distributed")
        self.address = address
        self.note_every = note_every
        self.notify = notify
        probe_scheduler(address, timeout)
        self._client = self._connect(_client_class(), address, timeout)
        try:
            self.n_workers = self._wait_for_workers()
        except BaseException:
            self.close()
            raise

    @staticmethod
    def _connect(Client, address, timeout):
        """The client, or a ``DaskError`` when it is not connected within the time allowed."""
        box = {}

        def connect():
            try:
                box["client"] = Client(address, timeout=f"{timeout}s")
            except BaseException as e:          # reported below, in the caller's thread
                box["error"] = e

        t = threading.Thread(target=connect, name="cbm-dask-connect", daemon=True)
        t.start()
        t.join(2 * timeout + 5)
        if "client" in box:
            return box["client"]
        e = box.get("error")
        if e is None:
            raise DaskError(f"--dask {address}: no Dask handshake within {2 * timeout + 5:g} s")
        text = " ".join(str(e).split())[:200] or type(e).__name__
        raise DaskError(f"cannot reach the Dask scheduler at {address}: {text}") from None

    def _threads(self):
        workers = self._client.scheduler_info().get("workers", {})
        return sum(w.get("nthreads", 1) for w in workers.values())

    def _wait_for_workers(self):
        waited = 0.0
        while True:
            n = self._threads()
            if n:
                return n
            try:
                self._client.wait_for_workers(1, timeout=self.note_every)
            except TimeoutError:
                waited += self.note_every
                self.notify(f"no workers at the Dask scheduler {self.address} for {waited:g} s; "
                            f"still waiting (start one with: dask worker {self.address})")

    def map(self, fn, jobs):
        from distributed import wait
        futs = [self._client.submit(fn, *job, pure=False) for job in jobs]
        index = {f.key: k for k, f in enumerate(futs)}
        pending, idle = set(futs), 0.0
        while pending:
            try:
                done, pending = wait(pending, timeout=self.note_every, return_when="FIRST_COMPLETED")
            except TimeoutError:
                if not self._threads():
                    idle += self.note_every
                    self.notify(f"no workers at the Dask scheduler {self.address} for {idle:g} s; "
                                f"still waiting")
                continue
            idle = 0.0
            for f in done:
                yield index[f.key], f.result()

    def close(self):
        try:
            self._client.close()
        except Exception:
            pass
