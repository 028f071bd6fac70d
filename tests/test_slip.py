"""sphcore.slip: the wall velocity from the layers next to the wall, unbiased on the exact profile."""
from fractions import Fraction

import numpy as np
import pytest

import sphcore
from sphcore import RunParams, io, kernels, scenes, slip

HDX = [2.0, 20.0, float(Fraction(512, 15))]


def _layers(n):
    return (np.arange(n) + 0.5) / n


@pytest.mark.parametrize("hdx", HDX)
@pytest.mark.parametrize("gradp, mu", [(-9.8, 0.744), (-3.0, 1.7)])
def test_deviation_estimator_is_exact_on_poiseuille_and_naive_is_biased_by_three_quarters_a_dx2(hdx, gradp, mu):
    h = 1 / 10
    n = round(hdx / h)
    dx = 1 / n
    x2 = _layers(n)
    u_star = -gradp / (2 * mu) * x2 * (1 - x2)
    a = -gradp / (2 * mu)
    for weights in (slip.LINEAR, slip.QUADRATIC):
        assert slip.slips(u_star, x2, u_star, 0.0, 0.0, weights) == pytest.approx((0.0, 0.0), abs=1e-12)
    naive = slip.slips(u_star, x2, u_star, 0.0, 0.0, deviation=False)
    assert naive == pytest.approx((0.75 * a * dx ** 2,) * 2, rel=1e-9)
    # the quadratic estimator is exact on the parabola even without the deviation
    assert slip.slips(u_star, x2, u_star, 0.0, 0.0, slip.QUADRATIC, deviation=False) == \
        pytest.approx((0.0, 0.0), abs=1e-12)


@pytest.mark.parametrize("hdx", HDX)
def test_couette_wall_velocities_are_the_walls(hdx):
    n = round(hdx / 0.1)
    x2 = _layers(n)
    u_top = 0.7
    u_star = u_top * x2
    for deviation in (True, False):  # the line is exact for both
        assert slip.wall_velocity(u_star, x2, u_star, "bottom", 0.0, deviation=deviation) == pytest.approx(0, abs=1e-12)
        assert slip.wall_velocity(u_star, x2, u_star, "top", u_top, deviation=deviation) == \
            pytest.approx(u_top, abs=1e-12)


CASES = [("eulerian", None), ("lagrangian", "rows"), ("lagrangian", "particles"), ("lagrangian", "wcsph")]


@pytest.mark.slow
@pytest.mark.parametrize("scheme, model", CASES)
@pytest.mark.parametrize("hdx", HDX)
@pytest.mark.parametrize("scene", ["poiseuille", "couette"])
def test_every_particle_scheme_reads_u_star_as_the_wall_velocity(scheme, model, hdx, scene):
    """At t = 0 (u = u*) the recorded wall velocities are U_B to 1e-12 at any dx, and at stop
    slip_naive - slip is the bias 0.75 A dx^2 of the naive estimator (0 for Couette)."""
    h = 1 / 4 if hdx > 10 else 1 / 10
    n = round(hdx / h)  # 1/dx: the strip holds whole columns, about 0.05 long
    extra = {"model": model, "L1": max(1, round(0.05 * n)) / n} if model else {}
    p = RunParams(scheme=scheme, extension="U0M", h=h, hdx=hdx, scene=scene, gradp=-3.0, mu=1.7, rho=1.3,
                  u_top=0.7, t_max=1e-4, **extra)
    r = sphcore.run(p)
    sc = scenes.from_params(p)
    assert r.u_wall[0] == pytest.approx(sc.u_bottom, abs=1e-12)
    assert r.u_wall_top[0] == pytest.approx(sc.u_top, abs=1e-12)
    a = -sc.gradp / (2 * sc.mu)
    assert r.slip_naive - r.slip == pytest.approx(0.75 * a * p.dx ** 2, abs=1e-12)
    assert (r.slip_bottom, r.slip_top) == pytest.approx(
        slip.slips(r.u[-1], r.x2, r.u_exact, sc.u_bottom, sc.u_top), abs=1e-13)


def test_the_continuous_wall_node_is_the_wall_velocity():
    p = RunParams(scheme="continuous", extension="ASM", h=1 / 10, hdx=6, integrator="steady", gradp=-3.0, mu=1.7)
    r = sphcore.run(p)
    assert r.slip_bottom == r.u[-1][0] and r.slip_top == r.u[-1][-1]


# -- the family of estimators -----------------------------------------------------------------------

KERNEL = kernels.make("gaussian", 2, 3.0)
UNBIASED = [name for name in slip.ESTIMATORS if name not in ("naive", "first")]


def _column(scene_name, x2, h, wall_nodes, gradp=-3.0, mu=1.7, u_top=0.7):
    p = RunParams(scheme="eulerian", extension="ASM", h=h, hdx=2, scene=scene_name, gradp=gradp, mu=mu, u_top=u_top)
    sc = scenes.from_params(p)
    return slip.Column(x2, sc.u_exact(x2), h, sc.u_bottom, sc.u_top, wall_nodes, KERNEL), sc


def _columns(scene_name):
    """Layers (h/dx = 2, 20, 512/15) and nodes (h/dq = 6, 20) of one scene at h = 1/10."""
    out = []
    for hdx in HDX:
        out.append(_column(scene_name, _layers(round(hdx / 0.1)), 0.1, False))
    for hdq in (6, 20):
        out.append(_column(scene_name, np.linspace(0.0, 1.0, round(hdq / 0.1) + 1), 0.1, True))
    return out


@pytest.mark.parametrize("scene_name", ["poiseuille", "couette"])
def test_every_unbiased_estimator_reads_u_star_as_the_wall_velocity(scene_name):
    """u = u*: every estimator but naive and first gives slip 0 (U_B at each wall) to 1e-12, on
    layers and on nodes; naive and first give their stated biases, 0.75 A dx^2 and A d0 (1 - d0)."""
    for column, sc in _columns(scene_name):
        values = slip.estimates(column, column.u_exact)
        assert set(values) == set(slip.ESTIMATORS)
        for name in UNBIASED:
            assert values[name] == pytest.approx(0.0, abs=1e-12), name
        a = -sc.gradp / (2 * sc.mu)
        if column.wall_nodes:
            d = column.x2[1]  # the first node off the wall
            assert values["naive"] == pytest.approx(2 * a * d * d, rel=1e-9, abs=1e-14)  # the line through d, 2d
        else:
            d = column.x2[0]
            assert values["naive"] == pytest.approx(0.75 * a * (2 * d) ** 2, rel=1e-9, abs=1e-14)
        assert values["first"] == pytest.approx(0.5 * (sc.u_exact(d) - sc.u_bottom + sc.u_exact(1 - d) - sc.u_top),
                                                rel=1e-12, abs=1e-14)


@pytest.mark.parametrize("shift", [0.013, -0.4])
def test_bulk_and_flow_read_a_uniform_shift_as_the_slip(shift):
    """u = u* + s: the bulk fit and (Q - Q*)/width both give s to 1e-12 (and so do all the
    unbiased estimators, s being a uniform deviation)."""
    for scene_name in ("poiseuille", "couette"):
        for column, _ in _columns(scene_name):
            values = slip.estimates(column, column.u_exact + shift)
            for name in UNBIASED:
                assert values[name] == pytest.approx(shift, abs=1e-12), name


def test_bulk_sees_the_kernel_floor_and_flow_carries_it():
    """A steady eulerian run at h/dx = 20 (gradP = -3, mu = 1.7, h = 1/20): the bulk fit's parabola
    recovers the column's interior factor, c = A (1/(2 K2) - 1) with 2 K2 = <Lap x^2>/2 of the
    column's own sums (read off mu <Lap u*> = 2 gradP K2 at the centre; the lattice moves K2 off the
    kernel's by ~1e-5, which moves c by 1.5 %), so the bulk slip is free of the floor; (Q - Q*)/width
    is the bulk slip plus that floor's mean, about c/6, plus the mean of the walls' layers, the
    near-wall deviation from the bulk parabola (about h/2 thick)."""
    p = RunParams(scheme="eulerian", extension="ASM", h=1 / 20, hdx=20, integrator="steady", gradp=-3.0, mu=1.7)
    r = sphcore.run(p)
    sc = scenes.from_params(p)
    column = slip.Column(r.x2, r.u_exact, p.h, 0.0, 0.0, False, KERNEL)
    u = r.u[-1]
    c, s_b, s_t = slip.bulk_fit(column, u)
    a = -sc.gradp / (2 * sc.mu)
    k2 = r.lap[0][len(r.x2) // 2] / (2 * sc.gradp)
    assert k2 == pytest.approx(kernels.moments(KERNEL).K2, rel=1e-4)
    assert c == pytest.approx(a * (1 / (2 * k2) - 1), rel=1e-3)
    assert s_b == pytest.approx(s_t, rel=1e-9)
    fitted = c * r.x2 * (1 - r.x2) + s_b * (1 - r.x2) + s_t * r.x2
    layers = float(np.mean(u - r.u_exact - fitted))  # the walls' layers: 0 in the bulk
    floor = c * (1 / 6 + p.dx ** 2 / 12)  # the layers' mean of c x (1 - x)
    assert r.slips["flow"] == pytest.approx(r.slips["apparent_bulk"] + floor + layers, rel=1e-12)
    print(f"flow {r.slips['flow']:.6e} = bulk {r.slips['apparent_bulk']:.6e} + floor {floor:.6e} + layers {layers:.6e}")
    assert abs(layers) < 0.2 * abs(floor)  # a thin layer: the floor makes the difference


@pytest.mark.parametrize("scheme, model", CASES)
@pytest.mark.parametrize("scene", ["poiseuille", "couette"])
def test_every_estimator_of_a_run_file_is_exact_on_its_initial_profile(scheme, model, scene, tmp_path):
    """Each run's step-0 profile (u = u*) read by the run's own estimators (what the run file's
    slip_<name> would hold there) gives U_B, on and off the lattice (jittered particles: the layer
    means of u* at scattered x2 are u* at the layer centres); and the file holds every estimator."""
    extra = {"model": model, "L1": 0.2} if model else {}
    if model in ("particles", "wcsph"):
        extra.update(jitter=0.3, seed=4)
    p = RunParams(scheme=scheme, extension="U0M", h=1 / 10, hdx=2, scene=scene, gradp=-3.0, mu=1.7, rho=1.3,
                  u_top=0.7, t_max=1e-4, **extra)
    r = sphcore.run(p)
    sc = scenes.from_params(p)
    column = slip.Column(r.x2, r.u_exact, p.h, sc.u_bottom, sc.u_top, False, KERNEL)
    values = slip.estimates(column, r.u[0])
    for name in UNBIASED:
        assert values[name] == pytest.approx(0.0, abs=1e-12), name
    io.write(r, tmp_path / "r.nc")
    ds = io.read(tmp_path / "r.nc")
    for name in slip.ESTIMATORS:
        assert float(ds[f"slip_{name}"]) == pytest.approx(r.slips[name], abs=0, rel=0)
        assert ds[f"slip_{name}"].attrs["units"] == "m/s" and name in ds[f"slip_{name}"].attrs["long_name"]


@pytest.mark.parametrize("hdx", [2.0, float(Fraction(512, 15))])
def test_asm_and_tak_have_one_bulk_slip_and_differ_in_the_wall_layer(hdx):
    """Both extensions are exact on a line through U_B, so the bulk sees the same effective slip
    (to 1e-3 at h = 1/20, steady eulerian column); next to the wall their deviations differ, which the
    near-wall estimators read (linear: by a factor of 2.5 at h/dx = 2, 300 at 512/15)."""
    p = RunParams(scheme="eulerian", extension="ASM", h=1 / 20, hdx=hdx, integrator="steady")
    asm, tak = sphcore.run(p), sphcore.run(p.replace(extension="TAK", integrator="steady"))
    assert tak.slips["apparent_bulk"] == pytest.approx(asm.slips["apparent_bulk"], rel=1e-3)
    assert asm.slips["linear"] > 2 * tak.slips["linear"] > 0
