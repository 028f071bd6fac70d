r"""Time integrators, one registered function each (docs/design.md#integrators).

An integrator turns a problem into ``advance(k, k_end) -> (k, stop code, residual)``,
which the run driver (`sphcore.driver`) calls in chunks; it decides the time
step, and calls `sphcore.record.observe` at every step. The problem kinds:

- ``column``: the linear 1D operator <Lap u> = A u + c of the continuous and
  eulerian schemes (`sphcore.schemes.column`), state u;
- ``particles``: a 2D lagrangian model (`sphcore.schemes.rows`,
  `sphcore.schemes.particles`) with the primitives kick, drift and evaluate (and
  those an integrator needs beyond them, `Integrator.needs`: ``rewind``).

===================  =========  ===========================================================
name                 problem    what it does
===================  =========  ===========================================================
euler                column     explicit Euler on rho du/dt = mu <Lap u> - gradP (the paper's
                                sec. V and VI); dt from the viscous, force and operator bounds
implicit             column     backward Euler, one banded LU for the whole run; dt set by
                                accuracy: dt = 0.5/(pi^2 nu), a fraction of the slowest mode's time
steady               column     the stationary state by one banded solve of mu (A u + c) = gradP
leapfrog             particles  kick-drift-kick (the paper's sec. VII, its ref. [16])
predictor_corrector  particles  Monaghan's predictor-corrector leap-frog, the wall values computed
                                at the predicted and at the corrected state (sec. VII); for the
                                models with ``rewind`` (rows)
===================  =========  ===========================================================
"""
from __future__ import annotations

import dataclasses
import math
from typing import Callable

import numpy as np

from . import lazy, registry, timestep
from .stops import CONVERGED, DIVERGED, RUNNING

column_loops = lazy.module("sphcore.column_loops")
record = lazy.module("sphcore.record")

C_IMPLICIT = 0.5  # implicit dt in units of the slowest diffusion time 1/(pi^2 nu)
#: the time at which the steady solve's state is stored: exp(-pi^2 nu t) of the slowest mode
#: of the continuous problem is then 1e-16 (`final_time` of the steady integrator)
STATIONARY_DECAY = math.log(1e16)


@dataclasses.dataclass(frozen=True)
class Integrator:
    """make(problem, constants, record) -> advance; time_step(problem, p, scene) -> (dt, bound, bounds);
    fixed_dt(p, scene) -> (dt, bound): a time step set without the problem (implicit, steady), None
    for one the problem's stiffness bounds (`sphcore.budget` plans a run with it before the build)."""

    name: str
    description: str
    problem: str
    make: Callable
    time_step: Callable
    steps_in_time: bool = True  # False: a direct solve of the stationary state
    fixed_dt: Callable | None = None
    #: primitives beyond those of every problem of its kind (`registry.Model.primitives`): a model
    #: without them is not offered the integrator (`registry.integrators_for`)
    needs: tuple = ()

    def final_time(self, steps: int, dt: float, p) -> float:
        """Time of the final state (steady: when the continuous problem's slowest mode has decayed by 1e-16)."""
        return steps * dt if self.steps_in_time else STATIONARY_DECAY / (math.pi ** 2 * p.mu / p.rho)


REGISTRY: dict[str, Integrator] = registry.INTEGRATORS


def register(name: str, description: str, problem: str, time_step: Callable, steps_in_time: bool = True,
             fixed_dt: Callable | None = None, needs: tuple = ()):
    def add(make):
        REGISTRY[name] = Integrator(name, description, problem, make, time_step, steps_in_time, fixed_dt, needs)
        return make
    return add


def get(name: str) -> Integrator:
    try:
        return REGISTRY[name]
    except KeyError:
        raise ValueError(f"integrator: unknown {name!r} (choose from {', '.join(REGISTRY)})") from None


# -- time steps -----------------------------------------------------------------------

def explicit_step(problem, p, scene, stages: float = 1.0):
    """dt = min(viscous, force, operator bounds), `sphcore.timestep`, with the problem's stiffness."""
    return timestep.choose(p, scene, problem.stiffness(p.stability_estimate), stages)


def implicit_dt(p, scene):
    """dt = C_IMPLICIT/(pi^2 nu): a fraction of the slowest diffusion time, set by accuracy."""
    return C_IMPLICIT / (math.pi ** 2 * scene.nu), "accuracy (implicit)"


def steady_dt(p, scene):
    return 0.0, "none (steady solve)"


def implicit_step(problem, p, scene):
    _, _, bounds = explicit_step(problem, p, scene)
    return (*implicit_dt(p, scene), bounds)


def no_step(problem, p, scene):
    _, _, bounds = explicit_step(problem, p, scene)
    return (*steady_dt(p, scene), bounds)


def leapfrog_step(problem, p, scene):
    """explicit_step with two half kicks per step, and the model's own bounds (e.g. a CFL bound)."""
    return timestep.choose(p, scene, problem.stiffness(p.stability_estimate), 2.0, problem.extra_bounds(p, scene))


def predictor_corrector_step(problem, p, scene):
    r"""The viscous, force and model bounds of `leapfrog_step`, and explicit Euler's operator bound
    (stages = 1, half the leap-frog's): on du/dt = -lambda u, z = lambda dt, the predictor-corrector
    multiplies u by 1 - z + z^2/2, at most 1 in size for 0 <= z <= 2, the kick-drift-kick by
    (1 - z/2)^2, for 0 <= z <= 4 (docs/design.md#integrators)."""
    return timestep.choose(p, scene, problem.stiffness(p.stability_estimate), 1.0, problem.extra_bounds(p, scene))


# -- column integrators (their loops: `sphcore.column_loops`) -----------------------------

@register("euler", "explicit Euler (the paper's sec. V and VI)", "column", explicit_step)
def euler(problem, run, rec):
    op = problem.op
    i0, i1, stencil = op.interior

    def advance(k, k_end):
        return column_loops.euler_chunk(op.band, stencil, i0, i1, op.c, problem.u, problem.lap, rec, k, k_end,
                                        run.dt, run.mu, run.rho, run.gradp, run.tol, run.growth_bound, run.max_steps)
    return advance


def _observe_column(problem, rec, run, k):
    """mu <Lap u> of the column state, its residual, and observe() of step k."""
    problem.lap[:] = run.mu * problem.op.apply(problem.u)
    residual = float(np.max(np.abs(problem.lap - run.gradp)))
    code = record.observe(rec, k, k * run.dt, problem.u, problem.lap, column_loops.EMPTY, residual, run.tol,
                          run.max_steps)
    return code, residual


@register("implicit", "backward Euler, one banded LU, dt = 0.5/(pi^2 nu)", "column", implicit_step,
          fixed_dt=implicit_dt)
def implicit(problem, run, rec):
    """(I - dt nu A) u^{n+1} = u^n + dt/rho (mu c - gradP): LAPACK gbtrf once (at the first
    call, inside the timing), gbtrs per step; unconditionally stable."""
    from scipy.linalg import lapack

    op, factors = problem.op, []

    def factorise():
        K, n, nu = op.half_bandwidth, op.n, run.mu / run.rho
        ab = np.zeros((3 * K + 1, n))  # gbtrf layout with K extra rows for the fill-in
        for o in range(-K, K + 1):
            i = np.arange(max(0, -o), min(n, n - o))
            ab[2 * K - o, i + o] = -run.dt * nu * op.band[i, K + o]
        ab[2 * K] += 1.0
        lu, piv, info = lapack.dgbtrf(ab, K, K)
        if info != 0:
            raise RuntimeError(f"implicit step matrix is singular (gbtrf info={info})")
        factors.extend([lu, piv, run.dt / run.rho * (run.mu * op.c - run.gradp)])

    def advance(k, k_end):
        if not factors:
            factorise()
        lu, piv, forcing = factors
        while True:
            code, residual = _observe_column(problem, rec, run, k)
            if code != RUNNING:
                return k, code, residual
            u_new, info = lapack.dgbtrs(lu, op.half_bandwidth, op.half_bandwidth, problem.u + forcing, piv)
            if info != 0 or not np.all(np.isfinite(u_new)) or np.max(np.abs(u_new)) > run.growth_bound:
                return k, DIVERGED, residual
            problem.u[:] = u_new
            k += 1
            if k >= k_end:
                return k, RUNNING, residual
    return advance


@register("steady", "the stationary state by one banded solve", "column", no_step, steps_in_time=False,
          fixed_dt=steady_dt)
def steady(problem, run, rec):
    """mu (A u + c) = gradP by banded LU (LAPACK gbsv); step 0 is the initial state, which a
    non-finite or unbounded solution leaves in place (diverged)."""

    def advance(k, k_end):
        _, residual = _observe_column(problem, rec, run, 0)
        u = problem.op.solve(run.gradp / run.mu - problem.op.c)
        if not np.all(np.isfinite(u)) or np.max(np.abs(u)) > run.growth_bound:  # the initial state is kept
            return 0, DIVERGED, residual
        problem.u[:] = u
        problem.lap[:] = run.mu * problem.op.apply(problem.u)
        return 0, CONVERGED, float(np.max(np.abs(problem.lap - run.gradp)))
    return advance


# -- particle integrators -----------------------------------------------------------------

def particle_steps(model, run, rec, step):
    """advance(k, k_end) of a particle integrator whose `step(model)` takes the model from the
    evaluated state of step k to the kicked and drifted state of step k + 1. That state is
    evaluated (the rates and the layers of step k + 1); a state that is non-finite or beyond the
    growth bound, or whose measurement (layer velocities, Laplacian, spread, residual) is not
    finite, is not accepted: the model restores the last one."""

    def advance(k, k_end):
        measured = model.measure()
        while True:
            u, lap, u_std, residual = measured
            code = record.observe(rec, k, k * run.dt, u, lap, u_std, residual, run.tol, run.max_steps)
            if code != RUNNING:
                return k, code, residual
            model.save()
            step(model)
            accepted = model.bounded(run.growth_bound)
            if accepted:
                model.evaluate()
                measured = model.measure()
                accepted = all(np.all(np.isfinite(m)) for m in measured)
            if not accepted:
                model.restore()
                return k, DIVERGED, residual
            k += 1
            if k >= k_end:
                return k, RUNNING, residual
    return advance


@register("leapfrog", "kick-drift-kick (the paper's sec. VII)", "particles", leapfrog_step)
def leapfrog(model, run, rec):
    r"""u += dt/2 a(x, u); x += dt u; u += dt/2 a(x, u), a = (mu <Lap u> - gradP)/rho for the
    models with v = 0 (wcsph kicks u, v and rho by their rates, `sphcore.schemes.wcsph`); the
    second kick and the next step's first kick both at the drifted positions, so each step
    evaluates the model twice (`particle_steps`). The second kick takes the rate at u^{n+1/2}: for
    the viscous rate, which depends on u, the step is first order in dt (u is multiplied by
    (1 - z/2)^2 against e^{-z}, z = lambda dt; tests/test_integrators.py)."""
    return particle_steps(model, run, rec, lambda m: kick_drift_kick(m, run.dt))


def kick_drift_kick(model, dt: float) -> None:
    """kick(dt/2), drift(dt), evaluate at the drifted state, kick(dt/2) with those rates: a leap-frog
    step but for its closing evaluation (`particle_steps` makes it; the relaxed start of
    `sphcore.schemes.packing`, whose rates depend on the positions alone, needs none)."""
    model.kick(0.5 * dt)
    model.drift(dt)
    model.evaluate()
    model.kick(0.5 * dt)


@register("predictor_corrector", "predictor-corrector leap-frog (Monaghan 1989), wall values at both stages",
          "particles", predictor_corrector_step, needs=("rewind",))
def predictor_corrector(model, run, rec):
    r"""The predictor-corrector leap-frog of SPH codes of the paper's time (J. J. Monaghan, J. Comput.
    Phys. 82 (1989) 1-15; A. Colagrossi, M. Landrini, J. Comput. Phys. 191 (2003) 448-475), with
    a = (mu <Lap u> - gradP)/rho evaluated by the model:

    .. math::

        x^* = x^n + \tfrac{dt}{2} u^n, \quad u^* = u^n + \tfrac{dt}{2} a(x^n, u^n), \quad
        a^* = a(x^*, u^*) \quad (\text{predictor}),

        u^{n+1} = u^n + dt\, a^*, \quad x^{n+1} = x^n + \tfrac{dt}{2} (u^n + u^{n+1})
        \quad (\text{corrector}),

    then a^{n+1} = a(x^{n+1}, u^{n+1}), which is also the next predictor's a(x^n, u^n): two
    evaluations a step, as the leap-frog's. The corrector is written as a kick-drift-kick from the
    state n with a* held: u' = u^n + dt/2 a*, x^{n+1} = x^n + dt u' = x^n + dt u^n + dt^2/2 a*,
    u^{n+1} = u' + dt/2 a*, which is the form above since dt/2 (u^n + u^{n+1}) = dt u^n + dt^2/2 a*.
    The model's ``rewind`` brings state n back with the rates a* kept. Each evaluation computes the
    wall values (ASM's mirrors, U0M's, Takeda's per pair) at the state it evaluates, which is the
    paper's "imposed after every predictor and corrector loop" (sec. VII; docs/design.md#integrators).
    Second order in dt; dt from `predictor_corrector_step`."""
    half = 0.5 * run.dt

    def step(m):
        m.drift(half)
        m.kick(half)
        m.evaluate()
        m.rewind()
        m.kick(half)
        m.drift(run.dt)
        m.kick(half)
    return particle_steps(model, run, rec, step)
