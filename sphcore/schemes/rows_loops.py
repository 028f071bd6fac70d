"""Jitted loops of the row-reduced model (`sphcore.schemes.rows`, whose module doc writes out the
lattice sums and the row Laplacian they compute)."""
from __future__ import annotations

import math

from .. import jit  # noqa: F401  (numba's cache folder first)
import numba
import numpy as np

#: kc = [dx, cutoff^2, 1/h^2, C, sigma V/h^2, the wall rows' volume over a fluid row's, 1: the kernel's
#: second derivative instead of Morris's eq. (3) (the weight e (q^2 - 1), `kernels.Gaussian.f1_kernel`)]
DX, CUT2, INV_H2, C_PAIR, GAMMA_SCALE, WALL_VOLUME, KERNEL_FORM = range(7)


@numba.njit(cache=True)
def lattice_sum(delta, dy2, ey, kc, cm):
    r"""(E(delta, dy), number of lattice terms inside the cutoff) for dy2 = dy^2, ey = e^{-dy^2/h^2}.

    E = ey e^{-d^2/h^2} [c_0 + sum_{m >= 1} c_m q^m + sum_{m >= 1} c_m q^{-m}], q = e^{-2 d dx/h^2},
    cm[m] = c_m = e^{-m^2 dx^2/h^2}, d = delta - dx floor(delta/dx + 1/2). On each side of m = 0,
    |d +- m dx| grows with m, so the terms inside the cutoff ((d +- m dx)^2 + dy^2 < cutoff^2, the
    direct sum's test) are those before the first one outside; q^{+-m} by repeated multiplication.
    """
    dx, cut2 = kc[DX], kc[CUT2]
    d = delta - dx * math.floor(delta / dx + 0.5)
    q = math.exp(-2.0 * d * dx * kc[INV_H2])
    q_inv = 1.0 / q
    acc = 0.0
    acc2 = 0.0  # the same terms times (d +- m dx)^2, for the kernel's second derivative
    n = 0
    if d * d + dy2 < cut2:
        acc = 1.0  # c_0 q^0
        acc2 = d * d
        n = 1
    qm = 1.0
    for m in range(1, cm.shape[0]):  # m = 1, 2, ...
        d1 = d + m * dx
        if d1 * d1 + dy2 >= cut2:
            break
        qm *= q
        acc += cm[m] * qm
        acc2 += cm[m] * qm * d1 * d1
        n += 1
    qm = 1.0
    for m in range(1, cm.shape[0]):  # m = -1, -2, ...
        d1 = d - m * dx
        if d1 * d1 + dy2 >= cut2:
            break
        qm *= q_inv
        acc += cm[m] * qm
        acc2 += cm[m] * qm * d1 * d1
        n += 1
    scale = ey * math.exp(-d * d * kc[INV_H2])
    if kc[KERNEL_FORM] != 0.0:  # sum of e (q^2 - 1), q^2 = ((d + m dx)^2 + dy^2)/h^2
        return scale * ((acc2 + dy2 * acc) * kc[INV_H2] - acc), n
    return scale * acc, n


@numba.njit(cache=True)
def pair_sums(sums, s, walls, geometry, kc, cm):
    """Every lattice sum of one evaluation, with its number of terms:

    ef[i, k] = E(s_{i+k} - s_i, x2_{i+k} - x2_i) for 0 <= k <= J (row i + k feels row i through the
    same sum, E(-delta, -dy) = E(delta, dy)); ew[i, w] = E(offset_w - s_i, x2_w - x2_i) for the wall
    rows within the cutoff (0 and 0 terms beyond it). Row i writes only row i of the tables."""
    ef, nf, ew, nw = sums
    dy2f, eyf, dy2w, eyw = geometry
    wsrc = walls[4]
    n_rows = s.shape[0]
    for i in range(n_rows):
        for k in range(min(ef.shape[1], n_rows - i)):
            ef[i, k], nf[i, k] = lattice_sum(s[i + k] - s[i], dy2f[i, k], eyf[i, k], kc, cm)
        for w in range(ew.shape[1]):
            if dy2w[i, w] < kc[CUT2]:
                offset = s[wsrc[w]] if wsrc[w] >= 0 else 0.0
                ew[i, w], nw[i, w] = lattice_sum(offset - s[i], dy2w[i, w], eyw[i, w], kc, cm)
            else:
                ew[i, w] = 0.0
                nw[i, w] = 0


@numba.njit(cache=True)
def wall_values(val, u, walls, sums, coef):
    """val_w = k_U U_B - k_m u(mirror row) - k_s (Shepard average of the fluid rows at w),
    the Shepard weights E(s_j - offset_w, x2_j - x2_w) = ew[j, w] (`pair_sums`)."""
    wx2, wub, wdb, wyw, wsrc = walls
    ew = sums[2]
    for w in range(wx2.shape[0]):
        mirror = u[wsrc[w]] if wsrc[w] >= 0 else 0.0
        shepard = 0.0
        if coef[2] != 0.0:
            num = 0.0
            den = 0.0
            for j in range(u.shape[0]):
                num += ew[j, w] * u[j]
                den += ew[j, w]
            shepard = num / den if den > 0.0 else 0.0
        val[w] = coef[0] * wub[w] - coef[1] * mirror - coef[2] * shepard


@numba.njit(cache=True)
def row_laplacian(lap, gam, cnt, u, x2, walls, val, sums, kc, coef, scale):
    """lap_i = scale C S_i / (1 + r(Gamma_i - 1)) for every row from the lattice sums of `pair_sums`;
    gam_i = sum of E over fluid rows (self term included), cnt_i = terms evaluated.

    Serial on purpose: a few hundred rows are less work than waking threads."""
    wx2, wub, wdb, wyw, wsrc = walls
    ef, nf, ew, nw = sums
    n_rows = u.shape[0]
    J = ef.shape[1] - 1
    tak, beta_max, renorm = coef[3], coef[4], coef[5]
    for i in range(n_rows):
        ya, ua = x2[i], u[i]
        sf = 0.0
        g = 0.0
        n = 0
        for j in range(max(0, i - J), min(n_rows, i + J + 1)):
            lo, k = (j, i - j) if j < i else (i, j - i)
            e = ef[lo, k]
            sf += e * (u[j] - ua)
            g += e
            n += nf[lo, k]
        sw = 0.0
        for w in range(wx2.shape[0]):
            if nw[i, w] == 0:
                continue
            beta = min(beta_max, 1.0 + wdb[w] / abs(ya - wyw[w]))
            sw += ew[i, w] * (val[w] + tak * ((1.0 - beta) * ua + beta * wub[w]) - ua)
            n += nw[i, w]
        if kc[WALL_VOLUME] != 1.0:
            sw *= kc[WALL_VOLUME]
        lap[i] = scale * kc[C_PAIR] * (sf + sw) / (1.0 + renorm * (kc[GAMMA_SCALE] * g - 1.0))
        gam[i] = g
        cnt[i] = n - 1  # the self pair


@numba.njit(cache=True)
def evaluate(lap, u, s, x2, walls, geometry, work, kc, cm, coef, mu):
    """mu <Lap u> of every row into lap; returns the lattice terms evaluated."""
    val, gam, cnt, sums = work
    pair_sums(sums, s, walls, geometry, kc, cm)
    wall_values(val, u, walls, sums, coef)
    row_laplacian(lap, gam, cnt, u, x2, walls, val, sums, kc, coef, mu)
    return np.sum(cnt)
