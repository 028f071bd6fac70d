r"""Time-step bounds (docs/measurements.md).

dt = min(c_visc h^2/nu, c_force sqrt(h/|f|), operator bound), f = gradP/rho.

The operator bound is what keeps TAK alive: its factor d_b/d_a makes the
near-wall rows about h/dx times stiffer than the interior. For explicit Euler on
du/dt = nu (A u + c) + f the iteration is stable when dt nu rho(A) <= 2; the
Gershgorin radius G = max_i sum_j |A_ij| >= rho(A) gives the safe bound
dt_op = dt_factor * 2/(nu G). With `stability_estimate = "spectral"` the 1D
schemes use the exact limit instead: the eigenvalue lambda of A of largest
magnitude gives dt* = 2 |Re lambda| / (nu |lambda|^2) (the hard-case report runs
at 0.9 and 1.1 of it). Leap-frog (kick-drift-kick) applies the
velocity update as two half kicks, so its bound is twice that.
"""
from __future__ import annotations

import math

#: the RunParams fields each bound depends on, with t_max (steps = t_max/dt): a message about
#: too many time steps names the one of them furthest from its usual value (`params.most_unusual`)
SET_BY = {
    "viscous": ("t_max", "c_visc", "h", "mu", "rho"),
    "force": ("t_max", "c_force", "h", "gradp", "rho"),
    "operator": ("t_max", "dt_factor", "gap", "hdx", "h", "mu", "rho"),
    "cfl": ("t_max", "cfl", "c_sound_factor", "h", "gradp", "mu", "u_top"),
    "accuracy (implicit)": ("t_max", "mu", "rho"),
}


def common_bounds(p, scene) -> dict:
    """The bounds every explicit scheme shares and that need no problem: viscous c_visc h^2/nu
    and force c_force sqrt(h/|f|), f = gradP/rho (inf without a force)."""
    force = abs(scene.gradp) / scene.rho
    return {"viscous": p.c_visc * p.h ** 2 / scene.nu,
            "force": p.c_force * math.sqrt(p.h / force) if force > 0 else math.inf}


def smallest(bounds: dict) -> tuple[float, str]:
    """(dt, name) of the smallest of `bounds`."""
    name = min(bounds, key=bounds.get)
    return bounds[name], name


def choose(p, scene, stiffness: float, stages: float = 1.0, extra: dict | None = None) -> tuple[float, str, dict]:
    """Return (dt, name of the active bound, all bounds).

    stiffness: the Gershgorin radius G, or |lambda|^2/|Re lambda| of the stiffest mode.
    stages: 1 for explicit Euler, 2 for kick-drift-kick (two half kicks).
    extra: further bounds of the model, by name (e.g. a CFL bound).
    With p.stability_bound False the operator bound is left out (hard-case tests).
    """
    bounds = common_bounds(p, scene)
    bounds["operator"] = p.dt_factor * 2.0 * stages / (scene.nu * stiffness)
    bounds.update(extra or {})
    dt, name = smallest({k: v for k, v in bounds.items() if p.stability_bound or k != "operator"})
    return dt, name, bounds
