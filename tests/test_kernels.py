"""Kernel normalisation, F = -W'/q, exact marginals and the moments of eq. (7)-(9)."""
import math

import numpy as np
import pytest
from scipy import integrate

from sphcore import kernels

R = 3.0


def truncated_2d_closed_forms(R):
    """Closed forms of the 2D Gaussian truncated at R and renormalised on the disk."""
    sigma = 1.0 / (math.pi * (1.0 - math.exp(-R * R)))
    half_r2 = math.sqrt(math.pi) / 4.0 * math.erf(R) - R / 2.0 * math.exp(-R * R)  # int_0^R r^2 e^-r^2
    return {
        "M0": 2.0 * sigma * math.pi * (1.0 - math.exp(-R * R)),
        "M1": 4.0 * sigma * half_r2,  # int_{y>0} y F dA
        "C2": sigma * math.pi / 2.0 * (1.0 - math.exp(-R * R) * (1.0 + R * R)),
    }


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_normalised_over_the_truncated_support(dim):
    k = kernels.make(dim=dim, support=R)
    m = kernels.moments(k)
    assert m.C0 == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_moments_match_untruncated_closed_forms_within_truncation(dim):
    m = kernels.moments(kernels.make(dim=dim, support=R))
    exact = kernels.untruncated_moments()
    for name, value in exact.items():
        # truncating at 3h moves them by up to 1.3e-3 (measured: C2 is 5.6e-4 low
        # in 2D, 1.25e-3 low in 3D; M1 1.8e-4 low in 2D); nothing else may
        assert abs(getattr(m, name) - value) < 1.5e-3, name
    assert m.M0 == pytest.approx(2.0, abs=1e-3)


@pytest.mark.parametrize("support", [2.0, R, 5.0])
def test_moments_match_the_truncated_closed_forms_to_rounding(support):
    """To 1e-15 (about 4 ulps): adaptive quadrature in y, before the substitution y = R sin(theta)
    of `kernels._half_moment`, missed M0 by 9e-16 at support 3 and C2 by 5e-14 at support 5 (the
    marginal's square root at y = R)."""
    m = kernels.moments(kernels.make(dim=2, support=support))
    for name, value in truncated_2d_closed_forms(support).items():
        assert getattr(m, name) == pytest.approx(value, rel=1e-15, abs=0.0), name


def test_wider_supports_approach_the_untruncated_moments():
    # a wider support approaches the untruncated values
    m5 = kernels.moments(kernels.make(dim=2, support=5.0))
    assert abs(m5.M1 - 1 / math.sqrt(math.pi)) < 1e-9
    assert abs(m5.C2 - 0.5) < 1e-9


def test_F_is_minus_dW_over_q():
    k = kernels.make(dim=2)
    q = np.linspace(0.1, 2.9, 15)
    eps = 1e-6
    dW = (k.W(q + eps) - k.W(q - eps)) / (2 * eps)
    assert np.allclose(k.F(q), -dW / q, rtol=1e-8)


@pytest.mark.parametrize("dim", [2, 3])
def test_marginals_integrate_out_the_tangential_coordinates(dim):
    k = kernels.make(dim=dim)
    for y in (0.0, 0.7, 1.9, 2.95):
        a = math.sqrt(R * R - y * y)
        if dim == 2:
            val, _ = integrate.quad(lambda z: float(k.F(math.hypot(y, z))), -a, a, epsabs=1e-14)
        else:
            val, _ = integrate.quad(lambda rho: 2 * math.pi * rho * float(k.F(math.hypot(y, rho))), 0, a,
                                    epsabs=1e-14)
        assert k.f1(y) == pytest.approx(val, rel=1e-10, abs=1e-14)
    assert k.f1(3.0) == 0.0 and k.w1(3.5) == 0.0


def test_edge_pairs_are_cut_by_the_same_test():
    k = kernels.make()
    assert k.F(3.0) == 0.0 and k.F(3.0 * (1 - 2e-9)) > 0.0
