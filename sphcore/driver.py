r"""The run driver: the one loop every scheme and integrator shares (docs/design.md#the-run-driver).

A run is RunParams in, RunResult out. The driver

1. looks up the scheme, model, kernel, extension, scene and integrator of the run once
   (:func:`resolve`) and hands them down; builds the problem of the model (a column
   operator or a particle model, `sphcore.schemes`) and the time step (`sphcore.timestep`),
   and holds that time step to the run's budget (`sphcore.budget`);
2. makes the `sphcore.record.Record` (wall series, snapshots) and warms the
   integrator up on a scratch copy of the problem, outside every timing;
3. calls the integrator's ``advance(k, k_end)`` in chunks of about half a
   second, reporting progress between them, until it returns a stop reason
   (`sphcore.stops`);
4. measures the final state and assembles the RunResult.

An integrator (`sphcore.integrators`) turns a problem into ``advance``; at
every step it calls `sphcore.record.observe`, which records the wall series and
the snapshots and applies the stopping rule, eq. (18) of the paper:
max_i |mu <Lap u>_i - gradP| <= tol.
"""
from __future__ import annotations

import collections
import dataclasses
import math
import resource
import time

import numpy as np

from . import budget, integrators, kernels, lazy, registry, scenes, schemes, slip
from .cost import LONG_RUN_S
from .errors import ParameterError
from .params import RunParams, _show, check_resources, most_unusual
from .result import RunResult
from .stops import DIVERGED, REASONS, RUNNING, T_MAX, Stop

recorder = lazy.module("sphcore.record")  # the jitted recorder (`record`, below, makes its Record)

# -- the loop -----------------------------------------------------------------------

RunConstants = collections.namedtuple("RunConstants", "dt mu rho gradp tol growth_bound max_steps")
#: the registered objects a run is made of (`resolve`)
Setup = collections.namedtuple("Setup", "scheme model kernel extension scene integrator")


def resolve(p: RunParams) -> Setup:
    """The scheme, model, kernel, extension, scene and integrator of `p`, looked up once."""
    scheme = registry.SCHEMES[p.scheme]
    return Setup(scheme, scheme.model(p.model), kernels.make(p.kernel, p.kernel_dim, p.support),
                 registry.EXTENSIONS[p.extension], scenes.from_params(p), registry.INTEGRATORS[p.integrator])


def growth_bound(scene, x2) -> float:
    """A state beyond budget.GROWTH (1e6) times the natural velocity scale counts as diverged."""
    scale = max(np.max(np.abs(scene.u_exact(x2))), abs(scene.u_bottom), abs(scene.u_top),
                abs(scene.gradp) / scene.mu)
    return budget.GROWTH * max(scale, 1e-12)


def window_steps(p: RunParams, dt: float, max_steps: int) -> tuple[int, int]:
    """(first step of the time window, first step of its second half), or (-1, -1) without one:
    the window opens at t = window_start / (pi^2 nu), window_start slowest-mode time constants
    (docs/measurements.md#the-state-of-a-measurement), and lasts to the run's end."""
    if p.window_start <= 0 or dt <= 0:
        return -1, -1
    first = int(math.ceil(p.window_start * slowest_time(p) / dt - 1e-9))
    return first, first + (max_steps - first + 1) // 2


def mode_time(rho: float, mu: float) -> float:
    """1/(pi^2 nu), nu = mu/rho: the time constant of the slowest diffusion mode across the channel
    (width 1), the unit of the windows and of the pipeline's t_max_modes (docs/pipeline.md)."""
    return rho / (math.pi ** 2 * mu)


def slowest_time(p: RunParams) -> float:
    """The slowest diffusion mode's time constant of run `p` (:func:`mode_time`)."""
    return mode_time(p.rho, p.mu)


def snapshot_steps(p: RunParams, dt: float) -> np.ndarray:
    """Step 0 and the first step at or after each requested snapshot time, without repeats."""
    if dt <= 0.0:
        return np.zeros(1, np.int64)
    steps = [0] + [int(math.ceil(t / dt - 1e-9)) for t in p.snapshot_times]
    return np.unique(np.asarray(steps, np.int64))


def drive(advance, progress=None, dt: float = 0.0, chunk: int = 16) -> tuple[int, int, float, float]:
    """Call advance(k, k_end) in chunks of about half a second until it stops.

    Returns (steps, stop code, residual, wall time of the stepping)."""
    k = 0
    t0 = time.perf_counter()
    while True:
        tc = time.perf_counter()
        k, code, residual = advance(k, k + chunk)
        if code != RUNNING:
            return int(k), int(code), float(residual), time.perf_counter() - t0
        if progress is not None:
            progress.update(k, k * dt, residual)
        chunk = int(min(max(chunk * 0.5 / max(time.perf_counter() - tc, 1e-6), 1), 1e6))


def threads_used(requested: int) -> int:
    """The numba threads a run gets: the requested number, at most what numba was started with."""
    import numba

    return max(1, min(requested, numba.config.NUMBA_NUM_THREADS))


def run(p: RunParams, progress=None) -> RunResult:
    """Run the simulation p describes; `progress` (a sphcore.progress.Progress) hears about long runs.

    The result records the threads that ran (a note says so when fewer than requested)."""
    import numba

    if not isinstance(p, RunParams):
        raise TypeError(f"run: expected a sphcore.RunParams, got {type(p).__name__} {_show(p)}; "
                        "build one with sphcore.RunParams(scheme=..., extension=..., h=..., hdx=...)")
    planned = check_resources(p)  # memory and time past the limits: one ParameterError before any work
    notes = []
    used = threads_used(p.threads)
    if used != p.threads:
        notes.append(f"threads: {p.threads} requested, {used} used (numba was started with NUMBA_NUM_THREADS = "
                     f"{numba.config.NUMBA_NUM_THREADS})")
        p = p.replace(threads=used)
    numba.set_num_threads(used)
    setup = resolve(p)
    t_build = time.perf_counter()
    problem, first_step_only, (dt, dt_bound, bounds) = build(p, setup)
    build_time = time.perf_counter() - t_build
    max_steps, budget_notes, cost = budget.step_budget(p, dt, dt_bound, first_step_only)
    if progress is not None and cost.seconds > max(LONG_RUN_S, 2 * planned.seconds):
        progress.note(f"with dt = {dt:.3g} s (the {dt_bound} bound) this run will take {cost.describe()}")
    constants = RunConstants(dt, p.mu, p.rho, setup.scene.gradp, p.tol, growth_bound(setup.scene, problem.x2),
                             max_steps)

    def record():
        return recorder.make_record(problem.walls, problem.lap_idx, problem.x2.size, snapshot_steps(p, dt),
                                    window_steps(p, dt, max_steps))

    integrator = setup.integrator
    integrator.make(problem.copy(), constants, record())(0, 1)  # compile or load: outside the timing
    rec = record()
    steps, code, residual, wall_time = drive(integrator.make(problem, constants, rec), progress, dt)
    if code == DIVERGED and steps == 0:
        refuse_unevaluable_start(p, setup.model, rec)
    if first_step_only and code == T_MAX:
        code = int(Stop.FIRST_STEP_ONLY)
    reason = REASONS[code]
    if progress is not None:
        progress.close(steps, steps * dt, residual, reason)
    result = assemble(p, setup.scene, setup.kernel, problem, rec, integrator, steps, reason, residual, dt, dt_bound,
                      bounds, wall_time)
    result.build_time_s = build_time
    result.notes = notes + budget_notes + result.notes
    return result


def build(p: RunParams, setup: Setup) -> tuple:
    """(the model's problem, first step only, (dt, the bound that set it, every bound by name)):
    the run's problem and its real time step, before any step."""
    problem = setup.model.build(p, setup.kernel, setup.extension, setup.scene)
    first_step_only = setup.scheme.first_step_only(setup.extension)
    # a first-step-only run takes the paper's first step (eq. 35) whatever the integrator: the
    # explicit dt, after which the wall node is singular unless the step left u unchanged (TAKR)
    step_rule = integrators.explicit_step if first_step_only else setup.integrator.time_step
    return problem, first_step_only, step_rule(problem, p, setup.scene)


def planned(p: RunParams, est):
    """The estimate of run `p` for `run --estimate` (docs/cli.md#what-a-run-costs): `est` (before
    the build) with the real time step of the built problem where building it is cheap, a column
    (the operator bound a Takeda wall sets: 3 to 7 times below the viscous one at h/dx = 20), else
    `est` itself. Nothing is stepped or written."""
    setup = resolve(p)
    if setup.model.kind != "column" or est.build_s > PLAN_BUILD_S:
        return est
    _, first_step_only, (dt, dt_bound, bounds) = build(p, setup)
    _, _, real = budget.step_budget(p, dt, dt_bound, first_step_only)
    return dataclasses.replace(real, bounds={k: v for k, v in bounds.items() if p.stability_bound or k != "operator"},
                               built=True)


#: the longest build `run --estimate` makes to find the real time step (estimated, one thread)
PLAN_BUILD_S = 5.0


def refuse_unevaluable_start(p: RunParams, model, rec) -> None:
    """ParameterError when the run diverged at step 0 because the model's evaluation of the
    initial state was not finite: no state of the run is finite, so there is nothing to record.
    It names the parameter, of the model's options and the physics, furthest from its usual value."""
    recorded = {"u": rec.snaps[0, 0], "mu <Lap u>": rec.snaps[1, 0], "the layer spread of u": rec.snaps[2, 0],
                "the wall series": rec.head[0]}
    bad = [what for what, values in recorded.items() if not np.all(np.isfinite(values))]
    if not bad:
        return
    name = most_unusual(p, (*model.options, "gradp", "mu", "rho", "u_top", "u_plug", "h", "hdx"))
    value = getattr(p, name)
    shown = f"{value:.3g}" if isinstance(value, float) else repr(value)
    raise ParameterError(f"{name}: {shown} leaves the {p.scheme} {p.model} model's evaluation of the initial state "
                         f"not finite ({bad[0]} at step 0): there is no state to record")


def state_of(reason: str, integrator, windowed: bool) -> str:
    """The state a run's slips and errors describe (docs/measurements.md#the-state-of-a-measurement):
    steady (a direct solve of the stationary state), window (a time mean over the run's window),
    stop_rule (the paper's eq. (18) fired), t_max, first_step (eq. (13)'s single step) or diverged."""
    if reason in ("diverged", "first_step_only"):
        return "first_step" if reason == "first_step_only" else reason
    if not integrator.steps_in_time:
        return "steady"
    if windowed:
        return "window"
    return "stop_rule" if reason == "converged" else "t_max"


def assemble(p, scene, kernel, problem, rec, integrator, steps, reason, residual, dt, dt_bound, bounds, wall_time):
    """The RunResult of a finished run: snapshots (step 0, the requested ones reached, the final
    state), the wall series, the slips by every estimator of `sphcore.slip` (of the final layers,
    or of their mean over the time window), the state they describe, and the costs."""
    u, lap, u_std = problem.layers()
    t_final = integrator.final_time(steps, dt, p)
    taken = rec.snap_steps <= steps
    t_snap = rec.snap_steps[taken] * dt
    missed = [t for t in p.snapshot_times if dt <= 0 or math.ceil(t / dt - 1e-9) > steps]
    keep_final = not (taken.any() and rec.snap_steps[taken][-1] == steps and t_snap[-1] == t_final)
    stack = [rec.snaps[i][taken] for i in range(3)]
    if keep_final:
        t_snap = np.append(t_snap, t_final)
        stack = [np.vstack([s, f[None]]) for s, f in zip(stack, (u, lap, u_std if u_std is not None else u))]
    walls = [slip.apply(functional, u) for functional in problem.walls]
    final_row = [t_final, walls[0], lap[problem.lap_idx[0]], walls[1], lap[problem.lap_idx[1]]]
    wall_series = recorder.series(rec, steps, final_row)
    column = slip.Column(problem.x2, scene.u_exact(problem.x2), p.h, scene.u_bottom, scene.u_top,
                         not problem.layered, kernel)
    counts = rec.window_count
    windowed = reason != "diverged" and counts.sum() > 0
    window = {}
    u_mean = None
    if windowed:  # every estimator is affine in u: the mean profile's slips are the slips' time means
        u_mean = rec.window_sum.sum(axis=0) / counts.sum()
        t_open = rec.window_steps[0] * dt
        slip_t = 0.5 * (wall_series[:, 1] - scene.u_bottom + wall_series[:, 3] - scene.u_top)
        window = {"slip_std": float(np.std(slip_t[wall_series[:, 0] >= t_open]))}
        if counts.min() > 0:
            halves = [slip.ESTIMATORS[slip.HEADLINE].estimate(column, rec.window_sum[k] / counts[k]) for k in (0, 1)]
            if None not in halves:
                window["slip_drift"] = halves[1] - halves[0]
    state = state_of(reason, integrator, windowed)
    slips = slip.estimates(column, u if u_mean is None else u_mean)
    if windowed:
        walls = [slip.apply(functional, u_mean) for functional in problem.walls]
    extra = {f"dt_{name}": value for name, value in bounds.items() if math.isfinite(value)}  # inf: no such bound
    extra.update(problem.attrs())
    extra["snapshot_times_missed"] = missed  # requested times after the run stopped: no profile for them
    extra["state"] = state
    if windowed:
        extra.update(window_start_s=t_open, window_end_s=steps * dt, window_steps=int(counts.sum()))
    notes = []
    if missed and dt <= 0:
        notes.append(f"snapshot times {times_text(missed)} s not kept: the {integrator.name} solve has no time steps")
    elif missed:
        notes.append(f"snapshot times {times_text(missed)} s not reached: the run stopped ({reason}) at "
                     f"t = {t_final:.4g} s")
    if p.window_start > 0 and not windowed and reason != "diverged":
        notes.append(f"no time window: the run stopped ({reason}) at t = {t_final:.4g} s, before the window "
                     f"opened at t = {p.window_start * slowest_time(p):.4g} s")
    return RunResult(**window, **problem.scalars(),
        params=p, x2=problem.x2, t=t_snap, u=stack[0], lap=stack[1],
        u_std=stack[2] if u_std is not None else None, u_exact=scene.u_exact(problem.x2),
        t_wall=wall_series[:, 0], u_wall=wall_series[:, 1], lap_wall=wall_series[:, 2],
        u_wall_top=wall_series[:, 3], lap_wall_top=wall_series[:, 4],
        slip_bottom=walls[0] - scene.u_bottom, slip_top=walls[1] - scene.u_top, slips=slips, state=state,
        u_mean=u_mean, residual=residual, steps=steps, dt=dt, dt_bound=dt_bound, stop_reason=reason,
        wall_time_s=wall_time, gradp=scene.gradp, pairs=problem.pairs, extra_attrs=extra, notes=notes,
        peak_memory_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0)


def times_text(times, shown: int = 6) -> str:
    """'0.1, 0.2' for a few times; the first and last few and how many in all for more (a note stays one
    short line whatever the number of snapshot times)."""
    text = [f"{t:g}" for t in times]
    if len(text) <= shown:
        return ", ".join(text)
    return f"{', '.join(text[:shown // 2])}, ..., {', '.join(text[-(shown // 2):])} ({len(text)} times)"


def warm_up(kind: str | None = None) -> list[str]:
    """Compile every jitted loop into numba's cache in this process: one tiny run of every
    scheme, model and integrator of the registries (of the models of `kind` only, when given).
    The pipeline does this before its parallel jobs, one kind after the other (`schemes.KINDS`:
    the column runs also compile the recorder's `_store` and `observe` for every signature, so the
    particle warm-up compiles only particle loops and can run beside the column jobs): two
    processes compiling the same function at once can corrupt the cache."""
    done = []
    for scheme in schemes.SCHEMES.values():
        for model in scheme.models.values():
            if kind is not None and model.kind != kind:
                continue
            for name in schemes.integrators_for(model):
                run(RunParams(scheme=scheme.name, model=model.name, integrator=name, **model.warm_up_case))
                done.append(f"{scheme.name}/{model.name}/{name}")
    return done

