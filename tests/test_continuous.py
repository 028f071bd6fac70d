"""The continuous scheme (paper sec. V) against the closed forms of sec. III and V."""
import numpy as np
import pytest

import sphcore
from sphcore import RunParams, extensions, kernels, scenes, theory
from sphcore.schemes import continuous

KERNEL = kernels.make()
M = kernels.moments(KERNEL)
U_TOP = 0.7  # a moving top wall: the extensions must handle U_B != 0


def operator(ext, h, hdx):
    p = RunParams(scheme="continuous", extension=ext, h=h, hdx=hdx, scene="couette", u_top=U_TOP)
    return continuous.build(p, KERNEL, extensions.get(ext), scenes.from_params(p))


@pytest.mark.parametrize("h", [1 / 20, 1 / 40])
@pytest.mark.parametrize("ext", ["U0M", "ASM", "TAK", "TAKR"])
@pytest.mark.parametrize("power", [1, 2, 3])
def test_boundary_laplacian_matches_eq_10_11_12(ext, power, h):
    op = operator(ext, h, hdx=8)
    x = op.x2
    # u = U_B + d^p, d the distance to each wall, U_B = 0 below and U_TOP above
    u = np.where(x < 0.5, x ** power, U_TOP + (1 - x) ** power)
    lap = op.apply(u)
    expected = theory.boundary_laplacian(ext, power, h, M)
    for wall_value in (lap[0], lap[-1]):
        if expected == 0.0:  # eq. (11), p = 1 of eq. (12): absolute, in units of 1/h^2
            assert abs(wall_value) * h ** 2 < 1e-6
        else:
            assert wall_value == pytest.approx(expected, rel=1e-6)


@pytest.mark.parametrize("ext", ["U0M", "ASM", "TAK"])
def test_interior_value_is_the_kernels_not_the_exact_laplacian(ext):
    h = 1 / 20
    op = operator(ext, h, hdx=6)
    x = op.x2
    far = (x > 3 * h + 1e-12) & (x < 1 - 3 * h - 1e-12)
    lap2 = op.apply(x ** 2)[far]
    lap3 = op.apply(x ** 3)[far]
    interior = theory.interior_laplacian_x2(M)  # 4 K2 = 1.997778 (truncation)
    assert np.allclose(lap2, interior, rtol=1e-6)
    assert np.allclose(lap3, 3 * x[far] * interior, rtol=1e-6)
    assert interior - 2.0 == pytest.approx(-2.2216e-3, abs=1e-6)  # the truncation, as a number
    assert np.allclose(op.apply(np.ones_like(x))[far], 0.0, atol=1e-9)


def test_quadrature_error_is_below_1e_minus_6_of_the_kernel_values():
    """Coarse and fine node spacing give the same eq. (10) values: the kernel error dominates."""
    h = 1 / 30
    for power in (1, 2, 3):
        values = []
        for hdx in (3, 512 / 15):
            op = operator("U0M", h, hdx)
            x = op.x2
            values.append(op.apply(np.where(x < 0.5, x ** power, U_TOP + (1 - x) ** power))[0])
        assert values[0] == pytest.approx(values[1], rel=1e-9)


@pytest.mark.parametrize("gradp, mu, rho", [(-3.0, 1.7, 1.0), (-20.0, 0.3, 2.5)])
def test_u0m_first_step_wall_value_and_slip(gradp, mu, rho):
    h = 1 / 30
    r = sphcore.run(RunParams(scheme="continuous", extension="U0M", h=h, hdx=10, gradp=gradp, mu=mu, rho=rho))
    # Fig. 8 start value: -gradP/2 (2 M1/h - 1)  (with K2 for the truncated kernel's 1/2)
    assert r.lap_wall[0] == pytest.approx(theory.wall_laplacian_start("U0M", gradp, mu, h, M), rel=1e-9)
    assert r.lap_wall[0] == pytest.approx(-gradp / 2 * (2 * M.M1 / h - 1), rel=1e-3)
    # eq. (22): v1 = -dt gradP (M1/h + 1/2) / rho
    assert r.u_wall[1] == pytest.approx(theory.first_step_slip("U0M", gradp, mu, rho, h, r.dt, M), rel=1e-9)
    assert r.u_wall[1] == pytest.approx(-r.dt * gradp * (M.M1 / h + 0.5) / rho, rel=1e-3)


@pytest.mark.parametrize("ext, eq", [("ASM", 28), ("TAK", 35)])
def test_first_step_slip_asm_tak(ext, eq):
    gradp, mu, h = -6.0, 0.5, 1 / 25
    r = sphcore.run(RunParams(scheme="continuous", extension=ext, h=h, hdx=10, gradp=gradp, mu=mu))
    assert r.u_wall[1] == pytest.approx(theory.first_step_slip(ext, gradp, mu, 1.0, h, r.dt, M), rel=1e-9)
    if ext == "TAK":
        assert r.stop_reason == "first_step_only" and r.steps == 1


@pytest.mark.parametrize("gradp, mu", [(-9.8, 0.744), (-3.0, 1.7), (-20.0, 0.3)])
@pytest.mark.parametrize("h", [1 / 20, 1 / 40])
def test_asm_residual_slip_eq_32(gradp, mu, h):
    r = sphcore.run(RunParams(scheme="continuous", extension="ASM", h=h, hdx=10, gradp=gradp, mu=mu,
                              tol=0.01 * abs(gradp)))
    assert r.stop_reason == "converged"
    ratio = (r.slip / h ** 2) / (-gradp / (2 * M.M0 * mu))
    assert abs(ratio - 1) < 0.02
    assert r.slip_bottom == pytest.approx(r.slip_top, rel=1e-9)


@pytest.mark.parametrize("gradp, mu", [(-9.8, 0.744), (-2.0, 0.35)])
def test_takr_keeps_the_exact_steady_state(gradp, mu):
    r = sphcore.run(RunParams(scheme="continuous", extension="TAKR", h=1 / 30, hdx=10, gradp=gradp, mu=mu))
    assert r.stop_reason == "converged"
    assert np.max(np.abs(r.u[-1] - r.u_exact)) / np.max(np.abs(r.u_exact)) <= 1e-3
    assert np.max(np.abs(r.lap[0] - gradp)) < 1e-2 * abs(gradp)  # mu Lap u* = gradP everywhere


def test_steady_integrator_agrees_with_euler():
    p = RunParams(scheme="continuous", extension="U0M", h=1 / 20, hdx=10, tol=1e-4)
    euler = sphcore.run(p)
    steady = sphcore.run(p.replace(integrator="steady"))
    assert steady.residual < 1e-8
    assert steady.slip == pytest.approx(euler.slip, rel=1e-3)


def test_u0m_slip_shrinks_with_h():
    slips = [sphcore.run(RunParams(scheme="continuous", extension="U0M", h=h, hdx=6, integrator="steady")).slip
             for h in (1 / 10, 1 / 20, 1 / 40)]
    assert slips[0] > slips[1] > slips[2] > 0
