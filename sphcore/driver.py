r"""The run driver: the one loop every scheme and integrator shares (docs/design.md#the-run-driver).

A run is RunParams in, RunResult out. The driver

1. builds the problem of the scheme (a column operator or a particle model,
   `sphcore.schemes`) and the time step (`sphcore.timestep`);
2. makes the :class:`Record` (wall series, snapshots) and warms the
   integrator up on a scratch copy of the problem, outside every timing;
3. calls the integrator's ``advance(k, k_end)`` in chunks of about half a
   second, reporting progress between them, until it returns a stop reason;
4. measures the final state and assembles the RunResult.

An integrator (`sphcore.integrators`) turns a problem into ``advance``; at
every step it calls :func:`observe`, which records the wall series and the
snapshots and applies the stopping rule, eq. (18) of the paper:
max_i |mu <Lap u>_i - gradP| <= tol.

The wall series keeps steps 0..10 and then every `stride`-th step in a buffer
of `TAIL` rows; when the buffer fills, every other row is dropped and the
stride doubles, so a series never exceeds ~2000 points whatever the run's
length. The wall velocity of a step is the affine functional of the layer
velocities given by `sphcore.slip`.
"""
from __future__ import annotations

import collections
import enum
import math
import resource
import time

import numba
import numpy as np

from . import extensions, kernels, params, scenes, schemes, slip
from .params import ParameterError, RunParams
from .result import RunResult


class Stop(enum.IntEnum):
    """Why a run stopped (RUNNING: the chunk ended, call advance again)."""

    RUNNING = -1
    CONVERGED = 0  # eq. (18): max |mu <Lap u> - gradP| <= tol
    T_MAX = 1  # t reached t_max first
    DIVERGED = 2  # a non-finite or unbounded state: the last finite one is kept
    FIRST_STEP_ONLY = 3  # a scheme that is singular after the first step (continuous TAK)


REASONS = tuple(s.name.lower() for s in Stop if s >= 0)
RUNNING, CONVERGED, T_MAX = int(Stop.RUNNING), int(Stop.CONVERGED), int(Stop.T_MAX)
HEAD = 11  # steps 0..10 always kept
TAIL = 1024  # decimated buffer length (series <= HEAD + TAIL + 1 points)

#: everything observe() writes: wall series (head, tail, last; counters = [n_tail, stride]),
#: snapshots (snaps[0..2] = u, lap, u_std of the layers at snap_steps), the wall functionals
#: (wall_idx, wall_w, wall_off: u_wall[side] = wall_w . u[wall_idx] + wall_off; lap_idx: the
#: layer whose mu <Lap u> is the wall's) and the time window (window_steps = [first step, first
#: step of its second half], -1: no window; window_sum[half] = sum of the layer velocities over
#: the half's steps, window_count[half] their number)
Record = collections.namedtuple("Record", "head tail last counters snap_steps snaps wall_idx wall_w wall_off lap_idx "
                                "window_steps window_sum window_count")


def make_record(walls, lap_idx, n_layers: int, snap_steps, window_steps=(-1, -1)) -> Record:
    """A Record for layers of size n_layers; walls = (bottom, top) functionals (idx, w, offset);
    window_steps = (first step of the time window, first step of its second half) or (-1, -1)."""
    width = max(len(w[0]) for w in walls)
    wall_idx = np.zeros((2, width), np.int64)
    wall_w = np.zeros((2, width))
    for side, (idx, w, _) in enumerate(walls):
        wall_idx[side, :len(idx)] = idx
        wall_w[side, :len(w)] = w
    steps = np.asarray(snap_steps, np.int64)
    return Record(np.zeros((HEAD, 5)), np.zeros((TAIL, 5)), np.zeros(5), np.array([0, 1], np.int64), steps,
                  np.zeros((3, steps.size, n_layers)), wall_idx, wall_w,
                  np.array([w[2] for w in walls], dtype=float), np.asarray(lap_idx, np.int64),
                  np.asarray(window_steps, np.int64), np.zeros((2, n_layers)), np.zeros(2, np.int64))


@numba.njit(cache=True)
def _store(k, last, head, tail, counters):
    """Keep step k (the row `last`) in the head (k <= 10) or, every stride-th step, in the tail."""
    if k < HEAD:
        head[k, :] = last
        return
    stride = counters[1]
    if (k - HEAD) % stride != 0:
        return
    n_tail = counters[0]
    if n_tail == tail.shape[0]:  # compact: keep every other entry, double the stride
        half = n_tail // 2
        for i in range(half):
            tail[i, :] = tail[2 * i, :]
        n_tail = half
        stride *= 2
        counters[1] = stride
        if (k - HEAD) % stride != 0:
            counters[0] = n_tail
            return
    tail[n_tail, :] = last
    counters[0] = n_tail + 1


@numba.njit(cache=True)
def observe(rec, k, t, u, lap, u_std, residual, tol, max_steps):
    """Record step k at time t (layer velocities u, mu <Lap u> lap and row std u_std,
    empty for 1D) and apply the stopping rule; returns CONVERGED, T_MAX or RUNNING."""
    rec.last[0] = t
    for side in range(2):
        uw = rec.wall_off[side]
        for j in range(rec.wall_idx.shape[1]):
            uw += rec.wall_w[side, j] * u[rec.wall_idx[side, j]]
        rec.last[1 + 2 * side] = uw
        rec.last[2 + 2 * side] = lap[rec.lap_idx[side]]
    _store(k, rec.last, rec.head, rec.tail, rec.counters)
    if 0 <= rec.window_steps[0] <= k:
        half = 1 if k >= rec.window_steps[1] else 0
        rec.window_sum[half] += u
        rec.window_count[half] += 1
    for s in range(rec.snap_steps.shape[0]):
        if rec.snap_steps[s] == k:
            rec.snaps[0, s] = u
            rec.snaps[1, s] = lap
            if u_std.shape[0] == u.shape[0]:
                rec.snaps[2, s] = u_std
    if k >= 1 and residual <= tol:
        return CONVERGED
    if k >= max_steps:
        return T_MAX
    return RUNNING


def series(rec: Record, steps: int, final_row=None) -> np.ndarray:
    """The recorded wall series (n, 5): t, u_wall, lap_wall, u_wall_top, lap_wall_top. final_row
    (the state after the loop) is appended unless the series already ends at its time."""
    n_tail = int(rec.counters[0])
    rows = [rec.head[:min(steps + 1, HEAD)], rec.tail[:n_tail]]
    last = rec.last if final_row is None else np.asarray(final_row, dtype=float)
    ends = rows[1][-1] if n_tail else rows[0][-1]
    if ends[0] != last[0]:
        rows.append(last[None, :])
    return np.concatenate(rows)


# -- the loop -----------------------------------------------------------------------

RunConstants = collections.namedtuple("RunConstants", "dt mu rho gradp tol growth_bound max_steps")


def growth_bound(scene, x2) -> float:
    """A state beyond 1e6 times the natural velocity scale counts as diverged."""
    scale = max(np.max(np.abs(scene.u_exact(x2))), abs(scene.u_bottom), abs(scene.u_top),
                abs(scene.gradp) / scene.mu)
    return 1e6 * max(scale, 1e-12)


def window_steps(p: RunParams, dt: float, max_steps: int) -> tuple[int, int]:
    """(first step of the time window, first step of its second half), or (-1, -1) without one:
    the window opens at t = window_start / (pi^2 nu), window_start slowest-mode time constants
    (docs/measurements.md#the-state-of-a-measurement), and lasts to the run's end."""
    if p.window_start <= 0 or dt <= 0:
        return -1, -1
    first = int(math.ceil(p.window_start * slowest_time(p) / dt - 1e-9))
    return first, first + (max_steps - first + 1) // 2


def slowest_time(p: RunParams) -> float:
    """1/(pi^2 nu): the time constant of the slowest diffusion mode across the channel (width 1)."""
    return p.rho / (math.pi ** 2 * p.mu)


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


def run(p: RunParams, progress=None) -> RunResult:
    """Run the simulation p describes; `progress` (a sphcore.progress.Progress) hears about long runs."""
    from . import integrators

    params.check_resources(p)  # memory past the machine's: one ParameterError before any work
    numba.set_num_threads(max(1, min(p.threads, numba.config.NUMBA_NUM_THREADS)))
    scheme = schemes.get(p.scheme)
    model = scheme.model(p.model)
    kernel = kernels.make(p.kernel, p.kernel_dim, p.support)
    ext = extensions.get(p.extension)
    scene = scenes.from_params(p)
    integrator = integrators.get(p.integrator)
    t_build = time.perf_counter()
    problem = model.build(p, kernel, ext, scene)
    first_step_only = scheme.first_step_only(ext)
    # a first-step-only run takes the paper's first step (eq. 35) whatever the integrator: the
    # explicit dt, after which the wall node is singular unless the step left u unchanged (TAKR)
    step_rule = integrators.explicit_step if first_step_only else integrator.time_step
    dt, dt_bound, bounds = step_rule(problem, p, scene)
    build_time = time.perf_counter() - t_build
    max_steps, notes = step_budget(p, dt, dt_bound, first_step_only)
    constants = RunConstants(dt, p.mu, p.rho, scene.gradp, p.tol, growth_bound(scene, problem.x2), max_steps)

    def record():
        return make_record(problem.walls, problem.lap_idx, problem.x2.size, snapshot_steps(p, dt),
                           window_steps(p, dt, max_steps))

    integrator.make(problem.copy(), constants, record())(0, 1)  # compile or load: outside the timing
    rec = record()
    steps, code, residual, wall_time = drive(integrator.make(problem, constants, rec), progress, dt)
    if first_step_only and code == T_MAX:
        code = int(Stop.FIRST_STEP_ONLY)
    reason = REASONS[code]
    if progress is not None:
        progress.close(steps, steps * dt, residual, reason)
    result = assemble(p, scene, kernel, problem, rec, integrator, steps, reason, residual, dt, dt_bound, bounds,
                      wall_time)
    result.build_time_s = build_time
    result.notes = notes + result.notes
    return result


def step_budget(p: RunParams, dt: float, dt_bound: str, first_step_only: bool) -> tuple[int, list]:
    """(the most steps the run may take, notes): ceil(t_max/dt), at least one, so a t_max below
    dt takes one step and says so; more than params.MAX_STEPS steps is a ParameterError naming
    the parameter that made dt so small."""
    if first_step_only:
        return 1, []
    if dt <= 0:  # a steady solve
        return 0, []
    n = p.t_max / dt
    if n > params.MAX_STEPS:
        names = {"operator": ("dt_factor", "t_max"), "viscous": ("t_max", "c_visc", "mu", "rho"),
                 "force": ("t_max", "c_force", "gradp", "rho")}.get(dt_bound, ("t_max",))
        name = params.most_unusual(p, names)
        raise ParameterError(f"{name}: {getattr(p, name):.3g} gives t_max/dt = {n:.3g} time steps (dt = {dt:.3g} s "
                             f"by the {dt_bound} bound), more than {params.MAX_STEPS:.0e}")
    if n < 1 - 1e-9:
        return 1, [f"t_max = {p.t_max:.3g} s is below the time step dt = {dt:.3g} s: one step taken, to t = {dt:.3g} s"]
    return int(math.ceil(n - 1e-9)), []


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
    wall_series = series(rec, steps, final_row)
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
    extra = {f"dt_{name}": value for name, value in bounds.items()}
    extra.update(problem.attrs())
    extra["snapshot_times_missed"] = missed  # requested times after the run stopped: no profile for them
    extra["state"] = state
    if windowed:
        extra.update(window_start_s=t_open, window_end_s=steps * dt, window_steps=int(counts.sum()))
    notes = []
    if missed and dt <= 0:
        notes.append(f"snapshot times {', '.join(f'{t:g}' for t in missed)} s not kept: the {integrator.name} "
                     "solve has no time steps")
    elif missed:
        notes.append(f"snapshot times {', '.join(f'{t:g}' for t in missed)} s not reached: the run stopped "
                     f"({reason}) at t = {t_final:.4g} s")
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


def warm_up(kind: str | None = None) -> list[str]:
    """Compile every jitted loop into numba's cache in this process: one tiny run of every
    scheme, model and integrator of the registries (of the models of `kind` only, when given).
    The pipeline does this before its parallel jobs, one kind after the other (`schemes.KINDS`:
    the column runs also compile the driver's `_store` and `observe` for every signature, so the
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

