"""The bit-parallel signaling kernel (codi-1bit and every preset whose signals are 0/1).

Layout (built by ``engine.bitplane``): every module's sig is a bit string in raster order,
``L = ceil(N / 64)`` ``uint64`` words a module (bit ``c % 64`` of word ``c // 64``; the
bits past ``N`` are 0), modules one after another, with ``pad`` zero words before the
first and after the last, so that the neighbour in direction d is the bit ``delta_d``
places away (a box shift: ``+-1``, ``+-X``, ``+-X*Y``) for every module at once.  Two such
rows are kept (double buffering).  A step, module by module (its words stay in L1):

- for each direction d the word of neighbour values ``v_d`` is the row shifted by
  ``delta_d`` bits (two words, two shifts, an OR); across a wrapped boundary a second
  shift, and the box's mask ``geo[d]`` (1 where the first shift applies) picks between
  them;
- axons and dendrites: ``sig' = OR_d (v_d & W_d)``, ``W_d`` the module's mask of cells
  that take the input from d and whose neighbour there emits toward them (the golden
  model's weight ``w[c, d] = +1``); for 0/1 signals the clamp of a sum is that OR.  Blank
  cells and neurons have no bit in any ``W_d``;
- neurons (a list, sorted by module and cell): the six bits ``v_d`` at the neuron give a
  6-bit pattern ``x``; ``s = popcount(x & pos) - popcount(x & neg)`` (its ``+1`` and
  ``-1`` weights), ``acc' = sat(acc + s + drive)``, fire and reset as the golden model,
  and the fire bit is set in the new row;
- channels: ``popcount(word & mask)`` of the module's channel words (a cell counted as
  often as its channel lists it), plus, for neurons counted by their input
  (``neuron_activity`` "input"), ``s`` minus the fire bit already counted.

The factory closes over the neuron numbers and over which directions wrap (two shifts)
so that the word loop has no branch and vectorises.  ``NUMBA_DISABLE_JIT=1`` runs the same
code in Python (numpy ``uint64`` scalars: no operation here overflows or shifts by 64).
"""

import numpy as np

from numba import prange

from .jit import njit

__all__ = ["bit_kernel", "POP6"]

#: popcount of a 6-bit pattern
POP6 = np.array([bin(m).count("1") for m in range(64)], np.int64)

_ONE = np.uint64(1)
_M1 = np.uint64(0x5555555555555555)
_M2 = np.uint64(0x3333333333333333)
_M4 = np.uint64(0x0F0F0F0F0F0F0F0F)
_S1, _S2, _D3, _S4, _D5, _S8, _S16, _S32 = (np.uint64(v) for v in (1, 2, 3, 4, 5, 8, 16, 32))
_LOW7 = np.uint64(0x7F)

_kernels = {}


def bit_kernel(threshold, reset_below, acc_min, acc_max, wrapped, parallel=False):
    """The burst kernel for one set of neuron numbers and wrapped directions (six bools:
    direction d has a second shift across a wrapped boundary); ``parallel``: the module
    ranges of ``vbuf``'s first axis run on numba's threads (never inside a worker pool)."""
    key = (int(threshold), int(reset_below), int(acc_min), int(acc_max),
           tuple(bool(w) for w in wrapped), bool(parallel))
    k = _kernels.get(key)
    if k is None:
        k = _kernels[key] = _make_bit_kernel(*key)
    return k


@njit(cache=True, nogil=True, inline="always")
def _popcount(x):
    """Set bits of a ``uint64`` (SWAR; no multiply, so nothing overflows)."""
    x = x - ((x >> _S1) & _M1)
    x = (x & _M2) + ((x >> _S2) & _M2)
    x = (x + (x >> _S4)) & _M4
    x = x + (x >> _S8)
    x = x + (x >> _S16)
    x = x + (x >> _S32)
    return np.int64(x & _LOW7)


@njit(cache=True, nogil=True, inline="always")
def _shifted(row, k, r, rc):
    """Bits ``64 * k + r ..`` of ``row`` as one word (``rc = 63 - r``; never a shift by 64)."""
    return (row[k] >> r) | ((row[k + 1] << _ONE) << rc)


@njit(cache=True, nogil=True, inline="always")
def _values(V, a, r, rc, L):
    """``V[j]``: bits ``64 * j + r ..`` of ``a`` (one shift term)."""
    for j in range(L):
        V[j] = _shifted(a, j, r, rc)


@njit(cache=True, nogil=True, inline="always")
def _wrapped_values(V, a, b, g, r, rc, s, e, L):
    """``V[j]``: the first shift term where ``g`` has a bit, the one across the wrap elsewhere."""
    for j in range(L):
        V[j] = (_shifted(a, j, r, rc) & g[j]) | (_shifted(b, j, s, e) & ~g[j])


def _make_bit_kernel(THR_, RESET_, AMIN_, AMAX_, wrapped, PARALLEL):
    THR, RESET, AMIN, AMAX = (np.int64(v) for v in (THR_, RESET_, AMIN_, AMAX_))
    WR0, WR1, WR2, WR3, WR4, WR5 = wrapped

    @njit(cache=True, nogil=True, parallel=PARALLEL)
    def bit_burst(bufs, cur, pad, L, q, r, rc, geo, W, ncell, npos, nneg, nacc, ndrv, nptr,
                  cin_ptr, cin_ch, cin_mult, chan_j, chan_mask, chan_k, chan_mult, pop6, vbuf,
                  out, steps):
        """Run ``steps`` steps from ``bufs[cur]``; returns the row holding the new state.

        ``q[t], r[t], rc[t]``: the shift of term t (t = d: the first shift of direction d;
        t = 6 + d: its shift across the wrap) as word and bit offsets; ``geo (6, L)``;
        ``W (6, B * L)``; neurons ``ncell`` (cell in its module), ``npos``/``nneg`` (6-bit
        weight masks), ``nacc`` (updated in place), ``ndrv``, ``nptr (B + 1)`` (each
        module's first neuron); ``cin_*``: per neuron (``cin_ptr``) the channels that count
        its input; ``chan_*``: the channel words of a module; ``vbuf (chunks, 6, L)`` scratch, one
        per range of modules;
        ``out (B, channels)`` receives the channel sums (added).
        """
        B = nptr.shape[0] - 1
        q0, q1, q2, q3, q4, q5 = q[0], q[1], q[2], q[3], q[4], q[5]
        p0, p1, p2, p3, p4, p5 = q[6], q[7], q[8], q[9], q[10], q[11]
        r0, r1, r2, r3, r4, r5 = r[0], r[1], r[2], r[3], r[4], r[5]
        s0, s1, s2, s3, s4, s5 = r[6], r[7], r[8], r[9], r[10], r[11]
        c0, c1, c2, c3, c4, c5 = rc[0], rc[1], rc[2], rc[3], rc[4], rc[5]
        e0, e1, e2, e3, e4, e5 = rc[6], rc[7], rc[8], rc[9], rc[10], rc[11]
        g0, g1, g2, g3, g4, g5 = geo[0], geo[1], geo[2], geo[3], geo[4], geo[5]
        nce = chan_j.shape[0]
        # (PARALLEL named in the body: numba's cache tells the two versions apart by the
        # closure's values)
        nchunk = vbuf.shape[0] if PARALLEL else 1
        for _ in range(steps):
            prev = bufs[cur]
            new = bufs[1 - cur]
            for ci in prange(nchunk):              # module ranges (threads if parallel)
                V0, V1, V2 = vbuf[ci, 0], vbuf[ci, 1], vbuf[ci, 2]
                V3, V4, V5 = vbuf[ci, 3], vbuf[ci, 4], vbuf[ci, 5]
                for b in range(ci * B // nchunk, (ci + 1) * B // nchunk):
                    o = pad + b * L
                    # the neighbour values of each direction (a loop each, few arrays a loop,
                    # non-negative indices: the loops vectorise), then the OR of the masked ones
                    if WR0:
                        _wrapped_values(V0, prev[o + q0:], prev[o + p0:], g0, r0, c0, s0, e0, L)
                    else:
                        _values(V0, prev[o + q0:], r0, c0, L)
                    if WR1:
                        _wrapped_values(V1, prev[o + q1:], prev[o + p1:], g1, r1, c1, s1, e1, L)
                    else:
                        _values(V1, prev[o + q1:], r1, c1, L)
                    if WR2:
                        _wrapped_values(V2, prev[o + q2:], prev[o + p2:], g2, r2, c2, s2, e2, L)
                    else:
                        _values(V2, prev[o + q2:], r2, c2, L)
                    if WR3:
                        _wrapped_values(V3, prev[o + q3:], prev[o + p3:], g3, r3, c3, s3, e3, L)
                    else:
                        _values(V3, prev[o + q3:], r3, c3, L)
                    if WR4:
                        _wrapped_values(V4, prev[o + q4:], prev[o + p4:], g4, r4, c4, s4, e4, L)
                    else:
                        _values(V4, prev[o + q4:], r4, c4, L)
                    if WR5:
                        _wrapped_values(V5, prev[o + q5:], prev[o + p5:], g5, r5, c5, s5, e5, L)
                    else:
                        _values(V5, prev[o + q5:], r5, c5, L)
                    nw = new[o:o + L]
                    wb = b * L
                    W0 = W[0, wb:wb + L]
                    W1 = W[1, wb:wb + L]
                    W2 = W[2, wb:wb + L]
                    for j in range(L):
                        nw[j] = (V0[j] & W0[j]) | (V1[j] & W1[j]) | (V2[j] & W2[j])
                    W0 = W[3, wb:wb + L]
                    W1 = W[4, wb:wb + L]
                    W2 = W[5, wb:wb + L]
                    for j in range(L):
                        nw[j] |= (V3[j] & W0[j]) | (V4[j] & W1[j]) | (V5[j] & W2[j])
                    # neurons, in cell order: a word's six neighbour words loaded once, its
                    # fire bits gathered and ORed in once
                    jl = -1
                    fw = np.uint64(0)
                    x0 = x1 = x2 = x3 = x4 = x5 = np.uint64(0)
                    for k in range(nptr[b], nptr[b + 1]):
                        c = np.int64(ncell[k])
                        j = c >> 6
                        if j != jl:
                            if jl >= 0:
                                nw[jl] |= fw
                            fw = np.uint64(0)
                            jl = j
                            x0, x1, x2, x3, x4, x5 = V0[j], V1[j], V2[j], V3[j], V4[j], V5[j]
                        bb = np.uint64(c & 63)
                        x = (((x0 >> bb) & _ONE) | (((x1 >> bb) & _ONE) << _S1)
                             | (((x2 >> bb) & _ONE) << _S2) | (((x3 >> bb) & _ONE) << _D3)
                             | (((x4 >> bb) & _ONE) << _S4) | (((x5 >> bb) & _ONE) << _D5))
                        xi = np.int64(x)
                        s = pop6[xi & npos[k]] - pop6[xi & nneg[k]]
                        a = min(max(np.int64(nacc[k]) + s + np.int64(ndrv[k]), AMIN), AMAX)
                        f = np.int64(a > THR)                  # branch-free: firing is erratic
                        nacc[k] = a * (np.int64(a >= RESET) & (1 - f))
                        fw |= np.uint64(f) << bb
                        for e in range(cin_ptr[k], cin_ptr[k + 1]):
                            out[b, cin_ch[e]] += cin_mult[e] * (s - f)
                    if jl >= 0:
                        nw[jl] |= fw
                    for e in range(nce):
                        out[b, chan_k[e]] += chan_mult[e] * _popcount(new[o + chan_j[e]] & chan_mask[e])
            cur = 1 - cur
        return cur

    return bit_burst
