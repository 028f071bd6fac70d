"""Jitted loops of the column problems (`sphcore.integrators`, `sphcore.schemes.column_operator`):
the banded product of the operator <Lap u> = A u + c and explicit Euler's steps."""
from __future__ import annotations

from . import jit  # noqa: F401  (numba's cache folder first)
import numba
import numpy as np

from . import record
from .stops import DIVERGED, RUNNING

EMPTY = np.zeros(0)


@numba.njit(fastmath={"reassoc", "contract"}, cache=True)
def stencil_dot(stencil, u, first):
    """sum_q stencil[q] u[first + q]: one row of a banded product, summed in vector lanes."""
    acc = 0.0
    for q in range(stencil.shape[0]):
        acc += stencil[q] * u[first + q]
    return acc


@numba.njit(parallel=True, cache=True)
def euler_chunk(band, stencil, i0, i1, c, u, lap, rec, k, k_end, dt, mu, rho, gradp, tol, growth_bound, max_steps):
    """Explicit Euler u^{k+1} = u^k + dt/rho (mu (A u^k + c) - gradP) from step k to k_end.

    `u` and `lap` (= mu <Lap u> of u) are updated in place; a state that is
    non-finite or beyond growth_bound is not accepted (DIVERGED, u keeps the
    last finite state). Rows i0 <= i < i1 of A are all `stencil`
    (`ColumnOperator.interior`): their product reads the stencil, not the band,
    in the same order. The banded product is written out here rather than
    calling the parallel `band_matvec`: a cached function that calls a
    parallel one can segfault when loaded from the cache (numba issue #8578).
    """
    n, width = band.shape
    K = (width - 1) // 2
    u_new = np.empty(n)
    while True:
        for i in numba.prange(n):  # mu (A u + c), A banded; each row written by one thread
            if i0 <= i < i1:
                acc = stencil_dot(stencil, u, i - K)
            else:
                lo = max(0, K - i)
                acc = stencil_dot(band[i, lo:min(width, n - i + K)], u, i + lo - K)
            lap[i] = mu * (acc + c[i])
        res = 0.0
        for i in range(n):
            res = max(res, abs(lap[i] - gradp))
        code = record.observe(rec, k, k * dt, u, lap, EMPTY, res, tol, max_steps)
        if code != RUNNING:
            return k, code, res
        for i in range(n):
            u_new[i] = u[i] + (dt / rho) * (lap[i] - gradp)
            if not np.isfinite(u_new[i]) or abs(u_new[i]) > growth_bound:
                return k, DIVERGED, res
        u[:] = u_new
        k += 1
        if k >= k_end:
            return k, RUNNING, res


@numba.njit(parallel=True, cache=True)
def band_matvec(band, u):
    """y = A u for A in diagonal-offset band storage (each row written by one thread)."""
    n, width = band.shape
    K = (width - 1) // 2
    y = np.empty(n)
    for i in numba.prange(n):
        lo = max(0, K - i)
        hi = min(width, n - i + K)
        s = 0.0
        for k in range(lo, hi):
            s += band[i, k] * u[i + k - K]
        y[i] = s
    return y
