"""Compiled CoDi engine (numba): growth and signaling, bit-identical to the golden model.

The same API as the numpy golden model (``emulator``), so a device can take either:

- ``grow(config, segments) -> machine.results.GrowthResult`` (phenotype, ticks, stable), for ``(N,)`` or
  ``(B, N)`` segments;
- ``SignalState(config, phenotype, segments)`` with ``n_modules``, ``set_drives``,
  ``step``, ``burst``, ``phenotype`` and ``select``;
- beyond that API, for a caller's own compiled loop (``host.robot.fused``):
  ``burst_steps``, the burst kernel to inline with the numbers and arrays of
  ``SignalState.burst_parts()``; and ``engine.jit``: numba's ``njit`` with the cache below.

Kernels are compiled on first use, one version per preset's rule parameters, and cached
on disk.  The cache lives under the user's cache folder (``$NUMBA_CACHE_DIR`` if set, else
``$XDG_CACHE_HOME/cbm-toolkit/numba``, default ``~/.cache/cbm-toolkit/numba``), never in the
source tree, so that a read-only install works; ``engine.jit`` sets it up, before numba is
first imported, for the engine's kernels and the robot's.  ``NUMBA_DISABLE_JIT=1`` runs the same
kernels as plain Python (slow; for debugging).
"""

from .jit import cache_dir                       # first: numba's cache folder, then numba
from ._kernels import burst_steps                # noqa: E402
from .growth import grow                         # noqa: E402
from .signaling import SignalState               # noqa: E402

__all__ = ["grow", "SignalState", "burst_steps", "cache_dir"]

