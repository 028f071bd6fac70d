r"""Relaxed packings: a jittered lattice brought to rest with the flow off (docs/schemes.md, "A start that is a state").

A raw jitter (`particles.build`) is not a state a Lagrangian code would start from:
its summation density varies by tens of per cent from particle to particle, while a
continuity density starts at rho0 everywhere and never sees it. The relaxed start
moves the jittered particles with the `wcsph` model's own forces, the flow off, until
they stop moving, and the flow is then started on the packing they reach:

- the fixed wall lattice of the run (U0M's: the same packing for every extension), no
  body force, no viscosity (the damping below takes its place), u = v = 0 at the start;
- density by summation over fluid and walls, so that the pressure sees the packing, and a
  background pressure rho0 c0^2, so that p = c0^2 rho > 0 pushes particles apart
  everywhere and the walls push them back (with the model's wall repulsion);
- kick-drift-kick (`integrators.kick_drift_kick`) at dt = min(cfl h/c0, the wall repulsion's
  bound), the velocities damped by exp(-dt/tau) after each step, tau = DAMPING h/c0; one
  evaluation per step: the rates depend on the positions alone (summation density, mu = 0),
  so a second one at the damped velocities would give the same rates;
- it ends when no particle has moved by more than TOLERANCE dx over the last
  WINDOW h/c0 (the criterion), or at MAX_TIME h/c0 (the run records which).

Time is in units of h/c0 and the forces scale with c0^2, so the packing depends on the
geometry alone (h, h/dx, L1, jitter, seed, the wall lattice, the kernel), not on the
extension, the model or the physics: runs that differ in those start from the same particles.
"""
from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from .. import integrators, kernels, registry
from . import particles, wcsph

DAMPING = 1.0  # tau = DAMPING h/c0: the damping time, one sound crossing of h
WINDOW = 10.0  # the criterion's window, in h/c0
TOLERANCE = 1e-2  # the largest displacement allowed over the window, in units of dx
MAX_TIME = 400.0  # the relaxation stops here (in h/c0) if the criterion is not met
#: the share of its most steps a relaxation takes, for the run's estimate: 0.1 to 0.4 measured
#: (jitter 0.1 to 0.4, h = 1/20 and 1/30, h/dx 2 and 3; docs/cli.md#what-a-run-costs)
TYPICAL_SHARE = 0.25


def relax(p, scene):
    """(x1, x2, record) of the relaxed packing of p's jittered lattice, in the lattice's order
    (ids), record = {relax_converged, relax_steps, relax_time, relax_last_move, relax_rho_spread_raw,
    relax_rho_spread}: 1/0, the steps and time (s) it took, the largest displacement over the last
    window (in dx), and the rms of the summation density's deviation from rho0 (in rho0) before and after.
    Runs that differ only in what the packing does not depend on share one relaxation (per process)."""
    raw = dataclasses.replace(p, model="wcsph", extension="U0M", start="raw", density="summation",
                              integrator="leapfrog", regulariser=0.0, gap=0.0, t_max=1.0, tol=0.1,
                              window_start=0.0, snapshot_times=(), threads=1)
    x1, x2, record = _relaxed(raw, scene)
    return x1.copy(), x2.copy(), dict(record)


@functools.lru_cache(maxsize=8)
def _relaxed(raw, scene):
    kernel = kernels.make(raw.kernel, raw.kernel_dim, raw.support)
    lat = particles.build(raw, kernel, registry.EXTENSIONS["U0M"], scene)
    model = wcsph.WCSPHModel(lat, raw, scene)
    c0, h, dx = model.c0, raw.h, lat.dx
    model.wc = model.wc._replace(g=0.0, mu=0.0, p_bg=scene.rho * c0 * c0)
    model.fluid.u[:] = 0.0
    model.moved = True
    model.evaluate()
    spread_raw = _spread(model)
    dt, window, max_steps = _steps(raw, dx, c0)
    decay = math.exp(-dt / (DAMPING * h / c0))
    last = _positions(model)
    steps, converged, moved = 0, False, math.inf
    while steps < max_steps:
        for _ in range(window):
            integrators.kick_drift_kick(model, dt)  # the rates depend on the positions alone (mu = 0)
            model.fluid.u[:] *= decay
            model.v[:] *= decay
        steps += window
        if not model.bounded(math.inf):
            raise RuntimeError(f"start: the relaxation of the jittered packing failed: {model.diverged_reason}")
        now = _positions(model)
        moved = float(np.max(np.abs(_wrapped(now - last, lat.m1 * dx)))) / dx
        last = now
        if moved <= TOLERANCE:
            converged = True
            break
    x1, x2 = last[0] % (lat.m1 * dx), last[1]  # the final positions, in the order of the ids
    record = {"relax_converged": int(converged), "relax_steps": steps, "relax_time": steps * dt,
              "relax_last_move": moved, "relax_rho_spread_raw": spread_raw, "relax_rho_spread": _spread(model)}
    return x1, x2, record


def _steps(raw, dx: float, c0: float) -> tuple[float, int, int]:
    """(dt, the criterion's window in steps, the most steps) of the relaxation (module docstring)."""
    dt = min(raw.cfl * raw.h / c0, *wcsph.wall_force_bound(raw, dx, c0).values())
    return dt, max(1, int(math.ceil(WINDOW * raw.h / c0 / dt))), int(math.ceil(MAX_TIME * raw.h / c0 / dt))


def steps_at_most(p, scene) -> int:
    """The most steps the relaxation of run p's packing takes (MAX_TIME h/c0, in whole windows),
    before any work: what the run's estimate counts (`particles.size`)."""
    c0 = p.c_sound_factor * wcsph.velocity_scale(scene)
    _, window, max_steps = _steps(p, p.dx, c0)
    return window * math.ceil(max_steps / window)


def _positions(model) -> np.ndarray:
    """(x1, x2) in the order of the particles' ids (the model sorts its arrays by cell)."""
    order = np.argsort(model.fluid.ids)
    return np.vstack([model.fluid.x1[order], model.fluid.x2[order]])


def _wrapped(d: np.ndarray, period: float) -> np.ndarray:
    """Displacements with the x1 row taken to the nearest periodic image."""
    d = d.copy()
    d[0] -= period * np.rint(d[0] / period)
    return d


def _spread(model) -> float:
    """The rms of rho/rho0 - 1 of the model's (summation) density."""
    return float(np.sqrt(np.mean((model.rho / model.rho0 - 1.0) ** 2)))


registry.STARTS["relaxed"] = relax
registry.START_STEPS["relaxed"] = (steps_at_most, TYPICAL_SHARE)
