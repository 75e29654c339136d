"""The bit-parallel signaling kernel (codi-1bit and every preset whose signals are 0/1).

Layout (built by ``engine.bitplane``): every module's sig is a bit string in raster order,
``L = ceil(N / 64)`` ``uint64`` words a module (bit ``c % 64`` of word ``c // 64``; the
bits past ``N`` are 0), modules one after another, with ``pad`` zero words before the
first and after the last, so that the neighbour in direction d is the bit ``delta_d``
places away (a box shift: ``+-1``, ``+-X``, ``+-X*Y``) for every module at once.  Two such
rows are kept (double buffering).  A step, a chunk of modules at a time (its words stay
in L1):

- for each direction d the word of neighbour values ``v_d`` is the row shifted by
  ``delta_d`` bits (two words, two shifts, an OR); across a wrapped boundary a second
  shift, and the box's mask ``geo[d]`` (1 where the first shift applies) picks between
  them;
- axons and dendrites: ``sig' = OR_d (v_d & W_d)``, ``W_d`` the module's mask of cells
  that take the input from d and whose neighbour there emits toward them (the golden
  model's weight ``w[c, d] = +1``); for 0/1 signals the clamp of a sum is that OR.  Blank
  cells and neurons have no bit in any ``W_d``;
- neurons (a list, sorted by module and cell; one entry of each array a neuron): the six
  bits ``v_d`` at the neuron give a 6-bit pattern ``x``; its weighted sum ``s`` (the
  ``+1`` and ``-1`` weights) is one look-up in ``weight_sums`` (64 entries for each of
  the 729 weight classes), ``acc' = sat(acc + s + drive)`` with fire and reset one look-up
  in ``acc_table``, so that the loop has no branch (firing is erratic); the fire bits are
  then ORed into the new row;
- channels: ``popcount(word & mask)`` of the module's channel words (a cell counted as
  often as its channel lists it), plus, for neurons counted by their input
  (``neuron_activity`` "input"), ``s`` minus the fire bit already counted.

Modules go a chunk at a time (``C`` modules, ``C * L`` words, at least ``CHUNK_WORDS`` of
``engine.bitplane`` for small modules), so that each loop runs over a chunk rather than
over one small module: the shifts cross module boundaries harmlessly (the masks are 0
where a neighbour lies outside the box), the wrap masks are repeated for a chunk.

Quiet chunks are skipped.  A chunk's next state depends on its own modules' words and
neurons only (every mask and weight of a neighbour outside the box is 0), so a chunk whose
sig words are all 0 and whose neurons all hold acc 0 with drive 0 stays so (where the
preset's rule keeps a resting neuron at rest, acc 0 not above the threshold: ``REST``):
its new words are 0, its neurons unchanged, its channel sums 0.  ``zero[b, ch]`` records
that row ``b``'s words of chunk ``ch`` are known to be 0 (0: not known; found by reading
them when it matters, and kept up to date for the rows the kernel writes), so a skipped
chunk costs no more than its flags once both rows are known; ``rest[ch]`` that its neurons
rest (found for every chunk when a burst starts, the drives being the burst's, and kept as
the steps go).  Random CoDi modules are mostly quiet (``bench/speed/brain_speed.py``
reports the share of active cells), so a brain of many of them runs several times faster
than one whose every chunk is active, which is the kernel's dense rate.

The factory closes over the neuron numbers, over which directions wrap (two shifts) and
over the chunk's words (the six scratch rows in one array at constant offsets) so that the
word loops have no branch and vectorise and the neuron loop keeps its arrays in registers.
``NUMBA_DISABLE_JIT=1`` runs the same code in Python (numpy ``uint64`` scalars: no operation here overflows or shifts by 64).
"""

import numpy as np

from numba import prange

from .jit import njit

# --- golden-model names (kept in one block) ---------------------------------------------
from machine.phenotype import NEURON
# ------------------------------------------------------------------------------------------

NEURON_TYPE = int(NEURON)

__all__ = ["bit_kernel", "bit_masks", "weight_sums", "weight_class", "acc_table", "rests"]

_ONE = np.uint64(1)
_M1 = np.uint64(0x5555555555555555)
_M2 = np.uint64(0x3333333333333333)
_M4 = np.uint64(0x0F0F0F0F0F0F0F0F)
_S1, _S2, _D3, _S4, _D5, _S8, _S16, _S32 = (np.uint64(v) for v in (1, 2, 3, 4, 5, 8, 16, 32))
_LOW7 = np.uint64(0x7F)
_S6, _LOW6, _LOW32 = np.uint64(6), np.uint64(63), np.uint64(0xFFFFFFFF)
#: ``acc_tables``' index of acc + s + drive = 0 (acc down to -128, s down to -6) and its size
#: (acc up to 127, s up to 6, drive up to 127)
ACC_OFFSET = 134
ACC_SPAN = ACC_OFFSET + 127 + 6 + 127 + 1


def rests(threshold, reset_below, acc_min, acc_max):
    """Whether a neuron at rest (acc 0, drive 0, no input) stays at rest and does not fire."""
    return int(acc_table(threshold, reset_below, acc_min, acc_max)[ACC_OFFSET]) == 0

_kernels = {}


def bit_kernel(threshold, reset_below, acc_min, acc_max, wrapped, chunk_words,
               input_activity=False, parallel=False):
    """The burst kernel for one set of neuron numbers and wrapped directions (six bools:
    direction d has a second shift across a wrapped boundary), the words of a chunk's
    scratch rows (``chunk_words``); ``input_activity``: channel
    neurons count their input (``neuron_activity`` "input"); ``parallel``: the chunk
    ranges of ``vbuf``'s first axis run on numba's threads (never inside a worker pool)."""
    key = (int(threshold), int(reset_below), int(acc_min), int(acc_max),
           tuple(bool(w) for w in wrapped), int(chunk_words), bool(input_activity),
           bool(parallel))
    k = _kernels.get(key)
    if k is None:
        k = _kernels[key] = _make_bit_kernel(*key)
    return k


@njit(cache=True, nogil=True)
def bit_masks(typ, gate, sign, use_sign, tables, K, term_d, term_delta, term_valid, L, W, npos,
              nneg):
    """The golden model's fixed input weights (``engine.weights.term_weights``, the same
    numbers cell by cell) as bit masks: ``W[d]`` (6, B * L) gets the bit of every
    non-neuron cell with a non-zero weight from d; a neuron's ``+1`` and ``-1`` directions
    go to ``npos``/``nneg`` (B, N) as 6-bit masks.

    ``typ``/``gate``/``sign`` (B, N) (``sign`` read where ``use_sign``); ``tables[d, kc *
    K + kn]`` the weight a cell of key kc takes from its neighbour of key kn in direction d
    (key = type * 7 + min(gate, 6), any other type blank); term t: direction ``term_d[t]``,
    neighbour ``c + term_delta[t]`` for the cells where ``term_valid[c, t]``.
    """
    B, N = typ.shape
    T = term_d.shape[0]
    P = 0
    for i in range(T):
        P = max(P, abs(term_delta[i]))
    key = np.zeros(N + 2 * P, np.int64)          # key 0 (blank) beyond the module's cells
    acc = np.zeros(6, np.uint64)
    for b in range(B):
        for c in range(N):
            t = np.int64(typ[b, c])
            key[P + c] = (t if t <= 3 else 0) * 7 + min(np.int64(gate[b, c]), 6)
        for j in range((N + 63) // 64):
            acc[:] = 0
            for c in range(64 * j, min(64 * j + 64, N)):
                kc = key[P + c] * K
                neuron = np.int64(key[P + c] // 7 == NEURON_TYPE)
                flip = np.int64(sign[b, c]) if use_sign else np.int64(63)
                mpos = np.int64(0)
                mneg = np.int64(0)
                for i in range(T):
                    d = term_d[i]
                    w = np.int64(tables[d, kc + key[P + c + term_delta[i]]]) * np.int64(term_valid[c, i])
                    # a neuron's sign bit 0: the weight negated
                    w *= 1 - 2 * (neuron & (1 - ((flip >> d) & 1)))
                    mpos |= np.int64(w > 0) << d
                    mneg |= np.int64(w < 0) << d
                m = (mpos | mneg) * (1 - neuron)
                for d in range(6):
                    acc[d] |= np.uint64((m >> d) & 1) << np.uint64(c & 63)
                npos[b, c] = mpos * neuron
                nneg[b, c] = mneg * neuron
            for d in range(6):
                W[d, b * L + j] = acc[d]


def weight_sums():
    """``(729 * 64,)`` int8: for weight class ``w = sum_d 3**d * (1 if +1, 2 if -1, 0)``,
    entry ``64 * w + x`` is the weighted sum of the 6-bit neighbour pattern x."""
    digits = (np.arange(729)[:, None] // 3 ** np.arange(6)) % 3           # (729, 6)
    sign = np.where(digits == 1, 1, np.where(digits == 2, -1, 0))
    bits = (np.arange(64)[:, None] >> np.arange(6)) & 1                    # (64, 6)
    return np.ascontiguousarray((sign @ bits.T).astype(np.int8).ravel())


def weight_class(pos, neg):
    """Each neuron's weight class (see ``weight_sums``) from its +1 and -1 6-bit masks."""
    d = np.arange(6)
    p = (np.asarray(pos, np.int64)[:, None] >> d) & 1
    m = (np.asarray(neg, np.int64)[:, None] >> d) & 1
    return ((p + 2 * m) * 3 ** d).sum(1)


def acc_table(threshold, reset_below, acc_min, acc_max):
    """``(ACC_SPAN,)`` int16, indexed by ``acc + s + drive + ACC_OFFSET`` for any int8 acc,
    ``|s| <= 6`` and drive 0..127: twice the new acc plus the fire bit (the golden model's
    saturate, fire and reset)."""
    a = np.clip(np.arange(-ACC_OFFSET, ACC_SPAN - ACC_OFFSET), acc_min, acc_max)
    fire = a > threshold
    return (2 * np.where(fire | (a < reset_below), 0, a) + fire).astype(np.int16)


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


def _make_bit_kernel(THR_, RESET_, AMIN_, AMAX_, wrapped, CW_, INPUT, PARALLEL):
    WR0, WR1, WR2, WR3, WR4, WR5 = wrapped
    REST = rests(THR_, RESET_, AMIN_, AMAX_)
    CW = np.int64(CW_)
    V1_, V2_, V3_, V4_, V5_ = (np.uint64(d * CW_) for d in range(1, 6))

    @njit(cache=True, nogil=True, parallel=PARALLEL)
    def bit_burst(bufs, cur, pad, L, C, q, r, rc, geo, W, nmod, nstat, nacc, ndrv, nptr,
                  cin_ptr, cin_ch, cin_mult, chan_j, chan_mask, chan_k, chan_mult, sums,
                  acc_step, vbuf, nfire, nsum, out, zero, rest, steps):
        """Run ``steps`` steps from ``bufs[cur]``; returns the row holding the new state.

        Modules go ``C`` at a time (a chunk: ``C * L <= CW`` words in one run of each
        loop).  ``q[t], r[t], rc[t]``: the shift of term t (t = d: the first shift of
        direction d; t = 6 + d: its shift across the wrap) as word and bit offsets;
        ``geo (6, C * L)`` the wrap masks of a chunk; ``W (6, B * L)``; neurons (sorted by
        module and cell): ``nmod``, ``nstat`` (its bit in the chunk, and 64 times its
        weight class above bit 32), ``nacc`` (updated in place), ``ndrv``, ``nptr (B + 1)``
        (each module's first neuron); ``sums[64 * class + x]``: the weighted input of the
        6-bit neighbour pattern x; ``acc_step[acc + s + drive + ACC_OFFSET]``: twice the
        new acc plus the fire bit; ``cin_*``: per neuron (``cin_ptr``) the channels that
        count its input; ``chan_*``: the channel words of a module; scratch: ``vbuf
        (ranges, 6 * CW)`` (one per range of chunks), ``nfire`` and ``nsum`` (one entry a
        neuron); ``out (B, channels)`` receives the channel sums (added); ``zero (2,
        chunks)`` and ``rest (chunks,)``: the quiet chunks (module docstring), ``zero``
        kept up to date, ``rest`` scratch.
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
        nchunk = (B + C - 1) // C
        # (PARALLEL named in the body: numba's cache tells the two versions apart by the
        # closure's values)
        nrange = min(vbuf.shape[0], nchunk) if PARALLEL else min(1, nchunk)
        for ri in prange(nrange):                  # which chunks' neurons rest
            for ch in range(ri * nchunk // nrange, (ri + 1) * nchunk // nrange):
                quiet = np.int64(REST)
                for k in range(nptr[ch * C], nptr[min(B, ch * C + C)]):
                    quiet &= np.int64((np.int64(nacc[k]) | np.int64(ndrv[k])) == 0)
                rest[ch] = quiet
        for _ in range(steps):
            prev = bufs[cur]
            new = bufs[1 - cur]
            zp = zero[cur]
            zn = zero[1 - cur]
            for ri in prange(nrange):              # chunk ranges (threads if parallel)
                V = vbuf[ri]
                V0, V1, V2 = V[0:CW], V[CW:2 * CW], V[2 * CW:3 * CW]
                V3, V4, V5 = V[3 * CW:4 * CW], V[4 * CW:5 * CW], V[5 * CW:6 * CW]
                for ch in range(ri * nchunk // nrange, (ri + 1) * nchunk // nrange):
                    b0 = ch * C
                    b1 = min(B, b0 + C)
                    n = (b1 - b0) * L
                    wb = b0 * L
                    o = pad + wb
                    if rest[ch] != 0 and zp[ch] == 0:      # not known: read the words
                        seen = np.uint64(0)
                        for j in range(n):
                            seen |= prev[o + j]
                        zp[ch] = np.uint8(seen == 0)
                    if rest[ch] != 0 and zp[ch] != 0:      # quiet: it stays so
                        if zn[ch] == 0:
                            for j in range(n):
                                new[o + j] = 0
                            zn[ch] = 1
                        continue
                    # the neighbour values of each direction (a loop each, few arrays a loop,
                    # non-negative indices: the loops vectorise), then the OR of the masked ones
                    if WR0:
                        _wrapped_values(V0, prev[o + q0:], prev[o + p0:], g0, r0, c0, s0, e0, n)
                    else:
                        _values(V0, prev[o + q0:], r0, c0, n)
                    if WR1:
                        _wrapped_values(V1, prev[o + q1:], prev[o + p1:], g1, r1, c1, s1, e1, n)
                    else:
                        _values(V1, prev[o + q1:], r1, c1, n)
                    if WR2:
                        _wrapped_values(V2, prev[o + q2:], prev[o + p2:], g2, r2, c2, s2, e2, n)
                    else:
                        _values(V2, prev[o + q2:], r2, c2, n)
                    if WR3:
                        _wrapped_values(V3, prev[o + q3:], prev[o + p3:], g3, r3, c3, s3, e3, n)
                    else:
                        _values(V3, prev[o + q3:], r3, c3, n)
                    if WR4:
                        _wrapped_values(V4, prev[o + q4:], prev[o + p4:], g4, r4, c4, s4, e4, n)
                    else:
                        _values(V4, prev[o + q4:], r4, c4, n)
                    if WR5:
                        _wrapped_values(V5, prev[o + q5:], prev[o + p5:], g5, r5, c5, s5, e5, n)
                    else:
                        _values(V5, prev[o + q5:], r5, c5, n)
                    nw = new[o:o + n]
                    W0 = W[0, wb:wb + n]
                    W1 = W[1, wb:wb + n]
                    W2 = W[2, wb:wb + n]
                    for j in range(n):
                        nw[j] = (V0[j] & W0[j]) | (V1[j] & W1[j]) | (V2[j] & W2[j])
                    W0 = W[3, wb:wb + n]
                    W1 = W[4, wb:wb + n]
                    W2 = W[5, wb:wb + n]
                    for j in range(n):
                        nw[j] |= (V3[j] & W0[j]) | (V4[j] & W1[j]) | (V5[j] & W2[j])
                    # neurons of the chunk, one entry of each array a neuron: the six bits at
                    # its cell (one flat scratch array, constant offsets, unsigned indices),
                    # the weighted sum and the acc's rule by table look-up (no branch), its
                    # fire bit ORed into the row (a neuron's own bit there is 0: no mask has
                    # it), and whether the chunk's neurons now rest
                    k0, k1 = np.uint64(nptr[b0]), np.uint64(nptr[b1])
                    quiet = np.int64(REST)
                    for k in range(k0, k1):
                        st = nstat[k]
                        jj = (st & _LOW32) >> _S6
                        bb = st & _LOW6
                        x = (((V[jj] >> bb) & _ONE) | (((V[V1_ + jj] >> bb) & _ONE) << _S1)
                             | (((V[V2_ + jj] >> bb) & _ONE) << _S2)
                             | (((V[V3_ + jj] >> bb) & _ONE) << _D3)
                             | (((V[V4_ + jj] >> bb) & _ONE) << _S4)
                             | (((V[V5_ + jj] >> bb) & _ONE) << _D5))
                        sw = np.int64(sums[(st >> _S32) + x])
                        v = np.int64(acc_step[np.uint64(np.int64(nacc[k]) + np.int64(ndrv[k]) + sw
                                                        + ACC_OFFSET)])
                        a = v >> 1
                        nacc[k] = a
                        nw[jj] |= np.uint64(v & 1) << bb
                        quiet &= np.int64((a | np.int64(ndrv[k])) == 0)
                        if INPUT:
                            nfire[k] = v & 1
                            nsum[k] = sw
                    rest[ch] = quiet
                    seen = np.uint64(0)
                    for j in range(n):
                        seen |= nw[j]
                    zn[ch] = np.uint8(seen == 0)
                    if INPUT:
                        for k in range(k0, k1):
                            for e in range(cin_ptr[k], cin_ptr[k + 1]):
                                out[nmod[k], cin_ch[e]] += cin_mult[e] * (np.int64(nsum[k]) - np.int64(nfire[k]))
                    for b in range(b0, b1):
                        ob = pad + b * L
                        for e in range(nce):
                            out[b, chan_k[e]] += chan_mult[e] * _popcount(new[ob + chan_j[e]] & chan_mask[e])
            cur = 1 - cur
        return cur

    return bit_burst
