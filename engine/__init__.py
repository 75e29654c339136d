"""Compiled CoDi engine (numba): growth and signaling, bit-identical to the golden model.

The same API as the numpy golden model (``emulator``), so a device can take either:

- ``grow(config, segments) -> machine.results.GrowthResult`` (phenotype, ticks, stable), for ``(N,)`` or
  ``(B, N)`` segments;
- ``SignalState(config, phenotype, segments)`` with ``n_modules``, ``set_drives``,
  ``step``, ``burst``, ``phenotype`` and ``select``.

Kernels are compiled on first use, one version per preset's rule parameters, and cached
on disk.  The cache lives under the user's cache folder (``$NUMBA_CACHE_DIR`` if set, else
``$XDG_CACHE_HOME/cbm-toolkit/numba``, default ``~/.cache/cbm-toolkit/numba``), never in the
source tree, so that a read-only install works.  ``NUMBA_DISABLE_JIT=1`` runs the same
kernels as plain Python (slow; for debugging).
"""

import os
import sys
import tempfile


def _cache_dir():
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
    os.environ["NUMBA_CACHE_DIR"] = _cache_dir()
    if "numba" in sys.modules:                       # imported earlier by someone else
        sys.modules["numba"].config.CACHE_DIR = os.environ["NUMBA_CACHE_DIR"]

from .growth import grow                         # noqa: E402
from .signaling import SignalState               # noqa: E402

__all__ = ["grow", "SignalState", "cache_dir"]


def cache_dir():
    """Where the compiled kernels are cached."""
    return os.environ["NUMBA_CACHE_DIR"]
