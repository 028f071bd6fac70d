r"""The `eulerian` scheme: the paper's sec. VI, a fixed column of SPH particles.

Fluid particles sit at x_i = (i + 1/2) dx, i = 0..N-1, dx = 1/N, N = round(hdx/h);
none on the walls. Wall layers at the mirrored positions -(k + 1/2) dx and
1 + (k + 1/2) dx, k = 0..n_w - 1, with n_w = ceil(R hdx) (enough to fill the
kernel support; the paper's four rows cannot when h/dx = 512/15) unless
`wall_layers` is set. A fixed wall (every extension but ASM, whose ghosts are
the fluid's mirror images) can be moved `wall_offset` dx away from the fluid
and given `wall_volume` times a fluid particle's volume. The discrete
Laplacian of eq. (3), with the exact 1D marginal f1 of the kernel,

.. math::

    \langle\Delta u\rangle_a = \frac{2}{h^2}\sum_b dx\, f_1(|x_b - x_a|/h)\,\frac{1}{h}\,(u_b - u_a),

(or, with `laplacian = kernel`, the marginal of the kernel's second derivative,
`kernels.Gaussian.f1_kernel`) is linear in u for every extension, so it is
assembled once (banded).
ASM ghosts are the mirror images of fluid particles; ADAMI's Shepard average
is sum_j dx w1 u_j / sum_j dx w1 over the fluid; TAKR divides by
Gamma_a = sum_j dx w1(|x_j - x_a|/h)/h.
"""
from __future__ import annotations

import math

import numpy as np

from .. import slip
from . import Model, Scheme, register, register_model
from .column import build_with
from .column_operator import ColumnOperator, RowBuilder, assemble


def build(p, kernel, ext, scene) -> ColumnOperator:
    N = p.n_cells
    dx = 1.0 / N
    h = p.h
    x = (np.arange(N) + 0.5) * dx
    r = kernel.support * h / dx  # support in units of dx
    n_w = p.wall_layers if p.wall_layers is not None else int(math.ceil(r))
    pref = 2.0 / h ** 2
    K = min(N - 1, int(math.ceil(r)) + 1)  # ghosts and Shepard points stay within this
    mirrored = ext.wall_points == "mirror"  # ASM's ghosts are the fluid's mirror images: no offset, its volume
    depth = (np.arange(n_w) + 0.5 + (0.0 if mirrored else p.wall_offset)) * dx
    wall_volume = 1.0 if mirrored else p.wall_volume
    weight = kernel.f1 if p.laplacian == "morris" else kernel.f1_kernel

    def kernel_f(dist):
        return dx * weight(dist / h) / h

    def shepard(xb):
        """Shepard rows at wall positions xb over the fluid particles within support: (cols, S)."""
        near = np.nonzero((x > xb.min() - kernel.support * h) & (x < xb.max() + kernel.support * h))[0]
        wts = dx * kernel.w1((xb[:, None] - x[None, near]) / h) / h
        keep = near[np.nonzero(wts.any(axis=0))[0]]
        wts = dx * kernel.w1((xb[:, None] - x[None, keep]) / h) / h
        return keep, wts / wts.sum(axis=1, keepdims=True)

    def row(a: int) -> RowBuilder:
        rb = RowBuilder(a)
        nb = np.arange(max(0, a - K), min(N, a + K + 1))
        nb = nb[nb != a]
        w = pref * kernel_f(np.abs(x[nb] - x[a]))
        rb.add_fluid(w, nb[:, None], np.ones((len(nb), 1)))
        for side in ("bottom", "top"):
            if side == "bottom":
                xb, d_a, U_B, mirror_idx = -depth, x[a], scene.u_bottom, np.arange(n_w)
            else:
                xb, d_a, U_B, mirror_idx = 1.0 + depth, 1.0 - x[a], scene.u_top, N - 1 - np.arange(n_w)
            wb = wall_volume * pref * kernel_f(np.abs(xb - x[a]))
            sel = wb != 0.0
            if not sel.any():
                continue
            mirror = (mirror_idx[sel][:, None], np.ones((sel.sum(), 1))) if ext.k_mirror else None
            shep = shepard(xb[sel]) if ext.k_shepard else None
            rb.add_wall(wb[sel], ext, d_a, depth[sel], U_B, mirror, shep)
        if ext.renormalise:
            js = np.arange(max(0, a - K), min(N, a + K + 1))
            gamma = float(np.sum(dx * kernel.w1(np.abs(x[js] - x[a]) / h) / h))
            rb.scale(1.0 / gamma)
        return rb

    reach = int(math.ceil(r))  # rows closer than this to a wall see it (or its Shepard points)
    interior = np.arange(reach, N - reach)
    near = [a for a in range(N) if a < reach or a >= N - reach]
    near_rows = [row(a) for a in near]
    interior_row = row(int(interior[len(interior) // 2])) if len(interior) else None
    band, c = assemble(N, K, near_rows, interior_row, interior)
    u_star = scene.u_exact(x)
    return ColumnOperator(x2=x, band=band, c=c,
                          wall_bottom=slip.wall_functional(x, u_star, "bottom", scene.u_bottom),
                          wall_top=slip.wall_functional(x, u_star, "top", scene.u_top),
                          lap_bottom=0, lap_top=N - 1)


register(Scheme("eulerian", "a fixed column of particles, none on the walls (paper sec. VI)",
                default_model="column", default_integrator="euler"))
register_model(Model("eulerian", "column", "banded operator on the particle column", "column", build_with(build),
                     warm_up_case=dict(extension="ADAMI", h=0.125, hdx=1.0, t_max=1e-3),
                     options=("wall_offset", "wall_volume", "laplacian")))
