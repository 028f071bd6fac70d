"""sphcore.integrators: the particle integrators' order in time, stationary state, stop reasons and
time step, and which models take the predictor-corrector (docs/design.md#integrators)."""
import numpy as np
import pytest

import sphcore
from sphcore import ParameterError, RunParams, cli, io

ROWS = dict(scheme="lagrangian", model="rows", h=1 / 10, hdx=2)
OTHER_PHYSICS = dict(gradp=-3.0, mu=1.3)


def time_errors(integrator: str, ext: str, t_end: float = 0.1, n0: int = 40, halvings: int = 3, ref: int = 5):
    """Start-up from rest to t_end in n0 2^k steps (k < halvings), dt halved exactly through c_visc (the
    viscous bound is the active one): the largest |u - u_ref| over the rows at t_end, u_ref the run of
    n0 2^ref steps. The support is 5h: with the 3h cut, lattice terms crossing the cutoff make the rate
    jump by ~e^-9 as the rows slide, and each jump costs O(dt) whatever the integrator's order."""
    p = RunParams(**ROWS, extension=ext, scene="poiseuille_startup", support=5.0, tol=1e-300)
    nu = p.mu / p.rho
    final = {}
    for k in (*range(halvings), ref):
        c_visc = t_end / n0 * nu / p.h ** 2 / 2 ** k
        n = n0 * 2 ** k
        r = sphcore.run(p.replace(integrator=integrator, c_visc=c_visc, t_max=n * c_visc * p.h ** 2 / nu * (1 - 1e-12)))
        assert r.steps == n and r.dt_bound == "viscous" and r.t[-1] == pytest.approx(t_end, rel=1e-12)
        final[k] = r.u[-1]
    return np.array([np.max(np.abs(final[k] - final[ref])) for k in range(halvings)])


@pytest.mark.slow
@pytest.mark.parametrize("ext", ["U0M", "ASM", "TAK"])
def test_the_predictor_corrector_is_second_order_in_time(ext):
    """Halving dt divides the predictor-corrector's error by 4. The kick-drift-kick's by 2 only: its
    second kick takes the rate at u^{n+1/2}, and the viscous rate depends on u, so it is first order
    here (the paper's sec. VII calls its leap-frog second order)."""
    pc = time_errors("predictor_corrector", ext)
    lf = time_errors("leapfrog", ext)
    assert np.all((3.8 < pc[:-1] / pc[1:]) & (pc[:-1] / pc[1:] < 4.3)), pc
    assert np.all((1.9 < lf[:-1] / lf[1:]) & (lf[:-1] / lf[1:] < 2.3)), lf
    assert pc[0] < 0.02 * lf[0]


@pytest.mark.slow
@pytest.mark.parametrize("ext", ["U0M", "ASM", "TAK"])
def test_the_stationary_state_is_the_leapfrogs(ext):
    """Both integrators stop on eq. (18) with tol = 1e-11 at the same state: the stop rule leaves each
    within ~tol/(mu pi^2) = 8e-13 m/s of the fixed point, which is the same for both (a = 0 leaves u
    alone), and the estimators weigh the layers by factors of a few. Support 5h: with 3h, lattice terms
    crossing the cutoff keep the rows' state fluctuating by ~1e-5 (tests/test_rows.py)."""
    p = RunParams(**ROWS, **OTHER_PHYSICS, extension=ext, support=5.0, tol=1e-11, t_max=5.0)
    lf = sphcore.run(p)
    pc = sphcore.run(p.replace(integrator="predictor_corrector"))
    u_max = abs(p.gradp) / (8 * p.mu)
    assert lf.stop_reason == pc.stop_reason == "converged"
    assert np.max(np.abs(pc.u[-1] - lf.u[-1])) < 1e-11 * u_max
    assert abs(pc.slip - lf.slip) < 5e-11 * u_max
    for name, value in lf.slips.items():
        assert pc.slips[name] == pytest.approx(value, abs=5e-11 * u_max), name


@pytest.mark.parametrize("fields, reason", [
    ({}, "converged"),
    (dict(tol=1e-12, t_max=0.05), "t_max"),
    (dict(c_visc=4.0, stability_bound=False), "diverged"),
])
def test_a_run_stops_for_the_leapfrogs_reasons(fields, reason):
    """The stop rule (at the same step), t_max, and a time step past the stability limit (the last
    finite state kept)."""
    p = RunParams(**ROWS, **OTHER_PHYSICS, extension="ASM", **fields)
    lf, pc = (sphcore.run(p.replace(integrator=name)) for name in ("leapfrog", "predictor_corrector"))
    assert lf.stop_reason == pc.stop_reason == reason
    assert reason == "diverged" or lf.steps == pc.steps
    for r in (lf, pc):
        assert np.all(np.isfinite(r.u)) and np.all(np.isfinite(r.lap))


def test_the_operator_bound_is_explicit_eulers():
    """The predictor-corrector multiplies a decaying mode by 1 - z + z^2/2 (z = lambda dt): stable for
    z <= 2, half the kick-drift-kick's range, so its operator bound is half the leap-frog's. TAK (its
    Gershgorin radius close to the spectral one) at the leap-frog's dt diverges; at its own it does not.
    c_visc = 100 leaves the operator bound the active one."""
    p = RunParams(**ROWS, **OTHER_PHYSICS, extension="TAK", c_visc=100.0, tol=1e-12, t_max=0.5)
    lf = sphcore.run(p)
    pc = sphcore.run(p.replace(integrator="predictor_corrector"))
    assert lf.dt_bound == pc.dt_bound == "operator" and pc.dt == pytest.approx(lf.dt / 2, rel=1e-14)
    assert lf.stop_reason == pc.stop_reason == "t_max"
    at_leapfrog_dt = sphcore.run(p.replace(integrator="predictor_corrector", dt_factor=2 * p.dt_factor))
    assert at_leapfrog_dt.dt == pytest.approx(lf.dt, rel=1e-14) and at_leapfrog_dt.stop_reason == "diverged"


@pytest.mark.parametrize("fields", [dict(scheme="lagrangian", model="particles"),
                                    dict(scheme="lagrangian", model="wcsph"), dict(scheme="eulerian")])
def test_the_predictor_corrector_is_refused_where_it_has_no_rewind(fields):
    """The particles and wcsph models keep no rates across a restore of their cell-sorted arrays
    (`rewind`), the column schemes have no particles: one line naming the integrator and the choices."""
    with pytest.raises(ParameterError, match=r"^integrator: 'predictor_corrector' not available .*\(choose from "
                                             r"(leapfrog|euler, implicit, steady)\)$"):
        RunParams(**{"extension": "ASM", "h": 1 / 10, "hdx": 2, **fields, "integrator": "predictor_corrector"})


def test_the_cli_runs_and_refuses_it(capsys, tmp_path):
    argv = ["run", "--scheme", "lagrangian", "--extension", "TAK", "--h", "1/10", "--hdx", "2",
            "--integrator", "predictor_corrector"]
    assert cli.main([*argv, "--model", "rows", "--out", str(tmp_path / "pc.nc")]) == 0
    assert io.read(tmp_path / "pc.nc").attrs["integrator"] == "predictor_corrector"
    capsys.readouterr()
    assert cli.main([*argv, "--model", "particles", "--out", str(tmp_path / "no.nc")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--integrator" in err and "leapfrog" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pc.nc"]
