"""The 2D lagrangian scheme (paper sec. VII): its Laplacian, walls, stepping and measurements.

Most checks use gradP = -3, mu = 1.3 (not the paper's values) so nothing hides
behind the defaults.
"""
import io

import numba
import numpy as np
import pytest

import sphcore
from sphcore import ParameterError, RunParams, extensions, kernels, scenes
from sphcore.progress import Progress
from sphcore.schemes import eulerian
from sphcore.schemes import particles as lg
from conftest import at_threads, every_extension  # tests/ is on sys.path (pytest imports conftest.py from there)

EXTENSIONS = every_extension()  # the built-ins and the test plug-ins (conftest.PLUGINS)
PHYS = dict(gradp=-3.0, mu=1.3)


def setup(ext="ASM", h=1 / 20, **kw):
    p = RunParams(scheme="lagrangian", extension=ext, h=h, hdx=kw.pop("hdx", 2.0), **{**PHYS, **kw})
    kernel = kernels.make(p.kernel, p.kernel_dim, p.support)
    scene = scenes.from_params(p)
    return p, kernel, extensions.get(ext), scene, lg.build(p, kernel, extensions.get(ext), scene)


def row_mean(lat, values):
    """values are in lattice order (id = j*M1 + i)."""
    return values.reshape(lat.n_rows, lat.m1).mean(axis=1)


def sheared_state(lat, seed=0, noise=0.05):
    """Rows shifted by random fractions of dx; u = u0 plus per-particle noise."""
    rng = np.random.default_rng(seed)
    row = np.arange(lat.n_particles) // lat.m1
    x1 = (np.arange(lat.n_particles) % lat.m1 + 0.5) * lat.dx + rng.random(lat.n_rows)[row] * lat.dx
    u = lat.fluid.u + noise * rng.standard_normal(lat.n_particles)
    return x1, u


def brute_laplacian(p, kernel, ext, scene, lat, x1, u):
    """mu <Lap u> by all pairs and all periodic images, from kernel.F / kernel.W (eq. 3)."""
    h, dx, P, R = p.h, lat.dx, lat.grid.period, kernel.support
    x2 = lat.x2_layers[np.arange(lat.n_particles) // lat.m1]
    images = np.arange(-int(np.ceil(R * h / P)) - 1, int(np.ceil(R * h / P)) + 2) * P

    def q_to(xs1, xs2, xa1, xa2):  # (targets, sources, images) distances / h
        d1 = xs1[None, :, None] + images[None, None, :] - xa1[:, None, None]
        return np.hypot(d1, xs2[None, :, None] - xa2[:, None, None]) / h

    q = q_to(x1, x2, x1, x2)
    F = kernel.F(q)
    F[np.arange(len(x1)), np.arange(len(x1)), images.size // 2] = 0.0  # no self pair
    S = np.einsum("abm,ab->a", F, u[None, :] - u[:, None])
    gamma = dx * dx / h ** 2 * kernel.W(q).sum(axis=(1, 2))
    n_w = lat.layout.n_w
    if ext.wall_points == "mirror":
        src = np.nonzero(np.arange(lat.n_particles) // lat.m1 < n_w)[0]
        top = np.nonzero(np.arange(lat.n_particles) // lat.m1 >= lat.n_rows - n_w)[0]
        wx1, wx2 = np.r_[x1[src], x1[top]], np.r_[-x2[src], 2.0 - x2[top]]
        u_mirror = np.r_[u[src], u[top]]
    else:
        wx1 = np.tile((np.arange(lat.m1) + 0.5) * dx, 2 * n_w)
        depth = np.repeat((np.arange(n_w) + 0.5) * dx, lat.m1)
        wx2 = np.r_[-depth, 1.0 + depth]
        u_mirror = np.zeros(wx1.size)
    bottom = wx2 < 0
    ub = np.where(bottom, scene.u_bottom, scene.u_top)
    db = np.where(bottom, -wx2, wx2 - 1.0)
    Wf = kernel.W(q_to(x1, x2, wx1, wx2)).sum(axis=2)  # (walls, fluid): Shepard weights
    with np.errstate(invalid="ignore"):
        shepard = np.nan_to_num(Wf @ u / Wf.sum(axis=1))
    Fw = kernel.F(q_to(wx1, wx2, x1, x2)).sum(axis=2)  # (fluid, walls)
    d_a = np.where(bottom[None, :], x2[:, None], 1.0 - x2[:, None])
    beta = np.minimum(ext.beta_max, 1.0 + db[None, :] / d_a)
    u_b = (ext.k_wall * ub - ext.k_mirror * u_mirror - ext.k_shepard * shepard)[None, :] \
        + ext.takeda * ((1.0 - beta) * u[:, None] + beta * ub[None, :])
    S += np.sum(Fw * (u_b - u[:, None]), axis=1)
    lap = p.mu * 2.0 / h ** 2 * dx * dx / h ** 2 * S
    return lap / gamma if ext.renormalise else lap


# -- the Laplacian ------------------------------------------------------------------
@pytest.mark.parametrize("ext", EXTENSIONS)
def test_pair_loop_equals_all_pairs_brute_force(ext):
    """Sheared rows, per-particle noise, a strip narrower than the kernel (8 dx < 2 R h)."""
    for L1 in (1.0, 8 / 20):
        p, kernel, e, scene, lat = setup(ext, h=1 / 10, L1=L1)
        x1, u = sheared_state(lat)
        lap, _ = lg.laplacian(lat, x1, u, p.mu)
        ref = brute_laplacian(p, kernel, e, scene, lat, np.mod(x1, lat.grid.period), u)
        assert np.max(np.abs(lap - ref)) <= 1e-12 * np.max(np.abs(ref)), (ext, L1)


@pytest.mark.parametrize("support, tol", [(3.0, 1e-3), (5.0, 1e-8)])
@pytest.mark.parametrize("ext", EXTENSIONS)
def test_row_average_laplacian_at_t0_equals_eulerian(ext, support, tol):
    """max over rows |row mean of the 2D mu<Lap u> - eulerian mu<Lap u>| / max |eulerian|.

    The eulerian scheme integrates x1 out exactly (1D marginal of the 2D kernel);
    the lattice sums it at spacing dx = h/2: the Gaussian's lattice sum is exact to
    exp(-4 pi^2), what remains is the truncation edge, ~e^{-R^2}.
    """
    p, kernel, e, scene, lat = setup(ext, support=support)
    lap, _ = lg.laplacian(lat, lat.fluid.x1, lat.fluid.u, p.mu)
    op = eulerian.build(p.replace(scheme="eulerian", integrator="euler"), kernel, e, scene)
    ref = p.mu * op.apply(scene.u_initial(op.x2))
    assert np.allclose(op.x2, lat.x2_layers)
    err = np.max(np.abs(row_mean(lat, lap) - ref)) / np.max(np.abs(ref))
    assert err < tol


@pytest.mark.parametrize("ext", ["ASM", "TAK", "ADAMI"])
def test_a_one_column_strip_is_the_periodic_lattice(ext):
    """M1 = 1 (one particle per row) reproduces the L1 = 1 Laplacian of a sheared state."""
    p, kernel, e, scene, wide = setup(ext)
    narrow = lg.build(p.replace(L1=p.dx), kernel, e, scene)
    assert narrow.m1 == 1 and narrow.grid.K1 > 1
    rng = np.random.default_rng(3)
    shift, u_row = rng.random(narrow.n_rows) * p.dx, scene.u_initial(narrow.x2_layers) + 0.1 * rng.random(narrow.n_rows)
    lap_n, _ = lg.laplacian(narrow, 0.5 * p.dx + shift, u_row, p.mu)
    x1 = wide.fluid.x1 + np.repeat(shift, wide.m1)
    lap_w, _ = lg.laplacian(wide, x1, np.repeat(u_row, wide.m1), p.mu)
    assert np.max(np.abs(lap_w.reshape(wide.n_rows, -1) - lap_n[:, None])) < 1e-11 * np.max(np.abs(lap_n))


def test_gershgorin_bounds_the_spectrum_and_tak_is_stiffer():
    radii = {}
    for ext in ("U0M", "ASM", "TAK", "ADAMI"):
        p, kernel, e, scene, lat = setup(ext, h=1 / 10, L1=0.2)
        G = lg.gershgorin(lat)
        x1 = lat.fluid.x1
        base, _ = lg.laplacian(lat, x1, np.zeros(lat.n_particles), 1.0)
        A = np.stack([lg.laplacian(lat, x1, col, 1.0)[0] - base for col in np.eye(lat.n_particles)], axis=1)
        assert np.max(np.abs(np.linalg.eigvals(A))) <= G * (1 + 1e-12)
        assert np.max(np.abs(A).sum(axis=1)) <= G * (1 + 1e-12)
        radii[ext] = G
    assert radii["TAK"] > 1.1 * radii["U0M"]  # d_b/d_a (docs/measurements.md)


# -- runs ---------------------------------------------------------------------------
def assert_same_bits(a, b):
    for name in ("u", "lap", "u_std", "t", "t_wall", "u_wall", "lap_wall", "u_wall_top", "lap_wall_top"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape and x.tobytes() == y.tobytes(), name
    for name in ("slip_bottom", "slip_top", "residual", "steps", "pairs", "dt", "stop_reason"):
        assert getattr(a, name) == getattr(b, name), name


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 numba threads")
@pytest.mark.parametrize("ext, h, t_max", [("ASM", 1 / 30, 0.006), ("ADAMI", 1 / 20, 0.01), ("TAK", 1 / 20, 0.01)])
def test_bitwise_identical_at_one_and_two_threads(ext, h, t_max):
    p = RunParams(scheme="lagrangian", extension=ext, h=h, hdx=2, t_max=t_max, tol=1e-9,
                  snapshot_times=(t_max / 2,), **PHYS)
    one, two = sphcore.run(p), sphcore.run(p.replace(threads=2))
    assert one.stop_reason == "t_max" and one.steps > 10
    assert_same_bits(one, two)


@pytest.mark.slow
@pytest.mark.parametrize("ext", ["ASM", "U0M"])
def test_slip_against_eulerian_and_narrow_strip(ext):
    """ASM: within 10% of the eulerian slip at the same h/dx = 2 (sec. VII: "almost negligible").

    U0M: the paper reports a larger 2D slip. Here (v = 0, so rows slide rigidly,
    and the Gaussian lattice sum at h/dx = 2 does not depend on the rows' offset)
    the 2D slip equals the eulerian one to 1e-4: the paper's increase is not
    reproduced by this model. A strip L1 = 0.25 agrees with L1 = 1 to 2%.
    """
    p = RunParams(scheme="lagrangian", extension=ext, h=1 / 20, hdx=2)
    wide = sphcore.run(p)
    narrow = sphcore.run(p.replace(L1=0.25))
    euler = sphcore.run(p.replace(scheme="eulerian", integrator="euler"))
    for r in (wide, narrow, euler):
        assert r.stop_reason == "converged"
    rel = abs(wide.slip - euler.slip) / euler.slip
    assert rel < (0.1 if ext == "ASM" else 1e-4)
    assert abs(narrow.slip - wide.slip) < 0.02 * abs(wide.slip)
    assert narrow.extra_attrs["L1_used"] == 0.25 and wide.extra_attrs["n_particles"] == 40 * 40


def test_tak_converges_without_divergence():
    r = sphcore.run(RunParams(scheme="lagrangian", extension="TAK", h=1 / 20, hdx=2))
    assert r.stop_reason == "converged" and r.residual <= r.params.tol
    assert np.all(np.isfinite(r.u)) and abs(r.slip) < 0.05


def test_operator_bound_keeps_tak_stable_and_divergence_keeps_the_last_finite_state():
    p = RunParams(scheme="lagrangian", extension="TAK", h=1 / 10, hdx=2, L1=0.2, c_visc=10.0, c_force=10.0,
                  t_max=0.2, **PHYS)
    safe = sphcore.run(p)
    assert safe.dt_bound == "operator" and safe.stop_reason in ("converged", "t_max")
    wild = sphcore.run(p.replace(stability_bound=False, t_max=3.0))
    assert wild.dt > 2 * safe.dt and wild.stop_reason == "diverged"
    for name in ("u", "lap", "u_std", "u_wall", "lap_wall", "u_wall_top", "lap_wall_top"):
        assert np.all(np.isfinite(getattr(wild, name))), name
    assert np.isfinite(wild.slip) and np.isfinite(wild.residual)


def test_result_record():
    stream = io.StringIO()
    p = RunParams(scheme="lagrangian", extension="ADAMI", h=1 / 20, hdx=2, L1=0.25, t_max=0.05, tol=1e-12,
                  snapshot_times=(0.01,), scene="couette", u_top=0.7, **PHYS)
    r = sphcore.run(p, Progress(p.t_max, stream=stream))
    assert "stopped: t_max" in stream.getvalue()
    assert r.t[0] == 0.0 and r.t[1] == pytest.approx(0.01, abs=r.dt) and r.t[-1] == pytest.approx(r.steps * r.dt)
    assert r.u.shape == r.lap.shape == r.u_std.shape == (3, 40)
    assert np.allclose(r.u[0], 0.7 * r.x2) and np.allclose(r.u_exact, 0.7 * r.x2)
    assert np.max(r.u_std) < 1e-12  # rows stay uniform: every particle of a row sees the same neighbours
    assert r.t_wall[0] == 0.0 and r.t_wall[-1] == pytest.approx(r.steps * r.dt) and len(r.t_wall) == r.steps + 1
    assert r.u_wall[-1] - 0.0 == pytest.approx(r.slip_bottom)
    assert r.u_wall_top[-1] - 0.7 == pytest.approx(r.slip_top)
    assert r.lap_wall[0] == r.lap[0, 0] and r.lap_wall_top[0] == r.lap[0, -1]
    assert isinstance(r.pairs, int) and r.pairs > 2 * r.steps * r.extra_attrs["n_particles"]
    assert r.wall_time_s > 0 and r.extra_attrs["dt_operator"] > 0
    assert "dt_force" not in r.extra_attrs  # no force here (couette): the bound does not apply
    assert r.dt == min(r.extra_attrs[f"dt_{k}"] for k in ("viscous", "operator"))


def test_two_dimensional_kernel_is_required():
    with pytest.raises(sphcore.ParameterError, match="kernel_dim"):
        sphcore.run(RunParams(scheme="lagrangian", extension="ASM", h=1 / 20, hdx=2, kernel_dim=1))


def test_jittered_particles_stay_in_the_fluid_and_in_their_layers():
    p = RunParams(scheme="lagrangian", extension="U0M", h=1 / 10, hdx=2, L1=0.5, jitter=0.5, seed=3)
    lat = lg.build(p, kernels.make(), extensions.get("U0M"), scenes.from_params(p))
    x1, x2 = lat.fluid.x1, lat.fluid.x2
    assert np.all((x2 > 0) & (x2 < 1)) and np.all((x1 >= 0) & (x1 < lat.grid.period))
    rows = lat.fluid.ids // lat.m1
    assert np.max(np.abs(x2 - (rows + 0.5) * p.dx)) <= 0.5 * p.dx  # by up to jitter dx
    assert np.max(np.abs(x2 - (rows + 0.5) * p.dx)) > 0.4 * p.dx
    again = lg.build(p, kernels.make(), extensions.get("U0M"), scenes.from_params(p))
    assert np.array_equal(again.fluid.x2, x2)  # the seed fixes the positions
    other = lg.build(p.replace(seed=4), kernels.make(), extensions.get("U0M"), scenes.from_params(p))
    assert not np.array_equal(other.fluid.x2, x2)


def test_jitter_is_refused_where_it_has_no_meaning():
    with pytest.raises(ParameterError, match="^jitter: not an option of the lagrangian rows model"):
        RunParams(scheme="lagrangian", extension="ASM", h=1 / 10, hdx=2, model="rows", jitter=0.1)
    with pytest.raises(ParameterError, match="^jitter: must lie in"):
        RunParams(scheme="lagrangian", extension="ASM", h=1 / 10, hdx=2, jitter=0.7)
    with pytest.raises(ParameterError, match="^regulariser: not an option of the eulerian"):
        RunParams(scheme="eulerian", extension="ASM", h=1 / 10, hdx=2, regulariser=0.01)


@pytest.mark.slow
def test_jittered_slip_fluctuates_stays_bounded_and_converges_with_h():
    """Off the lattice (jitter 0.1 dx, gradp -3, mu 1.7, rho 1.3) the slip is a time series; its mean
    over a window from 2 slowest-mode times (0.155 s) to 0.3 s, averaged over three seeds, falls like
    h^2 for ASM (eq. 32): order 1.9 - 2.1 over 1/10 ... 1/20."""
    hs = [1 / 10, 1 / 15, 1 / 20]
    means = []
    for h in hs:
        runs = [sphcore.run(RunParams(scheme="lagrangian", extension="ASM", h=h, hdx=2, L1=0.2, jitter=0.1, seed=s,
                                      gradp=-3.0, mu=1.7, rho=1.3, t_max=0.3, tol=1e-12, window_start=2.0))
                for s in range(3)]
        for r in runs:
            assert r.stop_reason == "t_max" and r.state == "window" and np.all(np.isfinite(r.u))
            assert np.max(np.abs(r.u - r.u_exact)) < 0.05 * np.max(r.u_exact)
            assert 0 < r.slip_std < 0.2 * abs(r.slip) and np.max(r.u_std) > 1e-4  # it fluctuates
        means.append(np.mean([r.slip for r in runs]))
    order = np.polyfit(np.log(hs), np.log(means), 1)[0]
    assert 1.8 < order < 2.2, order


def test_the_regulariser_weakens_the_wall_friction():
    """Morris's r^2/(r^2 + 0.01 h^2) lowers every pair weight a little: the U0M slip grows."""
    p = RunParams(scheme="lagrangian", extension="U0M", h=1 / 10, hdx=2, L1=0.2, gradp=-3.0, mu=1.7)
    plain, morris = sphcore.run(p), sphcore.run(p.replace(regulariser=0.01))
    assert morris.slip > plain.slip and morris.slip == pytest.approx(plain.slip, rel=0.05)


# -- the parallel reductions: chunks fixed by the particle count --------------------------
@pytest.mark.parametrize("n", [1, 511, 512, 5000, 10007, 200_001])
def test_chunks_tile_the_particles_in_order(n):
    from sphcore.schemes import particle_loops as lk

    chunks = lk.chunk_count(n)
    bounds = [lk.chunk_range(c, n, chunks) for c in range(chunks)]
    assert 1 <= chunks <= lk.CHUNKS_MAX and bounds[0][0] == 0 and bounds[-1][1] == n
    assert all(end == first for (_, end), (first, _) in zip(bounds, bounds[1:]))
    sizes = [end - first for first, end in bounds]
    assert max(sizes) - min(sizes) <= 1 and (n < lk.CHUNK_MIN or min(sizes) >= lk.CHUNK_MIN)


def scattered_fluid(n, seed=3):
    """n particles at random (x1, x2), a few beyond the walls (the outer layers take them), with u."""
    from sphcore.schemes.particle_data import Fluid

    rng = np.random.default_rng(seed)
    x2 = rng.uniform(-0.01, 1.01, n)
    return Fluid(rng.uniform(0.0, 1.0, n), x2, 0.4 * x2 * (1 - x2) + 0.01 * rng.standard_normal(n),
                 np.arange(n)), rng


@pytest.mark.parametrize("n, n_layers", [(10007, 37), (700, 5)])
def test_measure_is_the_layer_statistics_and_the_same_on_any_thread_count(n, n_layers):
    """Layer velocity (u* at the centre plus the mean deviation), mean Laplacian, std of u - u* and
    both residuals against numpy's; bit for bit the same at 1 and 2 threads."""
    from sphcore.schemes import particle_loops as lk

    fluid, rng = scattered_fluid(n)
    lap, rho = rng.standard_normal(n), rng.uniform(0.5, 2.0, n)
    exact = np.array([0.7, -0.2, 0.3])  # u* = 0.7 x (1 - x) - 0.2 + 0.5 x
    layer = np.clip((fluid.x2 * n_layers).astype(int), 0, n_layers - 1)

    def u_star(x):
        return exact[0] * x * (1 - x) + exact[1] + (exact[2] - exact[1]) * x

    dev = fluid.u - u_star(fluid.x2)
    count = np.bincount(layer, minlength=n_layers)
    mean = np.bincount(layer, dev, n_layers) / count
    centres = (np.arange(n_layers) + 0.5) / n_layers
    std = np.sqrt(np.bincount(layer, (dev - mean[layer]) ** 2, n_layers) / count)
    for rate, weight, shift, residual in ((lap, lap[:0], -3.0, np.max(np.abs(lap + 3.0))),
                                          (lap, rho, 0.0, np.max(np.abs(rho * lap)))):
        one = at_threads(1, lk.measure, fluid, lap, exact, n_layers, rate, weight, shift)
        two = at_threads(2, lk.measure, fluid, lap, exact, n_layers, rate, weight, shift)
        np.testing.assert_allclose(one[0], u_star(centres) + mean, rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(one[1], np.bincount(layer, lap, n_layers) / count, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(one[2], std, rtol=1e-12)
        assert one[3] == residual
        assert all(np.asarray(a).tobytes() == np.asarray(b).tobytes() for a, b in zip(one, two))


def test_displacement_bound_is_the_range_formula_on_any_thread_count():
    from sphcore.schemes import particle_loops as lk

    rng = np.random.default_rng(4)
    x1_ref, x2_ref = rng.random(9001), rng.random(9001)
    d1, d2 = 1e-3 * rng.standard_normal(9001), 1e-3 * rng.standard_normal(9001)
    d1[7777] = 0.05  # the largest move, in a late chunk
    pair = np.hypot(np.ptp(np.append(d1, 0.0)), np.ptp(np.append(d2, 0.0)))
    wall = np.sqrt(np.max(d1 ** 2 + d2 ** 2))
    for mirror, expected in ((False, max(pair, wall)), (True, max(pair, 2 * wall))):
        args = (x1_ref + d1, x2_ref + d2, x1_ref, x2_ref, mirror)
        assert at_threads(1, lk.displacement_bound, *args) == at_threads(2, lk.displacement_bound, *args)
        assert at_threads(2, lk.displacement_bound, *args) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("where", [0, 4321, 9999])
@pytest.mark.parametrize("bad", [np.nan, np.inf, -2.0])
def test_bounded_finds_a_bad_velocity_in_any_chunk(where, bad):
    from sphcore.schemes import particle_loops as lk

    u = np.linspace(-1.0, 1.0, 10000)
    assert at_threads(2, lk.bounded, u, 1.0) and at_threads(1, lk.bounded, u, 1.0)
    u[where] = bad
    assert not at_threads(2, lk.bounded, u, 1.5) and not at_threads(1, lk.bounded, u, 1.5)
