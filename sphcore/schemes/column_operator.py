r"""The linear 1D column operator shared by the `continuous` and `eulerian` schemes.

Both 1D schemes reduce the SPH Laplacian of eq. (3) with any extension of
`sphcore.extensions` to an affine map on the unknowns u (nodes or particles):

.. math::   \langle \Delta u \rangle = A u + c,

A banded (half-bandwidth K) and c collecting the wall velocities. It is
assembled once per run; stepping never repeats the quadrature. Storage is
diagonal-offset form: ``band[i, K + o]`` multiplies ``u[i + o]``.
"""
from __future__ import annotations

import dataclasses
import functools

import numpy as np

from .. import lazy

column_loops = lazy.module("sphcore.column_loops")


@dataclasses.dataclass
class ColumnOperator:
    """<Lap u> = A u + c on a column of unknowns, plus how to read the walls.

    wall_bottom / wall_top: (indices, weights, offset) giving the wall velocity
    as the affine functional weights . u[indices] + offset (`sphcore.slip`:
    continuous, the wall node; particles, the deviation from u* extrapolated
    from the two nearest layers). lap_bottom / lap_top: index of the unknown
    whose Laplacian is reported as the wall value.
    """

    x2: np.ndarray
    band: np.ndarray
    c: np.ndarray
    wall_bottom: tuple
    wall_top: tuple
    lap_bottom: int
    lap_top: int
    wall_nodes: bool = False  # True: unknowns on the walls (continuous), no layer extrapolation

    @property
    def n(self) -> int:
        return self.band.shape[0]

    @property
    def half_bandwidth(self) -> int:
        return (self.band.shape[1] - 1) // 2

    @functools.cached_property
    def interior(self) -> tuple[int, int, np.ndarray]:
        """(i0, i1, stencil): rows i0 <= i < i1 are all the one full-band row `stencil`
        (the interior of both schemes is translation invariant). A product over them needs no
        row of the band in memory; the sums keep their order, so the result is the same bits."""
        n, K = self.n, self.half_bandwidth
        if n <= 2 * K:
            return 0, 0, self.band[0].copy()
        mid = n // 2
        same = np.all(self.band[K:n - K] == self.band[mid], axis=1)
        i0 = i1 = mid - K
        while i0 > 0 and same[i0 - 1]:
            i0 -= 1
        while i1 < same.size and same[i1]:
            i1 += 1
        return i0 + K, i1 + K, self.band[mid].copy()

    def apply(self, u: np.ndarray) -> np.ndarray:
        return column_loops.band_matvec(self.band, u) + self.c

    def to_sparse(self):
        """A as a scipy.sparse CSR matrix."""
        from scipy import sparse

        K = self.half_bandwidth
        n = self.n
        rows, cols, vals = [], [], []
        for o in range(-K, K + 1):
            i = np.arange(max(0, -o), min(n, n - o))
            v = self.band[i, K + o]
            keep = v != 0.0
            rows.append(i[keep])
            cols.append(i[keep] + o)
            vals.append(v[keep])
        return sparse.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                                 shape=(n, n))

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """Solve A u = rhs by banded LU (LAPACK gbsv): O(n K^2), no sparse conversion."""
        from scipy.linalg import solve_banded

        K = self.half_bandwidth
        n = self.n
        ab = np.zeros((2 * K + 1, n))
        for o in range(-K, K + 1):  # LAPACK layout: ab[K - o, i + o] = A[i, i + o]
            i = np.arange(max(0, -o), min(n, n - o))
            ab[K - o, i + o] = self.band[i, K + o]
        return solve_banded((K, K), ab, rhs)

    def gershgorin_radius(self) -> float:
        """max_i sum_j |A_ij|: bounds the spectral radius of A (docs/measurements.md, the time step)."""
        return float(np.max(np.abs(self.band).sum(axis=1)))

    def euler_stiffness(self) -> float:
        """|lambda|^2 / |Re lambda| of the eigenvalue of A of largest magnitude, so that
        explicit Euler on du/dt = nu A u is stable exactly for dt <= 2 / (nu stiffness).
        Dense eigenvalues up to n = 2500, ARPACK beyond (the top of the spectrum is clustered)."""
        from scipy.sparse.linalg import eigs

        if self.n <= 2500:
            ev = np.linalg.eigvals(self.to_sparse().toarray())
        else:
            ev = eigs(self.to_sparse(), k=6, ncv=60, which="LM", tol=1e-8, maxiter=20000,
                      return_eigenvectors=False)
        lam = ev[np.argmax(np.abs(ev))]
        return float(abs(lam) ** 2 / abs(lam.real))

    def read_walls(self, u: np.ndarray, naive: bool = False) -> tuple[float, float]:
        """Velocity at the bottom and top wall; naive: without the offsets (u itself
        extrapolated, `sphcore.slip`)."""
        return tuple(float(np.dot(u[idx], w)) + (0.0 if naive else offset)
                     for idx, w, offset in (self.wall_bottom, self.wall_top))


class RowBuilder:
    """Accumulates one row of <Lap u>_a = sum_j A_aj u_j + c_a from weighted source points.

    Every source point g carries a weight w_g (quadrature or particle volume
    times the kernel, times 2/h^2) and contributes w_g (ubar_g - u_a), where
    ubar_g is a fluid value (a linear row over the unknowns) or a wall value
    given by the extension's affine form (`Extension.pair_coefficients`).
    """

    def __init__(self, a: int):
        self.a = a
        self.cols: list[np.ndarray] = []
        self.vals: list[np.ndarray] = []
        self.const = 0.0

    def add(self, cols, vals):
        self.cols.append(np.asarray(cols, dtype=np.int64).ravel())
        self.vals.append(np.asarray(vals, dtype=float).ravel())

    def add_fluid(self, w, idx, coef):
        """Sources inside the fluid: ubar_g = sum_k coef[g, k] u[idx[g, k]]."""
        self.add(idx, w[:, None] * coef)
        self.add([self.a], [-w.sum()])

    def add_wall(self, w, ext, d_a, d_b, U_B, mirror=None, shepard=None):
        """Wall sources at depths d_b: u_b - u_a = c_U U_B + c_self u_a + c_m u_mirror + c_s u_shepard.

        mirror: (idx, coef), the mirror value at wall point g is coef[g] . u[idx[g]];
        shepard: (cols, S), the Shepard average at wall point g is S[g] @ u[cols], so the
        row gains (w c_s) @ S on cols (each needed only if the extension uses it).
        """
        c_U, c_self, c_m, c_s = ext.pair_coefficients(d_a, d_b)
        self.const += float(np.sum(w * c_U)) * U_B
        self.add([self.a], [np.sum(w * c_self)])
        if ext.k_mirror:
            idx, coef = mirror
            self.add(idx, (w * c_m)[:, None] * coef)
        if ext.k_shepard:
            cols, S = shepard
            self.add(cols, (w * c_s) @ S)

    def add_singular_takeda(self, w, tau, d_b, U_B, slope_idx, slope_coef, slope_const):
        """The Takeda term of an uncapped extension at a fluid point ON the wall (d_a = 0, continuous
        scheme): tau [(1 - beta) u_a + beta U_B] -> tau (U_B - d_b du/dn), the limit d_a -> 0 of eq.
        (12)'s extension, with du/dn = slope_coef . u[slope_idx] + slope_const * U_B (one-sided,
        through U_B). The rest of the form (and its -u_a) is `add_wall` of `Extension.without_takeda`:
        for TAK, u_b - u_a = -(u_a - U_B) - d_b du/dn."""
        self.const += tau * float(w.sum()) * U_B
        wd = float(np.sum(w * d_b))
        self.add(slope_idx, -(tau * wd) * np.asarray(slope_coef))
        self.const += -(tau * wd) * slope_const * U_B

    def scale(self, factor: float):
        self.vals = [v * factor for v in self.vals]
        self.const *= factor

    def dense(self, n: int) -> tuple[np.ndarray, float]:
        """The row over the n unknowns (repeated columns summed in order) and its constant."""
        row = np.bincount(np.concatenate(self.cols), weights=np.concatenate(self.vals), minlength=n)
        return row, self.const


def assemble(n: int, K: int, near_rows: list, interior_row: RowBuilder | None,
             interior_rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Band storage and constant vector from explicit rows and one shared interior stencil."""
    band = np.zeros((n, 2 * K + 1))
    c = np.zeros(n)

    def put(i, row):
        lo, hi = max(0, i - K), min(n, i + K + 1)
        if np.any(row[:lo]) or np.any(row[hi:]):
            raise AssertionError(f"row {i} reaches beyond the half bandwidth {K}")
        band[i, lo - i + K:hi - i + K] = row[lo:hi]

    if interior_row is not None and len(interior_rows):
        row, const = interior_row.dense(n)
        a0 = interior_row.a
        stencil = np.zeros(2 * K + 1)
        lo, hi = max(0, a0 - K), min(n, a0 + K + 1)
        stencil[lo - a0 + K:hi - a0 + K] = row[lo:hi]
        band[interior_rows] = stencil
        c[interior_rows] = const
    for rb in near_rows:
        row, const = rb.dense(n)
        put(rb.a, row)
        c[rb.a] = const
    return band, c
