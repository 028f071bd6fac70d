r"""Probes of the schemes' operators: the boundary values of <Lap u> for u = U_B + x^p (eq. 10-12).

They assemble a scheme's operator (or its discrete sum) for a given profile
instead of running it; `sphcore.tables.laplacian_boundary_table` sets them
against the paper's closed forms.
"""
from __future__ import annotations

import math

import numpy as np

from .. import extensions, kernels, scenes
from ..params import RunParams
from . import continuous


def _profile(x, p: int, u_b: float):
    """u = U_B + d^p, d the distance to the nearer wall (both walls at U_B)."""
    x = np.asarray(x, dtype=float)
    return u_b + np.minimum(x, 1.0 - x) ** p


def continuous_wall_laplacian(extension: str, p: int, h: float, hdx: float, kernel: str = "gaussian",
                              kernel_dim: int = 2, support: float = 3.0) -> float:
    """<Lap u> at the bottom wall node of the continuous scheme (sec. V) for u = x^p.

    Assembles the scheme's operator (:func:`sphcore.schemes.continuous.build`,
    walls at rest) and applies it to the profile on the nodes: the quadrature
    is exact for p <= 3, so this is the kernel's value of eq. (10)-(12).
    """
    prm = RunParams(scheme="continuous", extension=extension, h=h, hdx=hdx, kernel=kernel,
                    kernel_dim=kernel_dim, support=support)
    k = kernels.make(kernel, kernel_dim, support)
    op = continuous.build(prm, k, extensions.get(extension), scenes.from_params(prm))
    return float(op.apply(_profile(op.x2, p, 0.0))[0])


def eulerian_wall_probe(extension: str, p: int, h: float, hdx: float, kernel: str = "gaussian",
                        kernel_dim: int = 2, support: float = 3.0, u_b: float = 0.0) -> float:
    r"""The eulerian scheme's discrete Laplacian (sec. VI) probed at the wall point x = 0
    for u = U_B + x^p.

    The eulerian column has no particle on the wall, so the wall value of
    eq. (10)-(12) is measured by evaluating the discrete sum of eq. (3) at
    x = 0 itself, where u = U_B:

    .. math::

        \langle\Delta u\rangle(0) = \frac{2}{h^2}\sum_b dx\, f_1(|x_b|/h)\,\frac{1}{h}\,
            (\bar u_b - U_B)

    over the fluid particles x_b = (i + 1/2) dx (ubar_b = u(x_b)) and the wall
    layers x_b = -(k + 1/2) dx, depth d_b = (k + 1/2) dx, filling the support,
    with dx = 1/round(hdx/h) as in the scheme. A wall layer's value comes from
    the extension's affine form (:meth:`sphcore.extensions.Extension.pair_coefficients`)
    seen from the probe, u_a = U_B at d_a = 0: U0M gives U_B, ASM 2 U_B - u(d_b),
    ADAMI 2 U_B minus the Shepard average of the fluid at x_b. Takeda's form
    u_b = U_B - (d_b/d_a)(u_a - U_B) is singular at d_a = 0; for the profile
    u_a = U_B + d_a^p its limit d_a -> 0 is the one of the paper's sec. III.C,
    ubar(x') = U_B + d_a^{p-1} x', i.e. U_B - d_b for p = 1 and U_B for p >= 2
    (a clamped Takeda factor, TAKC, gives U_B for every p). TAKR divides the sum
    by Gamma(0) = sum_fluid dx w1(|x_b|/h)/h (about C0/2).
    """
    ext = extensions.get(extension)
    k = kernels.make(kernel, kernel_dim, support)
    n_cells = int(round(hdx / h))
    dx = 1.0 / n_cells
    reach = k.support * h
    x_f = (np.arange(n_cells) + 0.5) * dx
    x_f = x_f[x_f < reach]
    depth = (np.arange(int(math.ceil(reach / dx))) + 0.5) * dx
    u = lambda x: u_b + np.asarray(x, dtype=float) ** p  # noqa: E731  (the fluid side, x > 0)

    c_u, c_self, c_m, c_s = ext.without_takeda().pair_coefficients(0.0, depth)
    shepard = 0.0
    if ext.k_shepard:
        w = dx * k.w1((depth[:, None] + x_f[None, :]) / h) / h  # |x_b - x_j| with x_b = -d_b
        shepard = (w @ u(x_f)) / w.sum(axis=1)
    wall = u_b + c_u * u_b + c_self * u_b + c_m * u(depth) + c_s * shepard
    if ext.takeda:  # tau [U_B + (1 - beta)(u_a - U_B)], u_a - U_B = d_a^p -> 0
        # uncapped: (1 - beta) d_a^p -> -d_b d_a^{p-1}, i.e. -d_b for p = 1; capped: 0
        wall = wall + ext.takeda * (u_b - depth if ext.singular_at_wall and p == 1 else np.full_like(depth, u_b))

    lap = 2.0 / h ** 2 * (np.sum(dx * k.f1(x_f / h) / h * (u(x_f) - u_b))
                          + np.sum(dx * k.f1(depth / h) / h * (wall - u_b)))
    if ext.renormalise:
        lap /= float(np.sum(dx * k.w1(x_f / h) / h))
    return float(lap)


def continuous_near_wall_laplacian(p: RunParams, u_nodes, d_a) -> np.ndarray:
    r"""mu <Lap u>(x2 = d_a) of the continuous scheme for the nodal field u_nodes, at points
    between the nodes, near the bottom wall (the field interpolated as by the scheme).

    For an extension without mirror or Shepard points (U0M, TAK, TAKR, TAKC): the wall side
    is the extension's affine form seen from the point, u_b - u_a = c_U U_B + c_self u_a
    (`Extension.pair_coefficients`). For TAK it is U_B - (d_b/d_a)(u_a - U_B), so once the
    wall velocity V_B differs from U_B the Laplacian grows like 1/d_a as d_a -> 0: eq. (13)'s
    extended field has no value at the wall.
    """
    ext = extensions.get(p.extension)
    if ext.k_mirror or ext.k_shepard:
        raise ValueError(f"the near-wall probe takes extensions without mirror or Shepard points, not {ext.name}")
    kernel = kernels.make(p.kernel, p.kernel_dim, p.support)
    grid = continuous.ContinuousGrid(p.h, p.n_cells, kernel)
    u_nodes = np.asarray(u_nodes, dtype=float)
    U_B = scenes.from_params(p).u_bottom
    out = []
    for d in np.atleast_1d(d_a):
        center = d / grid.dq
        idx, coef = grid.interp(np.array([center]))
        u_a = float(coef[0] @ u_nodes[idx[0]])
        xn, s, w, om = grid.points(center)
        fluid, wall = (xn >= 0.0) & (xn <= grid.N), xn < 0.0
        fi, fc = grid.interp(xn[fluid])
        lap = np.sum(w[fluid] * (np.sum(fc * u_nodes[fi], axis=1) - u_a))
        c_U, c_self, _, _ = ext.pair_coefficients(d, -xn[wall] * grid.dq)
        lap += np.sum(w[wall] * (c_U * U_B + c_self * u_a))
        if ext.renormalise:
            lap /= float(np.sum(om[fluid] * kernel.w1(s[fluid] / grid.hdx))) / grid.hdx
        out.append(p.mu * 2.0 / p.h ** 2 * lap)
    return np.array(out)
