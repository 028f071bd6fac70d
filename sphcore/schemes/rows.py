r"""The row-reduced `lagrangian` model (`--model rows`): the 2D run without the particles.

In plane Poiseuille flow with v = 0 every particle row j of the 2D Lagrangian
scheme stays a uniform lattice (spacing dx) that slides as a whole: u depends on
the row only and the row's offset is s_j(t) = int u_j dt. A particle of row i
then feels row j through the lattice sum

.. math::

    E(\delta, \Delta_2) = \sum_{m\in\mathbb{Z}} e^{-[(\delta + m\,dx)^2 + \Delta_2^2]/h^2}
    \quad (\text{pairs with } r < R h (1 - 10^{-9})),
    \qquad \delta = (s_j - s_i) \bmod dx ,

so that, with C = 4 sigma_2 V/h^4 (eq. 3 with F = 2 sigma_2 e, eq. 2),

.. math::

    \mu\langle\Delta u\rangle_i = \mu C \Bigl[\sum_j E_{ij} (u_j - u_i)
      + \sum_{w} E_{iw} \bigl(val_w + \tau[(1-\beta) u_i + \beta U_B] - u_i\bigr)\Bigr]
      / (1 + r(\Gamma_i - 1)),

the same affine wall form as the particle model (`particle_loops`): fixed
wall rows at offset 0 (U0M, TAK, TAKR, TAKC, ADAMI) or ASM ghost rows mirroring
fluid rows j < n_w with their offsets s_j. The strip length L1 drops out
exactly (the periodic images fill the infinite lattice).

Each lattice sum is factored (`rows_loops.lattice_sum`; the jitted loops are in `rows_loops`):
with d = delta reduced to [-dx/2, dx/2),

.. math::

    e^{-[(d + m\,dx)^2 + \Delta_2^2]/h^2} = e^{-\Delta_2^2/h^2}\, e^{-d^2/h^2}\, c_m\, q^{m},
    \qquad q = e^{-2 d\,dx/h^2}, \quad c_m = e^{-m^2 dx^2/h^2},

with c_m fixed per run and e^{-Delta_2^2/h^2} fixed per pair of rows (rows do
not move in x2), so a pair costs two exponentials and a multiply-add recurrence
(q^m for m > 0, q^{-|m|} for m < 0) over its terms instead of one exponential
per term. The terms are the same as in the direct sum: each is kept by the test
(d + m dx)^2 + Delta_2^2 < cutoff^2. E(-delta, -Delta_2) = E(delta, Delta_2), so
the fluid pairs (i, j) and (j, i) share one sum (`rows_loops.pair_sums`).

Per evaluation the cost is N rows x ~R h/dx source rows x (2 exponentials +
~2R h/dx terms) instead of N M1 particles x ~pi (R h/dx)^2 neighbours.
Leap-frog (`sphcore.integrators`), stopping rule, dt and measurements are
those of the particle model; the row std of u is 0 by construction. The rows
also offer `rewind`, so `predictor_corrector` steps them too.
tests/test_rows.py shows it matches the particle model to 1e-10 in u at every
row, and the direct one-exponential-per-term sum to 1e-12.
"""
from __future__ import annotations

import math

import numpy as np

from .. import budget, kernels, lazy, slip
from ..cost import SECONDS_PER, Size
from ..registry import Model, register_model
from .column import ColumnProblem
from .column_operator import ColumnOperator

rl = lazy.module("sphcore.schemes.rows_loops")




def wall_rows(p, ext, scene, n_rows: int, n_w: int, dx: float):
    """Wall rows as (x2, U_B, d_b, y_wall, src): fixed lattices (src = -1, offset 0) at depths
    (k + 1/2 + wall_offset) dx, or ASM ghost rows of the fluid rows next to each wall (src = the
    mirrored row, at its mirror depth)."""
    k = np.arange(n_w)
    if ext.wall_points == "mirror":
        depth = (k + 0.5) * dx
        src = np.concatenate([k, n_rows - 1 - k])
    else:
        depth = (k + 0.5 + p.wall_offset) * dx
        src = np.full(2 * n_w, -1)
    return (np.concatenate([-depth, 1.0 + depth]),
            np.concatenate([np.full(n_w, scene.u_bottom), np.full(n_w, scene.u_top)]),
            np.concatenate([depth, depth]), np.concatenate([np.zeros(n_w), np.ones(n_w)]),
            src.astype(np.int64))


def pair_geometry(x2, wx2, J, inv_h2):
    """The fixed x2 part of every lattice sum: (dy^2, e^{-dy^2/h^2}) for the fluid pairs (i, i + k),
    0 <= k <= J (inf and 0 past the last row), and for the (row i, wall row w) pairs."""
    n = x2.size
    j = np.arange(n)[:, None] + np.arange(J + 1)[None, :]
    dyf = np.where(j < n, x2[np.minimum(j, n - 1)] - x2[:, None], np.inf)
    dyw = wx2[None, :] - x2[:, None]
    dy2f, dy2w = dyf * dyf, dyw * dyw
    return dy2f, np.exp(-dy2f * inv_h2), dy2w, np.exp(-dy2w * inv_h2)


class RowSystem:
    """Everything the jitted row loops need for one (h, hdx, extension)."""

    def __init__(self, p, kernel, ext, scene):
        self.n_rows = p.n_cells
        self.dx = 1.0 / self.n_rows
        h, R = p.h, kernel.support
        cutoff = R * kernels.EDGE * h
        self.n_w = p.wall_layers if p.wall_layers is not None else int(math.ceil(R * h / self.dx))
        self.x2 = (np.arange(self.n_rows) + 0.5) * self.dx
        self.walls = wall_rows(p, ext, scene, self.n_rows, self.n_w, self.dx)
        V = self.dx ** 2
        wall_volume = 1.0 if ext.wall_points == "mirror" else p.wall_volume  # ghosts: the fluid's volume
        self.kernel_form = p.laplacian == "kernel"
        self.kc = np.array([self.dx, cutoff ** 2, 1.0 / h ** 2, 4.0 * kernel.sigma * V / h ** 4,
                            kernel.sigma * V / h ** 2, wall_volume, float(self.kernel_form)])
        M = int(math.ceil(cutoff / self.dx)) + 1
        self.cm = np.exp(-(np.arange(M + 1) * self.dx) ** 2 * self.kc[rl.INV_H2])  # c_m, 0 <= m <= M
        self.J = int(math.ceil(cutoff / self.dx))
        self.geometry = pair_geometry(self.x2, self.walls[0], self.J, self.kc[rl.INV_H2])
        self.coef = ext.as_numba()
        self.m1 = max(1, int(round(p.L1 / self.dx)))  # only to state the equivalent particle count

    def work(self):
        """(val, gam, cnt, (ef, nf, ew, nw)): wall values, Gamma, term counts and the `pair_sums` tables."""
        n, n_walls = self.n_rows, self.walls[0].size
        sums = (np.empty((n, self.J + 1)), np.empty((n, self.J + 1), np.int64),
                np.empty((n, n_walls)), np.empty((n, n_walls), np.int64))
        return np.empty(n_walls), np.empty(n), np.empty(n, np.int64), sums

    def laplacian(self, u, s, mu):
        lap = np.empty(self.n_rows)
        terms = rl.evaluate(lap, np.asarray(u, float), np.asarray(s, float), self.x2, self.walls, self.geometry,
                            self.work(), self.kc, self.cm, self.coef, mu)
        return lap, int(terms)

    def gershgorin(self) -> float:
        """The particle solver's bound on the t = 0 lattice (`lagrangian.gershgorin`), per row; with
        the kernel's second derivative, whose weights change sign, max_i sum_j |A_ij| of the t = 0
        operator itself (`operator_matrix`)."""
        if self.kernel_form:
            sums = self.work()[3]
            rl.pair_sums(sums, np.zeros(self.n_rows), self.walls, self.geometry, self.kc, self.cm)
            return float(np.max(np.abs(operator_matrix(self, sums)[0]).sum(axis=1)))
        val, gam, cnt, sums = self.work()
        u = -np.ones(self.n_rows)
        wx2, wub, wdb, wyw, wsrc = self.walls
        probe = (wx2, np.zeros_like(wub), wdb, wyw, wsrc)
        rl.pair_sums(sums, np.zeros(self.n_rows), probe, self.geometry, self.kc, self.cm)
        lap = np.empty(self.n_rows)
        rl.row_laplacian(lap, gam, cnt, u, self.x2, probe, np.full(wx2.size, self.coef[1] + self.coef[2]), sums,
                         self.kc, self.coef, 1.0)
        # fluid_part: 2 C (Gamma_sum - 1) over the renormalisation, exactly as the particle solver;
        # lap above holds C * (wall part with u = -1) / renorm since sf = 0 for uniform u
        renorm = self.coef[5]
        denominator = 1.0 + renorm * (self.kc[rl.GAMMA_SCALE] * gam - 1.0)
        fluid_part = 2.0 * self.kc[rl.C_PAIR] * (gam - 1.0) / denominator
        return float(np.max(lap + fluid_part))


class RowModel:
    """The row state (u_j, offsets s_j) and the primitives of `sphcore.integrators.leapfrog` and
    `sphcore.integrators.predictor_corrector` (`rewind`)."""

    kind = "particles"
    layered = True

    def __init__(self, rs: RowSystem, mu: float, gradp: float, scene, u=None, s=None):
        self.rs, self.mu, self.gradp, self.scene = rs, mu, gradp, scene
        self.rho = scene.rho
        self.x2 = rs.x2
        self.u = scene.u_initial(self.x2).astype(float) if u is None else u.copy()
        self.s = np.zeros(rs.n_rows) if s is None else s.copy()
        u_star = scene.u_exact(self.x2)
        self.walls = tuple(slip.wall_functional(self.x2, u_star, side, U_B)
                           for side, U_B in (("bottom", scene.u_bottom), ("top", scene.u_top)))
        self.lap_idx = (0, rs.n_rows - 1)
        self.lap = np.empty(rs.n_rows)
        self._no_spread = np.zeros(rs.n_rows)
        self.work = rs.work()
        self.pairs = 0
        self.evaluate()
        self._saved = None

    def copy(self) -> "RowModel":
        return RowModel(self.rs, self.mu, self.gradp, self.scene, self.u, self.s)

    def evaluate(self) -> None:
        rs = self.rs
        self.pairs += int(rl.evaluate(self.lap, self.u, self.s, self.x2, rs.walls, rs.geometry, self.work, rs.kc,
                                      rs.cm, rs.coef, self.mu))

    def kick(self, dt_half: float) -> None:
        """u += dt/2 (mu <Lap u> - gradP)/rho."""
        self.u += dt_half / self.rho * (self.lap - self.gradp)

    def drift(self, dt: float) -> None:
        self.s += dt * self.u

    def save(self) -> None:
        self._saved = (self.u.copy(), self.s.copy(), self.lap.copy())

    def restore(self) -> None:
        self.u[:], self.s[:], self.lap[:] = self._saved

    def rewind(self) -> None:
        """The state `save` kept (u, s) back, the rates of the last evaluation (lap) kept: the
        corrector of `sphcore.integrators.predictor_corrector` kicks state n with the predicted rates."""
        self.u[:], self.s[:] = self._saved[:2]

    def bounded(self, bound: float) -> bool:
        return bool(np.all(np.isfinite(self.u)) and np.max(np.abs(self.u)) <= bound)

    def measure(self):
        """(u, mu <Lap u>, row std = 0 by construction, residual) of the rows."""
        return self.u, self.lap, self._no_spread, float(np.max(np.abs(self.lap - self.gradp)))

    def layers(self):
        return self.u, self.lap, self._no_spread

    def extra_bounds(self, p, scene) -> dict:
        """No time-step bound beyond the viscous, force and operator ones (v = 0: no sound)."""
        return {}

    def stiffness(self, estimate: str) -> float:
        return self.rs.gershgorin()

    def scalars(self) -> dict:
        """RunResult scalars of the model's own: none."""
        return {}

    def attrs(self) -> dict:
        rs = self.rs
        return {"gershgorin_radius": rs.gershgorin(), "n_rows": rs.n_rows, "n_wall_rows": rs.walls[0].size,
                "particle_pairs_equivalent": float(self.pairs) * rs.m1,  # a float: L1/dx may be any size
                "model_note": "rows: exact for v = 0 uniform rows"}


# -- the stationary state of the rows -------------------------------------------------------

def mean_lattice_sums(dy2, ey, kc):
    r"""E(delta, dy) averaged over the offset delta in [0, dx): the lattice sum becomes the integral

    .. math::   \bar E(dy) = \frac1{dx}\int_{-X}^{X} e^{-(x^2 + dy^2)/h^2} dx
                = e^{-dy^2/h^2} \frac{\sqrt\pi h}{dx} \mathrm{erf}(X/h),\quad X = \sqrt{cut^2 - dy^2},

    (the eulerian column's marginal of the 2D kernel; with the kernel's second derivative the
    integrand carries (x^2 + dy^2)/h^2 - 1, `kernels.Gaussian.f1_kernel`); 0 beyond the cutoff."""
    from scipy.special import erf

    h = 1.0 / math.sqrt(kc[rl.INV_H2])
    inside = dy2 < kc[rl.CUT2]
    dy2 = np.where(inside, dy2, 0.0)  # beyond the cutoff (inf past the last row): masked below
    a = np.sqrt(kc[rl.CUT2] - dy2) / h
    integral = math.sqrt(math.pi) * erf(a)  # of e^{-t^2} over |t| < a
    if kc[rl.KERNEL_FORM] != 0.0:  # of e^{-t^2} (t^2 + dy^2/h^2 - 1)
        integral = (dy2 * kc[rl.INV_H2] - 0.5) * integral - a * np.exp(-a * a)
    return np.where(inside, ey * h / kc[rl.DX] * integral, 0.0)


def mean_sums(rs: "RowSystem", u=None, same_speed: float = 0.0):
    """The `pair_sums` tables of the rows' stationary state: every pair of rows that slide past each
    other sees its lattice sum averaged over their offset (`mean_lattice_sums`); the pairs that
    move together keep the lattice sum of their offset 0 (the row and itself, a row and its own
    ASM ghost row and, once u is known, rows whose speeds differ by at most `same_speed`, such
    as the mirror-image rows of Poiseuille flow) (docs/schemes.md#the-stationary-state-of-the-rows)."""
    n = rs.n_rows
    lattice = rs.work()[3]
    rl.pair_sums(lattice, np.zeros(n), rs.walls, rs.geometry, rs.kc, rs.cm)  # every offset 0
    ef, nf, ew, nw = lattice
    dy2f, eyf, dy2w, eyw = rs.geometry
    src = rs.walls[4]
    rows = np.arange(n)
    together_w = src[None, :] == rows[:, None]
    together_f = np.zeros(ef.shape, bool)
    together_f[:, 0] = True
    if u is not None:
        partner = np.minimum(rows[:, None] + np.arange(ef.shape[1])[None, :], n - 1)
        together_f |= np.abs(u[partner] - u[:, None]) <= same_speed
        moving = np.where(src >= 0, u[np.maximum(src, 0)], rs.walls[1])  # the wall row's speed
        together_w |= np.abs(moving[None, :] - u[:, None]) <= same_speed
    ef = np.where(together_f, ef, mean_lattice_sums(dy2f, eyf, rs.kc))
    ew = np.where(together_w, ew, mean_lattice_sums(dy2w, eyw, rs.kc))
    return ef, nf, ew, nw


def operator_matrix(rs: "RowSystem", sums):
    """(A, c), dense, of <Lap u> = A u + c with the lattice sums `sums`: the Laplacian is affine in u,
    so c = L(0) and A e_j = L(e_j) - c (one evaluation per row)."""
    n = rs.n_rows
    val, gam, cnt, _ = rs.work()
    lap = np.empty(n)

    def laplacian(u):
        rl.wall_values(val, u, rs.walls, sums, rs.coef)
        rl.row_laplacian(lap, gam, cnt, u, rs.x2, rs.walls, val, sums, rs.kc, rs.coef, 1.0)
        return lap.copy()

    c = laplacian(np.zeros(n))
    A = np.empty((n, n))
    for j in range(n):
        unit = np.zeros(n)
        unit[j] = 1.0
        A[:, j] = laplacian(unit) - c
    return A, c


def mean_operator(rs: "RowSystem", sums, u_exact, scene):
    """`operator_matrix` of the lattice sums `sums` (`mean_sums`) as a banded ColumnOperator."""
    n = rs.n_rows
    A, c = operator_matrix(rs, sums)
    rows, cols = np.nonzero(A)
    K = int(np.max(np.abs(rows - cols))) if rows.size else 0
    band = np.zeros((n, 2 * K + 1))
    for o in range(-K, K + 1):
        i = np.arange(max(0, -o), min(n, n - o))
        band[i, K + o] = A[i, i + o]
    return ColumnOperator(x2=rs.x2, band=band, c=c,
                          wall_bottom=slip.wall_functional(rs.x2, u_exact, "bottom", scene.u_bottom),
                          wall_top=slip.wall_functional(rs.x2, u_exact, "top", scene.u_top),
                          lap_bottom=0, lap_top=n - 1)


def stationary_problem(rs: "RowSystem", mu: float, gradp: float, scene) -> ColumnProblem:
    """The rows' stationary state as a column problem for the `steady` integrator: the operator of
    `mean_sums`, first with the pairs that move together by construction, then once more with the
    pairs that the stationary solution moves at the same speed (to 1e-12 of its scale)."""
    u_exact = scene.u_exact(rs.x2)
    op = mean_operator(rs, mean_sums(rs), u_exact, scene)
    u = op.solve(gradp / mu - op.c)
    same_speed = 1e-12 * max(float(np.max(np.abs(u))), 1e-300)
    op = mean_operator(rs, mean_sums(rs, u, same_speed), u_exact, scene)
    return ColumnProblem(op, scene.u_initial(rs.x2))


def _build(p, kernel, ext, scene):
    rs = RowSystem(p, kernel, ext, scene)
    if p.integrator == "steady":
        return stationary_problem(rs, p.mu, scene.gradp, scene)
    return RowModel(rs, p.mu, scene.gradp, scene)


def _refuse(p, ext) -> str | None:
    """The kernel's second derivative replaces the lattice sums' weights, which TAKR's Gamma and
    ADAMI's Shepard average also read as the kernel itself."""
    if p.laplacian == "kernel" and (ext.renormalise or ext.k_shepard):
        return (f"laplacian: the kernel form is not available for {ext.name} in the rows model (its "
                f"{'Gamma' if ext.renormalise else 'Shepard average'} needs the kernel's own sums)")
    return None


def size(p) -> Size:
    """The cost of a row run (`sphcore.budget`): per evaluation (two per step) N rows x ~pi r^2
    lattice terms, r the support in cells; memory: the pair tables and the wall rows. The steady
    solve builds its operator twice from the mean sums (`stationary_problem`), each a pass over
    the N rows x terms."""
    N = p.n_cells
    r = p.support * p.hdx_used
    terms = math.pi * r * r
    memory = 8.0 * N * (3 * (math.ceil(r) + 1) + 8 * budget.wall_layers(p, r) + budget.snapshot_rows(p) + 16)
    evaluation = SECONDS_PER["term"] * N * terms
    build = 0.0
    if p.integrator == "steady":
        memory += 16.0 * N * N
        build = 2 * SECONDS_PER["mean_sum"] * N * terms
    what, names = budget.with_wall_layers(p, r, f"{N} rows x {terms:.0f} lattice terms", ("h", "hdx"))
    return Size(memory, build, 2 * evaluation, what, names)


register_model(Model("lagrangian", "rows", "rows of a lattice sliding rigidly (exact for v = 0 on the lattice)",
                     "particles", _build, warm_up_case=dict(extension="ADAMI", h=0.25, hdx=2.0, t_max=1e-3),
                     options=("wall_offset", "wall_volume", "laplacian", "L1"), extra_integrators=("steady",),
                     primitives=("rewind",), refuse=_refuse, **budget.rules(size)))
