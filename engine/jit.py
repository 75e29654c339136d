"""numba for the project's compiled kernels, with its on-disk cache outside the source tree.

The one place that sets the cache up: the engine's kernels (``engine._kernels``, through
this package's ``__init__``, which imports this module first) and the robot's
(``host.robot.kernels``, ``host.robot.fused``) take numba's ``njit`` from here, never
``numba`` directly, because the cache folder must be chosen before numba is first imported.
It is ``$NUMBA_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/cbm-toolkit/numba`` (default
``~/.cache/cbm-toolkit/numba``), or a per-user folder under the system's temporary folder
where that one cannot be written, so that a read-only install works.
``NUMBA_DISABLE_JIT=1`` makes ``njit`` return the plain Python functions (same code, slow;
for debugging).
"""

import os
import sys
import tempfile

__all__ = ["njit", "cache_dir"]


def _default_cache_dir():
    """The folder numba caches compiled kernels in (created if need be)."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    path = os.path.join(base, "cbm-toolkit", "numba")
    try:
        os.makedirs(path, exist_ok=True)
        if os.access(path, os.W_OK):
            return path
    except OSError:
        pass
    uid = getattr(os, "getuid", lambda: "user")()
    return os.path.join(tempfile.gettempdir(), f"cbm-toolkit-numba-{uid}")


# must happen before numba is first imported (numba reads it once, at import)
if not os.environ.get("NUMBA_CACHE_DIR"):
    os.environ["NUMBA_CACHE_DIR"] = _default_cache_dir()
    if "numba" in sys.modules:                       # imported earlier by someone else
        sys.modules["numba"].config.CACHE_DIR = os.environ["NUMBA_CACHE_DIR"]

from numba import njit  # noqa: E402


def cache_dir():
    """Where the compiled kernels are cached."""
    return os.environ["NUMBA_CACHE_DIR"]
