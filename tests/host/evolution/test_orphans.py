"""No orphans: the pool workers of ``cbm evolve --workers 2`` (and the multiprocessing
resource tracker they keep alive) end within seconds of their parent, however it dies, and
release the caller's stdout and stderr."""

import os
import signal
import subprocess
import sys
import time

import pytest

pytestmark = pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs /proc (Linux)")


def _stat(pid):
    """``(state, ppid)`` of a process, or ``None`` once it is gone (zombies count as gone)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            text = f.read()
    except OSError:
        return None
    fields = text[text.rindex(")") + 2:].split()
    return None if fields[0] in "ZX" else (fields[0], int(fields[1]))


def _cmdline(pid):
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            return f.read().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return ""


def _children(pid):
    out = []
    for name in os.listdir("/proc"):
        if name.isdigit():
            st = _stat(int(name))
            if st and st[1] == pid:
                out.append(int(name))
    return out


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM], ids=["SIGKILL", "SIGTERM"])
def test_pool_workers_end_with_their_killed_parent(tmp_path, sig):
    cmd = [sys.executable, "-m", "host.commands.cli", "evolve", "--generations", "50",
           "--population", "40", "--max-samples", "4000", "--workers", "2", "--no-progress",
           "--out", str(tmp_path / "run")]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120
        workers, tracker = [], []
        while time.monotonic() < deadline and proc.poll() is None:
            kids = _children(proc.pid)
            workers = [k for k in kids if "spawn_main" in _cmdline(k)]
            tracker = [k for k in kids if "resource_tracker" in _cmdline(k)]
            if len(workers) >= 2:
                break
            time.sleep(0.1)
        if len(workers) < 2:
            rc = proc.poll()
            err = proc.communicate(timeout=30)[1].decode(errors="replace") if rc is not None else ""
            pytest.fail(f"the pool did not start (exit status {rc}, children "
                        f"{_children(proc.pid)}); its stderr ends:\n{err[-3000:]}")
        time.sleep(0.5)                        # let them get to work
        proc.send_signal(sig)
        proc.wait(timeout=10)
        t0 = time.monotonic()
        left = workers + tracker
        while left and time.monotonic() - t0 < 60:   # a deadline for a loaded machine, not a timing
            time.sleep(0.1)
            left = [p for p in left if _stat(p) is not None]
        assert left == [], f"still running {time.monotonic() - t0:.1f} s after the parent: " \
                           f"{[(p, _cmdline(p)[:80]) for p in left]}"
        proc.communicate(timeout=5)            # nobody holds the caller's stdout/stderr open
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
