r"""Boundary extensions: how the field is continued into the wall (docs/extensions.md).

Every extension is one small registered object. All of them share one
affine form for the value given to a wall point b seen from fluid point a
(wall velocity U_B, fluid distance d_a > 0, wall depth d_b > 0):

.. math::

    u_b = k_U U_B - k_m u(\text{mirror of } b) - k_s \tilde u(x_b)
          + \tau\,[(1-\beta) u_a + \beta U_B],
    \qquad \beta = \min(\beta_{max}, 1 + d_b/d_a),

where :math:`\tilde u` is the Shepard average of the fluid field at x_b.
The schemes only ever evaluate this form, so they never branch on a name.

========  =====================================  ==============================
name      paper                                  coefficients
========  =====================================  ==============================
U0M       dummy particles, eq. (10)              k_U = 1
ASM       ghost particles, eq. (11)              k_U = 2, k_m = 1
TAK       Takeda et al. 1994, eq. (12)           tau = 1, beta_max = inf
TAKR      re-normalised Takeda, ref. [11]        TAK, Laplacian / Gamma_a
TAKC      Morris et al. 1997 (beyond paper)      tau = 1, beta_max = 1.5
ADAMI     Adami, Hu & Adams 2012 (beyond paper)  k_U = 2, k_s = 1
========  =====================================  ==============================

TAK gives u_b - u_a = -(1 + d_b/d_a)(u_a - U_B): the extension is linear
through U_B at the wall (paper Fig. 4). TAKR divides the TAK Laplacian by
Gamma_a = sum_{b in fluid} V_b W_ab (continuous: the integral of W over the
fluid), which makes it exact on quadratic profiles (paper sec. V, last
paragraph): our reconstruction of ref. [11].
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from . import registry


@dataclasses.dataclass(frozen=True)
class Extension:
    name: str
    description: str
    k_wall: float = 0.0
    k_mirror: float = 0.0
    k_shepard: float = 0.0
    takeda: float = 0.0
    beta_max: float = math.inf
    renormalise: bool = False

    @property
    def wall_points(self) -> str:
        """'mirror': wall points are mirror images of fluid points (ghosts,
        rebuilt as the fluid moves); 'lattice': a fixed wall lattice."""
        return "mirror" if self.k_mirror else "lattice"

    @property
    def singular_at_wall(self) -> bool:
        """True if beta -> infinity as d_a -> 0 (uncapped Takeda)."""
        return bool(self.takeda) and not math.isfinite(self.beta_max)

    def beta(self, d_a, d_b):
        """Takeda factor beta = min(beta_max, 1 + d_b/d_a) (Morris 1997 clamp if finite)."""
        d_a = np.asarray(d_a, dtype=float)
        with np.errstate(divide="ignore"):
            return np.minimum(self.beta_max, 1.0 + np.asarray(d_b, dtype=float) / d_a)

    def pair_coefficients(self, d_a, d_b):
        """Coefficients of u_b - u_a = c_U U_B + c_self u_a + c_m u_mirror + c_s u_shepard.

        Vectorised over (d_a, d_b); returns four arrays of their broadcast shape.
        """
        beta = self.beta(d_a, d_b) if self.takeda else np.zeros(np.broadcast(d_a, d_b).shape)
        c_U = self.k_wall + self.takeda * beta
        c_self = -1.0 + self.takeda * (1.0 - beta)
        shape = np.shape(beta)
        return (np.broadcast_to(c_U, shape), np.broadcast_to(c_self, shape),
                np.full(shape, -self.k_mirror), np.full(shape, -self.k_shepard))

    def as_numba(self) -> np.ndarray:
        """The coefficients as a float array for jitted loops:
        [k_wall, k_mirror, k_shepard, takeda, beta_max, renormalise]."""
        return np.array([self.k_wall, self.k_mirror, self.k_shepard, self.takeda,
                         self.beta_max if math.isfinite(self.beta_max) else 1e300,
                         float(self.renormalise)])


REGISTRY: dict[str, Extension] = registry.EXTENSIONS


def register(ext: Extension) -> Extension:
    REGISTRY[ext.name] = ext
    return ext


register(Extension("U0M", "dummy particles at the wall velocity (eq. 10)", k_wall=1.0))
register(Extension("ASM", "antisymmetric mirror / ghost particles (eq. 11)", k_wall=2.0, k_mirror=1.0))
register(Extension("TAK", "Takeda et al. 1994 imaginary particles (eq. 12)", takeda=1.0))
register(Extension("TAKR", "re-normalised Takeda, ref. [11] (our reconstruction)", takeda=1.0,
                   renormalise=True))
register(Extension("TAKC", "Takeda with the Morris 1997 clamp beta <= 1.5 (beyond the paper)",
                   takeda=1.0, beta_max=1.5))
register(Extension("ADAMI", "Adami, Hu & Adams 2012: 2 U_B - Shepard fluid average (beyond the paper)",
                   k_wall=2.0, k_shepard=1.0))

PAPER = ("U0M", "ASM", "TAK", "TAKR")


def get(name: str) -> Extension:
    try:
        return REGISTRY[name]
    except KeyError:
        raise ValueError(f"extension: unknown {name!r} (choose from {', '.join(REGISTRY)})") from None
