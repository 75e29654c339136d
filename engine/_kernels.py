"""The compiled kernels: one growth kernel and one signaling kernel per rule parameter set.

Each factory closes over the preset's numbers (they become compile-time constants) and
returns an ``numba.njit(cache=True)`` function; the result is kept per parameter set, so
each preset compiles (or loads from the on-disk cache) once per process.  Kernels work on
plain arrays only, nopython mode, one thread.  With ``NUMBA_DISABLE_JIT=1`` they run as the
same Python code.

Signaling layout (built by ``engine.signaling``): the sig of every cell of every module is
one flat ``int8`` row in raster-major order, batch innermost (``i = cell * B + module``),
with ``pad`` zero cells on each side, so that the neighbour in direction d is a fixed flat
offset ``offs[d]``.  Two rows are kept (double buffering).  A step is

- dense part, SIMD over blocks of cells: ``u = sum_d (prev[i + offs[d]] & masks[d, i])``;
  a cell stores its sig (mask ``-1``, all ones, for a ``+1`` weight) or, where it is
  stored negated (neurons, and for codi-1bit also axons and dendrites, whose signals are
  0/1), minus its sig: a ``+1`` weight is then the mask ``1`` and a ``-1`` weight the mask
  ``-1`` (a dual-axon neuron's inhibitory axon, codi-1bit sign masks);
- sparse corrections (sorted by cell), for the weights the masks cannot express (``-1`` on
  a cell stored as is; the second shift term of a wrapped axis): ``u[i] += w * prev[src]``;
- ``sig' = clamp(u, -1, 1)`` (stored negated where needed); neurons (a sorted compact list)
  gather their ``u``, integrate ``acc + u + drive``, fire and reset (vectorised over the
  neurons of a block), and scatter their new state back;
- channel cells accumulate their new stored value (``int32``, as the golden model), the
  sign undone at the end.

The preset's switches (``dual_axon``, ``sign_mask``, the boundaries) only change the
weights, so they are resolved when the masks are built; the kernel closes over the neuron
numbers (threshold, reset, accumulator range).

Growth works per module on a frontier: a cell's incoming growth-signal counts (``cnt``: A
signals aimed at it in bits 0..7, D signals in bits 8..15) change only when a neighbour
grows, so they are kept up to date incrementally and only blank cells that can still grow
on some tick of the schedule (a count equal to 1) are looked at on each tick.  Every module
stops at its own tick, as the golden model's ``ticks`` say.  The kernel closes over the
growth schedule.
"""

import numpy as np
import numba

from machine.phenotype import BLANK, NEURON, AXON, DENDRITE

__all__ = ["signal_kernel", "burst_steps", "growth_kernel", "BLOCK"]

#: cells per block of the dense signaling pass (the block's sums stay in L1)
BLOCK = 4096

#: lowest set bit of a 6-bit mask
_LOWBIT = np.array([0] + [(m & -m).bit_length() - 1 for m in range(1, 64)], np.int64)

_signal_kernels = {}
_growth_kernels = {}


def signal_kernel(threshold, reset_below, acc_min, acc_max):
    """The burst kernel for one set of neuron parameters (compiled once per set)."""
    key = (int(threshold), int(reset_below), int(acc_min), int(acc_max))
    k = _signal_kernels.get(key)
    if k is None:
        k = _signal_kernels[key] = _make_signal_kernel(*key)
    return k


def growth_kernel(axon_ticks, dendrite_ticks, period):
    """The growth kernel for one growth schedule (bit p of ``axon_ticks``: tick p of the
    period emits axon-growth signals; likewise ``dendrite_ticks``)."""
    key = (int(axon_ticks), int(dendrite_ticks), int(period))
    k = _growth_kernels.get(key)
    if k is None:
        k = _growth_kernels[key] = _make_growth_kernel(*key)
    return k


@numba.njit(cache=True, nogil=True, inline="always")
def _block_starts(keys, nblk):
    """``ptr`` with ``ptr[k]..ptr[k + 1]`` the entries of sorted ``keys`` in block ``k``."""
    ptr = np.zeros(nblk + 1, np.int64)
    for k in range(keys.shape[0]):
        ptr[keys[k] // BLOCK + 1] += 1
    for k in range(nblk):
        ptr[k + 1] += ptr[k]
    return ptr


@numba.njit(cache=True, nogil=True, inline="always")
def _block_inputs(u, prev, b, s, n, masks, o0, o1, o2, o3, o4, o5, c0, c1, cor_i, cor_src,
                  cor_w):
    """``u[j]``, the input sum of cell ``s + j`` of the block: the dense masked terms of the
    six directions, then the block's sparse corrections ``c0..c1``."""
    e = s + n
    # three directions per loop (few arrays per loop, so that the loops vectorise)
    p0 = prev[b + o0:b + o0 + n]
    p1 = prev[b + o1:b + o1 + n]
    p2 = prev[b + o2:b + o2 + n]
    m0 = masks[0, s:e]
    m1 = masks[1, s:e]
    m2 = masks[2, s:e]
    for j in range(n):
        u[j] = (p0[j] & m0[j]) + (p1[j] & m1[j]) + (p2[j] & m2[j])
    p0 = prev[b + o3:b + o3 + n]
    p1 = prev[b + o4:b + o4 + n]
    p2 = prev[b + o5:b + o5 + n]
    m0 = masks[3, s:e]
    m1 = masks[4, s:e]
    m2 = masks[5, s:e]
    for j in range(n):
        u[j] += (p0[j] & m0[j]) + (p1[j] & m1[j]) + (p2[j] & m2[j])
    for k in range(c0, c1):
        u[cor_i[k] - s] += cor_w[k] * prev[cor_src[k]]


@numba.njit(cache=True, nogil=True, inline="always")
def _block_neurons(THR, RESET, AMIN, AMAX, q, u, s, n0, n1, nidx, nacc, ndrv, nu, fire_val):
    """The block's neurons ``n0..n1`` integrate their input and fire (``q``: the block's
    new stored values; ``nu``: each neuron's input, for channels that count it)."""
    for k in range(n0, n1):
        j = nidx[k] - s
        x = np.int32(u[j])
        nu[k] = x
        a = min(max(np.int32(nacc[k]) + x + np.int32(ndrv[k]), AMIN), AMAX)
        f = a > THR
        nacc[k] = np.int16(a) if ((not f) and a >= RESET) else np.int16(0)
        q[j] = np.int8(fire_val) if f else np.int8(0)


@numba.njit(cache=True, nogil=True, inline="always")
def _add_channel_cells(racc, new, pad, chan_cells, chan_sign, nu, cin_row, cin_mod, cin_neuron):
    """Add the step's stored values of the channel cells to their rows (``racc``), and for
    the neurons counted by their input, that input instead (pre-multiplied by the row's
    sign, which the final sum multiplies again)."""
    nch, B = racc.shape
    if B >= 8:
        for k in range(nch):
            r = racc[k]
            base = pad + chan_cells[k] * B
            src = new[base:base + B]
            for m in range(B):
                r[m] += src[m]
    else:
        for k in range(nch):
            base = pad + chan_cells[k] * B
            for m in range(B):
                racc[k, m] += new[base + m]
    for i in range(cin_row.shape[0]):
        k = cin_row[i]
        m = cin_mod[i]
        racc[k, m] += nu[cin_neuron[i]] * chan_sign[k, m] - new[pad + chan_cells[k] * B + m]


@numba.njit(cache=True, nogil=True, inline="always")
def burst_steps(THR, RESET, AMIN, AMAX, bufs, cur, pad, masks, offs, wire_neg, fire_val,
                cor_i, cor_src, cor_w, nidx, nacc, ndrv_idx, drv, chan_cells, chan_sign,
                chan_ptr, chan_rows, cin_row, cin_mod, cin_neuron, out, steps):
    """Run ``steps`` steps from ``bufs[cur]``; returns the row holding the new state.

    The neuron numbers ``THR`` (threshold), ``RESET`` (reset below), ``AMIN``, ``AMAX``
    (accumulator range) come first, as ``int32``: callers pass constants (``signal_kernel``,
    ``host.robot.fused``), and inlining makes them compile-time constants there.

    A cell's stored value is its sig, or minus its sig where the cell is stored negated
    (``wire_neg``: axons and dendrites, -1 or 0; neurons store ``fire_val`` when they
    fire).  ``out`` (B, channels) receives the channel sums (added; ``chan_sign`` undoes
    the negation); ``nacc`` is updated in place.  ``cin_*`` list the channel entries
    (row, module, neuron) that count a neuron's signed input instead of its firing
    (``neuron_activity`` "input"; empty otherwise).

    Each step, block by block: the inputs (``_block_inputs``), the axons' and dendrites'
    new values (``clamp(u, -1, 1)``, stored negated where need be), the neurons
    (``_block_neurons``); then the channel cells (``_add_channel_cells``).  At the end the
    rows are summed into the channels.
    """
    M = masks.shape[1]
    B = out.shape[0]
    NN = nidx.shape[0]
    wm = np.int8(-1) if wire_neg else np.int8(0)
    ndrv = np.zeros(NN, np.int16)
    for k in range(NN):
        if ndrv_idx[k] >= 0:
            ndrv[k] = drv[ndrv_idx[k]]
    nblk = (M + BLOCK - 1) // BLOCK
    nptr = _block_starts(nidx, nblk)           # the first neuron of each block
    cptr = _block_starts(cor_i, nblk)          # and its first correction
    u = np.zeros(BLOCK, np.int8)
    nu = np.zeros(NN, np.int16)
    racc = np.zeros((chan_cells.shape[0], B), np.int32)
    o0, o1, o2, o3, o4, o5 = offs[0], offs[1], offs[2], offs[3], offs[4], offs[5]
    for _ in range(steps):
        prev = bufs[cur]
        new = bufs[1 - cur]
        for blk in range(nblk):
            s = blk * BLOCK
            n = min(BLOCK, M - s)
            b = pad + s
            _block_inputs(u, prev, b, s, n, masks, o0, o1, o2, o3, o4, o5, cptr[blk],
                          cptr[blk + 1], cor_i, cor_src, cor_w)
            q = new[b:b + n]
            for j in range(n):                 # axons, dendrites (and blank cells: u = 0)
                q[j] = (min(max(u[j], -1), 1) ^ wm) - wm
            _block_neurons(THR, RESET, AMIN, AMAX, q, u, s, nptr[blk], nptr[blk + 1], nidx,
                           nacc, ndrv, nu, fire_val)
        _add_channel_cells(racc, new, pad, chan_cells, chan_sign, nu, cin_row, cin_mod,
                           cin_neuron)
        cur = 1 - cur
    for ch in range(out.shape[1]):
        for p in range(chan_ptr[ch], chan_ptr[ch + 1]):
            r = racc[chan_rows[p]]
            sg = chan_sign[chan_rows[p]]
            for m in range(B):
                out[m, ch] += r[m] * sg[m]
    return cur


def _make_signal_kernel(threshold, reset_below, acc_min, acc_max):
    THR, RESET, AMIN, AMAX = (np.int32(v) for v in (threshold, reset_below, acc_min, acc_max))

    @numba.njit(cache=True, nogil=True)
    def signal_burst(bufs, cur, pad, masks, offs, wire_neg, fire_val, cor_i, cor_src, cor_w,
                     nidx, nacc, ndrv_idx, drv, chan_cells, chan_sign, chan_ptr, chan_rows,
                     cin_row, cin_mod, cin_neuron, out, steps):
        """``burst_steps`` for these neuron numbers."""
        return burst_steps(THR, RESET, AMIN, AMAX, bufs, cur, pad, masks, offs, wire_neg,
                           fire_val, cor_i, cor_src, cor_w, nidx, nacc, ndrv_idx, drv,
                           chan_cells, chan_sign, chan_ptr, chan_rows, cin_row, cin_mod,
                           cin_neuron, out, steps)

    return signal_burst


def _make_growth_kernel(axon_ticks, dendrite_ticks, period):
    A_TICKS = axon_ticks
    D_TICKS = dendrite_ticks
    PERIOD = period
    # can a blank cell with these counts still grow on some tick of the schedule?
    HAS_A = axon_ticks != 0
    HAS_D_ONLY = (dendrite_ticks & ~axon_ticks) != 0
    HAS_D_BOTH = (dendrite_ticks & axon_ticks) != 0

    @numba.njit(cache=True, nogil=True)
    def grow_modules(seg, lattice, nbr, inside, axon_lut, max_ticks, typ, gate, ticks, stable):
        """Grow every module of ``seg`` (B, N); fills typ, gate (B, N), ticks, stable (B,)."""
        B, N = seg.shape
        # per cell: A signals aimed at it (bits 0..7) and D signals (bits 8..15), and the
        # sums of the directions they come from (same layout)
        cnt = np.zeros(N, np.int32)
        gsum = np.zeros(N, np.int32)
        cand = np.zeros(N, np.int64)        # blank cells that may still grow
        incand = np.zeros(N, np.uint8)
        gl = np.zeros(N, np.int64)          # cells that grew on the last tick
        for mod in range(B):
            sg = seg[mod]
            t = typ[mod]
            g = gate[mod]
            cnt[:] = 0
            gsum[:] = 0
            incand[:] = 0
            ng = 0
            for c in range(N):
                if lattice[c] != 0 and ((sg[c] >> 6) & 1) == 1:
                    t[c] = NEURON
                    g[c] = (sg[c] & 63) % 6
                    gl[ng] = c
                    ng += 1
                else:
                    t[c] = BLANK
                    g[c] = 0
            nc = 0
            ticks[mod] = max_ticks
            stable[mod] = False
            tick = -1               # the seeds "grow" before tick 0
            changed = False
            while True:
                # emissions of the cells that just grew
                for k in range(ng):
                    c = gl[k]
                    tc = t[c]
                    ins = np.int64(inside[c])
                    gm = np.int64(sg[c]) & 63
                    lut = np.int64(axon_lut[g[c]])
                    am = (lut if tc == NEURON else (gm if tc == AXON else 0)) & ins
                    dm = ((63 ^ lut) if tc == NEURON else (gm if tc == DENDRITE else 0)) & ins
                    em = am | dm
                    while em != 0:
                        d = _LOWBIT[em]
                        em &= em - 1
                        inc = 1 + 255 * ((dm >> d) & 1)
                        r = nbr[c, d]
                        v = cnt[r] + inc
                        cnt[r] = v
                        gsum[r] += (d ^ 1) * inc
                        ca = v & 255
                        cd = v >> 8
                        add = ((t[r] == BLANK) & (incand[r] == 0)
                               & ((HAS_A & (ca == 1)) | ((cd == 1) & (HAS_D_ONLY | (HAS_D_BOTH & (ca == 0))))))
                        cand[nc] = r
                        nc += add
                        incand[r] |= add
                if ng:
                    changed = True
                if tick >= 0:
                    tick += 1
                    if tick % PERIOD == 0:
                        if not changed:
                            ticks[mod] = tick
                            stable[mod] = True
                            break
                        changed = False
                    if tick >= max_ticks:
                        break
                else:
                    tick = 0
                    changed = False
                # which candidates grow on this tick
                ph = tick % PERIOD
                a_on = ((A_TICKS >> ph) & 1) == 1
                d_on = ((D_TICKS >> ph) & 1) == 1
                ng = 0
                w = 0
                for k in range(nc):
                    c = cand[k]
                    v = cnt[c]
                    ca = v & 255
                    cd = v >> 8
                    a = ca if a_on else 0
                    dd = cd if d_on else 0
                    to_ax = a == 1
                    to_de = (a == 0) & (dd == 1)
                    grows = to_ax | to_de
                    keep = (~grows) & ((HAS_A & (ca == 1)) | ((cd == 1) & (HAS_D_ONLY | (HAS_D_BOTH & (ca == 0)))))
                    gs = gsum[c]
                    t[c] = AXON if to_ax else (DENDRITE if to_de else BLANK)
                    g[c] = (gs & 255) if to_ax else ((gs >> 8) if to_de else 0)
                    gl[ng] = c
                    ng += grows
                    cand[w] = c
                    w += keep
                    incand[c] = keep
                nc = w

    return grow_modules
