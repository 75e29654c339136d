"""What growing modules gives, whatever grew them (golden model, engine, a device).

``GrowthResult`` is the one growth result type: the golden model (``emulator.grow``), the
compiled engine (``engine.grow``) and the devices' robot-loop view all return it, so a
caller compares them field by field.
"""

from dataclasses import dataclass

import numpy as np

from .phenotype import Phenotype

__all__ = ["GrowthResult"]


@dataclass
class GrowthResult:
    """Result of growing ``B`` modules."""

    phenotype: Phenotype
    #: growth ticks each module took (including the final period without change), ``(B,)``
    ticks: np.ndarray
    #: whether each module reached a fixed point before ``max_growth_ticks``, ``(B,)``
    stable: np.ndarray

    def select(self, keep):
        return GrowthResult(self.phenotype.select(keep), self.ticks[keep], self.stable[keep])
