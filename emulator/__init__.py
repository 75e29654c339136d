"""Golden model of the CBM-style CoDi machine (numpy), on the shared description ``machine``.

- ``local_rule``: the cell rule written straight from the spec (the reference);
- ``growth``, ``signaling``: the fast batched model of the two phases;
- ``vectors``: golden stimulus/response files for the gateware and other simulators.
"""

from .growth import grow
from .signaling import SignalState

__all__ = ["grow", "SignalState"]

