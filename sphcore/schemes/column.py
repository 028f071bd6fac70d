"""Running a 1D column scheme (continuous or eulerian): dt, integrator, measurements.

The operator is assembled once (`build`), then either stepped with explicit
Euler (`integrators.euler_loop`) or solved for its stationary state
(`integrators = steady`). What is measured follows SPEC section 6.
"""
from __future__ import annotations

import time

import numpy as np
from scipy.linalg import solve_banded

from .. import integrators, timestep
from ..result import RunResult


def growth_bound(scene, x2) -> float:
    """A state beyond 1e6 times the natural velocity scale counts as diverged."""
    scale = max(np.max(np.abs(scene.u_exact(x2))), abs(scene.u_bottom), abs(scene.u_top),
                abs(scene.gradp) / scene.mu)
    return 1e6 * max(scale, 1e-12)


def solve(op, p, scene, ext, first_step_only: bool) -> RunResult:
    """Integrate rho du/dt = mu <Lap u> - gradP on the column `op` and measure the run."""
    u0 = scene.u_initial(op.x2)
    G = op.gershgorin_radius()
    dt, dt_bound, bounds = timestep.choose(p, scene, G)
    extra = {f"dt_{k}": v for k, v in bounds.items()}
    extra["gershgorin_radius"] = G
    extra["half_bandwidth"] = op.half_bandwidth
    if p.integrator == "steady":
        solve_banded((1, 1), np.ones((3, 3)), np.ones(3))  # load LAPACK outside the timing
        t0 = time.perf_counter()
        u = op.solve(scene.gradp / p.mu - op.c)
        lap = p.mu * op.apply(u)
        wall_time = time.perf_counter() - t0
        t_snap = np.array([0.0, np.inf])
        us = np.stack([u0, u])
        laps = np.stack([p.mu * op.apply(u0), lap])
        ub0, ut0 = op.read_walls(u0)
        ub, ut = op.read_walls(u)
        series = np.array([[0.0, ub0, laps[0, op.lap_bottom], ut0, laps[0, op.lap_top]],
                           [np.inf, ub, lap[op.lap_bottom], ut, lap[op.lap_top]]])
        steps, code = 0, 0
        residual = float(np.max(np.abs(lap - scene.gradp)))
        dt_bound = "none (steady solve)"
    else:
        integrators.warm_up()
        snap_steps = np.array([int(np.ceil(ts / dt - 1e-9)) for ts in p.snapshot_times], dtype=np.int64)
        ib, wb = op.wall_bottom
        it, wt = op.wall_top
        t0 = time.perf_counter()
        u, lap, steps, code, residual, snaps, head, tail, n_tail, last = integrators.euler_loop(
            op.band, op.c, u0, dt, p.mu, p.rho, scene.gradp, p.tol, p.t_max, growth_bound(scene, op.x2),
            first_step_only, ib.astype(np.int64), wb, it.astype(np.int64), wt, op.lap_bottom, op.lap_top,
            snap_steps)
        wall_time = time.perf_counter() - t0
        series = integrators.series_from(head, tail, n_tail, last, steps)
        reached = snap_steps <= steps
        t_snap = np.concatenate([[0.0], snap_steps[reached] * dt, [steps * dt]])
        us = np.vstack([u0[None], snaps[reached], u[None]])
        laps = np.vstack([[p.mu * op.apply(v) for v in us[:-1]], lap[None]])
        residual = float(residual)
    ub, ut = op.read_walls(u)
    return RunResult(
        params=p, x2=op.x2, t=t_snap, u=us, lap=laps, u_exact=scene.u_exact(op.x2),
        t_wall=series[:, 0], u_wall=series[:, 1], lap_wall=series[:, 2],
        u_wall_top=series[:, 3], lap_wall_top=series[:, 4],
        slip_bottom=ub - scene.u_bottom, slip_top=ut - scene.u_top, residual=residual,
        steps=int(steps), dt=dt, dt_bound=dt_bound, stop_reason=integrators.STOP_CODES[code],
        wall_time_s=wall_time, gradp=scene.gradp, extra_attrs=extra)
