"""The eulerian particle column (paper sec. VI): eq. (32), TAK stiffness, the slip law, steady solve."""
import numpy as np
import pytest

import sphcore
from sphcore import RunParams, extensions, kernels, scenes, theory
from sphcore.schemes import eulerian

M = kernels.moments(kernels.make())


def test_layout_rounds_one_over_dx_and_stores_the_hdx_used():
    p = RunParams(scheme="eulerian", extension="ASM", h=1 / 15, hdx=512 / 15)
    assert p.n_cells == 512 and p.hdx_used == pytest.approx(512 / 15)
    p = RunParams(scheme="eulerian", extension="ASM", h=1 / 7, hdx=2.3)
    assert p.n_cells == 16 and p.hdx_used == pytest.approx(16 / 7)
    op = eulerian.build(p, kernels.make(), extensions.get("ASM"), scenes.from_params(p))
    assert np.allclose(op.x2, (np.arange(16) + 0.5) / 16)


@pytest.mark.parametrize("gradp, mu", [(-9.8, 0.744), (-4.0, 1.9)])
@pytest.mark.parametrize("h", [1 / 20, 1 / 30, 1 / 40])
def test_asm_residual_slip_eq_32(gradp, mu, h):
    r = sphcore.run(RunParams(scheme="eulerian", extension="ASM", h=h, hdx=20, gradp=gradp, mu=mu,
                              tol=0.01 * abs(gradp)))
    assert r.stop_reason == "converged"
    ratio = (r.slip / h ** 2) / (-gradp / (2 * M.M0 * mu))
    assert abs(ratio - 1) < 0.03


@pytest.mark.parametrize("hdx", [20, 512 / 15])
def test_tak_converges_with_the_operator_bound(hdx):
    r = sphcore.run(RunParams(scheme="eulerian", extension="TAK", h=1 / 20, hdx=hdx))
    assert r.stop_reason == "converged"
    assert r.dt_bound == "operator"  # d_b/d_a makes the wall rows stiff (docs/measurements.md)
    assert abs(r.slip) < 1e-3


def test_tak_blows_up_at_the_dt_that_is_fine_for_asm():
    p = RunParams(scheme="eulerian", extension="TAK", h=1 / 20, hdx=20, t_max=0.05)
    asm_dt = sphcore.run(p.replace(extension="ASM")).dt
    r = sphcore.run(p.replace(stability_bound=False))
    assert r.dt == pytest.approx(asm_dt)
    assert r.stop_reason == "diverged"
    assert np.all(np.isfinite(r.u)) and np.all(np.isfinite(r.u_wall))


def test_u0m_slip_follows_a_h2_plus_b_h():
    hs = np.array([1 / 10, 1 / 15, 1 / 20, 1 / 30, 1 / 40, 1 / 60])
    slips = np.array([sphcore.run(RunParams(scheme="eulerian", extension="U0M", h=h, hdx=20,
                                            integrator="steady")).slip for h in hs])
    X = np.stack([hs ** 2, hs], axis=1)
    coef, *_ = np.linalg.lstsq(X, slips, rcond=None)
    resid = slips - X @ coef
    r2 = 1 - np.sum(resid ** 2) / np.sum((slips - slips.mean()) ** 2)
    assert r2 > 0.999
    assert coef[1] > 0  # the O(h) term of eq. (27) is there


@pytest.mark.parametrize("ext", ["U0M", "ASM", "TAK", "TAKR", "TAKC", "ADAMI"])
def test_steady_agrees_with_euler_within_the_stopping_tolerance(ext):
    """Euler stops when the force residual is <= tol; the slowest mode (pi^2 nu) then leaves
    an error of about tol / (mu pi^2) in u; the steady solve has none."""
    tol = 0.05
    p = RunParams(scheme="eulerian", extension=ext, h=1 / 20, hdx=8, gradp=-3.0, mu=0.5, tol=tol)
    euler = sphcore.run(p)
    steady = sphcore.run(p.replace(integrator="steady"))
    assert steady.residual < 1e-9
    assert np.max(np.abs(euler.u[-1] - steady.u[-1])) <= 2 * tol / (p.mu * np.pi ** 2)


def test_couette_u0m_wall_laplacian_is_2_m1_over_h_at_the_moving_wall():
    """p = 1 of eq. (10): a linear profile under U0M sees 2 M1/h at the wall (continuous: exactly)."""
    h, U = 1 / 20, 1.3
    r = sphcore.run(RunParams(scheme="continuous", extension="U0M", h=h, hdx=10, scene="couette", u_top=U))
    slope = U
    assert r.lap_wall[0] / r.params.mu == pytest.approx(slope * theory.boundary_laplacian("U0M", 1, h, M), rel=1e-9)
    assert r.lap_wall_top[0] / r.params.mu == pytest.approx(-slope * theory.boundary_laplacian("U0M", 1, h, M),
                                                             rel=1e-9)


# -- the wall's position, its points' volume, the viscous operator -------------------------------

def _operator(**fields):
    p = RunParams(scheme="eulerian", h=1 / 20, **fields)
    return eulerian.build(p, kernels.make(), extensions.get(p.extension), scenes.from_params(p))


@pytest.mark.parametrize("ext", ["U0M", "TAK", "ADAMI"])
def test_the_wall_offset_moves_the_fixed_wall_and_leaves_the_asm_ghosts(ext):
    """wall_offset = delta puts the fixed wall layers at depths (k + 1/2 + delta) dx: the first
    layer's wall coefficient at t = 0 is the sum over those depths (gradP = -3, mu = 1.3); 0 is the
    default bitwise; ASM's ghosts are the fluid's mirror images and do not move."""
    base = dict(extension=ext, hdx=4, gradp=-3.0, mu=1.3)
    default = _operator(**base)
    assert np.array_equal(_operator(**base, wall_offset=0.0).band, default.band)
    for delta in (-0.5, 0.3):
        shifted = _operator(**base, wall_offset=delta)
        assert not np.array_equal(shifted.band, default.band)
    for delta in (-0.5, 0.3, 2.0):
        asm = _operator(**{**base, "extension": "ASM"}, wall_offset=delta)
        assert np.array_equal(asm.band, _operator(**{**base, "extension": "ASM"}).band)
    if ext == "U0M":  # the wall's part of row 0: -sum_k w(x_0 + depth_k) on the diagonal, U_B = 0
        k, h, dx = np.arange(12), 1 / 20, 1 / 80  # ceil(3 h/dx) = 12 layers
        for delta in (-0.5, 0.3):
            x0 = dx / 2
            w = 2 / h ** 2 * dx * kernels.make().f1((x0 + (k + 0.5 + delta) * dx) / h) / h
            diag = _operator(**base, wall_offset=delta).band[0, (default.band.shape[1] - 1) // 2]
            assert diag - default.band[0, (default.band.shape[1] - 1) // 2] == pytest.approx(
                -(w.sum() - (2 / h ** 2 * dx * kernels.make().f1((x0 + (k + 0.5) * dx) / h) / h).sum()), rel=1e-12)


def test_moving_the_dummy_wall_away_raises_the_u0m_slip():
    slips = [sphcore.run(RunParams(scheme="eulerian", extension="U0M", h=1 / 20, hdx=2, integrator="steady",
                                   wall_offset=d)).slips["linear"] for d in (-0.5, -0.25, 0.0, 0.25, 0.5)]
    assert np.all(np.diff(slips) > 0)


@pytest.mark.parametrize("ext", ["U0M", "TAK", "TAKC"])
def test_the_wall_volume_scales_the_wall_part_of_the_laplacian(ext):
    """The wall points' part of <Lap u> is linear in their volume: with r the volume ratio, the
    operator is A_fluid + r A_wall (and so is c), to rounding; ASM's ghosts keep the fluid's volume."""
    ops = {r: _operator(extension=ext, hdx=6, wall_volume=r) for r in (0.5, 1.0, 2.0)}
    for name in ("band", "c"):
        a, b, c = (getattr(ops[r], name) for r in (0.5, 1.0, 2.0))
        np.testing.assert_allclose(c - b, 2 * (b - a), atol=1e-9 * np.max(np.abs(b)))
    assert np.array_equal(_operator(extension="ASM", hdx=6, wall_volume=3.0).band, _operator(extension="ASM", hdx=6).band)


def test_the_kernel_laplacian_in_the_interior_is_its_own_second_moment():
    """laplacian = kernel: sum_b V (u_b - u_a) Lap W. In the interior <Lap x^2> = int y^2 f1_kernel, which
    the truncation leaves 1.1 % below 2 (Morris's eq. (3): 0.11 %), to the 1.3e-4 by which the column's
    sum at h/dx = 20 misses the integral (the marginal's slope is singular at the support's edge); a
    constant and a line give 0."""
    from scipy import integrate

    k = kernels.make()
    op = _operator(extension="U0M", hdx=20, laplacian="kernel")
    mid = len(op.x2) // 2
    second = integrate.quad(lambda y: y * y * float(k.f1_kernel(y)), -3, 3, epsabs=1e-14)[0]
    lap = op.apply(op.x2 ** 2)[mid]
    assert lap == pytest.approx(2 * second, rel=3e-4) and 0.985 < second < 0.995  # Lap x^2 = 2 exactly
    assert op.apply(np.ones_like(op.x2))[mid] == pytest.approx(0.0, abs=1e-9)
    assert op.apply(op.x2)[mid] == pytest.approx(0.0, abs=1e-9)


def test_the_kernel_laplacian_has_no_stable_stationary_state_on_a_fine_column():
    """The kernel's second derivative changes sign at q = 1, so next to the wall its weights no longer
    hold the fluid to the wall: the slowest mode, -pi^2 in Morris's operator (-9.0 with U0M at
    h/dx = 2), is -0.26 at h/dx = 2 and turns unstable (a positive eigenvalue) at h/dx = 20."""
    def slowest(hdx, lap):
        return np.max(np.linalg.eigvals(_operator(extension="U0M", hdx=hdx, laplacian=lap).to_sparse().toarray()).real)

    assert slowest(2, "morris") < -8.0 and slowest(20, "morris") < -8.0
    assert -1.0 < slowest(2, "kernel") < 0.0
    assert slowest(20, "kernel") > 1.0
