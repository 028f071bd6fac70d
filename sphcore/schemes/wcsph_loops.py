r"""Jitted loops of the `wcsph` model (`sphcore.schemes.wcsph`): wall states, rates, drift.

They run over the kernel tables of `particle_loops` (e_ab at every candidate of the
column spans of each target, sorted sources, no index array; the fluid pairs in the
half table, each pair once; tabulated after every drift by `particles.Neighbours`), so
each evaluation of a leap-frog step recomputes only the separations (d1, d2) = x_b - x_a
and the fields. Notation: m = rho0 V the particle mass (V = dx^2), W_ab = sigma h^-2 e_ab,
grad_a W_ab = G e_ab (x_b - x_a) with G = 2 sigma/h^4, e_ab = 0 beyond the cutoff.

Wall points w (fixed lattices or ASM ghosts), Adami, Hu & Adams 2012 eq. (27)-(28),
as PySPH's SolidWallPressureBC with fixed walls (a_w = 0)::

    p_w = sum_f [p_f + rho_f g (x1_w - x1_f)] e_wf / sum_f e_wf,   rho_w = rho0 + (p_w - p_bg)/c0^2,

g = -gradP/rho0 the body force along x1; p_w = p_bg, rho_w = rho0 where no fluid is
within the cutoff. The viscous term's wall values are the extension's affine form
(`sphcore.extensions`) for both components, U_B for u and 0 for v:
ut_w = k_U U_B - k_m u(mirror) - k_s u~_w + tau[(1 - beta) u_a + beta U_B], u~ the
Shepard average sum e u / sum e.

Fluid particle a::

    du_a/dt = -m sum_b (1/rho_a^2 + 1/rho_b^2) pbar_ab grad_a W_ab + mu <Lap u>_a / rho_a + g e_1,
    pbar_ab = (rho_b p_a + rho_a p_b)/(rho_a + rho_b)

(PySPH's MomentumEquationPressureGradient with V = rho/m), over fluid and wall points,
plus the wall-normal repulsion of a particle closer than d0 = dx/2 to a wall line
(distance d: x2 from the bottom, 1 - x2 from the top), pushing it back into the fluid,

    f_rep(d) = K c0^2/d0 (1 - d/d0)^2   for d < d0,   0 beyond

(docs/schemes.md, "Walls that hold"); then
Morris et al. 1997's viscous term with the particle model's operator,

    mu <Lap u>_a = mu C sum_b (rho0/rho_b) e_ab m_ab (ut_b - u_a) / (1 + r(Gamma_a - 1)),

C = 4 sigma V/h^4, m_ab = r^2/(r^2 + c h^2) (1 without the regulariser), r = 1 for
TAKR (Gamma_a = sigma V h^-2 sum_f e_af), the same for v; and the continuity equation
(PySPH's basic ContinuityEquation, the walls at their velocity (U_B, 0)),

    drho_a/dt = m sum_b (v_a - v_b) . grad_a W_ab.

With rho = rho0 the viscous term is the particle model's to the last bit of its
formula. Every fluid pair's terms are a symmetric factor times an antisymmetric one:
the pressure force q_ab (x_b - x_a) with q_ab = e_ab (1/rho_a^2 + 1/rho_b^2) pbar_ab, the
viscous s_ab (u_b - u_a) with s_ab = e_ab m_ab/(rho_a rho_b), and the continuity term
e_ab (v_a - v_b) . (x_b - x_a), the same for both; so the half table computes each once,
adds it to a and to b (negated, but for the continuity term), and a's viscous sum is
rho_a sum_b s_ab (u_b - u_a) (`particle_loops` module doc). The fluid's x1 momentum
therefore changes by the body force and the wall pairs' forces only (TAKR's
renormalisation aside); `rates` writes the wall pairs' x1 forces per particle (friction:
viscous; pressure) for that balance. Every parallel loop writes only its own particle's
or block's entries, arrays written are arguments of their own, and the loops index
slices from 0 (`particle_loops` SLICE_NOTE).
"""
from __future__ import annotations

import collections
import math

from .. import jit  # noqa: F401  (numba's cache folder first)
import numba
import numpy as np
from numba import prange

from .. import scratch
from . import particle_loops as lk
from .particle_loops import FAST

#: mass m, gradient constant G = 2 sigma/h^4, Laplacian constant C, mu, rho0, body force g,
#: c0^2, background pressure, Morris's c h^2 (in the tables' wv), sigma V/h^2, extension coefficients
#: (`Extension.as_numba`), the wall repulsion's reach d0 and its strength at the wall K c0^2/d0
Consts = collections.namedtuple("Consts", "m G C mu rho0 g c2 p_bg reg_h2 gamma_scale coef rep_d0 rep_a")


@numba.njit(parallel=True, fastmath=FAST, error_model="numpy", cache=True)
def wall_states(pw, rhow, inv_w, valu, valv, walls, fx1, u, v, rho, p, ws, grid, wc, fixed):
    """Per wall point: Adami's pressure and density (with `fixed`, the reference state p_bg,
    rho0), 1/rho_w and 1/rho_w^2 in inv_w, and the parts of the extension's wall values that
    do not depend on the fluid particle a (for u and v), from the walls' table ws."""
    k_wall, k_mirror, k_shepard = wc.coef[0], wc.coef[1], wc.coef[2]
    for b in prange(walls.x1.shape[0]):
        xb = walls.x1[b]
        k = ws.offs[b]
        sp = 0.0
        su = 0.0
        sv = 0.0
        for o in range(ws.span.shape[1]):
            first, end = ws.span[b, o, 0], ws.span[b, o, 1]
            shift = grid.vshift[ws.span[b, o, 2]]
            xs, us, vs, rs, ps = fx1[first:end], u[first:end], v[first:end], rho[first:end], p[first:end]
            es = ws.w[k:k + end - first]
            for j in range(end - first):
                e = es[j]
                sp += e * (ps[j] + rs[j] * wc.g * (xb - xs[j] - shift))
                su += e * us[j]
                sv += e * vs[j]
            k += end - first
        g = ws.gsum[b]
        if fixed:
            pw[b], rhow[b] = wc.p_bg, wc.rho0
        else:
            pw[b] = sp / g if g > 0.0 else wc.p_bg
            rhow[b] = wc.rho0 + (pw[b] - wc.p_bg) / wc.c2
        inv_w[0, b] = 1.0 / rhow[b]
        inv_w[1, b] = inv_w[0, b] * inv_w[0, b]
        src = walls.src[b]
        u_mirror, v_mirror = (u[src], v[src]) if src >= 0 else (0.0, 0.0)
        u_shepard, v_shepard = (su / g, sv / g) if g > 0.0 else (0.0, 0.0)
        valu[b] = k_wall * walls.ub[b] - k_mirror * u_mirror - k_shepard * u_shepard
        valv[b] = -k_mirror * v_mirror - k_shepard * v_shepard


#: the rows of the fluid pairs' block buffer (`fluid_rates`): pressure force along x1 and x2,
#: viscous sums of u and v, continuity
PU, PV, SU, SV, CONT = range(5)


@numba.njit(fastmath=FAST, error_model="numpy", cache=True)
def block_rates(buf, c, x1, x2, u, v, rho, inv, w, wv, offs, span, grid, blocks, c2, rho0, p_bg):
    """Block c's parts of the fluid pairs' sums from the half table ff (w = e, wv = e m_ab), in the
    rows of buf (PU .. CONT; `particle_loops` module doc): sum_b q_ab d, sum_b s_ab (u_b - u_a), the
    same for v, and sum_b e_ab (v_b - v_a) . d, d = x_b - x_a (module doc; `rates` negates the
    last). The pressures p = c2 (rho - rho0) + p_bg are computed here from the densities, 1/rho^2
    from 1/rho (inv[0]): fewer loads in the loop that bounds the step.

    The block's parts are summed in five rows of `sphcore.scratch` (one per term), and copied
    into buf at the end: the span loop then adds the sources' side of a span's five pair terms
    (the first four negated) straight into them. LLVM vectorises a span loop behind run-time
    checks that the arrays it writes overlap none that it reads: with the five rows of buf
    written in it those checks were about 50 per span of some 20 slots and cost more than the
    span's arithmetic (also with rows from ``np.empty``, whose origin LLVM cannot trace); rows
    of `sphcore.scratch` alias nothing, so it needs none. Every entry of buf gets the same
    additions in the same order as when the loop added into buf itself (docs/benchmarks.md)."""
    base, size = blocks.part[c, 0], blocks.end[c] - blocks.part[c, 0]
    rows = (scratch.allocate(size), scratch.allocate(size), scratch.allocate(size), scratch.allocate(size),
            scratch.allocate(size))
    s_pu, s_pv, s_su, s_sv, s_c = (numba.carray(rows[0], size), numba.carray(rows[1], size),
                                   numba.carray(rows[2], size), numba.carray(rows[3], size),
                                   numba.carray(rows[4], size))
    for row in (s_pu, s_pv, s_su, s_sv, s_c):
        row[:] = 0.0
    for a in range(blocks.colstart[c], blocks.colstart[c + 1]):
        xa, ya, ua, va, ra = x1[a], x2[a], u[a], v[a], rho[a]
        pa = c2 * (ra - rho0) + p_bg
        ia = inv[0, a]
        ia2 = ia * ia
        pu = 0.0
        pv = 0.0
        su = 0.0
        sv = 0.0
        cont = 0.0
        k = offs[a]
        for o in range(span.shape[1]):
            first, end, bb = span[a, o, 0], span[a, o, 1], span[a, o, 2] - base
            m = end - first
            dx = grid.vshift[span[a, o, 3]] - xa  # d1 = x1_b + shift - x1_a
            xs, ys, us, vs, rs, i1 = (x1[first:end], x2[first:end], u[first:end], v[first:end], rho[first:end],
                                      inv[0, first:end])
            es, evs = w[k:k + m], wv[k:k + m]
            t_pu, t_pv, t_su, t_sv, t_c = (s_pu[bb:bb + m], s_pv[bb:bb + m], s_su[bb:bb + m], s_sv[bb:bb + m],
                                           s_c[bb:bb + m])
            for j in range(m):
                e = es[j]
                d1 = xs[j] + dx
                d2 = ys[j] - ya
                rb = rs[j]
                ib = i1[j]
                pb = c2 * (rb - rho0) + p_bg
                q = e * (ia2 + ib * ib) * (rb * pa + ra * pb) / (ra + rb)
                s = evs[j] * (ia * ib)
                dua = us[j] - ua
                dva = vs[j] - va
                tpu = q * d1
                tpv = q * d2
                tsu = s * dua
                tsv = s * dva
                tc = e * (dua * d1 + dva * d2)
                pu += tpu
                pv += tpv
                su += tsu
                sv += tsv
                cont += tc
                t_pu[j] -= tpu
                t_pv[j] -= tpv
                t_su[j] -= tsu
                t_sv[j] -= tsv
                t_c[j] += tc
            k += m
        own = a - blocks.colstart[c]  # a's entry in part 0
        s_pu[own] += pu
        s_pv[own] += pv
        s_su[own] += su
        s_sv[own] += sv
        s_c[own] += cont
    for r, row in enumerate((s_pu, s_pv, s_su, s_sv, s_c)):
        buf[r, base:base + size] = row
    for row in rows:
        scratch.release(row)


@numba.njit(parallel=True, cache=True)
def fluid_rates(buf, x1, x2, u, v, rho, inv, w, wv, offs, span, grid, blocks, wc):
    """The fluid pairs' sums of every block (`block_rates`) from the tables of the current positions."""
    c2, rho0, p_bg = wc.c2, wc.rho0, wc.p_bg
    for c in prange(blocks.part.shape[0]):
        block_rates(buf, c, x1, x2, u, v, rho, inv, w, wv, offs, span, grid, blocks, c2, rho0, p_bg)


@numba.njit(parallel=True, cache=True)
def table_and_rates(buf, cnt, x1, x2, u, v, rho, inv, w, wv, offs, span, grid, blocks, kc, separate, sums, gbuf,
                    c2, rho0, p_bg):
    """The half table at the current positions block by block (`particle_loops.block_table`; with
    `sums` the kernel sums' parts into gbuf) and, while each block's table is in cache, its
    `block_rates`: the first evaluation after a drift. (The wcsph constants come as numbers: numba
    cannot pass two namedtuples of the same class name, `Consts`, into one prange loop.)"""
    empty = u[:0]
    for c in prange(blocks.part.shape[0]):
        lk.block_table(c, w, wv, cnt, offs, span, x1, x2, grid, blocks, kc, kc.reg_h2, separate)
        if sums:
            lk.block_sums(gbuf, c, w, empty, offs, span, blocks)
        block_rates(buf, c, x1, x2, u, v, rho, inv, w, wv, offs, span, grid, blocks, c2, rho0, p_bg)


@numba.njit(cache=True)
def part_sums(buf, home):
    """The rows PU .. CONT of one particle's sums from the block buffer (`particle_loops.part_sum`)."""
    pu = pv = su = sv = cont = 0.0
    for o in range(home.shape[0]):
        i = home[o]
        pu += buf[PU, i]
        pv += buf[PV, i]
        su += buf[SU, i]
        sv += buf[SV, i]
        cont += buf[CONT, i]
    return pu, pv, su, sv, cont


@numba.njit(parallel=True, fastmath=FAST, error_model="numpy", cache=True)
def rates(du, dv, drho, lap, f_fric, f_press, buf, blocks, fluid, v, rho, p, inv, gsum, walls, valu, valv, pw,
          rhow, inv_w, fw, grid, wc):
    """du/dt, dv/dt, drho/dt (continuity), mu <Lap u> and the wall pairs' x1 forces
    (friction, pressure) on every fluid particle: the fluid pairs' sums from the buffer of
    `fluid_rates`, the wall pairs' from the table fw (module doc); inv, inv_w = (1/rho, 1/rho^2)
    of the fluid and the wall points, gsum = sum_f e_af (TAKR)."""
    tak, beta_max, renorm = wc.coef[3], wc.coef[4], wc.coef[5]
    x1, x2, u = fluid.x1, fluid.x2, fluid.u
    m, G = wc.m, wc.G
    for a in prange(x1.shape[0]):
        xa, ya, ua, va, ra, pa = x1[a], x2[a], u[a], v[a], rho[a], p[a]
        ia2 = inv[1, a]
        pu, pv, su, sv, c = part_sums(buf, blocks.home[a])
        su *= ra
        sv *= ra
        c = -c
        # wall pairs: the same, with the wall states and the extension's values
        wpu = 0.0
        wpv = 0.0
        wsu = 0.0
        wsv = 0.0
        if fw.cnt[a] > 0:
            k = fw.offs[a]
            for o in range(fw.span.shape[1]):
                first, end = fw.span[a, o, 0], fw.span[a, o, 1]
                n = end - first
                shift = grid.vshift[fw.span[a, o, 2]]
                xs, ys, ubs, dbs, yws = (walls.x1[first:end], walls.x2[first:end], walls.ub[first:end],
                                         walls.db[first:end], walls.yw[first:end])
                vus, vvs, rs, ps = valu[first:end], valv[first:end], rhow[first:end], pw[first:end]
                i1, i2, es, evs = inv_w[0, first:end], inv_w[1, first:end], fw.w[k:k + n], fw.wv[k:k + n]
                for j in range(n):
                    e = es[j]
                    d1 = xs[j] + shift - xa
                    d2 = ys[j] - ya
                    rb = rs[j]
                    q = e * (ia2 + i2[j]) * (rb * pa + ra * ps[j]) / (ra + rb)
                    wpu += q * d1
                    wpv += q * d2
                    beta = min(beta_max, 1.0 + dbs[j] / abs(ya - yws[j]))
                    wv = evs[j] * i1[j]
                    tu = vus[j] + tak * ((1.0 - beta) * ua + beta * ubs[j]) - ua
                    tv = vvs[j] + tak * (1.0 - beta) * va - va
                    wsu += wv * tu if e > 0.0 else 0.0  # beyond the cutoff beta may not be finite
                    wsv += wv * tv if e > 0.0 else 0.0
                    c += e * ((ua - ubs[j]) * d1 + va * d2)
                k += n
        norm = wc.mu * wc.C * wc.rho0 / (1.0 + renorm * (wc.gamma_scale * gsum[a] - 1.0))
        lap[a] = norm * (su + wsu)
        du[a] = -m * G * (pu + wpu) + lap[a] * inv[0, a] + wc.g
        dv[a] = -m * G * (pv + wpv) + norm * (sv + wsv) * inv[0, a] + wall_repulsion(ya, wc.rep_d0, wc.rep_a)
        drho[a] = m * G * c
        f_fric[a] = m * norm * wsu * inv[0, a]
        f_press[a] = -m * m * G * wpu


@numba.njit(fastmath=FAST, cache=True)
def wall_repulsion(y, d0, a0):
    """The wall-normal repulsion f_rep of the module doc at height y: + from the bottom wall, - from the top."""
    f = 0.0
    if y < d0:
        s = 1.0 - y / d0
        f += a0 * s * s
    if 1.0 - y < d0:
        s = 1.0 - (1.0 - y) / d0
        f -= a0 * s * s
    return f


@numba.njit(parallel=True, cache=True)
def fluid_state(p, inv, rho, c2, rho0, p_bg):
    """The pressure p = c2 (rho - rho0) + p_bg, 1/rho and 1/rho^2 (inv) of every fluid particle."""
    for a in prange(rho.shape[0]):
        p[a] = c2 * (rho[a] - rho0) + p_bg
        inv[0, a] = 1.0 / rho[a]
        inv[1, a] = inv[0, a] * inv[0, a]


@numba.njit(parallel=True, cache=True)
def kick(u, v, rho, du, dv, drho, dt_half, density_too, f_wall, impulse, body):
    """(u, v) += dt/2 (du/dt, dv/dt), and rho += dt/2 drho/dt with `density_too`; adds dt/2 times
    the body force `body` and the sums of the wall pairs' x1 forces f_wall (friction, pressure;
    chunk by chunk, `particle_loops.chunk_count`) to the impulses."""
    n = u.shape[0]
    chunks = lk.chunk_count(n)
    part = np.empty((chunks, 2))
    for c in prange(chunks):
        first, end = lk.chunk_range(c, n, chunks)
        us, vs, rs, dus, dvs, drs = u[first:end], v[first:end], rho[first:end], du[first:end], dv[first:end], \
            drho[first:end]
        fs, ps = f_wall[0, first:end], f_wall[1, first:end]
        fric = 0.0
        press = 0.0
        for a in range(end - first):
            us[a] += dt_half * dus[a]
            vs[a] += dt_half * dvs[a]
            if density_too:
                rs[a] += dt_half * drs[a]
            fric += fs[a]
            press += ps[a]
        part[c, 0], part[c, 1] = fric, press
    fric, press = part[0, 0], part[0, 1]
    for c in range(1, chunks):
        fric += part[c, 0]
        press += part[c, 1]
    impulse[0] += dt_half * body
    impulse[1] += dt_half * fric
    impulse[2] += dt_half * press


@numba.njit(parallel=True, cache=True)
def within(x1, x2, u, v, rho, bound, n_rows):
    """Whether the state is finite, |u|, |v| <= bound, rho > 0, every particle inside the channel
    (0 < x2 < 1) and every layer of width 1/n_rows holding one: one pass, chunk by chunk
    (`particle_loops.chunk_count`), the test of every step (`WCSPHModel.bounded` finds the reason
    when it fails)."""
    n = x1.shape[0]
    chunks = lk.chunk_count(n)
    ok = np.empty(chunks, np.bool_)
    seen = np.empty((chunks, n_rows), np.bool_)
    for c in prange(chunks):
        first, end = lk.chunk_range(c, n, chunks)
        ok[c] = chunk_within(seen[c], x1[first:end], x2[first:end], u[first:end], v[first:end], rho[first:end],
                             bound)
    for c in range(chunks):
        if not ok[c]:
            return False
    for j in range(n_rows):
        held = False
        for c in range(chunks):
            held |= seen[c, j]
        if not held:
            return False
    return True


@numba.njit(cache=True)
def chunk_within(seen, x1, x2, u, v, rho, bound):
    """`within` for one chunk's particles; seen[j]: whether layer j holds one of them."""
    n_rows = seen.shape[0]
    for j in range(n_rows):
        seen[j] = False
    for a in range(x1.shape[0]):
        if not (math.isfinite(x1[a]) and math.isfinite(x2[a]) and math.isfinite(u[a]) and math.isfinite(v[a])
                and math.isfinite(rho[a]) and abs(u[a]) <= bound and abs(v[a]) <= bound and rho[a] > 0.0
                and 0.0 < x2[a] < 1.0):
            return False
        seen[lk.layer_of(x2[a], n_rows)] = True
    return True


@numba.njit(parallel=True, cache=True)
def drift(x1, x2, u, v, dt):
    """x1 += dt u, x2 += dt v (x1 is wrapped when the neighbour list is rebuilt)."""
    for a in prange(x1.shape[0]):
        x1[a] += dt * u[a]
        x2[a] += dt * v[a]
