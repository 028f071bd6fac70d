"""The weakly compressible model (`--model wcsph`): its rates, its limits and its balances.

Most checks use gradP = -3, mu = 1.3 (not the paper's values) so nothing hides behind the
defaults; the agreement with the rows model is measured at the paper's values too.
"""
import io
import itertools
import math
import re

import numba
import numpy as np
import pytest

import sphcore
from sphcore import ParameterError, RunParams, extensions, kernels, scenes
from sphcore import io as runio
from sphcore.progress import Progress
from sphcore.schemes import packing, particles, wcsph
from conftest import at_threads, every_extension  # tests/ is on sys.path (pytest imports conftest.py from there)

PHYS = dict(gradp=-3.0, mu=1.3)
EXTENSIONS = every_extension()  # the built-ins and the test plug-ins (conftest.PLUGINS)


def make(ext="U0M", h=1 / 10, **kw):
    p = RunParams(scheme="lagrangian", model="wcsph", extension=ext, h=h, hdx=2, **{**PHYS, **kw})
    scene = scenes.from_params(p)
    return p, scene, wcsph.build(p, kernels.make(p.kernel, p.kernel_dim, p.support), extensions.get(ext), scene)


def perturb(model, seed=0):
    """Random positions (up to 0.3 dx off the lattice), u, v and rho; then a fresh evaluation."""
    rng = np.random.default_rng(seed)
    f, dx, n = model.fluid, model.lat.dx, model.lat.n_particles
    f.x1[:] = np.mod(f.x1 + rng.uniform(-0.3, 0.3, n) * dx, model.lat.grid.period)
    f.x2[:] += rng.uniform(-0.3, 0.3, n) * dx
    f.u[:] += 0.1 * rng.standard_normal(n)
    model.v[:] = 0.1 * rng.standard_normal(n)
    model.rho[:] = model.rho0 * (1.0 + 0.01 * rng.standard_normal(n))
    model.moved = True
    model.evaluate()


def brute_rates(model):
    """(du, dv, drho, mu <Lap u>, p_w) of the wcsph_loops formulas by all pairs and all periodic images."""
    lat, wc, p = model.lat, model.wc, model.p
    h, P, cut2 = p.h, lat.grid.period, lat.kc.cut2
    f, w = model.fluid, model.wall_points
    x1, x2, u, v, rho = f.x1, f.x2, f.u, model.v, model.rho
    k_wall, k_mirror, k_shepard, tak, beta_max, renorm = lat.coef
    images = np.arange(-int(np.ceil(3 * h / P)) - 1, int(np.ceil(3 * h / P)) + 2) * P

    def pairs(tx1, tx2, sx1, sx2):
        """(d1, d2, e) of every (target, source, image): d = x_source - x_target."""
        d1 = sx1[None, :, None] + images[None, None, :] - tx1[:, None, None]
        d2 = np.broadcast_to(sx2[None, :, None] - tx2[:, None, None], d1.shape)
        r2 = d1 * d1 + d2 * d2
        return d1, d2, np.where(r2 < cut2, np.exp(-r2 / h ** 2), 0.0), r2

    pf = wc.c2 * (rho - wc.rho0) + wc.p_bg
    # wall points: Adami's pressure and the extension's values
    d1, d2, e, _ = pairs(w.x1, w.x2, x1, x2)
    g_w = e.sum(axis=(1, 2))
    with np.errstate(invalid="ignore", divide="ignore"):
        pw = np.where(g_w > 0, np.einsum("wfm,wfm->w", e, pf[None, :, None] - rho[None, :, None] * wc.g * d1) / g_w,
                      wc.p_bg)
        shep_u = np.where(g_w > 0, np.einsum("wfm,f->w", e, u) / g_w, 0.0)
        shep_v = np.where(g_w > 0, np.einsum("wfm,f->w", e, v) / g_w, 0.0)
    rhow = wc.rho0 + (pw - wc.p_bg) / wc.c2
    mirror = w.src >= 0
    valu = k_wall * w.ub - k_mirror * np.where(mirror, u[w.src], 0.0) - k_shepard * shep_u
    valv = -k_mirror * np.where(mirror, v[w.src], 0.0) - k_shepard * shep_v

    def morris(r2):
        return r2 / (r2 + wc.reg_h2) if wc.reg_h2 > 0 else np.ones_like(r2)

    d1, d2, e, r2 = pairs(x1, x2, x1, x2)
    d1w, d2w, ew, r2w = pairs(x1, x2, w.x1, w.x2)
    ra = rho[:, None, None]
    q = e * (1 / ra ** 2 + 1 / rho[None, :, None] ** 2) * (rho[None, :, None] * pf[:, None, None]
                                                           + ra * pf[None, :, None]) / (ra + rho[None, :, None])
    qw = ew * (1 / ra ** 2 + 1 / rhow[None, :, None] ** 2) * (rhow[None, :, None] * pf[:, None, None]
                                                              + ra * pw[None, :, None]) / (ra + rhow[None, :, None])
    press_u = -wc.m * wc.G * ((q * d1).sum(axis=(1, 2)) + (qw * d1w).sum(axis=(1, 2)))
    press_v = -wc.m * wc.G * ((q * d2).sum(axis=(1, 2)) + (qw * d2w).sum(axis=(1, 2)))
    kv = e * morris(r2) * wc.rho0 / rho[None, :, None]
    kw = ew * morris(r2w) * wc.rho0 / rhow[None, :, None]
    d_a = np.abs(x2[:, None, None] - w.yw[None, :, None])
    beta = np.minimum(beta_max, 1.0 + w.db[None, :, None] / d_a)
    ua, va = u[:, None, None], v[:, None, None]
    ut = valu[None, :, None] + tak * ((1 - beta) * ua + beta * w.ub[None, :, None]) - ua
    vt = valv[None, :, None] + tak * (1 - beta) * va - va
    norm = wc.mu * wc.C / (1.0 + renorm * (wc.gamma_scale * e.sum(axis=(1, 2)) - 1.0))
    lap = norm * ((kv * (u[None, :, None] - ua)).sum(axis=(1, 2)) + (kw * ut).sum(axis=(1, 2)))
    visc_v = norm * ((kv * (v[None, :, None] - va)).sum(axis=(1, 2)) + (kw * vt).sum(axis=(1, 2)))
    drho = wc.m * wc.G * ((e * ((ua - u[None, :, None]) * d1 + (va - v[None, :, None]) * d2)).sum(axis=(1, 2))
                          + (ew * ((ua - w.ub[None, :, None]) * d1w + va * d2w)).sum(axis=(1, 2)))
    d0 = 0.5 * lat.dx  # the wall repulsion, from each wall line
    repulsion = (wc.rep_a * np.clip(1.0 - x2 / d0, 0.0, None) ** 2
                 - wc.rep_a * np.clip(1.0 - (1.0 - x2) / d0, 0.0, None) ** 2)
    return press_u + lap / rho + wc.g, press_v + visc_v / rho + repulsion, drho, lap, pw


# -- the rates ------------------------------------------------------------------------
@pytest.mark.parametrize("ext", EXTENSIONS)
def test_rates_equal_all_pairs_brute_force(ext):
    """Random positions, velocities and densities, the regulariser and a background pressure on,
    in a strip narrower than the kernel (x1 images) and a wider one."""
    for L1, extra in ((0.4, {}), (1.0, dict(regulariser=0.01, background_pressure=2.0, c_sound_factor=4.0))):
        p, scene, model = make(ext, L1=L1, **extra)
        perturb(model)
        du, dv, drho, lap, pw = brute_rates(model)
        for name, got, ref in (("du", model.rates[0], du), ("dv", model.rates[1], dv), ("drho", model.rates[2], drho),
                               ("lap", model.lap, lap), ("p_w", model.wall_state[0], pw)):
            assert np.max(np.abs(got - ref)) <= 1e-12 * np.max(np.abs(ref)), (ext, L1, name)


def test_at_rest_on_the_lattice_only_the_body_force_and_the_viscous_term_act():
    """v = 0, rho = rho0 on the lattice: the x1 rate is the particle model's (mu <Lap u> - gradP)/rho,
    v and rho do not change (to rounding of the lattice sums)."""
    for ext in ("U0M", "ASM", "TAK", "ADAMI"):
        p, scene, model = make(ext, h=1 / 20, background_pressure=5.0)
        lap_particles, _ = sphcore.schemes.particles.laplacian(model.lat, model.lat.fluid.x1, model.lat.fluid.u, p.mu)
        lap = np.empty_like(model.lap)
        lap[model.fluid.ids] = model.lap
        assert np.max(np.abs(lap - lap_particles)) < 1e-12 * np.max(np.abs(lap_particles)), ext
        assert np.max(np.abs(model.rates[0] - (model.lap - p.gradp) / p.rho)) < 1e-9 * abs(p.gradp), ext
        assert np.max(np.abs(model.rates[1])) < 1e-9 * abs(p.gradp) and np.max(np.abs(model.rates[2])) < 1e-9, ext


# -- the limits: wcsph -> particles with v = 0 -> rows ---------------------------------------
#: measured at t = 0.2, h = 1/20, L1 = 0.25, Ma = 0.05, 0.1, 0.2 (paper's values and gradp -3, mu 1.3):
#: slip differs from the rows model's by <= 1.6e-4 of it, u by <= 2.1e-5 U, v_rms/U <= 1.5e-5 and
#: max |rho - rho0|/rho0 <= 1.2e-5, the same at every Mach number (the lattice sums' truncation, not
#: the compressibility, sets them: far below Ma^2); tested with a margin of 3.
@pytest.mark.slow
@pytest.mark.parametrize("physics", [{}, PHYS])
@pytest.mark.parametrize("ext", ["U0M", "ASM", "TAK", "ADAMI"])
def test_on_the_lattice_wcsph_is_the_rows_model_within_mach_squared(ext, physics):
    p = RunParams(scheme="lagrangian", extension=ext, h=1 / 20, hdx=2, L1=0.25, t_max=0.2, tol=1e-12, **physics)
    rows = sphcore.run(p.replace(model="rows"))
    r = sphcore.run(p.replace(model="wcsph", c_sound_factor=10.0))
    U = r.extra_attrs["velocity_scale"]
    assert r.stop_reason == "t_max" and r.steps == rows.steps and r.extra_attrs["mach"] == pytest.approx(0.1)
    assert abs(r.slip - rows.slip) < 5e-4 * abs(rows.slip)
    assert np.max(np.abs(r.u[-1] - rows.u[-1])) < 6e-5 * U
    assert r.v_rms_rel < 5e-5 and r.rho_dev_max < 4e-5


def test_summation_density_agrees_with_continuity_on_the_lattice():
    p = RunParams(scheme="lagrangian", model="wcsph", extension="ADAMI", h=1 / 20, hdx=2, L1=0.25, t_max=0.1,
                  tol=1e-12, **PHYS)
    cont, summ = sphcore.run(p), sphcore.run(p.replace(density="summation"))
    assert summ.stop_reason == "t_max" and summ.rho_dev_max < 1e-3  # the truncated lattice sum of W
    assert abs(summ.slip - cont.slip) < 1e-3 * abs(cont.slip)


def test_walls_out_of_the_density_sum_leave_a_deficit_within_the_support_of_the_walls_only():
    """summation_fluid: on the lattice rho_a = rho0 (1 - the walls' share of the lattice sum of W):
    the particles farther than the support from both walls keep rho0 to rounding (the fluid sum
    is the whole lattice sum), the nearest layer loses the wall rows' share; `summation` (walls
    in the sum) gives the same rho0 - deficit structure the truncated sum leaves everywhere."""
    p_all, _, with_walls = make("U0M", h=1 / 10, L1=0.5, density="summation")
    _, _, fluid_only = make("U0M", h=1 / 10, L1=0.5, density="summation_fluid")
    x2, dx = fluid_only.fluid.x2, fluid_only.lat.dx
    reach = fluid_only.p.support * fluid_only.p.h  # the first wall row lies dx/2 beyond the wall line
    near = np.minimum(x2, 1.0 - x2) + dx / 2 < reach * (1 - 1e-9)  # the cutoff of the truncated kernel
    assert near.any() and (~near).any()
    deficit = 1.0 - fluid_only.rho / with_walls.rho
    first = np.isclose(x2, x2.min()) | np.isclose(x2, x2.max())
    assert np.all(deficit[first] > 0.3) and np.all(deficit[first] < 0.5), deficit[first]  # measured 0.359
    assert np.all(deficit[near] > 1e-12) and np.max(np.abs(deficit[~near])) < 1e-13


def test_fixed_wall_density_holds_the_walls_at_the_reference_state():
    """wall_density = fixed: p_w = p_bg and rho_w = rho0 at every evaluation, whatever the fluid
    does (Adami's walls follow the fluid's pressure); on the undisturbed lattice both are that."""
    _, _, fixed = make("ASM", wall_density="fixed", background_pressure=2.5)
    _, _, adami = make("ASM", background_pressure=2.5)
    for model in (fixed, adami):
        perturb(model, seed=3)
    assert np.all(fixed.wall_state[0] == 2.5) and np.all(fixed.wall_state[1] == fixed.rho0)
    assert np.max(np.abs(adami.wall_state[1] - adami.rho0)) > 1e-4 * adami.rho0


def test_fixed_wall_density_and_walls_out_of_the_sum_change_the_slip_by_what_they_change():
    """On the lattice the fluid stays near rho0 and p_bg, so Adami's walls are nearly the fixed
    ones: the same slip to 1e-4 of it (measured 6.9e-6 at t = 0.05 s: the compressible transient).
    Walls out of the density sum leave the near-wall particles a density deficit of ~0.36 rho0
    that pressure then acts on: the run records its state (it may diverge, and says so)."""
    p = RunParams(scheme="lagrangian", model="wcsph", extension="U0M", h=1 / 10, hdx=2, L1=0.3, t_max=0.05,
                  tol=1e-12, **PHYS)
    adami, fixed = sphcore.run(p), sphcore.run(p.replace(wall_density="fixed"))
    assert abs(fixed.slip - adami.slip) < 1e-4 * abs(adami.slip)
    fluid_only = sphcore.run(p.replace(density="summation_fluid"))
    assert fluid_only.stop_reason in ("t_max", "diverged") and np.isfinite(fluid_only.slip)
    assert fluid_only.rho_dev_max > 0.3  # the near-wall deficit


def test_the_wall_density_options_are_wcsph_options():
    with pytest.raises(ParameterError, match="wall_density"):
        sphcore.run(RunParams(scheme="lagrangian", model="particles", extension="U0M", h=0.1, hdx=2,
                              wall_density="fixed"))
    with pytest.raises(ParameterError, match="wall_density: unknown 'soft'"):
        RunParams(scheme="lagrangian", model="wcsph", extension="U0M", h=0.1, hdx=2, wall_density="soft")


# -- balances ---------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("ext, jitter", [("U0M", 0.0), ("ASM", 0.3), ("TAK", 0.0), ("ADAMI", 0.3), ("TAKC", 0.3)])
def test_momentum_changes_by_the_body_force_and_the_wall_forces_and_mass_is_kept(ext, jitter):
    """d/dt m sum u = N m g + the wall pairs' x1 forces (friction; pressure, ~1e-9 of it on the lattice):
    the fluid pairs cancel, to rounding (measured 1e-14 of the body force's impulse)."""
    p = RunParams(scheme="lagrangian", model="wcsph", extension=ext, h=1 / 20, hdx=2, L1=0.25, t_max=0.1, tol=1e-12,
                  jitter=jitter, seed=2, **PHYS)
    r = sphcore.run(p)
    a = r.extra_attrs
    impulse = a["impulse_body"] + a["impulse_wall_friction"] + a["impulse_wall_pressure"]
    assert a["impulse_body"] == pytest.approx(-p.gradp * a["L1_used"] * r.steps * r.dt, rel=1e-12)
    assert abs(a["momentum_change"] - impulse) < 1e-12 * a["impulse_body"]
    assert abs(a["impulse_wall_friction"]) > 0.5 * a["impulse_body"]  # the walls hold the flow back
    if jitter == 0.0:
        assert abs(a["impulse_wall_pressure"]) < 1e-6 * a["impulse_body"]
    n = r.extra_attrs["n_particles"]
    assert a["mass"] == pytest.approx(p.rho * n * p.dx ** 2, rel=1e-15)  # N m: no particle lost
    assert a["volume"] == pytest.approx(a["L1_used"], rel=1e-3)  # sum m/rho fills the channel


def test_renormalised_takeda_does_not_conserve_momentum():
    """TAKR divides every pair sum by Gamma_a: the fluid pairs no longer cancel."""
    p = RunParams(scheme="lagrangian", model="wcsph", extension="TAKR", h=1 / 20, hdx=2, L1=0.25, t_max=0.05,
                  tol=1e-12, **PHYS)
    a = sphcore.run(p).extra_attrs
    impulse = a["impulse_body"] + a["impulse_wall_friction"] + a["impulse_wall_pressure"]
    assert abs(a["momentum_change"] - impulse) > 1e-3 * a["impulse_body"]


# -- runs -----------------------------------------------------------------------------
@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 numba threads")
@pytest.mark.parametrize("ext, jitter, L1", [("ASM", 0.0, 0.3), ("ADAMI", 0.4, 0.3), ("TAK", 0.2, 0.3),
                                             ("U0M", 0.3, 1.0)])
def test_bitwise_identical_at_one_and_two_threads(ext, jitter, L1):
    """Also where the reductions over the particles split them in chunks (1600 particles: 3)."""
    from sphcore.schemes import particle_loops as lk

    p = RunParams(scheme="lagrangian", model="wcsph", extension=ext, h=1 / 20, hdx=2, L1=L1, t_max=0.02, tol=1e-12,
                  jitter=jitter, seed=5, snapshot_times=(0.01,), **PHYS)
    one, two = sphcore.run(p), sphcore.run(p.replace(threads=2))
    assert one.stop_reason == "t_max" and one.steps > 10
    assert L1 < 1 or lk.chunk_count(one.extra_attrs["n_particles"]) > 1
    for name in ("u", "lap", "u_std", "u_wall", "lap_wall", "u_wall_top", "lap_wall_top"):
        assert getattr(one, name).tobytes() == getattr(two, name).tobytes(), name
    for name in ("slip_bottom", "slip_top", "residual", "v_rms_rel", "rho_dev_max", "pairs"):
        assert getattr(one, name) == getattr(two, name), name
    assert one.extra_attrs["momentum_change"] == two.extra_attrs["momentum_change"]


def test_time_step_takes_the_acoustic_bound_when_it_is_the_smallest():
    p = RunParams(scheme="lagrangian", model="wcsph", extension="U0M", h=1 / 20, hdx=2, L1=0.25, t_max=1e-3,
                  c_sound_factor=400.0, **PHYS)
    r = sphcore.run(p)
    U, c0 = r.extra_attrs["velocity_scale"], r.extra_attrs["c0"]
    assert c0 == pytest.approx(400.0 * U) and U == pytest.approx(3.0 / (8 * 1.3))
    assert r.dt_bound == "cfl" and r.dt == pytest.approx(0.25 * p.h / (c0 + U))
    assert sphcore.run(p.replace(cfl=0.3)).dt == pytest.approx(1.2 * r.dt)


def test_the_wall_repulsion_bounds_the_time_step_where_it_is_stiffer_than_sound():
    """At cfl = 0.5 the repulsion's bound 0.9 * 2/omega, omega = sqrt(2 K) c0/(dx/2), is the smaller one;
    K = 4 halves it, and without the repulsion the acoustic bound is back."""
    p = RunParams(scheme="lagrangian", model="wcsph", extension="U0M", h=1 / 20, hdx=2, L1=0.25, t_max=1e-3,
                  c_sound_factor=400.0, cfl=0.5, **PHYS)
    r = sphcore.run(p)
    c0, dx = r.extra_attrs["c0"], p.dx
    assert r.dt_bound == "wall_force" and r.dt == pytest.approx(0.9 * 2 * (dx / 2) / (np.sqrt(2.0) * c0))
    assert sphcore.run(p.replace(wall_repulsion=4.0)).dt == pytest.approx(r.dt / 2)
    assert sphcore.run(p.replace(wall_repulsion=0.0)).dt_bound == "cfl"


def test_couette_takes_the_wall_speed_as_velocity_scale():
    p = RunParams(scheme="lagrangian", model="wcsph", extension="ADAMI", h=1 / 20, hdx=2, L1=0.25, t_max=0.05,
                  tol=1e-12, scene="couette", u_top=0.7, mu=1.3)
    r = sphcore.run(p)
    assert r.extra_attrs["velocity_scale"] == pytest.approx(0.7)
    assert np.max(np.abs(r.u[-1] - r.u_exact)) < 0.02 * 0.7 and r.v_rms_rel < 1e-4


# -- walls that hold, and a start that is a state (docs/schemes.md) ------------------------
def test_the_wall_repulsion_is_zero_on_the_lattice_and_pushes_a_particle_back_into_the_fluid():
    """On the lattice (first layer at d0 = dx/2) the rates with and without the repulsion agree to
    rounding; a particle moved to 0.1 dx from the bottom wall gets K c0^2/d0 (1 - 0.2)^2 more dv/dt, one near
    the top wall as much downwards."""
    _, _, on = make("ASM", **PHYS)
    _, _, off = make("ASM", wall_repulsion=0.0, **PHYS)
    assert np.max(np.abs(on.rates - off.rates)) <= 1e-14 * np.max(np.abs(off.rates))
    for model in (on, off):
        low, high = np.argmin(model.fluid.x2), np.argmax(model.fluid.x2)
        model.fluid.x2[low], model.fluid.x2[high] = 0.1 * model.lat.dx, 1.0 - 0.1 * model.lat.dx
        model.moved = True
        model.evaluate()  # sorts the particles by cell: both models alike
    assert on.fluid.ids.tobytes() == off.fluid.ids.tobytes()
    low, high = np.argmin(on.fluid.x2), np.argmax(on.fluid.x2)
    d0 = 0.5 * on.lat.dx
    push = on.c0 ** 2 / d0 * 0.8 ** 2
    assert on.rates[1, low] - off.rates[1, low] == pytest.approx(push, rel=1e-12)
    assert on.rates[1, high] - off.rates[1, high] == pytest.approx(-push, rel=1e-12)
    others = np.setdiff1d(np.arange(on.lat.n_particles), [low, high])
    assert np.max(np.abs(on.rates[:, others] - off.rates[:, others])) <= 1e-14 * np.max(np.abs(off.rates))


@pytest.mark.slow
@pytest.mark.parametrize("ext", ["U0M", "ASM", "TAK"])
def test_a_raw_disordered_start_runs_to_t_max_with_no_particle_across_a_wall(ext):
    """The paper's values, jitter 0.3 dx, L1 = 1, seeds 1-3 (which crossed a wall line at steps 346, 670
    and 545 without the repulsion): every run reaches t_max and v stays a small fraction of U."""
    for seed in (1, 2, 3):
        r = sphcore.run(RunParams(scheme="lagrangian", model="wcsph", extension=ext, h=1 / 10, hdx=2, jitter=0.3,
                                  seed=seed, L1=1.0, t_max=1.0, tol=1e-30))
        assert r.stop_reason == "t_max", (seed, r.extra_attrs.get("diverged_reason"))
        assert r.v_rms_rel < 0.1


@pytest.mark.slow
def test_particles_started_on_the_wall_lines_stay_inside():
    """Jitter 0.5 dx (particles start next to the wall lines), the stability report's case, and h = 1/20."""
    for ext in ("U0M", "ASM", "TAK"):
        r = sphcore.run(RunParams(scheme="lagrangian", model="wcsph", extension=ext, h=1 / 20, hdx=2, L1=0.25,
                                  jitter=0.5, seed=1, tol=1e-12, t_max=0.3))
        assert r.stop_reason == "t_max", (ext, r.extra_attrs.get("diverged_reason"))


def test_the_relaxed_start_is_a_packing_at_rest_shared_by_every_extension_and_model(tmp_path):
    """gradP = -3, mu = 1.3, jitter 0.3: the relaxation meets its criterion, the summation density's spread
    falls by more than 50 times, no particle is left within d0 = dx/2 of a wall, and U0M, ASM and the v = 0
    particles model start from the same particles; the run file says which start it had."""
    kw = dict(scheme="lagrangian", h=1 / 10, hdx=2, L1=0.5, jitter=0.3, seed=4, start="relaxed", **PHYS)
    kern = kernels.make("gaussian", 2, 3.0)
    lattices = []
    for ext, model in (("U0M", "wcsph"), ("ASM", "wcsph"), ("TAK", "particles")):
        p = RunParams(extension=ext, model=model, **kw)
        lattices.append(particles.build(p, kern, extensions.get(ext), scenes.from_params(p)))
    record = lattices[0].relaxation
    assert record["relax_converged"] == 1 and record["relax_last_move"] <= packing.TOLERANCE
    assert record["relax_rho_spread"] < record["relax_rho_spread_raw"] / 50
    x2 = lattices[0].fluid.x2
    assert np.min(np.minimum(x2, 1.0 - x2)) >= 0.5 * lattices[0].dx * 0.9
    raw = particles.build(RunParams(extension="U0M", model="wcsph", **{**kw, "start": "raw"}), kern,
                          extensions.get("U0M"), scenes.from_params(RunParams(extension="U0M", **kw)))
    assert np.max(np.abs(raw.fluid.x2 - x2)) > 0.05 * raw.dx  # it moved
    for lat in lattices[1:]:
        assert lat.fluid.x1.tobytes() == lattices[0].fluid.x1.tobytes()
        assert lat.fluid.x2.tobytes() == x2.tobytes() and lat.relaxation == record
    p = RunParams(extension="ASM", model="wcsph", t_max=0.02, **kw)
    ds = runio.read(runio.write(sphcore.run(p), tmp_path / "r.nc"))
    assert ds.attrs["start"] == "relaxed" and ds.attrs["relax_converged"] == 1


def test_a_crossing_says_which_wall_and_by_how_much_in_digits_that_survive_rounding():
    """x2 = 1.0003 printed to 6 digits reads as 'x2 = 1'; the distance past the line does not round away."""
    ids = np.array([7, 8, 9])
    assert wcsph.crossing(np.array([0.5, 1.0003, -2e-5]), ids, np.array([1, 2])) == \
        "particle 8 crossed the wall line x2 = 1 by 0.0003 m; 2 particles outside the channel"
    assert wcsph.crossing(np.array([-2e-5]), ids, np.array([0])) == "particle 7 crossed the wall line x2 = 0 by 2e-05 m"
    assert wcsph.crossing(np.array([0.0]), ids, np.array([0])) == "particle 7 reached the wall line x2 = 0"


def test_a_blow_up_stops_the_run_with_its_reason_and_nothing_non_finite(tmp_path):
    """dt at 4 times the acoustic bound (c0 dt/h = 1; the bound is binding: c0 = 40 U, c_visc 1) blows up;
    without the wall repulsion, jittered (0.5 dx) particles start on the wall lines and one crosses. Both
    runs end as diverged with the last finite state and a reason, and the file has no NaN."""
    p = RunParams(scheme="lagrangian", model="wcsph", extension="U0M", h=1 / 20, hdx=2, L1=0.25, t_max=0.5,
                  tol=1e-9, c_sound_factor=40.0, c_visc=1.0, cfl=1.0, wall_repulsion=0.0)
    stream = io.StringIO()
    r = sphcore.run(p, Progress(p.t_max, stream=stream))
    assert r.stop_reason == "diverged" and "stopped: diverged" in stream.getvalue() and r.dt_bound == "cfl"
    reason = r.extra_attrs["diverged_reason"]
    assert "holds no particle" in reason or "crossed the wall line" in reason, reason
    crossed = sphcore.run(RunParams(scheme="lagrangian", model="wcsph", extension="ASM", h=1 / 20, hdx=2, L1=0.25,
                                    t_max=0.5, tol=1e-9, jitter=0.5, seed=1, wall_repulsion=0.0))
    assert crossed.stop_reason == "diverged"
    assert re.search(r"crossed the wall line x2 = 1 by \d\.?\d*(e-\d+)? m", crossed.extra_attrs["diverged_reason"])
    for name in ("u", "lap", "u_std", "u_wall", "lap_wall", "u_wall_top", "lap_wall_top"):
        assert np.all(np.isfinite(getattr(r, name))), name
    assert np.isfinite(r.v_rms_rel) and np.isfinite(r.rho_dev_max)
    ds = runio.read(runio.write(r, tmp_path / "diverged.nc"))
    assert ds.attrs["stop_reason"] == "diverged" and ds.attrs["diverged_reason"] == reason
    assert float(ds["v_rms_rel"]) == r.v_rms_rel


def test_the_run_file_has_the_wcsph_scalars(tmp_path):
    p = RunParams(scheme="lagrangian", model="wcsph", extension="ASM", h=1 / 20, hdx=2, L1=0.25, t_max=0.01, **PHYS)
    ds = runio.read(runio.write(sphcore.run(p), tmp_path / "w.nc"))
    for name in ("v_rms_rel", "rho_dev_max"):
        assert ds[name].attrs["units"] == "1" and "wcsph" in ds[name].attrs["long_name"]
    assert ds.attrs["model"] == "wcsph" and ds.attrs["c_sound_factor"] == 10.0 and ds.attrs["density"] == "continuity"


# -- parameters -------------------------------------------------------------------------
@pytest.mark.parametrize("field, value, message", [
    ("c_sound_factor", 0.0, "^c_sound_factor: must be > 0"),
    ("background_pressure", -1.0, "^background_pressure: must be >= 0"),
    ("density", "lagrangian", "^density: unknown 'lagrangian'"),
    ("cfl", -0.1, "^cfl: must be > 0"),
    ("wall_repulsion", -1.0, "^wall_repulsion: must be >= 0"),
    ("start", "annealed", "^start: unknown 'annealed'"),
    ("start", "relaxed", "^start: relaxed relaxes a jittered packing"),
])
def test_bad_wcsph_parameters_are_one_line_errors(field, value, message):
    with pytest.raises(ParameterError, match=message):
        RunParams(scheme="lagrangian", model="wcsph", extension="ASM", h=1 / 10, hdx=2, **{field: value})


@pytest.mark.parametrize("field, value", [("c_sound_factor", 20.0), ("background_pressure", 1.0),
                                          ("density", "summation"), ("cfl", 0.1), ("wall_repulsion", 2.0)])
def test_wcsph_options_are_refused_by_the_other_models(field, value):
    for scheme, model in itertools.product(("lagrangian",), ("particles", "rows")):
        with pytest.raises(ParameterError, match=f"^{field}: not an option of the lagrangian {model} model"):
            RunParams(scheme=scheme, model=model, extension="ASM", h=1 / 10, hdx=2, **{field: value})


def test_a_scene_without_velocity_scale_is_refused():
    with pytest.raises(ParameterError, match="^c_sound_factor: the scene has no velocity scale"):
        RunParams(scheme="lagrangian", model="wcsph", extension="ASM", h=1 / 10, hdx=2, gradp=0.0)


# -- the parallel reductions (`particle_loops.chunk_count`) -------------------------------
def test_the_kick_adds_the_rates_and_sums_the_wall_forces_the_same_on_any_thread_count():
    """(u, v, rho) += dt/2 rates exactly as numpy adds them; the impulses gain dt/2 times the body
    force and the wall forces' sums (math.fsum's to rounding), bit for bit the same at 1 and 2 threads."""
    from sphcore.schemes import wcsph_loops as wk

    rng = np.random.default_rng(8)
    n = 7001
    state, rates, f_wall = rng.random((3, n)), rng.standard_normal((3, n)), rng.standard_normal((2, n))
    out = {}
    for threads in (1, 2):
        for density_too in (True, False):
            s, impulse = state.copy(), np.array([1.0, 2.0, 3.0])
            at_threads(threads, wk.kick, s[0], s[1], s[2], rates[0], rates[1], rates[2], 0.25, density_too, f_wall,
                       impulse, -4.0)
            out[threads, density_too] = s, impulse
    for density_too in (True, False):
        s, impulse = out[1, density_too]
        expected = state + 0.25 * rates
        if not density_too:
            expected[2] = state[2]
        assert np.array_equal(s, expected)
        np.testing.assert_allclose(impulse, [1.0 - 1.0, 2.0 + 0.25 * math.fsum(f_wall[0]),
                                             3.0 + 0.25 * math.fsum(f_wall[1])], rtol=1e-13)
        assert s.tobytes() == out[2, density_too][0].tobytes()
        assert impulse.tobytes() == out[2, density_too][1].tobytes()


@pytest.mark.parametrize("threads", [1, 2])
def test_within_finds_what_breaks_a_state_in_any_chunk(threads):
    """A particle out of the channel, a non-finite or too fast one, a non-positive density, or a layer
    with no particle, wherever it is, makes the state fail the per-step check."""
    from sphcore.schemes import wcsph_loops as wk

    rng = np.random.default_rng(9)
    n, n_rows = 6000, 30
    x2 = (np.arange(n) % n_rows + 0.5) / n_rows  # every layer held, in every chunk
    base = dict(x1=rng.random(n), x2=x2, u=rng.standard_normal(n), v=rng.standard_normal(n), rho=1.0 + 0 * x2)

    def ok(**changed):
        a = {k: v.copy() for k, v in base.items()}
        for k, (i, value) in changed.items():
            a[k][i] = value
        return at_threads(threads, wk.within, a["x1"], a["x2"], a["u"], a["v"], a["rho"], 10.0, n_rows)

    assert ok()
    for i in (0, 3001, n - 1):
        for change in (dict(x2=(i, 1.0)), dict(x2=(i, -1e-9)), dict(x1=(i, np.nan)), dict(u=(i, 11.0)),
                       dict(v=(i, -np.inf)), dict(rho=(i, 0.0))):
            assert not ok(**change), (i, change)
    empty = base["x2"].copy()
    empty[empty == empty[17]] = empty[18]  # layer 17 emptied, its particles moved to layer 18
    assert not at_threads(threads, wk.within, base["x1"], empty, base["u"], base["v"], base["rho"], 10.0, n_rows)
