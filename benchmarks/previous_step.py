r"""The particle step as it was at 8f25100, the reference of the fast path (Verlet list, half tables).

At 8f25100 the `particles` and `wcsph` models re-sorted the fluid by cell after every
drift, computed the column spans again (fitted to the disc, not trimmed), tabulated
e_ab at every *ordered* candidate with a table-driven exponential, and summed every
ordered pair in each evaluation (the wcsph rates with Morris's factor recomputed there).
This module keeps those loops verbatim (the wcsph rates with the wall repulsion added since,
docs/schemes.md "Walls that hold"), under these models' current primitives:
`PreviousParticles` and `PreviousWCSPH` are the models of `sphcore.schemes.particles` and
`sphcore.schemes.wcsph` with 8f25100's `evaluate` and `drift`. Their lattice is built
with skin 0 (`lattice`), so its cells are the cutoff over (2, 12) as at 8f25100 (R h
(1 - 1e-18) instead of R h: the same cells).

benchmarks/bench_particles.py times the fast path against it and tests/test_fast_path.py
checks that both give the same slip and profile.
"""
from __future__ import annotations

import math

import numba
import numpy as np
from numba import prange

from sphcore.schemes import particle_data
from sphcore.schemes import particle_loops as lk
from sphcore.schemes import particles as lg
from sphcore.schemes import wcsph
from sphcore.schemes import wcsph_loops as wk

#: 8f25100's tables are sphcore's own Table type (its wv left empty: that step had none), so that
#: sphcore's cached loops this step calls (wall_values, wall_states) see only sphcore's types: a
#: namedtuple class of this module in their signatures would put `benchmarks` into sphcore's
#: cache index, which a process without `benchmarks` on its path then finds damaged
Table = particle_data.Table

# -- 8f25100's exp: 2^(-n/8) from a table times a degree-8 Taylor polynomial ----------
EXP_INV = 11.541560327111707  # 8/ln 2
EXP_HI = 0.08664339780807495  # ln2/8 rounded to 24 bits: n * EXP_HI is exact
EXP_LO = -2.38081787494721e-10  # ln2/8 - EXP_HI
EXP_TABLE = np.exp2(-np.arange(int(math.ceil(-lk.EXP_MIN * EXP_INV)) + 2) / 8.0)


@numba.njit(fastmath=lk.FAST, cache=True)
def exp_neg(x):
    n = np.int64(-x * EXP_INV + 0.5)
    r = (x + n * EXP_HI) + n * EXP_LO
    p = 1.0 + r * (1.0 + r * (1 / 2 + r * (1 / 6 + r * (1 / 24 + r * (1 / 120 + r * (
        1 / 720 + r * (1 / 5040 + r * (1 / 40320))))))))
    return EXP_TABLE[n] * p


@numba.njit(fastmath=lk.FAST, error_model="numpy", cache=True)
def morris(r2, reg_h2):
    return r2 / (r2 + reg_h2) if reg_h2 > 0.0 else 1.0


@numba.njit(parallel=True, cache=True)
def spans(offs, span, tx1, tx2, start, grid):
    n = tx1.shape[0]
    for i in prange(n):
        c1, _ = lk.cell_coords(tx1[i], tx2[i], grid)
        m = 0
        for o in range(2 * grid.K1 + 1):
            first, end = lk.column_span(c1, o - grid.K1, tx1[i], tx2[i], grid, start)
            span[i, o, 0] = first
            span[i, o, 1] = end
            span[i, o, 2] = c1 + o
            m += end - first
        offs[i + 1] = m
    offs[0] = 0
    for i in range(n):
        offs[i + 1] += offs[i]
    return offs[n]


@numba.njit(parallel=True, fastmath=lk.FAST, error_model="numpy", cache=True)
def kernel_table(w, gsum, cnt, offs, span, tx1, tx2, sx1, sx2, grid, kc, reg_h2):
    inv_h2, x_min, cut2 = kc.inv_h2, kc.x_min, kc.cut2
    for i in prange(tx1.shape[0]):
        xa, ya = tx1[i], tx2[i]
        k = offs[i]
        g = 0.0
        n = 0
        for o in range(span.shape[1]):
            first, end = span[i, o, 0], span[i, o, 1]
            shift = grid.vshift[span[i, o, 2]]
            xs, ys, ws = sx1[first:end], sx2[first:end], w[k:k + end - first]
            for j in range(end - first):
                d1 = xs[j] + shift - xa
                d2 = ys[j] - ya
                r2 = d1 * d1 + d2 * d2
                e = exp_neg(max(-r2 * inv_h2, x_min))
                e = e if r2 < cut2 else 0.0
                ws[j] = e * morris(r2, reg_h2)
                g += e
                n += r2 < cut2
            k += end - first
        gsum[i] = g
        cnt[i] = n


@numba.njit(parallel=True, cache=True)
def pair_sums(lap, fluid, ff, walls, val, fw, kc, coef, scale):
    tak = coef[3]
    beta_max = coef[4]
    renorm = coef[5]
    u = fluid.u
    for a in prange(u.shape[0]):
        ua = u[a]
        sf = lk.weighted_sum(ff.w, ff.offs[a], ff.span[a], u, ua)
        sw = lk.wall_sum(fw.w, fw.offs[a], fw.span[a], fluid.x2[a], ua, walls, val, tak, beta_max) if fw.cnt[a] else 0.0
        lap[a] = scale * kc.C * (sf + sw) / (1.0 + renorm * (kc.gamma_scale * ff.gsum[a] - 1.0))


@numba.njit(parallel=True, cache=True)
def drift(x1, x2, u, v, dt, period):
    for a in prange(x1.shape[0]):
        x1[a] = lk.wrap(x1[a] + dt * u[a], period)
        x2[a] += dt * v[a]


@numba.njit(parallel=True, fastmath=lk.FAST, error_model="numpy", cache=True)
def rates(du, dv, drho, lap, f_fric, f_press, fluid, v, rho, p, inv, walls, valu, valv, pw, rhow, inv_w, ff, fw,
          grid, wc, reg_h2):
    tak, beta_max, renorm = wc.coef[3], wc.coef[4], wc.coef[5]
    x1, x2, u = fluid.x1, fluid.x2, fluid.u
    m, G = wc.m, wc.G
    for a in prange(x1.shape[0]):
        xa, ya, ua, va, ra, pa = x1[a], x2[a], u[a], v[a], rho[a], p[a]
        ia2 = inv[1, a]
        pu = 0.0
        pv = 0.0
        su = 0.0
        sv = 0.0
        c = 0.0
        k = ff.offs[a]
        for o in range(ff.span.shape[1]):
            first, end = ff.span[a, o, 0], ff.span[a, o, 1]
            shift = grid.vshift[ff.span[a, o, 2]]
            xs, ys, us, vs = x1[first:end], x2[first:end], u[first:end], v[first:end]
            rs, ps, i1, i2 = rho[first:end], p[first:end], inv[0, first:end], inv[1, first:end]
            es = ff.w[k:k + end - first]
            for j in range(end - first):
                e = es[j]
                d1 = xs[j] + shift - xa
                d2 = ys[j] - ya
                rb = rs[j]
                q = e * (ia2 + i2[j]) * (rb * pa + ra * ps[j]) / (ra + rb)
                pu += q * d1
                pv += q * d2
                wv = e * morris(d1 * d1 + d2 * d2, reg_h2) * i1[j]
                su += wv * (us[j] - ua)
                sv += wv * (vs[j] - va)
                c += e * ((ua - us[j]) * d1 + (va - vs[j]) * d2)
            k += end - first
        wpu = 0.0
        wpv = 0.0
        wsu = 0.0
        wsv = 0.0
        if fw.cnt[a] > 0:
            k = fw.offs[a]
            for o in range(fw.span.shape[1]):
                first, end = fw.span[a, o, 0], fw.span[a, o, 1]
                shift = grid.vshift[fw.span[a, o, 2]]
                xs, ys, ubs, dbs, yws = (walls.x1[first:end], walls.x2[first:end], walls.ub[first:end],
                                         walls.db[first:end], walls.yw[first:end])
                vus, vvs, rs, ps = valu[first:end], valv[first:end], rhow[first:end], pw[first:end]
                i1, i2, es = inv_w[0, first:end], inv_w[1, first:end], fw.w[k:k + end - first]
                for j in range(end - first):
                    e = es[j]
                    d1 = xs[j] + shift - xa
                    d2 = ys[j] - ya
                    rb = rs[j]
                    q = e * (ia2 + i2[j]) * (rb * pa + ra * ps[j]) / (ra + rb)
                    wpu += q * d1
                    wpv += q * d2
                    beta = min(beta_max, 1.0 + dbs[j] / abs(ya - yws[j]))
                    wv = e * morris(d1 * d1 + d2 * d2, reg_h2) * i1[j]
                    tu = vus[j] + tak * ((1.0 - beta) * ua + beta * ubs[j]) - ua
                    tv = vvs[j] + tak * (1.0 - beta) * va - va
                    wsu += wv * tu if e > 0.0 else 0.0
                    wsv += wv * tv if e > 0.0 else 0.0
                    c += e * ((ua - ubs[j]) * d1 + va * d2)
                k += end - first
        norm = wc.mu * wc.C * wc.rho0 / (1.0 + renorm * (wc.gamma_scale * ff.gsum[a] - 1.0))
        lap[a] = norm * (su + wsu)
        du[a] = -m * G * (pu + wpu) + lap[a] * inv[0, a] + wc.g
        dv[a] = -m * G * (pv + wpv) + norm * (sv + wsv) * inv[0, a] + wk.wall_repulsion(ya, wc.rep_d0, wc.rep_a)
        drho[a] = m * G * c
        f_fric[a] = m * norm * wsu * inv[0, a]
        f_press[a] = -m * m * G * wpu


def lattice(p, kernel, ext, scene) -> lg.Lattice:
    """The lattice of p with 8f25100's cells (no skin)."""
    return lg.build(p, kernel, ext, scene, skin=0.0)


class Neighbours:
    """8f25100's tables: every ordered candidate of the spans, tabulated after every drift."""

    def __init__(self, lat: lg.Lattice, n_walls: int, shepard: bool | None = None, viscous: bool = True):
        self.lat = lat
        self.shepard = bool(lat.coef[2]) if shepard is None else shepard
        self.reg_h2 = lat.kc.reg_h2 if viscous else 0.0
        n, cells = lat.n_particles, lat.grid.nc1 * lat.grid.nc2 + 1
        self.fstart = np.zeros(cells, np.int64)
        self.wstart = lat.wstart.copy()
        self.val = np.zeros(n_walls)
        n_ws = n_walls if self.shepard else 0
        width = 2 * lat.grid.K1 + 1
        self.ff, self.fw, self.ws = (Table(offs=np.zeros(m + 1, np.int64), span=np.zeros((m, width, 3), np.int64),
                                           w=np.empty(0), wv=np.empty(0), gsum=np.zeros(m), cnt=np.zeros(m, np.int64))
                                     for m in (n, n, n_ws))
        self.pairs = 0

    def refresh(self, fluid, walls, more=None):
        lat = self.lat
        lk.sort_fluid(fluid, np.empty((0, fluid.x1.size)) if more is None else more, lat.grid, self.fstart)
        if lat.ghosts:
            lk.build_ghosts(walls, fluid, lat.layout)
            lk.sort_walls(walls, lat.grid, self.wstart)
        parts = [(self.ff, fluid, fluid, self.fstart, self.reg_h2), (self.fw, fluid, walls, self.wstart, self.reg_h2)]
        if self.shepard:
            parts.append((self.ws, walls, fluid, self.fstart, 0.0))
        tables = []
        for table, targets, sources, start, reg_h2 in parts:
            size = spans(table.offs, table.span, targets.x1, targets.x2, start, lat.grid)
            if size > table.w.size:
                table = table._replace(w=np.empty(int(1.25 * size) + 64))
            kernel_table(table.w, table.gsum, table.cnt, table.offs, table.span, targets.x1, targets.x2,
                         sources.x1, sources.x2, lat.grid, lat.kc, reg_h2)
            tables.append(table)
        self.ff, self.fw = tables[:2]
        if self.shepard:
            self.ws = tables[2]
        self.pairs = int(self.ff.cnt.sum()) - fluid.x1.size + int(self.fw.cnt.sum())

    def laplacian(self, fluid, walls, mu, lap):
        lat = self.lat
        lk.wall_values(self.val, walls, fluid.u, self.ws, lat.coef)
        pair_sums(lap, fluid, self.ff, walls, self.val, self.fw, lat.kc, lat.coef, mu)
        return self.pairs


class PreviousParticles(lg.ParticleModel):
    """The `particles` model with 8f25100's evaluation (tables of every ordered pair after every drift)."""

    def __init__(self, lat, mu, gradp, scene, fluid=None):
        self.previous = Neighbours(lat, lat.walls.x1.size)
        super().__init__(lat, mu, gradp, scene, fluid)

    def copy(self):
        return PreviousParticles(self.lat, self.mu, self.gradp, self.scene, self.fluid)

    def evaluate(self):
        if self.moved or self.drifted:
            self.previous.refresh(self.fluid, self.wall_points)
            self.moved = self.drifted = False
        self.pairs += self.previous.laplacian(self.fluid, self.wall_points, self.mu, self.lap)

    def drift(self, dt):
        drift(self.fluid.x1, self.fluid.x2, self.fluid.u, np.zeros(self.fluid.u.size), dt, self.lat.grid.period)
        self.drifted = True


class PreviousWCSPH(wcsph.WCSPHModel):
    """The `wcsph` model with 8f25100's evaluation."""

    def __init__(self, lat, p, scene, state=None):
        self.previous = Neighbours(lat, lat.walls.x1.size, shepard=True, viscous=False)
        super().__init__(lat, p, scene, state)

    def copy(self):
        return PreviousWCSPH(self.lat, self.p, self.scene, (self.fluid, self.more, self.momentum0))

    def evaluate(self):
        nb, wc = self.previous, self.wc
        if self.moved or self.drifted:
            nb.refresh(self.fluid, self.wall_points, self.more)
            self.moved = self.drifted = False
            if self.summation:
                self.rho[:] = self.rho0 * wc.gamma_scale * (nb.ff.gsum + nb.fw.gsum)
        wk.fluid_state(self.p_fluid, self.inv, self.rho, wc.c2, wc.rho0, wc.p_bg)
        pw, rhow, valu, valv = self.wall_state
        wk.wall_states(pw, rhow, self.inv_w, valu, valv, self.wall_points, self.fluid.x1, self.fluid.u, self.v,
                       self.rho, self.p_fluid, nb.ws, self.lat.grid, wc, self.fixed_walls)
        du, dv, drho = self.rates
        fric, press = self.f_wall
        rates(du, dv, drho, self.lap, fric, press, self.fluid, self.v, self.rho, self.p_fluid, self.inv,
              self.wall_points, valu, valv, pw, rhow, self.inv_w, nb.ff, nb.fw, self.lat.grid, wc, self.lat.kc.reg_h2)
        self.pairs += nb.pairs

    def drift(self, dt):
        drift(self.fluid.x1, self.fluid.x2, self.fluid.u, self.v, dt, self.lat.grid.period)
        self.drifted = True
