r"""Jitted loops of the lagrangian particle models (paper sec. VII): cells, Verlet tables, pair sums, measurements.

Data (structure of arrays, re-sorted by cell whenever the neighbour list is rebuilt; the
namedtuples are defined in `particle_data`, which the models import without numba):

- `Fluid` (x1, x2, u, ids): positions, velocity and lattice id j*M1 + i (row j = id // M1);
- `Walls` (x1, x2, ub, db, yw, src): positions, wall velocity U_B, depth d_b, wall
  line y_w (0 or 1) and the mirrored fluid particle (ASM ghosts) or -1 (fixed
  lattices); beside them `val`, the part of the extended value that does not
  depend on the fluid particle a: val_b = k_U U_B - k_m u_src - k_s u~_b;
- `Grid`: nc1 x nc2 cells of w1 x w2, id c1*nc2 + c2 (the cells of one column are
  contiguous), x1 periodic with period P. A source in column c seen through the
  periodic image m sits in the "virtual column" c + m nc1; a particle in column
  c1 scans virtual columns c1-K1..c1+K1, K1 = ceil(reach/w1), which reaches every
  image within `reach` even when P is narrower than the kernel. In virtual
  column c1 + o it scans the cell rows that hold the x2 within reach at the
  column's x1 distance d_o: |x2 - x2_a| <= sqrt(reach^2 - d_o^2) (`column_span`), so
  the candidates of the 2 K1 + 1 contiguous column spans fit the disc (cells are
  narrow in x2, `particles.CELL_SPLIT`); each span is then trimmed to its first and
  last source within reach (`trimmed`).

The Verlet list (docs/schemes.md, "The particle step"). reach = cutoff (1 + 1e-9) + skin.
`particles.Neighbours.rebuild` sorts the particles by cell at positions x0 and
records every target's spans of the sources within reach of x0. Until some pair
distance may have changed by more than the skin (`displacement_bound`), every pair
within the cutoff is still among these candidates, so the spans are kept and only
the kernel values are computed again after each drift (`half_kernel_table`,
`kernel_table`). Between rebuilds x1 is continued, not wrapped, so that the
periodic shift of each span stays valid; a rebuild wraps it into [0, P).

- `Table` (offs, span, w, wv, gsum, cnt), fluid <- wall points and wall points <- fluid:
  target i's candidates are the sources of its 2 K1 + 1 spans span[i] = (first, end,
  virtual column + K1), at slots offs[i] .. offs[i+1] of w = e_ib (0 beyond the cutoff,
  so every loop over a table stays branch-free and contiguous: no index array) and
  wv = e_ib m_ib (Morris's factor); gsum_i = sum of e_ib, cnt_i = sources within the cutoff.
  wv is w itself without the regulariser, and when only the viscous term reads the
  table (the particles model; w then holds e m_ib too).
- `Table` of fluid <- fluid, the half table: each unordered pair once, at its owner a,
  the particle whose spans see b in a virtual column o > 0, or in its own column
  (o = 0) after it (b > a). Target a's K1 + 1 spans span[a, o] = (first, end, bbase,
  virtual column + K1, live), o = 0..K1. So e_ab and m_ab are computed once per pair. Its cnt
  is per block (below): cnt[c] = the pairs block c's particles own within the cutoff.
- Padded spans (the wcsph model's half table, `particles.Neighbours` lanes): the sources
  within reach are first .. live - 1, and the span runs on to `end`, a multiple of LANES
  slots (short of it only where the fluid arrays end), whose slots past `live` hold e = 0.
  A vector loop over a span is then whole vectors, with no scalar remainder (the spans are
  ~20 sources, and the remainder a large part of the wcsph pair loop's time: docs/benchmarks.md).
  The padding's sources are whichever particles follow in memory, of this column or the
  next: they add 0 times finite values, nothing, to the target's sums and to buffer entries
  of the same block or of its part's padding. Unpadded, live = end.
- `Blocks`: the half table's consumers, one per cell column c (prange over columns).
  Block c walks its particles a in order and adds each pair's term to a and, with the
  opposite sign, to b, into buffer parts of its own: part o of block c holds the
  particles of the column c + o (buffer index part[c, o] + b - colstart[col], i.e.
  bbase + j for the j-th source of a span; with padded spans each part ends in LANES entries
  of padding, which the spans' last slots write into). A particle's sum is then the sum of its
  entries in part o of block c - o, o = 0..K1 (`part_sum`), in that order. Every
  prange iteration writes only its own block or its own particle, and the order of
  every sum is fixed by the cells, so results are bitwise identical at any thread count.

Pair sums for fluid particle a, e_ab = exp(-r_ab^2/h^2), counted if r_ab < R h (1 - 1e-9),
with Morris's factor m_ab = r^2/(r^2 + c h^2) (1 without the regulariser, c = 0):

.. math::

    S_a = \sum_{b\ \mathrm{fluid}} e_{ab} m_{ab} (u_b - u_a)
        + \sum_{b\ \mathrm{wall}} e_{ab} m_{ab} \bigl(val_b + \tau[(1-\beta_{ab}) u_a + \beta_{ab} U_B] - u_a\bigr),
    \qquad \beta_{ab} = \min(\beta_{max}, 1 + d_b/d_a),

    \mu\langle\Delta u\rangle_a = \mu\, C\, S_a / (1 + r(\Gamma_a - 1)),\quad
    C = 4\sigma_2 V/h^4,\quad \Gamma_a = \sigma_2 V h^{-2} \sum_{b\ \mathrm{fluid}} e_{ab},

i.e. eq. (3) with F = 2 sigma_2 e (eq. 2) and the extension's affine form
(`sphcore.extensions`; r = 1 for TAKR); ADAMI's Shepard average at wall point b is
sum_f e_bf u_f / sum_f e_bf (a kernel average: no Morris factor). The fluid part is
antisymmetric pair by pair (e_ab m_ab (u_b - u_a) = -e_ba m_ba (u_a - u_b)): the half
table's term goes to a and, negated, to b.
Arrays a parallel loop writes are passed as arguments of their own: numba 0.68
silently drops a prange loop whose output array came out of a tuple unpacking.

SLICE_NOTE: numba maps a negative index i to i + n, so a[b] with b of unknown sign
costs a select per element and LLVM turns every load into a gather (~6x slower on a
plain dot product). The pair loops therefore index slices a[first:end] with j from
range(end - first), which LLVM knows to be >= 0: contiguous vector loads.

CACHE_NOTE: a cached function that is not ``parallel=True`` but calls one that
is can segfault when loaded from the cache (docs/design.md#numba), so the prange
loops are called from Python (`particles.Neighbours`), never from another jitted
function.
"""
from __future__ import annotations

import math

from .. import jit  # noqa: F401  (numba's cache folder first)
from .. import scratch
import numba
import numpy as np
from numba import prange, types
from numba.extending import intrinsic

from .particle_data import Blocks, Grid


# -- exp ---------------------------------------------------------------------------
@intrinsic
def _as_float(typingctx, bits):
    """The float64 whose bits are the int64 `bits`."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], context.get_value_type(types.float64))
    return types.float64(types.int64), codegen


@intrinsic
def _as_int(typingctx, x):
    """The int64 whose bits are the float64 `x`."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], context.get_value_type(types.int64))
    return types.int64(types.float64), codegen


#: e^x = 2^-k e^r with k = round(-x/ln 2), |r| <= ln2/2 (Cody and Waite's two-part ln 2:
#: k LN2_HI is exact), e^r by its Taylor polynomial of degree 13 (truncation < 5e-18) and
#: 2^-k built from its exponent bits: plain arithmetic, no table and no libm call, so LLVM
#: vectorises the pair loops (numba's math.exp is a scalar libm call, no SVML here).
#: k stays a float (floor(-x/ln 2 + 1/2)), and its integer is read from the low mantissa bits
#: of k + 1.5 2^52: AVX2 has no packed float64 <-> int64 conversion, so the two conversions an
#: integer k needs ran one element at a time (docs/benchmarks.md, the particle step's levers).
#: tests/test_fast_path.py measures its error against numpy's exp (1 ulp).
INV_LN2 = 1.4426950408889634
LN2_HI = 6.93147180369123816490e-01  # 0x3fe62e42fee00000: 21 trailing zero bits
LN2_LO = 1.90821492927058770002e-10
ROUND = 6755399441055744.0  # 1.5 2^52: the bits of k + ROUND are ROUND_BITS + k for |k| < 2^51
ROUND_BITS = 0x4338000000000000
#: exp_neg's range: EXP_MIN <= x <= 0. Arguments are clamped at x_min = max(-(R^2 + 1), EXP_MIN):
#: beyond the cutoff they are masked anyway, and e^EXP_MIN = 4e-44 stands for the smaller
#: values only past support R = 9.9
EXP_MIN = -100.0
FAST = {"reassoc", "contract"}  # vector reductions and FMA; no nnan/ninf: NaN still propagates
#: the slots of a padded span (module doc) are a multiple of this: a vector of float64 with AVX-512
LANES = 8


@numba.njit(fastmath=FAST, cache=True)
def exp_neg(x):
    """e^x for EXP_MIN <= x <= 0."""
    k = np.floor(-x * INV_LN2 + 0.5)
    r = (x + k * LN2_HI) + k * LN2_LO
    p = 1.0 + r * (1.0 + r * (1 / 2 + r * (1 / 6 + r * (1 / 24 + r * (1 / 120 + r * (1 / 720 + r * (
        1 / 5040 + r * (1 / 40320 + r * (1 / 362880 + r * (1 / 3628800 + r * (1 / 39916800 + r * (
            1 / 479001600 + r * (1 / 6227020800)))))))))))))
    return _as_float((1023 + ROUND_BITS - _as_int(k + ROUND)) << 52) * p


# -- cells -----------------------------------------------------------------------
@numba.njit(cache=True)
def wrap(x, period):
    """x mapped into [0, period)."""
    y = x - period * math.floor(x / period)
    return y - period if y >= period else y


@numba.njit(parallel=True, cache=True)
def wrap_all(x1, period):
    for a in prange(x1.shape[0]):
        x1[a] = wrap(x1[a], period)


@numba.njit(cache=True)
def cell_coords(x1, x2, grid):
    c1 = min(max(int(x1 / grid.w1), 0), grid.nc1 - 1)
    c2 = min(max(int((x2 - grid.y0) / grid.w2), 0), grid.nc2 - 1)
    return c1, c2


@numba.njit(cache=True)
def cell_order(x1, x2, grid, start):
    """Stable counting sort by cell: returns the permutation, fills start[c]..start[c+1]."""
    n = x1.shape[0]
    cell = np.empty(n, np.int64)
    start[:] = 0
    for i in range(n):
        c1, c2 = cell_coords(x1[i], x2[i], grid)
        cell[i] = c1 * grid.nc2 + c2
        start[cell[i] + 1] += 1
    for c in range(grid.nc1 * grid.nc2):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(n, np.int64)
    for i in range(n):
        order[fill[cell[i]]] = i
        fill[cell[i]] += 1
    return order


@numba.njit(cache=True)
def sort_fluid(fluid, more, grid, start):
    """The fluid and the rows of `more` (further fields, e.g. v and rho) sorted by cell."""
    order = cell_order(fluid.x1, fluid.x2, grid, start)
    for a in (fluid.x1, fluid.x2, fluid.u):
        a[:] = a[order]
    fluid.ids[:] = fluid.ids[order]
    for r in range(more.shape[0]):
        more[r] = more[r][order]


@numba.njit(cache=True)
def sort_walls(walls, grid, start):
    order = cell_order(walls.x1, walls.x2, grid, start)
    for a in (walls.x1, walls.x2, walls.ub, walls.db, walls.yw):
        a[:] = a[order]
    walls.src[:] = walls.src[order]


@numba.njit(cache=True)
def column_span(c1, o, xa, ya, grid, start):
    """The candidates of a target at (xa, ya) in column c1 within virtual column v = c1 + o:
    (first, end) of the sources of the cell rows that meet |x2 - ya| <= e, e = sqrt(reach^2 - d^2),
    d = the x1 distance from xa to the column (none if d >= reach)."""
    v = c1 + o
    d = max(v * grid.w1 - xa, xa - (v + 1) * grid.w1, 0.0)
    e2 = grid.reach * grid.reach - d * d
    if e2 <= 0.0:
        return 0, 0
    e = math.sqrt(e2)
    lo = max(int(math.floor((ya - e - grid.y0) / grid.w2)), 0)
    hi = min(int(math.floor((ya + e - grid.y0) / grid.w2)), grid.nc2 - 1)
    if hi < lo:
        return 0, 0
    base = grid.vcol[v + grid.K1] * grid.nc2
    return start[base + lo], start[base + hi + 1]


@numba.njit(cache=True)
def trimmed(first, end, shift, xa, ya, sx1, sx2, reach):
    """The sub-span of sources first..end-1 from the first to the last within reach of (xa, ya)
    (x1 shifted by `shift`); empty (first, first) if none is."""
    lo, hi = end, first
    r2 = reach * reach
    for b in range(first, end):
        d1 = sx1[b] + shift - xa
        d2 = sx2[b] - ya
        if d1 * d1 + d2 * d2 < r2:
            lo = min(lo, b)
            hi = b + 1
    return (lo, hi) if hi > lo else (first, first)


# -- the Verlet list -------------------------------------------------------------
@numba.njit(cache=True)
def make_blocks(fstart, grid, lanes):
    """The blocks of the half table over the fluid sorted by cell (start: its cell index); with
    spans padded to `lanes` slots (lanes > 1), each part ends in `lanes` entries of padding
    (module doc). Part o of block c holds column c + o; parts are laid out block by block."""
    nc1, nc2, K1 = grid.nc1, grid.nc2, grid.K1
    pad = lanes if lanes > 1 else 0
    colstart = np.empty(nc1 + 1, np.int64)
    for c in range(nc1 + 1):
        colstart[c] = fstart[c * nc2]
    part = np.empty((nc1, K1 + 1), np.int64)
    end = np.empty(nc1, np.int64)
    m = 0
    for c in range(nc1):
        for o in range(K1 + 1):
            col = (c + o) % nc1
            part[c, o] = m
            m += colstart[col + 1] - colstart[col] + pad
        end[c] = m
    home = np.empty((colstart[nc1], K1 + 1), np.int64)
    base = np.empty(K1 + 1, np.int64)  # a particle's entry in part o of block col - o, less a
    for col in range(nc1):
        for o in range(K1 + 1):
            base[o] = part[(col - o) % nc1, o] - colstart[col]
        for a in range(colstart[col], colstart[col + 1]):
            for o in range(K1 + 1):
                home[a, o] = base[o] + a
    return Blocks(colstart, part, end, home)


@numba.njit(cache=True)
def padded(first, live, lanes, n):
    """The end of a span of the sources first .. live - 1 padded to a multiple of `lanes` slots,
    short of it where the n sources end."""
    return first + min(-(-(live - first) // lanes) * lanes, n - first)


@numba.njit(parallel=True, cache=True)
def spans(offs, span, tx1, tx2, sx1, sx2, start, grid):
    """span[i, o] = (first, end, v + K1) of target i's candidates in virtual column v = c1 + o - K1
    (`column_span`, `trimmed`; grid.vshift[v + K1] is their x1 shift) and offs[i] .. offs[i+1]
    their table slots, in scan order; returns the table length."""
    n = tx1.shape[0]
    for i in prange(n):
        xa, ya = tx1[i], tx2[i]
        c1, _ = cell_coords(xa, ya, grid)
        m = 0
        for o in range(2 * grid.K1 + 1):
            first, end = column_span(c1, o - grid.K1, xa, ya, grid, start)
            first, end = trimmed(first, end, grid.vshift[c1 + o], xa, ya, sx1, sx2, grid.reach)
            span[i, o, 0] = first
            span[i, o, 1] = end
            span[i, o, 2] = c1 + o
            m += end - first
        offs[i + 1] = m
    offs[0] = 0
    for i in range(n):
        offs[i + 1] += offs[i]
    return offs[n]


@numba.njit(parallel=True, cache=True)
def half_spans(offs, span, x1, x2, start, grid, blocks, lanes):
    """span[a, o] = (first, end, bbase, v + K1, live) of the pairs a owns in virtual column
    v = c1 + o, o = 0..K1 (in its own column only the sources after a): its sources within
    reach are first .. live - 1, padded to `end` (`padded`), bbase + j the buffer index of
    the j-th (`Blocks`); offs[a] .. offs[a+1] their slots; returns the table length."""
    n = x1.shape[0]
    K1 = grid.K1
    for a in prange(n):
        xa, ya = x1[a], x2[a]
        c1, _ = cell_coords(xa, ya, grid)
        m = 0
        for o in range(K1 + 1):
            first, end = column_span(c1, o, xa, ya, grid, start)
            if o == 0:
                first = max(first, a + 1)
                end = max(end, first)
            first, live = trimmed(first, end, grid.vshift[c1 + o + K1], xa, ya, x1, x2, grid.reach)
            end = padded(first, live, lanes, n)
            span[a, o, 0] = first
            span[a, o, 1] = end
            span[a, o, 2] = blocks.part[c1, o] + first - blocks.colstart[grid.vcol[c1 + o + K1]]
            span[a, o, 3] = c1 + o + K1
            span[a, o, 4] = live
            m += end - first
        offs[a + 1] = m
    offs[0] = 0
    for a in range(n):
        offs[a + 1] += offs[a]
    return offs[n]


@numba.njit(parallel=True, cache=True)
def displacement_bound(x1, x2, x1_ref, x2_ref, mirror):
    """An upper bound of how much any pair distance (fluid-fluid or fluid-wall point) changed
    since the fluid was at (x1_ref, x2_ref): sqrt(range(d1)^2 + range(d2)^2) for two fluid
    particles (d = x - x_ref; a common translation changes no distance), max |d| to a fixed wall
    point, 2 max |d| to an ASM ghost (`mirror`: it moves as its source, mirrored). Chunk by
    chunk (`chunk_count`); minima and maxima are exact in any order."""
    n = x1.shape[0]
    chunks = chunk_count(n)
    part = np.empty((chunks, 5))  # per chunk: min d1, max d1, min d2, max d2, max |d|^2
    for c in prange(chunks):
        first, end = chunk_range(c, n, chunks)
        xs, ys, xr, yr = x1[first:end], x2[first:end], x1_ref[first:end], x2_ref[first:end]
        lo1 = hi1 = lo2 = hi2 = 0.0
        big = 0.0
        for a in range(end - first):
            d1 = xs[a] - xr[a]
            d2 = ys[a] - yr[a]
            lo1, hi1 = min(lo1, d1), max(hi1, d1)
            lo2, hi2 = min(lo2, d2), max(hi2, d2)
            big = max(big, d1 * d1 + d2 * d2)
        part[c, 0], part[c, 1], part[c, 2], part[c, 3], part[c, 4] = lo1, hi1, lo2, hi2, big
    lo1, hi1, lo2, hi2, big = part[0, 0], part[0, 1], part[0, 2], part[0, 3], part[0, 4]
    for c in range(1, chunks):
        lo1, hi1 = min(lo1, part[c, 0]), max(hi1, part[c, 1])
        lo2, hi2 = min(lo2, part[c, 2]), max(hi2, part[c, 3])
        big = max(big, part[c, 4])
    wall = math.sqrt(big) * (2.0 if mirror else 1.0)
    return max(math.sqrt((hi1 - lo1) ** 2 + (hi2 - lo2) ** 2), wall)


# -- kernel tables ---------------------------------------------------------------
# A table is filled in two passes: the squared distances of each span (`target_r2`), then the
# kernel over the whole contiguous slot range of a target or a block (`weights`): the
# spans are short (~20 sources), and a vector loop over so few leaves much of the work to
# its scalar remainder, where the exponential and Morris's division cost most. The span
# loop holds no sum (LLVM unrolls a loop with a sum four vectors deep, 16 slots a pass,
# which leaves most of a span to the remainder: `weights` counts the sources within the
# cutoff over the long range) and is written inside the loop over the spans (called as a
# function of its own per span it took 4 times as long: docs/benchmarks.md).
@numba.njit(fastmath=FAST, cache=True)
def target_r2(w, k, spans, sx1, sx2, xa, ya, grid, v, live):
    """w = |x_b - x_a|^2 from slot k over one target's spans (rows of `spans`, their entry v the
    virtual column + K1, their entry live the end of the sources within reach: 1, the span's end,
    for a full table; x1 of the sources shifted by the column's periodic shift); in the padding
    past it (module doc) reach^2, beyond the cutoff."""
    far = grid.reach * grid.reach
    for o in range(spans.shape[0]):
        first, end = spans[o, 0], spans[o, 1]
        out, xs, ys = w[k:k + end - first], sx1[first:end], sx2[first:end]
        shift = grid.vshift[spans[o, v]]
        m = spans[o, live] - first
        for j in range(end - first):
            d1 = xs[j] + shift - xa
            d2 = ys[j] - ya
            out[j] = d1 * d1 + d2 * d2 if j < m else far
        k += end - first


@numba.njit(fastmath=FAST, error_model="numpy", cache=True)  # no ZeroDivision branch: vectorises
def weights(w, wv, kc, reg_h2, separate):
    """w, holding r^2, becomes e = exp(-r^2/h^2) (0 beyond the cutoff; the argument clamped at
    x_min, branch-free); with reg_h2 > 0, wv = e m_ab, Morris's m_ab = r^2/(r^2 + c h^2), into wv
    if `separate`, else into w itself. Returns the sum of e and how many r^2 are below the cutoff."""
    inv_h2, x_min, cut2 = kc.inv_h2, kc.x_min, kc.cut2
    g = 0.0
    n = 0
    if reg_h2 <= 0.0:
        for k in range(w.shape[0]):
            r2 = w[k]
            e = exp_neg(max(-r2 * inv_h2, x_min))
            w[k] = e if r2 < cut2 else 0.0
            g += w[k]
            n += r2 < cut2
    elif separate:
        for k in range(w.shape[0]):
            r2 = w[k]
            e = exp_neg(max(-r2 * inv_h2, x_min))
            e = e if r2 < cut2 else 0.0
            w[k] = e
            wv[k] = e * (r2 / (r2 + reg_h2))
            g += e
            n += r2 < cut2
    else:
        for k in range(w.shape[0]):
            r2 = w[k]
            e = exp_neg(max(-r2 * inv_h2, x_min))
            e = e if r2 < cut2 else 0.0
            w[k] = e * (r2 / (r2 + reg_h2))
            g += e
            n += r2 < cut2
    return g, n


@numba.njit(parallel=True, cache=True)
def kernel_table(w, wv, gsum, cnt, offs, span, targets, tx1, tx2, sx1, sx2, grid, kc, reg_h2, separate):
    """w = e_ib, 0 beyond the cutoff, at every slot of every target i in `targets` (`spans`; the
    others have no candidate), and e_ib m_ib (`weights`); gsum_i = sum_b e_ib, cnt_i = sources
    within the cutoff (a source at the target's own position included)."""
    for t in prange(targets.shape[0]):
        i = targets[t]
        target_r2(w, offs[i], span[i], sx1, sx2, tx1[i], tx2[i], grid, 2, 1)
        gsum[i], cnt[i] = weights(w[offs[i]:offs[i + 1]], wv[offs[i]:offs[i + 1]], kc, reg_h2, separate)


@numba.njit(fastmath=FAST, cache=True)
def block_sums(buf, c, w, u, offs, span, blocks):
    """Block c's parts (module doc) of sum_b w_ab (u_b - u_a), antisymmetric: the pair's term to a
    and, negated, to b; with u empty, of sum_b w_ab, symmetric (the same term to both). They are
    summed in a row of `sphcore.scratch` and copied into buf at the end: the span loop then
    writes memory that LLVM knows to overlap nothing it reads, and needs no run-time overlap
    check (the same additions in the same order as into buf itself)."""
    base, size = blocks.part[c, 0], blocks.end[c] - blocks.part[c, 0]
    row = scratch.allocate(size)
    sums = numba.carray(row, size)
    sums[:] = 0.0
    for a in range(blocks.colstart[c], blocks.colstart[c + 1]):
        k = offs[a]
        s = 0.0
        for o in range(span.shape[1]):
            first, end, bb = span[a, o, 0], span[a, o, 1], span[a, o, 2] - base
            m = end - first
            ws, bs = w[k:k + m], sums[bb:bb + m]
            if u.shape[0] == 0:
                for j in range(m):
                    s += ws[j]
                    bs[j] += ws[j]
            else:
                ua = u[a]
                us = u[first:end]
                for j in range(m):
                    t = ws[j] * (us[j] - ua)
                    s += t
                    bs[j] -= t
            k += m
        sums[a - blocks.colstart[c]] += s
    buf[base:base + size] = sums
    scratch.release(row)


@numba.njit(fastmath=FAST, cache=True)
def block_table(c, w, wv, cnt, offs, span, x1, x2, grid, blocks, kc, reg_h2, separate):
    """Block c's rows of the half table (module doc): w = e_ab, 0 beyond the cutoff, and e_ab m_ab
    (`weights`), cnt[c] = the pairs the block's particles own within the cutoff."""
    a0, a1 = blocks.colstart[c], blocks.colstart[c + 1]
    for a in range(a0, a1):
        target_r2(w, offs[a], span[a], x1, x2, x1[a], x2[a], grid, 3, 4)
    cnt[c] = weights(w[offs[a0]:offs[a1]], wv[offs[a0]:offs[a1]], kc, reg_h2, separate)[1]


@numba.njit(parallel=True, cache=True)
def half_kernel_table(w, wv, buf, cnt, offs, span, x1, x2, grid, blocks, kc, reg_h2, separate, sums, u, ubuf):
    """The half table (module doc) of the fluid (`block_table`). With `sums`, buf: the parts of
    sum_b e_ab (`kernel_sums`; w must then hold e alone: reg_h2 = 0 or `separate`). With u not
    empty, ubuf: the parts of `fluid_sums` of u, while the block's table is still in cache."""
    empty = u[:0]
    for c in prange(grid.nc1):
        block_table(c, w, wv, cnt, offs, span, x1, x2, grid, blocks, kc, reg_h2, separate)
        if sums:
            block_sums(buf, c, w, empty, offs, span, blocks)
        if u.shape[0]:
            block_sums(ubuf, c, wv, u, offs, span, blocks)


@numba.njit(cache=True)
def part_sum(buf, home):
    """A particle's sum from a block buffer: its entries home[o] in part o of block c - o, o = 0..K1."""
    s = 0.0
    for o in range(home.shape[0]):
        s += buf[home[o]]
    return s


@numba.njit(parallel=True, cache=True)
def kernel_sums(gsum, buf, blocks):
    """gsum_a = 1 (the self pair) + sum_b e_ab from the half table's buffer (`half_kernel_table`)."""
    for a in prange(gsum.shape[0]):
        gsum[a] = 1.0 + part_sum(buf, blocks.home[a])


@numba.njit(fastmath=FAST, cache=True)
def weighted_sum(w, k, span, u, ua):
    """sum_b w_b (u_b - ua) over the spans (rows of `span`) of one target whose slots start at k."""
    s = 0.0
    for o in range(span.shape[0]):
        first, end = span[o, 0], span[o, 1]
        us, ws = u[first:end], w[k:k + end - first]
        for j in range(end - first):
            s += ws[j] * (us[j] - ua)
        k += end - first
    return s


@numba.njit(fastmath=FAST, error_model="numpy", cache=True)  # no ZeroDivision branch: vectorises
def wall_sum(w, k, span, ya, ua, walls, val, tak, beta_max):
    """sum_b w_b (val_b + tau[(1 - beta_ab) ua + beta_ab U_B] - ua) over one target's wall spans."""
    s = 0.0
    for o in range(span.shape[0]):
        first, end = span[o, 0], span[o, 1]
        ubs, dbs, yws = walls.ub[first:end], walls.db[first:end], walls.yw[first:end]
        vals, ws = val[first:end], w[k:k + end - first]
        for j in range(end - first):
            beta = min(beta_max, 1.0 + dbs[j] / abs(ya - yws[j]))
            term = vals[j] + tak * ((1.0 - beta) * ua + beta * ubs[j]) - ua
            s += ws[j] * term if ws[j] > 0.0 else 0.0  # beyond the cutoff term may not be finite
        k += end - first
    return s


# -- one evaluation of mu <Lap u> ---------------------------------------------------
@numba.njit(parallel=True, cache=True)
def wall_values(val, walls, u, shep, coef):
    """val_b = k_U U_B - k_m u(mirror of b) - k_s (Shepard average of the fluid u at b),
    the Shepard weights from the walls' table `shep` (sum_f e_bf u_f / sum_f e_bf)."""
    k_wall = coef[0]
    k_mirror = coef[1]
    k_shepard = coef[2]
    for b in prange(walls.x1.shape[0]):
        mirror = u[walls.src[b]] if walls.src[b] >= 0 else 0.0
        shepard = 0.0
        if k_shepard != 0.0 and shep.gsum[b] > 0.0:
            shepard = weighted_sum(shep.w, shep.offs[b], shep.span[b], u, 0.0) / shep.gsum[b]
        val[b] = k_wall * walls.ub[b] - k_mirror * mirror - k_shepard * shepard


@numba.njit(parallel=True, cache=True)
def fluid_sums(buf, u, wv, offs, span, blocks):
    """The parts of sum_b wv_ab (u_b - u_a) over the fluid from the half table (module doc)."""
    for c in prange(blocks.part.shape[0]):
        block_sums(buf, c, wv, u, offs, span, blocks)


@numba.njit(parallel=True, cache=True)
def pair_sums(lap, buf, blocks, fluid, gsum, walls, val, fw, kc, coef, scale):
    """lap_a = scale C S_a / (1 + r(Gamma_a - 1)): S_a's fluid part from the buffer of `fluid_sums`,
    its wall part from the table fw (fluid <- walls), Gamma_a = sigma V/h^2 gsum_a."""
    tak = coef[3]
    beta_max = coef[4]
    renorm = coef[5]
    u = fluid.u
    for a in prange(u.shape[0]):
        sf = part_sum(buf, blocks.home[a])
        sw = wall_sum(fw.wv, fw.offs[a], fw.span[a], fluid.x2[a], u[a], walls, val, tak, beta_max) if fw.cnt[a] else 0.0
        lap[a] = scale * kc.C * (sf + sw) / (1.0 + renorm * (kc.gamma_scale * gsum[a] - 1.0))


# -- wall points ------------------------------------------------------------------
@numba.njit(cache=True)
def build_ghosts(walls, fluid, layout):
    """ASM ghosts: mirror images (x1, -x2) and (x1, 2 - x2) of the fluid rows within n_w of a wall."""
    k = 0
    for a in range(fluid.x1.shape[0]):
        j = fluid.ids[a] // layout.m1
        for top in (False, True):
            if (j >= layout.n_rows - layout.n_w) if top else (j < layout.n_w):
                walls.ub[k] = layout.u_top if top else layout.u_bottom
                walls.yw[k] = 1.0 if top else 0.0
                walls.src[k] = a
                mirror(walls.x1, walls.x2, walls.db, k, fluid.x1[a], fluid.x2[a], top)
                k += 1


@numba.njit(cache=True)
def mirror(gx1, gx2, gdb, k, x1, x2, top):
    """Ghost k at the mirror image of the fluid particle at (x1, x2) in the wall line x2 = 1 (top) or 0."""
    d = 1.0 - x2 if top else x2
    gx1[k] = x1
    gx2[k] = 1.0 + d if top else -d
    gdb[k] = d


@numba.njit(parallel=True, cache=True)
def follow_ghosts(gx1, gx2, gdb, walls, fluid):
    """Every ASM ghost moved to the mirror image of its fluid particle's current position."""
    for k in prange(gx1.shape[0]):
        a = walls.src[k]
        mirror(gx1, gx2, gdb, k, fluid.x1[a], fluid.x2[a], walls.yw[k] == 1.0)


# -- stepping and measurements -------------------------------------------------------
# The reductions over the particles (`measure`, `bounded`, `displacement_bound`, and wcsph's kick
# and `within`) run in parallel over chunks of consecutive particles whose count depends on the
# particle count alone (`chunk_count`): each chunk reduces its own particles in order into its
# own entries, and the chunks' entries are combined in chunk order, so every sum is the same on
# any number of threads. Their combining loops are written out: in a parallel function numba
# turns an array expression (or np.zeros) into a parallel loop of its own, whose start costs
# more than these loops (docs/design.md#numba).
#: a chunk holds CHUNK_MIN particles at least (one prange iteration each), and there are
#: CHUNKS_MAX chunks at most (their partial results, e.g. layer sums, are combined serially)
CHUNK_MIN = 512
CHUNKS_MAX = 16


@numba.njit(cache=True)
def chunk_count(n):
    """The number of chunks of n particles: n/CHUNK_MIN, rounded down, between 1 and CHUNKS_MAX."""
    return max(1, min(CHUNKS_MAX, n // CHUNK_MIN))


@numba.njit(cache=True)
def chunk_range(c, n, chunks):
    """The particles first .. end - 1 of chunk c of `chunks` (sizes differ by one at most)."""
    return c * n // chunks, (c + 1) * n // chunks


@numba.njit(parallel=True, cache=True)
def drift(x1, u, dt):
    """x1 += dt u (v = 0: x2 does not move; x1 is wrapped when the neighbour list is rebuilt)."""
    for a in prange(x1.shape[0]):
        x1[a] += dt * u[a]


@numba.njit(parallel=True, cache=True)
def kick(u, lap, gradp, dt_rho):
    """u += dt/(2 rho) (mu <Lap u> - gradP), dt_rho = dt/(2 rho)."""
    for a in prange(u.shape[0]):
        u[a] += dt_rho * (lap[a] - gradp)


@numba.njit(parallel=True, cache=True)
def bounded(u, bound):
    """Whether every u is finite and |u| <= bound."""
    n = u.shape[0]
    chunks = chunk_count(n)
    ok = np.empty(chunks, np.bool_)
    for c in prange(chunks):
        first, end = chunk_range(c, n, chunks)
        us = u[first:end]
        good = True
        for a in range(end - first):
            good &= math.isfinite(us[a]) and abs(us[a]) <= bound
        ok[c] = good
    for c in range(chunks):
        if not ok[c]:
            return False
    return True


@numba.njit(cache=True)
def layer_of(x2, n_layers):
    """The layer of width 1/n_layers that holds x2 (the first and last take what lies beyond)."""
    return min(max(int(x2 * n_layers), 0), n_layers - 1)


@numba.njit(cache=True)
def layer_sums(sums, dev, x2, u, lap, rate, weight, shift, exact, n_layers):
    """One chunk's part of `measure`: per layer j the count and the sums of u - u* and of lap into
    sums[:, j], and u - u* into dev; returns the chunk's residual (weight = 1 where it is empty)."""
    a_coef, u_b, u_t = exact[0], exact[1], exact[2]
    for i in range(3):
        for j in range(n_layers):
            sums[i, j] = 0.0
    weighted = weight.shape[0] > 0
    res = 0.0
    for a in range(x2.shape[0]):
        x = x2[a]
        j = layer_of(x, n_layers)
        dev[a] = u[a] - (a_coef * x * (1.0 - x) + u_b + (u_t - u_b) * x)
        sums[0, j] += 1.0
        sums[1, j] += dev[a]
        sums[2, j] += lap[a]
        res = max(res, abs((weight[a] if weighted else 1.0) * rate[a] - shift))
    return res


@numba.njit(cache=True)
def layer_squares(sq, x2, dev, mean, n_layers):
    """One chunk's sums of (dev - mean_j)^2 per layer j into sq."""
    for j in range(n_layers):
        sq[j] = 0.0
    for a in range(x2.shape[0]):
        j = layer_of(x2[a], n_layers)
        d = dev[a] - mean[j]
        sq[j] += d * d


@numba.njit(parallel=True, cache=True)
def measure(fluid, lap, exact, n_layers, rate, weight, shift):
    """The particles binned in layers of width dx = 1/n_layers in x2 (docs/measurements.md):
    (layer velocity, layer mean of mu <Lap u>, layer std of u - u*, the residual
    max_a |weight_a rate_a - shift|), weight = 1 where it is empty: the particles model's residual
    is max_a |mu <Lap u>_a - gradP|, wcsph's max_a rho_a |du_a/dt|.

    The layer velocity is u*(x_j) plus the layer mean of the deviation u_a - u*(x2_a), x_j the
    layer centre, so sampling u* at scattered x2 adds no bias; on the lattice it is the row mean.
    exact = (A, U_bottom, U_top): u*(x) = A x (1 - x) + U_bottom + (U_top - U_bottom) x.
    The sums are taken chunk by chunk (`chunk_count`).
    """
    x2, u = fluid.x2, fluid.u
    n = lap.shape[0]
    chunks = chunk_count(n)
    dev = np.empty(n)
    sums = np.empty((chunks, 3, n_layers))  # per chunk and layer: count, sum of u - u*, sum of lap
    sq = np.empty((chunks, n_layers))
    res = np.empty(chunks)
    for c in prange(chunks):
        first, end = chunk_range(c, n, chunks)
        res[c] = layer_sums(sums[c], dev[first:end], x2[first:end], u[first:end], lap[first:end],
                            rate[first:end], weight[first:end], shift, exact, n_layers)  # weight: empty or n
    total = np.empty((3, n_layers))
    for i in range(3):
        for j in range(n_layers):
            total[i, j] = sums[0, i, j]
    residual = res[0]
    for c in range(1, chunks):
        residual = max(residual, res[c])
        for i in range(3):
            for j in range(n_layers):
                total[i, j] += sums[c, i, j]
    mean = np.empty(n_layers)
    for j in range(n_layers):
        mean[j] = total[1, j] / total[0, j]
    for c in prange(chunks):
        first, end = chunk_range(c, n, chunks)
        layer_squares(sq[c], x2[first:end], dev[first:end], mean, n_layers)
    a_coef, u_b, u_t = exact[0], exact[1], exact[2]
    u_layer = np.empty(n_layers)
    lap_mean = np.empty(n_layers)
    u_std = np.empty(n_layers)
    for j in range(n_layers):
        var = sq[0, j]
        for c in range(1, chunks):
            var += sq[c, j]
        x = (j + 0.5) / n_layers
        u_layer[j] = a_coef * x * (1.0 - x) + u_b + (u_t - u_b) * x + mean[j]
        lap_mean[j] = total[2, j] / total[0, j]
        u_std[j] = math.sqrt(var / total[0, j])
    return u_layer, lap_mean, u_std, residual
