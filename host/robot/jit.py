"""numba for ``host.robot``, with its on-disk cache outside the source tree.

Import numba's ``njit`` from here, never ``numba`` directly: the cache folder must be chosen
before numba is first imported.  It is ``$NUMBA_CACHE_DIR`` if set, else
``$XDG_CACHE_HOME/cbm-toolkit/numba`` (default ``~/.cache/cbm-toolkit/numba``), the folder
``engine`` uses too, so that a read-only install works.  ``NUMBA_DISABLE_JIT=1`` makes
``njit`` return the plain Python functions (same code, slow; for debugging).
"""

import os
import sys


def cache_dir():
    """The user's cache folder for compiled kernels (``engine`` uses the same)."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "cbm-toolkit", "numba")


if not os.environ.get("NUMBA_CACHE_DIR"):
    os.environ["NUMBA_CACHE_DIR"] = cache_dir()
    if "numba" in sys.modules:                     # imported earlier by someone else
        sys.modules["numba"].config.CACHE_DIR = os.environ["NUMBA_CACHE_DIR"]

from numba import njit  # noqa: E402

__all__ = ["njit", "cache_dir"]
