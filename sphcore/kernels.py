r"""Smoothing kernels and their moments (docs/kernel.md; the paper's eq. (1), (2), (7)-(9)).

The default kernel is the Gaussian truncated at ``support * h`` and normalised
to unit integral over its support in the dimension ``dim`` it is defined in:

.. math::

    W(r; h) = \sigma_d h^{-d} e^{-q^2}, \quad q = r/h < R, \qquad
    F(q) := -\tilde W'(q)/q = 2 \sigma_d e^{-q^2}   \quad \text{(eq. 2)}

with :math:`\sigma_1 = 1/(\sqrt\pi\,\mathrm{erf} R)`,
:math:`\sigma_2 = 1/(\pi(1-e^{-R^2}))`,
:math:`\sigma_3 = 1/(\pi^{3/2}\mathrm{erf}R - 2\pi R e^{-R^2})`.

The 1D schemes use the exact 1D *marginal* of the d-dimensional functions,
i.e. the tangential coordinates :math:`z \in \mathbb{R}^{d-1}` integrated out
over the truncated support :math:`|z|^2 < R^2 - y^2`:

.. math::

    f_1(y) = \int F(\sqrt{y^2+|z|^2})\,dz = 2\sigma_d e^{-y^2} g_d(\sqrt{R^2-y^2}),
    \quad g_1 = 1,\ g_2(a) = \sqrt\pi\,\mathrm{erf}(a),\ g_3(a) = \pi(1-e^{-a^2}),

and likewise :math:`w_1(y) = \sigma_d e^{-y^2} g_d`. Both vanish for |y| >= R.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from . import registry

#: pairs count only if q < support * EDGE: the same test in every scheme (docs/kernel.md)
EDGE = 1.0 - 1e-9


@dataclasses.dataclass(frozen=True)
class Moments:
    r"""Kernel constants of eq. (7)-(9), computed numerically from the kernel.

    M0 = int_{R^d} F, M1 = int_{y_d>0} y_d F, C_p = int |y_d|^p W~ and the
    half-space F moments K_p = int_{y_d>0} y_d^p F (so K_0 = M0/2, K_1 = M1).
    For the untruncated Gaussian K_p = (p-1) C_{p-2} / 2 (integration by parts);
    the truncation breaks that identity by ~1e-4, which is why `theory` uses
    K_p directly.
    """

    M0: float
    M1: float
    C0: float
    C1: float
    C2: float
    C3: float
    K2: float
    K3: float

    @property
    def F2(self) -> float:
        """Second moment of F over R^d, int y_d^2 F = 2 K2 (=1 untruncated)."""
        return 2.0 * self.K2


class Gaussian:
    """Truncated, normalised Gaussian (the paper's kernel, docs/kernel.md)."""

    name = "gaussian"

    def __init__(self, dim: int = 2, support: float = 3.0):
        if dim not in (1, 2, 3):
            raise ValueError(f"kernel dim must be 1, 2 or 3, got {dim}")
        self.dim = int(dim)
        self.support = float(support)
        R = self.support
        self.sigma = {
            1: 1.0 / (math.sqrt(math.pi) * math.erf(R)),
            2: 1.0 / (math.pi * (1.0 - math.exp(-R * R))),
            3: 1.0 / (math.pi ** 1.5 * math.erf(R) - 2.0 * math.pi * R * math.exp(-R * R)),
        }[self.dim]

    def __repr__(self):
        return f"Gaussian(dim={self.dim}, support={self.support:g})"

    # -- d-dimensional radial functions --------------------------------------
    def W(self, q):
        """Dimensionless W~(q) = sigma_d exp(-q^2) for q < R (multiply by h^-d)."""
        q = np.asarray(q, dtype=float)
        return np.where(q < self.support * EDGE, self.sigma * np.exp(-q * q), 0.0)

    def F(self, q):
        """F(q) = -W~'(q)/q = 2 sigma_d exp(-q^2) for q < R (eq. 2)."""
        q = np.asarray(q, dtype=float)
        return np.where(q < self.support * EDGE, 2.0 * self.sigma * np.exp(-q * q), 0.0)

    # -- exact 1D marginals ---------------------------------------------------
    def _tangential(self, y):
        a2 = np.maximum(self.support ** 2 - y * y, 0.0)
        if self.dim == 1:
            return np.ones_like(y)
        if self.dim == 2:
            from scipy import special

            return math.sqrt(math.pi) * special.erf(np.sqrt(a2))
        return math.pi * (-np.expm1(-a2))

    def w1(self, y):
        """1D marginal of W~: integral of W~ over the d-1 tangential coordinates."""
        y = np.abs(np.asarray(y, dtype=float))
        val = self.sigma * np.exp(-y * y) * self._tangential(y)
        return np.where(y < self.support * EDGE, val, 0.0)

    def f1(self, y):
        """1D marginal of F (what the 1D schemes use): f1 = 2 w1 for the Gaussian."""
        return 2.0 * self.w1(y)

    def f1_kernel(self, y):
        r"""1D marginal of F(q) (q^2 - d/2): the weight of the kernel's-second-derivative Laplacian
        <Lap u>_a = sum_b V_b (u_b - u_a) Lap W_ab in the units of f1, since
        Lap W = h^{-d-2} F(q) (2 q^2 - d) = (2/h^2) h^{-d} F(q) (q^2 - d/2), where Morris's eq. (3)
        has (2/h^2) h^{-d} F(q) (docs/kernel.md). With a = sqrt(R^2 - y^2) the reach of the
        tangential coordinates:

        .. math::  d = 1: F(y)(y^2 - 1/2);\quad
                   d = 2: 2\sigma e^{-y^2}[(y^2 - 1/2)\sqrt\pi\,\mathrm{erf}(a) - a e^{-a^2}];\quad
                   d = 3: 2\sigma\pi e^{-y^2}[(y^2 - 1/2)(1 - e^{-a^2}) - a^2 e^{-a^2}].
        """
        y = np.abs(np.asarray(y, dtype=float))
        a2 = np.maximum(self.support ** 2 - y * y, 0.0)
        a = np.sqrt(a2)
        if self.dim == 1:
            val = 2.0 * self.sigma * np.exp(-y * y) * (y * y - 0.5)
        elif self.dim == 2:
            from scipy import special

            val = 2.0 * self.sigma * np.exp(-y * y) * ((y * y - 0.5) * math.sqrt(math.pi) * special.erf(a)
                                                       - a * np.exp(-a2))
        else:
            val = 2.0 * self.sigma * math.pi * np.exp(-y * y) * ((y * y - 0.5) * -np.expm1(-a2) - a2 * np.exp(-a2))
        return np.where(y < self.support * EDGE, val, 0.0)


REGISTRY = registry.KERNELS  # name -> kernel class
REGISTRY["gaussian"] = Gaussian


def make(name: str = "gaussian", dim: int = 2, support: float = 3.0):
    """Build a kernel by its registered name."""
    try:
        cls = REGISTRY[name]
    except KeyError:
        raise ValueError(f"kernel: unknown {name!r} (choose from {', '.join(REGISTRY)})") from None
    return cls(dim=dim, support=support)


#: the moments' quadrature in theta = arcsin(y/R): PANELS equal panels of [0, pi/2], GAUSS_NODES
#: Gauss-Legendre nodes each (numpy's nodes and weights are exact to rounding at this order; at
#: 48 or more nodes in one panel they are not, by 1e-15 - 1e-14)
PANELS = 4
GAUSS_NODES = 16


def _half_moment(fn, R, p):
    r"""int_0^R y^p fn(y) dy, with y = R sin(theta), dy = R cos(theta) d theta. The marginals hold
    sqrt(R^2 - y^2) (2D: erf(a), a = sqrt(R^2 - y^2)), whose derivative is infinite at y = R; in
    theta it is R cos(theta) and the integrand is smooth, so composite Gauss-Legendre is exact to
    rounding (tests/test_kernels.py: the closed forms of the 2D moments to 4 ulps) in one vectorised
    call of fn, where adaptive quadrature in y took 315 scalar calls a moment and fell short of it."""
    x, w = np.polynomial.legendre.leggauss(GAUSS_NODES)
    width = 0.5 * math.pi / PANELS
    theta = ((np.arange(PANELS)[:, None] + 0.5 * (x + 1.0)) * width).ravel()
    y = R * np.sin(theta)
    terms = np.tile(0.5 * width * w, PANELS) * y ** p * np.asarray(fn(y), dtype=float) * (R * np.cos(theta))
    return math.fsum(terms)


def moments(kernel) -> Moments:
    """M0, M1, C0..C3 and K2, K3 of `kernel`, by quadrature of its 1D marginals (`_half_moment`).

    Closed forms for the untruncated Gaussian: M0 = 2, M1 = 1/sqrt(pi), C0 = 1,
    C1 = 1/sqrt(pi), C2 = 1/2 (paper, after eq. 9).
    """
    return _moments_cached(type(kernel), kernel.dim, kernel.support)


_CACHE: dict = {}


def _moments_cached(cls, dim, support) -> Moments:
    key = (cls, dim, support)
    if key not in _CACHE:
        k = cls(dim=dim, support=support)
        R = k.support
        f1 = lambda y: k.f1(y)  # noqa: E731
        w1 = lambda y: k.w1(y)  # noqa: E731
        _CACHE[key] = Moments(
            M0=2.0 * _half_moment(f1, R, 0),
            M1=_half_moment(f1, R, 1),
            C0=2.0 * _half_moment(w1, R, 0),
            C1=2.0 * _half_moment(w1, R, 1),
            C2=2.0 * _half_moment(w1, R, 2),
            C3=2.0 * _half_moment(w1, R, 3),
            K2=_half_moment(f1, R, 2),
            K3=_half_moment(f1, R, 3),
        )
    return _CACHE[key]


def untruncated_moments() -> dict:
    """The closed forms quoted by the paper for the untruncated Gaussian."""
    s = 1.0 / math.sqrt(math.pi)
    return {"M0": 2.0, "M1": s, "C0": 1.0, "C1": s, "C2": 0.5}
