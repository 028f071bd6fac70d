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
    """Halving dt divides the predictor-corrector's error by 4. The kick-drift-kick's by 2 only: both
    its kicks take the rate at u^{n+1/2}, and the viscous rate depends on u, so it is first order
    here (the paper's sec. VII calls its leap-frog second order)."""
    pc = time_errors("predictor_corrector", ext)
    lf = time_errors("leapfrog", ext)
    assert np.all((3.8 < pc[:-1] / pc[1:]) & (pc[:-1] / pc[1:] < 4.3)), pc
    assert np.all((1.9 < lf[:-1] / lf[1:]) & (lf[:-1] / lf[1:] < 2.3)), lf
    assert pc[0] < 0.02 * lf[0]


@pytest.mark.slow
@pytest.mark.parametrize("ext", ["U0M", "ASM", "TAK"])
def test_the_stationary_state_is_the_leapfrogs(ext):
    """Both integrators stop on eq. (18) with tol = 1e-10 near the same fixed point, the rows' stationary
    state (the `steady` solve): a residual tol leaves the slowest mode, rate mu pi^2, within about
    tol/(mu pi^2) = 7.8e-12 m/s of it, and the layers and estimators weigh that by factors of a few.
    (tol well above the ~1e-10 m/s^2 the lattice terms crossing the cutoff make the residual
    fluctuate by at support 5h, tests/test_rows.py: below it the stop step is chance.)"""
    p = RunParams(**ROWS, **OTHER_PHYSICS, extension=ext, support=5.0, tol=1e-10, t_max=5.0)
    fixed = sphcore.run(p.replace(integrator="steady"))
    bound = 3 * p.tol / (p.mu * np.pi ** 2)
    for name in ("leapfrog", "predictor_corrector"):
        r = sphcore.run(p.replace(integrator=name))
        assert r.stop_reason == "converged", name
        assert np.max(np.abs(r.u[-1] - fixed.u[-1])) < bound, name
        for estimator, value in r.slips.items():
            assert fixed.slips[estimator] == pytest.approx(value, abs=bound), (name, estimator)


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
    """Both integrators multiply a decaying mode by a factor at most 1 in size for z = lambda dt <= 2
    (the kick-drift-kick u^{n+1/2} by 1 - z, the predictor-corrector u by 1 - z + z^2/2), so both take
    explicit Euler's operator bound, the same dt. TAK (its Gershgorin radius close to the spectral
    one) at that dt does not diverge; at twice it both do. c_visc = 100 leaves the operator bound the
    active one."""
    p = RunParams(**ROWS, **OTHER_PHYSICS, extension="TAK", c_visc=100.0, tol=1e-12, t_max=0.5)
    lf = sphcore.run(p)
    pc = sphcore.run(p.replace(integrator="predictor_corrector"))
    assert lf.dt_bound == pc.dt_bound == "operator" and pc.dt == lf.dt
    assert lf.stop_reason == pc.stop_reason == "t_max"
    for name in ("leapfrog", "predictor_corrector"):
        at_twice = sphcore.run(p.replace(integrator=name, dt_factor=2 * p.dt_factor))
        assert at_twice.dt == pytest.approx(2 * lf.dt, rel=1e-14) and at_twice.stop_reason == "diverged", name


class Decay:
    """du/dt = -lam u with the particle primitives, counting evaluations."""

    def __init__(self, lam, u0):
        self.lam, self.u, self.evaluations = lam, u0, 0
        self.evaluate()

    def evaluate(self):
        self.rate = -self.lam * self.u
        self.evaluations += 1

    def kick(self, dt_half):
        self.u += dt_half * self.rate

    def drift(self, dt):
        pass


@pytest.mark.parametrize("z", [0.3, 1.0, 1.9])
def test_the_kick_drift_kick_evaluates_once_per_step(z):
    """One evaluation per step, at u^{n+1/2}: u^n = (1 - z/2)^2 (1 - z)^(n-1) u^0 on du/dt = -lam u."""
    from sphcore.integrators import kick_drift_kick
    lam, n = 2.5, 7
    m = Decay(lam, 1.0)
    for _ in range(n):
        kick_drift_kick(m, z / lam)
    assert m.evaluations == n + 1
    assert m.u == pytest.approx((1 - z / 2) ** 2 * (1 - z) ** (n - 1), rel=1e-12)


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
