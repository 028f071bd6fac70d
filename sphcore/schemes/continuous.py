r"""The `continuous` scheme: the paper's sec. V, the SPH integrals done by quadrature.

Unknowns live on nodes x_k = k dq, k = 0..N, *including the two wall nodes*
(their velocity is the "velocity at the boundary" of Fig. 7 and 13); dq = 1/N
with N = round(hdx/h). The Laplacian of eq. (3), reduced to 1D with the exact
marginal f1 of the kernel's F,

.. math::

    \langle\Delta u\rangle(x_a) = \frac{2}{h^2}\int f_1\!\left(\frac{x-x_a}{h}\right)
        \frac{1}{h}\,[\bar u(x) - u_a]\,dx ,

is integrated with Gauss-Legendre panels split at every node, at both walls
and at the support edge (where f1 vanishes like sqrt(R - |y|) for d >= 2, so
the edge panels use y = R - t^2). Between nodes u is the piecewise cubic
Lagrange interpolant of the four nearest nodes, so for u = U_B + x^p, p <= 3,
the only error left is rounding: the kernel error dominates (tests check it
against eq. (10)-(12) to 1e-10).
"""
from __future__ import annotations

import functools
import math

import numpy as np

from .. import budget, slip
from ..registry import Model, Scheme, register, register_model
from . import column
from .column import build_with
from .column_operator import ColumnOperator, RowBuilder, assemble

N_GAUSS = 12
SHEPARD_CHUNK = 64  # wall positions whose Shepard rows are integrated together
_GL_X, _GL_W = np.polynomial.legendre.leggauss(N_GAUSS)

#: one-sided derivative at node 0 of the cubic through nodes 0..3 (unit spacing)
_D0 = np.array([-11.0 / 6.0, 3.0, -1.5, 1.0 / 3.0])


def panel_points(lo: np.ndarray, hi: np.ndarray, sqrt_lo: np.ndarray, sqrt_hi: np.ndarray):
    """Gauss-Legendre points and weights on the panels [lo[i], hi[i]], as (len(lo), N_GAUSS) arrays.

    A panel flagged sqrt_hi (it ends at the support edge hi) is mapped by s = hi - t^2,
    one flagged sqrt_lo only (it starts at the edge lo) by s = lo + t^2, so the
    sqrt(edge - s) behaviour of f1 there becomes smooth in t.
    """
    half = 0.5 * (hi - lo)[:, None]
    s = half * _GL_X + 0.5 * (hi + lo)[:, None]
    w = half * _GL_W
    mapped = sqrt_lo | sqrt_hi
    if mapped.any():
        T = np.sqrt(hi[mapped] - lo[mapped])[:, None]
        t = 0.5 * T * (_GL_X + 1.0)
        s[mapped] = np.where(sqrt_hi[mapped, None], hi[mapped, None] - t * t, lo[mapped, None] + t * t)
        w[mapped] = 0.5 * T * _GL_W * 2.0 * t
    return s, w


class ContinuousGrid:
    """Nodes, cubic interpolation and kernel quadrature for one (h, hdx)."""

    def __init__(self, h: float, n_cells: int, kernel):
        self.h = h
        self.N = n_cells
        self.dq = 1.0 / n_cells
        self.hdx = h / self.dq
        self.kernel = kernel
        self.rho = kernel.support * self.hdx  # support radius in node units
        self.x = np.arange(n_cells + 1) * self.dq
        self._shepard = {}  # below the fluid? -> (cols, positions, rows) of the cached Shepard rows

    def interp(self, xn: np.ndarray):
        """Cubic Lagrange interpolation rows at positions xn (node units, in [0, N]).

        Returns (idx, coef) of shape (len(xn), 4): u(xn) = sum coef * u[idx].
        """
        j0 = np.minimum(np.maximum(np.floor(xn).astype(np.int64) - 1, 0), self.N - 3)  # first of the 4 nodes
        tau = xn - j0
        d = [tau - j for j in range(4)]
        coef = np.empty((len(xn), 4))
        for i in range(4):
            c = 1.0
            for j in range(4):
                if j != i:
                    c = c * (d[j] / (i - j))
            coef[:, i] = c
        return j0[:, None] + np.arange(4)[None, :], coef

    def panels(self, centers, extra_breaks=()):
        """Quadrature panels of the kernel supports (c - R, c + R) around each of `centers` (node units).

        Every support is split at each node and each of extra_breaks strictly inside it.
        Returns (owner, lo, hi, sqrt_lo, sqrt_hi), one entry per panel [lo, hi] of the support of
        centers[owner], in order; sqrt_lo / sqrt_hi flag the panels at the support edges, where
        f1 vanishes like sqrt(R - |y|) (d >= 2; `panel_points` maps them).
        """
        r = self.rho
        c = np.asarray(centers, dtype=float)[:, None]
        nodes = np.floor(c - r) + 1.0 + np.arange(math.ceil(2.0 * r) + 1)  # from the first node above c - R
        extra = np.broadcast_to(np.asarray(extra_breaks, dtype=float), (len(c), len(extra_breaks)))
        inner = np.concatenate([nodes, extra], axis=1)
        inner = np.sort(np.where((inner > c - r) & (inner < c + r), inner, c + r), axis=1)  # outside: empty panels
        breaks = np.concatenate([c - r, inner, c + r], axis=1)
        lo, hi = breaks[:, :-1], breaks[:, 1:]
        owner, k = np.nonzero(hi > lo)
        lo, hi = lo[owner, k], hi[owner, k]
        edge = self.kernel.dim >= 2
        return owner, lo, hi, edge & (lo == c[owner, 0] - r), edge & (hi == c[owner, 0] + r)

    def points(self, center: float, extra_breaks=()):
        """Quadrature of the kernel support around `center` (node units), on the `panels`.

        Returns positions xn (node units), s = xn - center, the weights
        w = omega * f1(s/hdx)/hdx of int f1((x-x_c)/h) dx/h, and omega.
        """
        _, *panels = self.panels([center], extra_breaks)
        xn, om = (a.ravel() for a in panel_points(*panels))
        s = xn - center
        return xn, s, om * self.kernel.f1(s / self.hdx) / self.hdx, om

    def shepard_rows(self, xn_wall: np.ndarray):
        r"""Shepard average of the fluid field at wall positions xn_wall (node units, all beyond one wall):

        .. math::   \tilde u(x_b) = \int_{fluid} w_1\!\left(\frac{x - x_b}{h}\right) u(x)\,dx
                    \Big/ \int_{fluid} w_1\!\left(\frac{x - x_b}{h}\right) dx,

        on the quadrature panels of `points`, u cubically interpolated (`interp`). Returns (cols, S):
        ũ(xn_wall[g]) = S[g] @ u[cols], cols the nodes next to that wall that such a row can reach.
        Rows are cached by position, one table per wall: the quadrature points of every row sit
        at the same offsets from the integer nodes, so the rows near a wall share almost all
        their wall points, and only the new ones are integrated (`_shepard_block`, a chunk at a time).
        """
        below = bool(xn_wall[0] < 0.0)
        if below not in self._shepard:
            # fluid within R of the wall, x < R, interpolates from nodes up to max(3, ceil(R) + 1)
            reach = min(self.N + 1, max(4, math.ceil(self.rho) + 2))
            cols = np.arange(reach) if below else np.arange(self.N + 1 - reach, self.N + 1)
            self._shepard[below] = (cols, np.empty(0), np.empty((0, reach)))
        cols, pos, S = self._shepard[below]
        new = np.setdiff1d(xn_wall, pos)
        if len(new):  # in chunks: the temporaries of a chunk stay in the cache
            chunks = [self._shepard_block(new[i:i + SHEPARD_CHUNK], cols)
                      for i in range(0, len(new), SHEPARD_CHUNK)]
            pos, S = np.concatenate([pos, new]), np.concatenate([S, *chunks])
            self._shepard[below] = (cols, pos, S)
        order = np.argsort(pos)
        return cols, S[order[np.searchsorted(pos[order], xn_wall)]]

    def _shepard_block(self, centers: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """The Shepard rows (`shepard_rows`) at wall positions `centers`, dense over the nodes cols."""
        owner, lo, hi, sqrt_lo, sqrt_hi = self.panels(centers)
        fluid = (lo >= 0.0) & (hi <= self.N)  # the others lie wholly in a wall (0 and N are nodes, so breaks)
        xn, om = (a.ravel() for a in panel_points(lo[fluid], hi[fluid], sqrt_lo[fluid], sqrt_hi[fluid]))
        owner = np.repeat(owner[fluid], N_GAUSS)
        ww = om * self.kernel.w1((xn - centers[owner]) / self.hdx)
        idx, coef = self.interp(xn)
        if idx.min() < cols[0] or idx.max() > cols[-1]:
            raise AssertionError(f"Shepard rows reach beyond the nodes {cols[0]}..{cols[-1]}")
        vals = ww[:, None] * coef / np.bincount(owner, weights=ww, minlength=len(centers))[owner, None]
        flat = owner[:, None] * len(cols) + (idx - cols[0])
        n_out = len(centers) * len(cols)
        return np.bincount(flat.ravel(), weights=vals.ravel(), minlength=n_out).reshape(len(centers), len(cols))


def build(p, kernel, ext, scene) -> ColumnOperator:
    """Assemble <Lap u> = A u + c for the continuous scheme (wall nodes included)."""
    grid = ContinuousGrid(p.h, p.n_cells, kernel)
    N, dq, h = grid.N, grid.dq, p.h
    n = N + 1
    pref = 2.0 / h ** 2
    r = grid.rho
    K = min(n - 1, int(math.ceil(r)) + 3)

    def row(a: int) -> RowBuilder:
        rb = RowBuilder(a)
        extra = []
        if ext.takeda and math.isfinite(ext.beta_max):  # kink of the clamp
            extra = [-(ext.beta_max - 1.0) * a, N + (ext.beta_max - 1.0) * (N - a)]
        xn, s, w, om = grid.points(float(a), extra)
        w = pref * w
        fluid = (xn >= 0.0) & (xn <= N)
        idx, coef = grid.interp(xn[fluid])
        rb.add_fluid(w[fluid], idx, coef)
        for side, sel in (("bottom", xn < 0.0), ("top", xn > N)):
            if not sel.any():
                continue
            if side == "bottom":
                d_b, d_a, U_B = -xn[sel] * dq, a * dq, scene.u_bottom
                mirror_pos, slope_idx = -xn[sel], np.arange(1, 4)
            else:
                d_b, d_a, U_B = (xn[sel] - N) * dq, (N - a) * dq, scene.u_top
                mirror_pos, slope_idx = 2 * N - xn[sel], N - np.arange(1, 4)
            singular = ext.singular_at_wall and d_a == 0.0  # a node on the wall: Takeda's term is its limit
            mirror = grid.interp(mirror_pos) if ext.k_mirror else None
            shepard = grid.shepard_rows(xn[sel]) if ext.k_shepard else None
            rb.add_wall(w[sel], ext.without_takeda() if singular else ext, d_a, d_b, U_B, mirror, shepard)
            if singular:
                rb.add_singular_takeda(w[sel], ext.takeda, d_b, U_B, slope_idx, _D0[1:] / dq, _D0[0] / dq)
        if ext.renormalise:
            gamma = float(np.sum(om[fluid] * kernel.w1(s[fluid] / grid.hdx))) / grid.hdx
            rb.scale(1.0 / gamma)
        return rb

    first_interior = int(math.ceil(r)) + 1
    interior = np.arange(first_interior, N - first_interior + 1)
    near = [a for a in range(n) if a < first_interior or a > N - first_interior]
    near_rows = [row(a) for a in near]
    interior_row = row(int(interior[len(interior) // 2])) if len(interior) else None
    band, c = assemble(n, K, near_rows, interior_row, interior)
    u_star = scene.u_exact(grid.x)  # the wall nodes themselves: u_w = u[0], u[N] (offset U_B - u* = 0)
    return ColumnOperator(x2=grid.x, band=band, c=c,
                          wall_bottom=slip.wall_functional(grid.x, u_star, "bottom", scene.u_bottom, weights=[1.0]),
                          wall_top=slip.wall_functional(grid.x, u_star, "top", scene.u_top, weights=[1.0]),
                          lap_bottom=0, lap_top=N, wall_nodes=True)


register(Scheme("continuous", "the SPH integrals by quadrature, nodes on the walls (paper sec. V)",
                default_model="column", default_integrator="euler", singular_wall_node=True))
register_model(Model("continuous", "column", "banded operator on the quadrature nodes", "column", build_with(build),
                     warm_up_case=dict(extension="ADAMI", h=0.125, hdx=1.0, t_max=1e-3),
                     **budget.rules(functools.partial(column.size, nodes_on_walls=True))))
