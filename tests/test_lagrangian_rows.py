"""The row-reduced lagrangian model reproduces the particle solver (issue 5, item 6)."""
import numpy as np
import pytest

import sphcore
from sphcore import RunParams

pytest.importorskip("sphcore.schemes.lagrangian")

EXTENSIONS = ["U0M", "ASM", "TAK", "TAKR", "TAKC", "ADAMI"]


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
    eulerian = sphcore.run(p.replace(scheme="eulerian", model="particles", integrator="euler"))
    assert r.slip == pytest.approx(eulerian.slip, rel=0.1)
