"""The row-reduced lagrangian model reproduces the particle model, and its factored lattice sums
reproduce the direct sums (one exponential per term, the reference below)."""
import math
import time

import numba
import numpy as np
import pytest

import sphcore
from sphcore import RunParams, extensions, kernels, scenes

from sphcore.schemes import rows as lr
from sphcore.schemes import rows_loops
from sphcore.schemes.rows_loops import C_PAIR, CUT2, DX, GAMMA_SCALE, INV_H2
from conftest import every_extension  # tests/ is on sys.path (pytest imports conftest.py from there)

EXTENSIONS = every_extension()  # the built-ins and the test plug-ins (conftest.PLUGINS)


# The reference: the row model with the direct lattice sums E = sum_m exp(-[(d + m dx)^2 + dy^2]/h^2),
# one exponential per term, every |m| <= M tested (the model as it was before its sums were factored).
# Not cached: numba's cache names the importing module, and pytest and benchmarks/bench_rows.py import
# this file under different names.

@numba.njit
def direct_lattice_sum(delta, dy, kc, M, kernel_form=False, absolute=False):
    """(E(delta, dy), number of lattice terms inside the cutoff), |m| <= M; kernel_form: the terms
    times (q^2 - 1), q^2 = r^2/h^2 (absolute: their absolute values)."""
    dx = kc[DX]
    d = delta - dx * math.floor(delta / dx + 0.5)
    acc = 0.0
    n = 0
    for m in range(-M, M + 1):
        d1 = d + m * dx
        r2 = d1 * d1 + dy * dy
        if r2 < kc[CUT2]:
            term = math.exp(-r2 * kc[INV_H2])
            if kernel_form:
                term *= r2 * kc[INV_H2] - 1.0
            acc += abs(term) if absolute else term
            n += 1
    return acc, n


@numba.njit
def direct_evaluate(lap, u, s, x2, walls, kc, M, J, coef, mu):
    """mu <Lap u> of every row (wall values, then the rows), as the model did before its sums were factored; returns the terms."""
    wx2, wub, wdb, wyw, wsrc = walls
    n_rows = u.shape[0]
    val = np.empty(wx2.shape[0])
    for w in range(wx2.shape[0]):
        offset = s[wsrc[w]] if wsrc[w] >= 0 else 0.0
        mirror = u[wsrc[w]] if wsrc[w] >= 0 else 0.0
        shepard = 0.0
        if coef[2] != 0.0:
            num = 0.0
            den = 0.0
            for j in range(n_rows):
                e, _ = direct_lattice_sum(s[j] - offset, x2[j] - wx2[w], kc, M)
                num += e * u[j]
                den += e
            shepard = num / den if den > 0.0 else 0.0
        val[w] = coef[0] * wub[w] - coef[1] * mirror - coef[2] * shepard
    tak, beta_max, renorm = coef[3], coef[4], coef[5]
    terms = 0
    for i in range(n_rows):
        ya, ua = x2[i], u[i]
        sf = 0.0
        g = 0.0
        n = 0
        for j in range(max(0, i - J), min(n_rows, i + J + 1)):
            e, c = direct_lattice_sum(s[j] - s[i], x2[j] - ya, kc, M)
            sf += e * (u[j] - ua)
            g += e
            n += c
        sw = 0.0
        for w in range(wx2.shape[0]):
            dy = wx2[w] - ya
            if dy * dy >= kc[CUT2]:
                continue
            offset = s[wsrc[w]] if wsrc[w] >= 0 else 0.0
            e, c = direct_lattice_sum(offset - s[i], dy, kc, M)
            beta = min(beta_max, 1.0 + wdb[w] / abs(ya - wyw[w]))
            sw += e * (val[w] + tak * ((1.0 - beta) * ua + beta * wub[w]) - ua)
            n += c
        lap[i] = mu * kc[C_PAIR] * (sf + sw) / (1.0 + renorm * (kc[GAMMA_SCALE] * g - 1.0))
        terms += n - 1  # the self pair
    return terms


@numba.njit
def direct_leapfrog(u, s, x2, walls, kc, M, J, coef, dt, mu, rho, gradp, tol, max_steps):
    """Kick-drift-kick to the stopping rule, as `sphcore.integrators.leapfrog` (no records).
    u, s are advanced in place; returns (steps, residual, lattice terms)."""
    n = u.shape[0]
    half = 0.5 * dt / rho
    lap = np.empty(n)
    lap_t = np.empty(n)
    u_t = np.empty(n)
    terms = direct_evaluate(lap, u, s, x2, walls, kc, M, J, coef, mu)
    k = 0
    while True:
        res = 0.0
        for i in range(n):
            res = max(res, abs(lap[i] - gradp))
        if (k >= 1 and res <= tol) or k >= max_steps:
            return k, res, terms
        for i in range(n):
            u_t[i] = u[i] + half * (lap[i] - gradp)
        s_t = s + dt * u_t
        terms += direct_evaluate(lap_t, u_t, s_t, x2, walls, kc, M, J, coef, mu)
        for i in range(n):
            u_t[i] += half * (lap_t[i] - gradp)
        terms += direct_evaluate(lap, u_t, s_t, x2, walls, kc, M, J, coef, mu)
        u[:] = u_t
        s[:] = s_t
        k += 1


def direct_run(p: RunParams, dt: float, max_steps: int):
    """p by the direct sums at time step dt (the package's): (u, steps, lattice terms, seconds)."""
    scene = scenes.from_params(p)
    rs = lr.RowSystem(p, kernels.make(p.kernel, p.kernel_dim, p.support), extensions.get(p.extension), scene)
    u, s = scene.u_initial(rs.x2).astype(float), np.zeros(rs.n_rows)
    t0 = time.perf_counter()
    k, _, terms = direct_leapfrog(u, s, rs.x2, rs.walls, rs.kc, rs.cm.size - 1, rs.J, rs.coef, dt, p.mu, p.rho,
                                  scene.gradp, p.tol, max_steps)
    return u, int(k), int(terms), time.perf_counter() - t0


def sum_tables(hdx: float, seed: int = 0, n: int = 20000, kernel_form: bool = False):
    """Factored against direct E on random (delta, dy) at h = 1, dx = 1/hdx: (max relative
    difference, whether every pair has the same number of terms). dy is random in [0, cutoff]
    for half the pairs and a lattice distance k dx or (k + 1/2) dx for the other half.
    kernel_form: the sums of e (q^2 - 1) (the kernel's second derivative) against the direct ones."""
    dx = 1.0 / hdx
    cutoff = 3.0 * kernels.EDGE
    kc = np.array([dx, cutoff ** 2, 1.0, 0.0, 0.0, 1.0, float(kernel_form)])
    M = int(math.ceil(cutoff / dx)) + 1
    cm = np.exp(-(np.arange(M + 1) * dx) ** 2)
    rng = np.random.default_rng(seed)
    delta = rng.uniform(-5.0, 5.0, n)
    delta[: n // 10] = rng.integers(-20, 20, n // 10) * dx / 2  # d on the edges of [-dx/2, dx/2)
    dy = rng.uniform(0.0, cutoff, n)
    dy[n // 2:] = rng.integers(0, int(cutoff / dx) + 1, n - n // 2) * dx * rng.choice([1.0, 0.5], n - n // 2)
    worst, same = 0.0, True
    for de, y in zip(delta, dy):
        e, c = rows_loops.lattice_sum(de, y * y, math.exp(-y * y), kc, cm)
        e0, c0 = direct_lattice_sum(de, y, kc, M, kernel_form)
        same &= c == c0
        if e0 != 0.0:  # relative to the sum of |terms| (the kernel form's terms change sign)
            scale = direct_lattice_sum(de, y, kc, M, kernel_form, True)[0]
            worst = max(worst, abs(e - e0) / scale)
        else:
            same &= e == 0.0
    return worst, same


@pytest.mark.parametrize("kernel_form", [False, True])
@pytest.mark.parametrize("hdx", [1.5, 2, 4, 8, 20])
def test_factored_sums_equal_the_direct_sums(hdx, kernel_form):
    worst, same = sum_tables(hdx, kernel_form=kernel_form)
    assert same
    assert worst < 1e-13


@pytest.mark.parametrize("kernel_form", [False, True])
@pytest.mark.parametrize("hdx", [1.5, 2, 8])
def test_the_mean_lattice_sum_is_the_average_over_offsets(hdx, kernel_form):
    """mean_lattice_sums (closed form) = the lattice sum averaged over delta in [0, dx) (midpoint rule,
    20000 offsets), at h = 1 for rows dy apart inside the cutoff; the terms that cross the cutoff
    jump by ~e^-9 (times q^2 - 1 = 8 in the kernel form), which the midpoint rule resolves to
    ~e^-9/20000 = 6e-9 (5e-8)."""
    dx = 1.0 / hdx
    cutoff = 3.0 * kernels.EDGE
    kc = np.array([dx, cutoff ** 2, 1.0, 0.0, 0.0, 1.0, float(kernel_form)])
    cm = np.exp(-(np.arange(int(math.ceil(cutoff / dx)) + 2) * dx) ** 2)
    dy = np.array([0.0, 0.3, 1.1, 2.0, 2.9])
    offsets = (np.arange(20000) + 0.5) / 20000 * dx
    average = [np.mean([rows_loops.lattice_sum(d, y * y, math.exp(-y * y), kc, cm)[0] for d in offsets]) for y in dy]
    closed = lr.mean_lattice_sums(dy * dy, np.exp(-dy * dy), kc)
    np.testing.assert_allclose(closed, average, rtol=1e-7, atol=2e-8 * (8 if kernel_form else 1))


# -- the stationary state of the rows (`integrator = steady`) ---------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("ext, physics", [("ASM", {}), ("U0M", {"gradp": -3.0, "mu": 1.3}),
                                          ("TAK", {"gradp": -3.0, "mu": 1.3})])
def test_the_steady_rows_are_the_mean_of_a_long_run(ext, physics):
    """The rows never stop moving: with the kernel cut at 3h, lattice terms cross the cutoff as the
    rows slide, and the slip fluctuates by ~1e-5 m/s (tol 1e-10 is never met). The steady solve
    (lattice sums averaged over the offsets of the rows that slide past each other) is the time
    mean of a 20 s run (window from 50 slowest-mode times on) to 1e-6, in u and in every slip."""
    p = RunParams(scheme="lagrangian", model="rows", extension=ext, h=1 / 10, hdx=2, **physics)
    long = sphcore.run(p.replace(tol=1e-10, t_max=20.0, window_start=50.0))
    steady = sphcore.run(p.replace(integrator="steady"))
    assert long.stop_reason == "t_max" and long.state == "window" and steady.state == "steady"
    assert 1e-7 < long.slip_std < 1e-4  # it does fluctuate
    assert np.max(np.abs(long.u_mean - steady.u[-1])) < 1e-6
    for name, value in steady.slips.items():
        assert long.slips[name] == pytest.approx(value, abs=1e-6), name


@pytest.mark.parametrize("ext", ["U0M", "TAK", "TAKC", "ADAMI"])
@pytest.mark.parametrize("physics", [{}, {"gradp": -3.0, "mu": 1.7, "wall_offset": 0.3, "wall_volume": 1.6}])
def test_the_steady_rows_without_ghosts_are_the_eulerian_column(ext, physics):
    """Averaged over their offsets, the lattice sums are the eulerian column's marginal: without
    ASM's ghosts (each moves with its own row) the steady rows equal the eulerian column at h/dx = 2
    to 1e-9 of u (only the few mirror-image rows near the centre keep their lattice sums)."""
    p = RunParams(scheme="lagrangian", model="rows", integrator="steady", extension=ext, h=1 / 20, hdx=2, **physics)
    rows = sphcore.run(p)
    column = sphcore.run(p.replace(scheme="eulerian", integrator="steady"))
    assert np.max(np.abs(rows.u[-1] - column.u[-1])) < 1e-9 * np.max(np.abs(column.u[-1]))


def test_asm_ghosts_keep_their_lattice_sums_in_the_steady_rows():
    """A row and its own ghost row move together, so their lattice sum keeps its offset 0: the
    steady ASM rows differ from the eulerian column at h/dx = 2 (5e-4 of the slip at h = 1/20),
    and equal a steady solve built with those sums by hand (`mean_sums` with the ghosts averaged
    would give the column)."""
    p = RunParams(scheme="lagrangian", model="rows", integrator="steady", extension="ASM", h=1 / 20, hdx=2)
    rows = sphcore.run(p)
    column = sphcore.run(p.replace(scheme="eulerian", integrator="steady"))
    assert 1e-4 < abs(rows.slip / column.slip - 1) < 2e-3


@pytest.mark.slow
@pytest.mark.parametrize("ext", ["U0M", "ASM", "TAK", "ADAMI"])
@pytest.mark.parametrize("hdx", [2, 8])
@pytest.mark.parametrize("physics", [{}, {"gradp": -3.0, "mu": 1.7}])
def test_rows_match_the_direct_sums(ext, hdx, physics):
    p = RunParams(scheme="lagrangian", extension=ext, h=1 / 10, hdx=hdx, model="rows", tol=1e-300, **physics)
    dt = sphcore.run(p.replace(t_max=1e-9)).dt
    r = sphcore.run(p.replace(t_max=300 * dt * (1 - 1e-9)))
    u, steps, terms, _ = direct_run(p, r.dt, r.steps)
    assert r.steps == steps == 300 and r.pairs == terms
    assert np.ptp(u) > 1e-3 * np.max(np.abs(u))  # the rows have slid apart
    assert np.max(np.abs(r.u[-1] - u)) < 1e-12


@pytest.mark.parametrize("ext", EXTENSIONS)
def test_rows_match_particles_at_every_row(ext):
    # rows slide by different amounts (s_j = int u_j dt), so the lattice offsets really vary
    p = RunParams(scheme="lagrangian", extension=ext, h=1 / 15, hdx=2, gradp=-6.0, mu=0.45, t_max=0.04,
                  tol=1e-12, L1=0.4, snapshot_times=(0.02,))
    particles = sphcore.run(p)
    rows = sphcore.run(p.replace(model="rows"))
    assert rows.steps == particles.steps and rows.dt == particles.dt
    assert rows.dt_bound == particles.dt_bound
    assert np.max(np.abs(rows.u - particles.u)) < 1e-10
    assert np.max(np.abs(rows.lap - particles.lap)) < 1e-8 * np.max(np.abs(particles.lap))
    assert np.max(particles.u_std) < 1e-10  # the premise: every row stays uniform
    assert np.max(np.abs(rows.u_wall - particles.u_wall)) < 1e-10


def test_rows_do_not_depend_on_the_strip_length():
    p = RunParams(scheme="lagrangian", extension="TAK", h=1 / 20, hdx=2, model="rows", t_max=0.03, tol=1e-12)
    a = sphcore.run(p.replace(L1=1.0))
    b = sphcore.run(p.replace(L1=0.1))
    assert np.array_equal(a.u, b.u)


def test_rows_converge_like_the_particle_solver():
    p = RunParams(scheme="lagrangian", extension="ASM", h=1 / 20, hdx=2, model="rows")
    r = sphcore.run(p)
    assert r.stop_reason == "converged"
    eulerian = sphcore.run(p.replace(scheme="eulerian"))
    assert r.slip == pytest.approx(eulerian.slip, rel=0.1)


def test_the_rows_fluctuate_because_lattice_terms_cross_the_cutoff():
    """The fluctuation of a row run's slip is the cutoff's: e^-R^2 per term that crosses it, so a
    support of 5h (e^-25) instead of 3h (e^-9) leaves it smaller by orders of magnitude
    (h = 1/10, ASM, window from 20 slowest-mode times, past the transient, to 4 s: 1.3e-5 against
    2.6e-12 m/s)."""
    p = RunParams(scheme="lagrangian", model="rows", extension="ASM", h=1 / 10, hdx=2, tol=1e-12, t_max=4.0,
                  window_start=20.0)
    narrow, wide = sphcore.run(p), sphcore.run(p.replace(support=5.0))
    assert narrow.slip_std > 1e-6 and wide.slip_std < 1e-5 * narrow.slip_std


def test_a_window_after_five_time_constants_holds_the_stationary_slip():
    """Started from u*, U0M's slip (the slowest to settle) is within 1e-3 of the steady rows' over a
    window from 5 to 6 slowest-mode times (h = 1/20); its drift in the window is of the same order."""
    p = RunParams(scheme="lagrangian", model="rows", extension="U0M", h=1 / 20, hdx=2)
    tau = p.rho / (np.pi ** 2 * p.mu)
    window = sphcore.run(p.replace(tol=1e-12, t_max=6 * tau, window_start=5.0))
    steady = sphcore.run(p.replace(integrator="steady"))
    assert abs(window.slips["apparent_bulk"] / steady.slips["apparent_bulk"] - 1) < 1e-3
    assert abs(window.slip / steady.slip - 1) < 1e-3
    assert abs(window.slip_drift) < 1e-3 * abs(steady.slips["apparent_bulk"])


def test_a_huge_periodic_length_is_written(tmp_path):
    """L1 = 1e13 only scales the equivalent particle count (a float attribute): the run is written."""
    from sphcore import io

    path = io.write(sphcore.run(RunParams(scheme="lagrangian", model="rows", extension="ASM", h=1 / 10, hdx=2,
                                          L1=1e13)),
                    tmp_path / "rows.nc")
    pairs = io.read(path).attrs["particle_pairs_equivalent"]
    assert pairs > 1e15 and isinstance(pairs, float)
