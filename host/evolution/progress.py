"""A progress display for long runs: a bar on a terminal, one line per update otherwise."""

import sys
import time

__all__ = ["Progress"]


class Progress:
    """Shows ``done/total`` units of work with a free-text status.

    On a terminal the bar is redrawn in place; on a pipe or file (CI logs) one line is
    written per ``line()`` call, and ``update`` is silent, so logs stay short.
    """

    def __init__(self, total, label="", stream=None, enabled=True, width=24):
        self.total = max(1, int(total))
        self.label = label
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.width = width
        self.tty = enabled and hasattr(self.stream, "isatty") and self.stream.isatty()
        self.start = time.monotonic()
        self.done = 0

    def _eta(self, done):
        el = time.monotonic() - self.start
        if done <= 0:
            return f"{el:.0f}s"
        left = el / done * (self.total - done)
        return f"{el:.0f}s elapsed, ~{left:.0f}s left"

    def update(self, done, status=""):
        """Move the bar to ``done`` units (terminals only)."""
        self.done = done
        if not self.tty:
            return
        frac = min(1.0, done / self.total)
        fill = int(round(frac * self.width))
        bar = "#" * fill + "." * (self.width - fill)
        self.stream.write(f"\r{self.label} [{bar}] {done}/{self.total} {status} ({self._eta(done)})\033[K")
        self.stream.flush()

    def line(self, text):
        """A permanent line (e.g. one per generation)."""
        if not self.enabled:
            return
        if self.tty:
            self.stream.write("\r\033[K")
        self.stream.write(text + "\n")
        self.stream.flush()
        if self.tty:
            self.update(self.done)

    def close(self):
        if self.tty:
            self.stream.write("\r\033[K")
            self.stream.flush()
