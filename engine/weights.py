"""Every cell's fixed input weights after growth, as the golden model derives them.

``u(c) = sum_d w[c, d] * sig(nbr(c, d))`` with ``w`` in {-1, 0, +1}: the receiving cell's
use of direction d times the neighbour's emission coefficient toward c (and, in presets
with sign masks, the neuron's sign).  Both signaling kernels (``engine.signaling``'s byte
kernel and ``engine.bitplane``'s bit kernel) build their masks from these numbers.
"""

import numpy as np

from machine.phenotype import NEURON, AXON, DENDRITE

__all__ = ["term_weights", "pair_tables"]


def _pair_tables(dual_axon):
    """``T[d][kc * K + kn]``: the weight a cell with key ``kc`` gives the sig of its
    neighbour in direction d with key ``kn`` (key = type * 7 + min(gate, 6); any other
    type is blank), the receiver's use of direction d times the neighbour's emission
    toward ``opp(d)``; and ``R[kc]``: 1 where the receiver is a neuron (sign masks apply)."""
    K = 28
    recv = np.zeros((K, 6), np.int8)
    emit = np.zeros((K, 6), np.int8)
    for t in range(4):
        for g in range(7):
            k = t * 7 + g
            for d in range(6):
                own = d == g
                opp_ax = dual_axon and d == (g ^ 1)
                if t == AXON:
                    recv[k, d], emit[k, d] = own, 1
                elif t == DENDRITE:
                    recv[k, d], emit[k, d] = not own, own
                elif t == NEURON:
                    recv[k, d], emit[k, d] = not (own or opp_ax), int(own) - int(opp_ax)
    tables = [np.ascontiguousarray((recv[:, d][:, None] * emit[:, d ^ 1][None, :]).ravel())
              for d in range(6)]
    return tables, K


_TABLES = {}


def pair_tables(dual_axon):
    """``(tables (6, K * K) int8, K)``: ``_pair_tables``' weights, one row a direction."""
    dual = bool(dual_axon)
    if dual not in _TABLES:
        _TABLES[dual] = _pair_tables(dual)
    tables, K = _TABLES[dual]
    return np.ascontiguousarray(np.stack(tables)), K


def term_weights(config, typ, gate, sign):
    """The golden model's fixed input weights: ``[(d, delta, w)]``, ``w`` (N, B) int8.

    ``w[c, b]`` is what cell c of module b takes from ``nbr(c, d) = c + delta`` (one entry
    per shift term of the box, two for a wrapped direction); the same numbers as
    ``emulator.SignalState``'s terms, by table look-up.
    """
    preset = config.preset
    box = config.box
    N, B = typ.shape
    dual = bool(preset.dual_axon)
    if dual not in _TABLES:
        _TABLES[dual] = _pair_tables(dual)
    tables, K = _TABLES[dual]
    t = typ.astype(np.int64)
    t[(t < 0) | (t > 3)] = 0
    key = t * 7 + np.minimum(gate, 6)                              # (N, B)
    outside = box.outside_mask()
    terms = box.shift_terms()
    pad = max(abs(delta) for _, delta, _ in terms)
    key_pad = np.zeros((N + 2 * pad, B), np.int64)                 # key 0: blank
    key_pad[pad:pad + N] = key
    kc = key * K
    if preset.sign_mask:
        neuron = t == NEURON
    out = []
    for d, delta, mask in terms:
        w = tables[d].take(kc + key_pad[pad + delta:pad + delta + N])
        if mask is None:
            w[((outside >> d) & 1) == 1] = 0
        else:
            w[~mask] = 0
        if preset.sign_mask:
            w[neuron & (((sign >> d) & 1) == 0)] *= -1
        out.append((d, delta, w))
    return out
