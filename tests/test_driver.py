"""sphcore.driver: the state a run's slips describe, and the time window of time-averaged runs."""
import math

import numpy as np
import pytest

import sphcore
from sphcore import RunParams, io
from sphcore.params import ParameterError


def test_the_state_names_what_the_slips_describe():
    base = dict(extension="ASM", h=1 / 10, hdx=4, gradp=-3.0, mu=1.3)
    assert sphcore.run(RunParams(scheme="eulerian", integrator="steady", **base)).state == "steady"
    assert sphcore.run(RunParams(scheme="eulerian", **base)).state == "stop_rule"
    assert sphcore.run(RunParams(scheme="eulerian", tol=1e-12, t_max=0.05, **base)).state == "t_max"
    assert sphcore.run(RunParams(scheme="lagrangian", model="rows", integrator="steady", **base)).state == "steady"
    assert sphcore.run(RunParams(scheme="continuous", **{**base, "extension": "TAK"})).state == "first_step"
    window = sphcore.run(RunParams(scheme="eulerian", tol=1e-12, t_max=0.5, window_start=3.0, **base))
    assert window.state == "window"


@pytest.mark.parametrize("scheme, model", [("eulerian", None), ("lagrangian", "rows"), ("lagrangian", "particles")])
def test_the_window_is_the_time_mean_of_the_layers_after_its_opening(scheme, model, tmp_path):
    """window_start = w: the window opens at the first step at or after t = w/(pi^2 nu) and lasts to the
    end; u_mean is the mean of the layer velocities over its steps (checked against the snapshots of a
    run that keeps every step of a short window), every slip_<name> is the estimate of u_mean, and the
    file records the window and the drift of the headline slip inside it."""
    extra = {"model": model, "L1": 0.3} if model else {}
    p = RunParams(scheme=scheme, extension="U0M", h=1 / 10, hdx=2, gradp=-3.0, mu=1.3, tol=1e-12, **extra)
    tau = p.rho / (math.pi ** 2 * p.mu)
    dt = sphcore.run(p.replace(t_max=1e-6)).dt
    first = math.ceil(2.0 * tau / dt - 1e-9)
    n = 6  # a window of 6 steps, every one a snapshot
    times = tuple((first + k) * dt for k in range(n))
    r = sphcore.run(p.replace(t_max=times[-1] * (1 + 1e-12), window_start=2.0,
                              snapshot_times=tuple(t * (1 - 1e-12) for t in times)))
    assert r.state == "window" and r.steps == first + n - 1
    assert r.extra_attrs["window_steps"] == n
    assert r.extra_attrs["window_start_s"] == pytest.approx(first * dt, rel=1e-12)
    np.testing.assert_allclose(r.u_mean, r.u[-n:].mean(axis=0), rtol=1e-13)
    io.write(r, tmp_path / "w.nc")
    ds = io.read(tmp_path / "w.nc")
    np.testing.assert_allclose(ds.u_mean.values, r.u_mean, rtol=0, atol=0)
    assert ds.attrs["state"] == "window" and ds.attrs["window_steps"] == n
    assert float(ds.slip_drift) == pytest.approx(r.slip_drift) and np.isfinite(r.slip_drift)
    assert float(ds.slip) == pytest.approx(0.5 * (r.slip_bottom + r.slip_top))  # of u_mean, not the final state


def test_a_window_run_reads_its_errors_from_the_mean_profile():
    p = RunParams(scheme="eulerian", extension="ASM", h=1 / 10, hdx=4, tol=1e-12, t_max=0.3, window_start=1.0)
    r = sphcore.run(p)
    assert r.err_max == pytest.approx(float(np.max(np.abs(r.u_mean - r.u_exact))))


@pytest.mark.parametrize("fields, name", [
    (dict(scheme="eulerian", integrator="steady", window_start=5.0), "window_start"),
    (dict(scheme="continuous", extension="TAK", window_start=5.0), "window_start"),
    (dict(scheme="eulerian", window_start=-1.0), "window_start"),
    (dict(scheme="eulerian", window_start=50.0, t_max=1.0), "window_start"),
])
def test_a_window_that_cannot_exist_is_refused(fields, name):
    with pytest.raises(ParameterError, match=f"^{name}: "):
        RunParams(**{"extension": "ASM", "h": 1 / 10, "hdx": 4, **fields})
