"""The particle step's fast path (Verlet list with a skin, each fluid pair once) against the step
it replaced (benchmarks/previous_step.py: 8f25100's tables of every ordered pair after every drift).

Most checks use gradP = -3, mu = 1.3 (not the paper's values) so nothing hides behind the defaults.
"""
import sys
from pathlib import Path

import numba
import numpy as np
import pytest

from sphcore import RunParams, extensions, integrators, kernels, scenes, scratch, slip
from sphcore.schemes import particle_loops as lk
from sphcore.schemes import particles as lg
from sphcore.schemes import wcsph
from sphcore.schemes import wcsph_loops as wk

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the benchmarks package, beside sphcore
from benchmarks import previous_step  # noqa: E402
from benchmarks.bench_particles import steps as leapfrog  # noqa: E402  the `leapfrog` integrator's primitives

PHYS = dict(gradp=-3.0, mu=1.3)


def models(model, ext, **kw):
    """The fast model and 8f25100's for the same parameters, and the leap-frog dt."""
    p = RunParams(scheme="lagrangian", model=model, extension=ext, hdx=2.0, seed=2, **{**PHYS, **kw})
    scene, kernel, e = scenes.from_params(p), kernels.make(p.kernel, p.kernel_dim, p.support), extensions.get(ext)
    if model == "particles":
        fast = lg.ParticleModel(lg.build(p, kernel, e, scene), p.mu, scene.gradp, scene)
        old = previous_step.PreviousParticles(previous_step.lattice(p, kernel, e, scene), p.mu, scene.gradp, scene)
    else:
        fast = wcsph.build(p, kernel, e, scene)
        old = previous_step.PreviousWCSPH(previous_step.lattice(p, kernel, e, scene), p, scene)
    return fast, old, integrators.leapfrog_step(fast, p, scene)[0], scene


def by_id(model, values):
    out = np.empty_like(values)
    out[model.fluid.ids] = values
    return out


def wall_slip(model, scene):
    u = model.layers()[0]
    return 0.5 * sum(slip.apply(f, u) - ub for f, ub in zip(model.walls, (scene.u_bottom, scene.u_top)))


@numba.njit
def _two_scratch_rows(n):
    """sum_j (j - 2 j) over two scratch rows written one after the other, both then released."""
    a, b = scratch.allocate(n), scratch.allocate(n)
    row_a, row_b = numba.carray(a, n), numba.carray(b, n)
    for j in range(n):
        row_a[j] = j
    for j in range(n):
        row_b[j] = -2.0 * j
    total = 0.0
    for j in range(n):
        total += row_a[j] + row_b[j]
    scratch.release(a)
    scratch.release(b)
    return total


def test_scratch_rows_are_distinct_and_each_is_freed():
    """Two rows of `sphcore.scratch` hold their own values (one overlapping the other would sum
    to another number), and every row allocated is freed (numba's allocation counters)."""
    from numba.core.runtime import _nrt_python, rtsys

    _two_scratch_rows(1)  # compiled outside the count
    _nrt_python.memsys_enable_stats()
    try:
        before = rtsys.get_allocation_stats()
        assert [_two_scratch_rows(n) for n in (1, 7, 1000)] == [-n * (n - 1) / 2 for n in (1, 7, 1000)]
        after = rtsys.get_allocation_stats()
    finally:
        _nrt_python.memsys_disable_stats()
    assert (after.alloc - before.alloc, after.free - before.free) == (6, 6)


def test_exp_neg_is_within_one_ulp():
    """Against exp in 80-bit long double, over the whole range the pair loops use."""
    if np.finfo(np.longdouble).eps > 1e-18:
        pytest.skip("no extended precision long double to measure against")

    @numba.njit
    def apply(x, out):
        for i in range(x.size):
            out[i] = lk.exp_neg(x[i])

    rng = np.random.default_rng(0)
    x = np.concatenate([lk.EXP_MIN * rng.random(200_000), -10.0 * rng.random(200_000),
                        [0.0, -1e-300, lk.EXP_MIN, -9.0, -np.log(2) / 2, -np.log(2)]])
    out = np.empty_like(x)
    apply(x, out)
    exact = np.exp(x.astype(np.longdouble))
    ulps = np.abs(out - exact) / np.spacing(exact.astype(np.float64))
    assert np.max(ulps) <= 1.0
    assert out[x.size - 6] == 1.0  # e^0


CASES = [(model, ext, jitter) for model in ("particles", "wcsph") for ext in ("U0M", "ASM", "TAK", "ADAMI", "TAKR")
         for jitter in (0.0, 0.3)]


@pytest.mark.slow
@pytest.mark.parametrize("model, ext, jitter", CASES)
def test_slip_and_profile_equal_the_previous_step(model, ext, jitter):
    """60 steps at h = 1/15 (14 x 30 particles), on the lattice and off it: the Verlet list is
    rebuilt several times and reused in between; slip, layer profile, every particle's u (and
    wcsph's v and rho) agree to 1e-12 of the velocity scale, and both count the same pairs."""
    fast, old, dt, scene = models(model, ext, h=1 / 15, L1=0.5, jitter=jitter)
    leapfrog(fast, dt, 60)
    leapfrog(old, dt, 60)
    u_scale = abs(scene.gradp) / (8 * scene.mu)
    assert 2 <= fast.neighbours.rebuilds < 60
    assert abs(wall_slip(fast, scene) - wall_slip(old, scene)) <= 1e-12 * u_scale
    (u, lap, u_std), (u_old, lap_old, u_std_old) = fast.layers(), old.layers()
    assert np.max(np.abs(u - u_old)) <= 1e-12 * u_scale
    assert np.max(np.abs(lap - lap_old)) <= 1e-12 * np.max(np.abs(lap_old))
    assert np.max(np.abs(u_std - u_std_old)) <= 1e-12 * u_scale
    assert np.max(np.abs(by_id(fast, fast.fluid.u) - by_id(old, old.fluid.u))) <= 1e-12 * u_scale
    if model == "wcsph":
        assert np.max(np.abs(by_id(fast, fast.v) - by_id(old, old.v))) <= 1e-12 * u_scale
        assert np.max(np.abs(by_id(fast, fast.rho) - by_id(old, old.rho))) <= 1e-12 * fast.rho0
        assert abs(fast.momentum() - old.momentum()) <= 1e-12 * abs(old.momentum())
    assert fast.pairs == old.pairs


@pytest.mark.parametrize("model", ["particles", "wcsph"])
@pytest.mark.parametrize("ext, kw", [("ADAMI", dict(regulariser=0.01, jitter=0.3)),
                                     ("TAKR", dict(regulariser=0.01, jitter=0.2)),
                                     ("ASM", dict(h=1 / 10, L1=0.2, jitter=0.3)),  # the strip narrower than the kernel
                                     ("U0M", dict(gradp=-9.8, mu=0.744, jitter=0.3))])  # the paper's values
def test_the_previous_step_is_matched_with_other_options(model, ext, kw):
    """Morris's regulariser (e and e m_ab in two tables where the kernel sums are needed), a strip
    of period 0.2 < 2 R h (several images of a particle in one neighbour list), the paper's values."""
    kw = {"h": 1 / 15, "L1": 0.5, **kw}
    fast, old, dt, scene = models(model, ext, **kw)
    leapfrog(fast, dt, 100)
    leapfrog(old, dt, 100)
    u_scale = abs(scene.gradp) / (8 * scene.mu)
    assert fast.neighbours.rebuilds >= 2
    assert abs(wall_slip(fast, scene) - wall_slip(old, scene)) <= 1e-12 * u_scale
    assert np.max(np.abs(fast.layers()[0] - old.layers()[0])) <= 1e-12 * u_scale
    assert np.max(np.abs(by_id(fast, fast.fluid.u) - by_id(old, old.fluid.u))) <= 1e-12 * u_scale
    assert fast.pairs == old.pairs


@pytest.mark.parametrize("model", ["particles", "wcsph"])
def test_the_previous_step_hands_sphcore_s_loops_only_sphcore_s_types(model):
    """The reference step calls sphcore's cached loops (wall_values, wall_states) with its tables: a
    namedtuple class of the benchmarks package in their signatures goes into sphcore's numba cache
    index, which a process without `benchmarks` on its path then finds damaged (a warning and a
    recompile of those loops in every such process)."""
    _, old, dt, _ = models(model, "U0M", h=1 / 10, L1=0.5)
    leapfrog(old, dt, 2)
    called = lk.wall_values if model == "particles" else wk.wall_states
    assert called.signatures
    foreign = {cls.__module__ for sig in called.signatures for t in sig
               if (cls := getattr(t, "instance_class", None)) is not None and not cls.__module__.startswith("sphcore.")}
    assert not foreign, foreign


@pytest.mark.parametrize("ext", ["U0M", "ASM"])
def test_padded_spans_are_whole_vectors_of_zeros_past_their_sources_and_change_no_rate(ext, monkeypatch):
    """The wcsph half table's padded spans (particle_loops module doc): each a multiple of LANES
    slots (short only where the fluid ends), e = e m_ab = 0 on every slot past its sources, its
    buffer entries inside its own block's part (no write into another block's), and the rates
    those of the same model with unpadded spans, to rounding."""
    fast, _, dt, _ = models("wcsph", ext, h=1 / 15, L1=0.5, jitter=0.3, regulariser=0.01)
    monkeypatch.setattr(lk, "LANES", 1)
    plain = models("wcsph", ext, h=1 / 15, L1=0.5, jitter=0.3, regulariser=0.01)[0]
    for m in (fast, plain):
        m.kick(0.5 * dt)
        m.drift(dt)
        m.evaluate()
    nb, n = fast.neighbours, fast.lat.n_particles
    assert nb.lanes == 8 and plain.neighbours.lanes == 1
    span, offs, blocks = nb.ff.span, nb.ff.offs, nb.blocks
    first, end, bbase, live = span[..., 0], span[..., 1], span[..., 2], span[..., 4]
    assert np.all(((end - first) % 8 == 0) | (end == n)) and np.all((first <= live) & (live <= end))
    assert np.any(live < end)  # the padding is there to test
    slot = offs[:-1, None] + np.concatenate([np.zeros((n, 1), int), np.cumsum(end - first, axis=1)[:, :-1]], axis=1)
    past = np.concatenate([np.arange(s + l, s + e) for s, l, e in zip(slot.ravel(), (live - first).ravel(),
                                                                        (end - first).ravel())])
    assert past.size and not np.any(nb.ff.w[past]) and not np.any(nb.ff.wv[past])
    block = np.searchsorted(blocks.colstart, np.arange(n), side="right") - 1
    part_end = (blocks.part + np.diff(np.append(blocks.part.ravel(), blocks.end[-1])).reshape(blocks.part.shape))
    written = end > first
    assert np.all((bbase >= blocks.part[block]) & (bbase + end - first <= part_end[block]) | ~written)
    assert nb.pairs == plain.neighbours.pairs
    # a padding whose sources sit within the cutoff (here at the target itself) is still beyond it
    k = offs[0]
    grid = fast.lat.grid
    one = np.array([[0, 8, 0, span[0, 0, 3], 3]])
    sx = np.full(8, fast.fluid.x1[0] - grid.vshift[one[0, 3]]), np.full(8, fast.fluid.x2[0])
    lk.target_r2(nb.ff.w, k, one, *sx, fast.fluid.x1[0], fast.fluid.x2[0], grid, 3, 4)
    assert np.all(nb.ff.w[k:k + 3] == 0.0) and np.all(nb.ff.w[k + 3:k + 8] == grid.reach ** 2)
    for rate, rate_plain in zip(fast.rates, plain.rates):
        a, b = by_id(fast, rate), by_id(plain, rate_plain)
        assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(b))


@pytest.mark.parametrize("ext", ["U0M", "ASM"])
def test_a_reused_list_gives_what_a_rebuilt_one_gives(ext):
    """After drifts within the skin the list is not rebuilt; the tables it gives are those of a
    list built at the new positions (same pairs, same Laplacian to rounding)."""
    fast, _, dt, _ = models("particles", ext, h=1 / 15, L1=0.5, jitter=0.3)
    nb = fast.neighbours
    rebuilds = nb.rebuilds
    fast.kick(0.5 * dt)
    fast.drift(dt)
    fast.evaluate()
    assert nb.rebuilds == rebuilds  # one step moves far less than the skin
    lap_reused, pairs_reused = by_id(fast, fast.lap), nb.pairs
    fast.moved = True  # as after a restore: rebuild at the current positions
    fast.evaluate()
    assert nb.rebuilds == rebuilds + 1 and nb.pairs == pairs_reused
    assert np.max(np.abs(by_id(fast, fast.lap) - lap_reused)) <= 1e-13 * np.max(np.abs(lap_reused))


def test_the_list_is_rebuilt_when_the_skin_is_used_up():
    """A drift that changes some pair distance by more than the skin rebuilds the list; x1 is
    continued between rebuilds and wrapped into [0, P) by the rebuild."""
    fast, _, _, _ = models("particles", "U0M", h=1 / 15, L1=0.5)
    nb, lat = fast.neighbours, fast.lat
    rebuilds = nb.rebuilds
    fast.fluid.u[:] = 0.0
    fast.fluid.u[fast.fluid.ids == 0] = 1.0  # one particle moves, the others stay
    fast.drift(0.4 * lat.skin)
    fast.evaluate()
    assert nb.rebuilds == rebuilds  # its distances changed by at most 0.4 skin
    fast.drift(0.7 * lat.skin)
    fast.evaluate()
    assert nb.rebuilds == rebuilds + 1
    fast.fluid.u[:] = 1.0  # a translation of the whole fluid changes no fluid pair but every wall pair
    fast.drift(lat.grid.period - 0.5 * lat.dx)
    assert np.max(fast.fluid.x1) > lat.grid.period  # continued, not wrapped
    fast.evaluate()
    assert nb.rebuilds == rebuilds + 2
    assert np.all((fast.fluid.x1 >= 0) & (fast.fluid.x1 < lat.grid.period))


@pytest.mark.parametrize("model", ["particles", "wcsph"])
def test_the_step_clock_times_the_parts_of_the_step_without_changing_it(model):
    """benchmarks/bench_particles.py's StepClock, which times the parts inside the step sequence:
    the clocked model steps to the same state bit for bit as an unclocked one, its parts are those
    of a leap-frog step (two kicks, one drift, two evaluations and one tabulation), and the
    evaluations' time holds the rebuilds' and tabulations' (nothing counted twice or outside)."""
    from benchmarks.bench_particles import StepClock

    clocked, _, dt, _ = models(model, "U0M", h=1 / 15, L1=0.5, jitter=0.3)
    plain, _, _, _ = models(model, "U0M", h=1 / 15, L1=0.5, jitter=0.3)
    clock = StepClock(clocked)
    seconds = leapfrog(clocked, dt, 60)
    leapfrog(plain, dt, 60)
    assert np.array_equal(clocked.fluid.u, plain.fluid.u) and np.array_equal(clocked.fluid.x1, plain.fluid.x1)
    assert clock.calls["kick"] == 120 and clock.calls["drift"] == 60 and clock.calls["evaluate"] == 120
    assert clock.calls["tabulate"] == 60 and 1 <= clock.calls["rebuild"] < 60
    t = clock.seconds
    assert t["evaluate"] >= t["rebuild"] + t["tabulate"] > 0
    assert seconds >= t["kick"] + t["drift"] + t["evaluate"]


@pytest.mark.parametrize("model, lanes", [("particles", 1), ("wcsph", lk.LANES)])
def test_the_blocks_lay_out_each_column_once_per_part_and_find_every_particle_s_entries(model, lanes):
    """make_blocks: part o of block c holds column c + o (periodic) in order, then `lanes` entries of
    padding with padded spans; the parts follow one another block by block; a particle's entry in
    part o of block col - o is its place in its column."""
    fast, _, _, _ = models(model, "U0M", h=1 / 20, L1=0.7, jitter=0.3)
    grid, nb = fast.lat.grid, fast.neighbours
    b = lk.make_blocks(nb.fstart, grid, lanes)
    nc1, K1 = grid.nc1, grid.K1
    size = [int(b.colstart[c + 1] - b.colstart[c]) for c in range(nc1)]
    pad = lanes if lanes > 1 else 0
    m = 0
    for c in range(nc1):
        for o in range(K1 + 1):
            assert b.part[c, o] == m
            m += size[(c + o) % nc1] + pad
        assert b.end[c] == m
    for a in range(int(b.colstart[-1])):
        col = int(np.searchsorted(b.colstart, a, side="right")) - 1
        for o in range(K1 + 1):
            assert b.home[a, o] == b.part[(col - o) % nc1, o] + a - b.colstart[col]
    assert int(b.colstart[-1]) == fast.lat.n_particles and nc1 > K1 + 1
