r"""The leap-frog step of the `particles` and `wcsph` models: ms per step, throughput, what bounds it.

A step is the `leapfrog` integrator's: `sphcore.integrators.kick_drift_kick` (kick dt/2,
drift dt, evaluate, kick dt/2) and the closing evaluation, two evaluations at the same
positions. The package keeps a Verlet list (the particles sorted by cell, each target's
candidates within the cutoff plus a skin, rebuilt when a pair distance may have changed
by more than the skin), tabulates the kernel once per step and per fluid pair (the half
table) and sums from the tables
(`particles.Neighbours`, docs/schemes.md). The reference is the step of 8f25100
(`benchmarks.previous_step`: every drift re-sorts, re-scans the cells and tabulates every
ordered candidate; each evaluation sums every ordered pair), stepped the same way.

Both run the same steps from the same state, at the run's dt, at 1 and 2 threads,
interleaved `--repeats` times (the median of each; the machine is shared: the 1-minute
load average before and after each timing is in the table); warm-ups outside the
timings. They must agree to rounding (max |u_new - u_ref| / max |u| < 1e-12).

Throughput counts what it times. "full-step" pairs/s/thread divide the pairs of a
whole step (both evaluations; the neighbour list's upkeep, the exponential and the
tabulation included) by the step's time and the threads: "ordered" counts every (a, b)
a fluid particle sums (fluid and wall sources, self excluded), "unique" each fluid
pair once plus the fluid-wall pairs.

The parts of the step are timed inside the step sequence itself (the model's kick, drift
and evaluate and its list's rebuild and tabulate wrapped by a clock, `StepClock`), so
they add up to the step: the evaluation splits into the list's rebuild, the tabulation
and the rest (wall values or states and the pair sums; the wcsph model fills the fluid
pairs' half table inside its sums), and what lies outside the parts is listed too. The
last section sets them beside what bounds them: the exponential's throughput over a long
contiguous array and the memory bandwidth of a streaming read and of a copy.

Run from the repository root::

    python -m benchmarks.bench_particles [--steps 20] [--repeats 5] [--h 1/60]

prints a Markdown table and writes it to results/reports/bench_particles.md.
"""
from __future__ import annotations

import argparse
import math
import os
import platform
import statistics
import time
from pathlib import Path

import numba
import numpy as np

from benchmarks import previous_step, write_report
import sphcore
from sphcore import RunParams, extensions, integrators, io, kernels, scenes
from sphcore.params import parse_number
from sphcore.schemes import particle_loops as lk
from sphcore.schemes import particles as lg
from sphcore.schemes import wcsph

OUT = Path("results/reports/bench_particles.md")
#: (model, extension, regulariser, jitter)
CASES = (("particles", "U0M", 0.0, 0.0), ("particles", "U0M", 0.01, 0.0), ("particles", "ASM", 0.0, 0.0),
         ("particles", "ADAMI", 0.0, 0.3), ("wcsph", "U0M", 0.0, 0.0), ("wcsph", "U0M", 0.01, 0.3),
         ("wcsph", "ADAMI", 0.0, 0.3))
SKINS = (0.05, 0.1, 0.2, 0.4)


def steps(model, dt: float, n: int) -> float:
    """n leap-frog steps of the model's primitives (the `leapfrog` integrator's order); seconds."""
    t0 = time.perf_counter()
    for _ in range(n):
        integrators.kick_drift_kick(model, dt)
        model.evaluate()
    return time.perf_counter() - t0


#: evaluations per step of sphcore's `leapfrog` (docs/design.md#integrators)
EVALUATIONS_PER_STEP = 2


def pairs_per_evaluation(r) -> float:
    """The ordered pairs of one evaluation of a `leapfrog` run r (`RunResult.pairs` counts them over
    every evaluation: the first one and two a step)."""
    return r.pairs / (EVALUATIONS_PER_STEP * r.steps + 1)


def in_lattice_order(model) -> np.ndarray:
    u = np.empty(model.lat.n_particles)
    u[model.fluid.ids] = model.fluid.u
    return u


def build(model: str, ext: str, reg: float, jitter: float, h: float, skin: float = lg.SKIN):
    """The fast model, 8f25100's, and the leap-frog dt of one case."""
    p = RunParams(scheme="lagrangian", model=model, extension=ext, h=h, hdx=2.0, L1=1.0, regulariser=reg,
                  jitter=jitter, seed=1)
    scene, kernel, e = scenes.from_params(p), kernels.make(p.kernel, p.kernel_dim, p.support), extensions.get(ext)
    lat = lg.build(p, kernel, e, scene, skin=skin)
    if model == "particles":
        new = lg.ParticleModel(lat, p.mu, scene.gradp, scene)
        old = previous_step.PreviousParticles(previous_step.lattice(p, kernel, e, scene), p.mu, scene.gradp, scene)
    else:
        new = wcsph.WCSPHModel(lat, p, scene)
        old = previous_step.PreviousWCSPH(previous_step.lattice(p, kernel, e, scene), p, scene)
    return new, old, integrators.leapfrog_step(new, p, scene)[0]


def unique_pairs(nb: lg.Neighbours) -> int:
    """Each fluid pair once plus the fluid-wall pairs of the current tables."""
    return int(nb.ff.cnt.sum()) + int(nb.fw.cnt.sum())


def measure(h: float, n_steps: int, repeats: int) -> tuple[list[dict], list[str]]:
    rows, notes = [], []
    threads = [t for t in (1, 2) if t <= numba.config.NUMBA_NUM_THREADS]
    for model, ext, reg, jitter in CASES:
        new, old, dt = build(model, ext, reg, jitter, h)
        steps(new, dt, 2), steps(old, dt, 2)  # compile / load, outside the timings
        for t in threads:
            numba.set_num_threads(t)
            times = {"8f25100 (reference)": [], "Verlet half tables": []}
            loads = {k: [] for k in times}
            per_step, rebuilds = {}, []
            for _ in range(repeats):
                for label, m in zip(times, (old, new)):
                    before = os.getloadavg()[0]
                    pairs0, rebuilds0 = m.pairs, new.neighbours.rebuilds
                    times[label].append(steps(m, dt, n_steps))
                    loads[label].append((before, os.getloadavg()[0]))
                    per_step[label] = (m.pairs - pairs0) / n_steps
                    if m is new:
                        rebuilds.append(new.neighbours.rebuilds - rebuilds0)
            # the unique share of the ordered pairs, from the current tables (it hardly changes in n_steps)
            unique = per_step["Verlet half tables"] * unique_pairs(new.neighbours) / new.neighbours.pairs
            u_ref, u_new = in_lattice_order(old), in_lattice_order(new)
            diff = float(np.max(np.abs(u_new - u_ref)) / np.max(np.abs(u_ref)))
            if diff > 1e-12:
                raise AssertionError(f"{model} {ext}: new and reference u differ by {diff:.1e} of max |u|")
            for label, seconds in times.items():
                lo = min(b for b, _ in loads[label])
                hi = max(a for _, a in loads[label])
                rows.append(dict(case=f"{model}, {ext}, regulariser {reg:g}, jitter {jitter:g}", threads=t, code=label,
                                 ms=1e3 * statistics.median(seconds) / n_steps, ms_min=1e3 * min(seconds) / n_steps,
                                 ms_max=1e3 * max(seconds) / n_steps, pairs=per_step[label], unique=unique,
                                 load=(lo, hi), diff=diff,
                                 rebuilds=f"{min(rebuilds)}-{max(rebuilds)}" if label.startswith("Verlet") else None))
        numba.set_num_threads(threads[-1])
    for t in threads:  # the real integrator, from sphcore.run (measure and observe included), U0M
        for model in ("particles", "wcsph"):
            p = RunParams(scheme="lagrangian", model=model, extension="U0M", h=h, hdx=2.0, L1=1.0, tol=1e-300,
                          threads=t)
            dt = sphcore.run(p.replace(t_max=1e-9)).dt
            runs = [sphcore.run(p.replace(t_max=n_steps * dt * (1 - 1e-9))) for _ in range(repeats)]
            ms = statistics.median(1e3 * r.wall_time_s / r.steps for r in runs)
            per_step = EVALUATIONS_PER_STEP * pairs_per_evaluation(runs[0])
            notes.append(f"`sphcore.run` ({model}, U0M, {runs[0].steps} steps, {t} thread(s), measure and observe "
                         f"included): {ms:.2f} ms per step (median of {repeats}), {per_step / (ms * 1e-3) / t:.3g} "
                         "full-step ordered pairs/s/thread.")
    return rows, notes


class StepClock:
    """The time of each part of a model's step, taken where the part runs in the step sequence:
    the model's kick, drift and evaluate and its Verlet list's rebuild and tabulate are wrapped
    (instance attributes over the methods) to add their time to `seconds`."""

    PARTS = (("model", "kick"), ("model", "drift"), ("model", "evaluate"), ("neighbours", "rebuild"),
             ("neighbours", "tabulate"))

    def __init__(self, model):
        self.seconds = {name: 0.0 for _, name in self.PARTS}
        self.calls = {name: 0 for _, name in self.PARTS}
        for owner, name in self.PARTS:
            obj = model if owner == "model" else model.neighbours
            setattr(obj, name, self._timed(getattr(obj, name), name))

    def _timed(self, method, name):
        def timed(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return method(*args, **kwargs)
            finally:
                self.seconds[name] += time.perf_counter() - t0
                self.calls[name] += 1
        return timed


def measure_parts(h: float, n_steps: int, repeats: int) -> list[dict]:
    """Per model (U0M, regulariser 0, lattice) and thread count: `repeats` runs of n_steps steps of
    the leap-frog step with a `StepClock`; the step's time and its parts per step over all of them
    (kick, drift, the evaluation's rebuild, tabulation and rest, and the time outside the parts)."""
    rows = []
    for model in ("particles", "wcsph"):
        for t in [t for t in (1, 2) if t <= numba.config.NUMBA_NUM_THREADS]:
            numba.set_num_threads(t)
            new, _, dt = build(model, "U0M", 0.0, 0.0, h)
            steps(new, dt, 2)
            clock = StepClock(new)
            nb, total = new.neighbours, 0.0
            before = os.getloadavg()[0]
            for _ in range(repeats):
                total += steps(new, dt, n_steps)
            n = repeats * n_steps
            sec = clock.seconds
            parts = {"kick (both)": sec["kick"], "drift": sec["drift"], "rebuild": sec["rebuild"],
                     "tabulate": sec["tabulate"], "rest of the evaluation": sec["evaluate"] - sec["rebuild"] - sec["tabulate"],
                     "outside the parts": total - sec["kick"] - sec["drift"] - sec["evaluate"]}
            rows.append(dict(model=model, threads=t, step=1e3 * total / n, **{k: 1e3 * v / n for k, v in parts.items()},
                             rebuilds=clock.calls["rebuild"], steps=n, ordered=nb.pairs, unique=unique_pairs(nb),
                             slots=int(nb.ff.offs[-1]), load=(before, os.getloadavg()[0])))
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    return rows


def measure_skins(h: float, n_steps: int, repeats: int) -> list[dict]:
    """The skin's trade-off at 1 thread (wcsph, U0M, jitter 0.3): more candidates per pair against
    fewer rebuilds; ms per step over 5 n_steps steps (rebuilds amortised)."""
    rows = []
    numba.set_num_threads(1)
    for skin in SKINS:
        new, _, dt = build("wcsph", "U0M", 0.0, 0.3, h, skin)
        steps(new, dt, 2)
        best, rebuilds = math.inf, 0
        before = os.getloadavg()[0]
        for _ in range(max(1, repeats // 2)):
            r0 = new.neighbours.rebuilds
            best = min(best, steps(new, dt, 5 * n_steps))
            rebuilds = new.neighbours.rebuilds - r0
        rows.append(dict(skin=skin, ms=1e3 * best / (5 * n_steps), rebuilds=rebuilds, steps=5 * n_steps,
                         slots=int(new.neighbours.ff.offs[-1]), load=(before, os.getloadavg()[0])))
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    return rows


@numba.njit(fastmath=lk.FAST)
def exp_sum(x):
    s = 0.0
    for i in range(x.size):
        s += lk.exp_neg(x[i])
    return s


@numba.njit(fastmath=lk.FAST)
def stream_sum(x):
    s = 0.0
    for i in range(x.size):
        s += x[i]
    return s


@numba.njit
def stream_copy(x, y):
    for i in range(x.size):
        y[i] = x[i]


def measure_bounds(repeats: int) -> dict:
    """1 thread: exponentials per second (exp_neg over 10^6 arguments in [-9, 0], in cache), and the
    memory bandwidth of a streaming read and of a copy of 64 MB (out of every cache)."""
    numba.set_num_threads(1)
    x = -9.0 * np.random.default_rng(0).random(1_000_000)
    big = np.random.default_rng(1).random(8_000_000)
    out = np.empty_like(big)
    exp_sum(x), stream_sum(big), stream_copy(big, out)
    best = {"exp": math.inf, "read": math.inf, "copy": math.inf}
    before = os.getloadavg()[0]
    for _ in range(3 * repeats):
        for k, fn in (("exp", lambda: exp_sum(x)), ("read", lambda: stream_sum(big)),
                      ("copy", lambda: stream_copy(big, out))):
            t0 = time.perf_counter()
            fn()
            best[k] = min(best[k], time.perf_counter() - t0)
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    return {"exp_per_s": x.size / best["exp"], "read_GBs": big.nbytes / best["read"] / 1e9,
            "copy_GBs": 2 * big.nbytes / best["copy"] / 1e9, "load": (before, os.getloadavg()[0])}


def table(rows: list[dict], notes: list[str], h: float, n_steps: int, repeats: int) -> str:
    lines = [
        f"# The particle models' leap-frog step (h = 1/{round(1 / h)}, h/dx = 2, L1 = 1)",
        "",
        f"<!-- made by `python -m benchmarks.bench_particles`, sphcore {sphcore.__version__} "
        f"git {io.provenance()['git_commit']} -->",
        "",
        f"{n_steps} leap-frog steps (2 evaluations each), the median (min - max) of {repeats} "
        "interleaved repeats; "
        f"`{platform.processor() or platform.machine()}`, {os.cpu_count()} CPUs shared with other jobs "
        f"(load: the 1-minute load average, lowest before and highest after a timing), numba {numba.__version__} "
        f"({numba.threading_layer()} threading layer). Pairs: fluid-fluid and fluid-wall within the cutoff, self "
        "excluded. Full-step pairs/s/thread: the pairs of the step's two evaluations over the median step time (list "
        "upkeep, exponential, tabulation included); ordered: every pair each fluid particle sums, unique: each fluid "
        "pair once plus the fluid-wall pairs. Rebuilds: of the Verlet list, in each repeat's steps (range).",
        "",
        "| case | threads | code | ms/step | reference/new | full-step ordered pairs/s/thread "
        "| full-step unique pairs/s/thread | ordered pairs/step | rebuilds | load | max rel. diff of u |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        ref = next(q for q in rows if q["case"] == r["case"] and q["threads"] == r["threads"]
                   and q["code"].startswith("8f25100"))
        sec = r["ms"] * 1e-3 * r["threads"]
        lines.append(f"| {r['case']} | {r['threads']} | {r['code']} | {r['ms']:.2f} ({r['ms_min']:.2f} - "
                     f"{r['ms_max']:.2f}) | {ref['ms'] / r['ms']:.2f} "
                     f"| {r['pairs'] / sec:.3g} | {r['unique'] / sec:.3g} | {r['pairs']:.0f} "
                     f"| {'-' if r['rebuilds'] is None else r['rebuilds']} | {r['load'][0]:.2f} -> {r['load'][1]:.2f} "
                     f"| {r['diff']:.1e} |")
    return "\n".join(lines + [""] + [f"- {n}" for n in notes]) + "\n"


PART_NAMES = ("kick (both)", "drift", "rebuild", "tabulate", "rest of the evaluation", "outside the parts")


def parts_table(rows: list[dict], skins: list[dict], bounds: dict, h: float, n_steps: int, repeats: int) -> str:
    lines = ["", f"## Parts of the step (U0M, on the lattice, h = 1/{round(1 / h)}, {repeats} x {n_steps} steps)", "",
             "Each part timed where it runs inside the step sequence (`StepClock`), per step over all the steps; "
             "the parts add up to the step. Rebuild: wrap, sort by cell, spans of the Verlet list (only in the "
             "steps whose drift used up the skin); tabulate: the kernel tables at the current positions (particles: "
             "the fluid pairs' half table and the fluid-wall tables; wcsph: the fluid-wall tables, its fluid pairs' "
             "half table is filled inside its sums); rest of the evaluation: the list's skin check, the wall values "
             "or states and the pair sums (both evaluations); outside the parts: the step's own Python around them. "
             "Pair-sum pairs/s/thread (secondary): the two evaluations' ordered pairs over the rest of the evaluations.",
             "",
             "| model | threads | step (ms) | " + " | ".join(f"{k} (ms)" for k in PART_NAMES)
             + " | rebuilds | half-table slots | unique pairs | pair-sum ordered pairs/s/thread | load |",
             "|---|---|---|" + "---|" * len(PART_NAMES) + "---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['model']} | {r['threads']} | {r['step']:.2f} | "
                     + " | ".join(f"{r[k]:.3f}" for k in PART_NAMES)
                     + f" | {r['rebuilds']} in {r['steps']} | {r['slots']} | {r['unique']} "
                     f"| {2 * r['ordered'] / (r['rest of the evaluation'] * 1e-3) / r['threads']:.3g} "
                     f"| {r['load'][0]:.2f} -> {r['load'][1]:.2f} |")
    lines += ["", f"## The skin (wcsph, U0M, jitter 0.3, 1 thread, {5 * n_steps} steps)", "",
              "| skin / h | ms/step | rebuilds | half-table slots | load |", "|---|---|---|---|---|"]
    for r in skins:
        lines.append(f"| {r['skin']:g} | {r['ms']:.2f} | {r['rebuilds']} | {r['slots']} "
                     f"| {r['load'][0]:.2f} -> {r['load'][1]:.2f} |")
    one = {r["model"]: r for r in rows if r["threads"] == 1}
    lines += ["", "## What bounds the step (1 thread)", "",
              f"- exp_neg: {bounds['exp_per_s']:.3g} exponentials/s over 10^6 arguments in cache; memory: "
              f"{bounds['read_GBs']:.1f} GB/s streaming read, {bounds['copy_GBs']:.1f} GB/s copy (64 MB arrays; load "
              f"{bounds['load'][0]:.2f} -> {bounds['load'][1]:.2f}).",
              ]
    for m, r in one.items():
        exp_ms = 1e3 * r["slots"] / bounds["exp_per_s"]
        table_mb = 8e-6 * r["slots"]
        lines.append(f"- {m}: the half table has {r['slots']} slots, one exponential each ({exp_ms:.2f} ms at that "
                     f"rate), {table_mb:.1f} MB of table ({table_mb / bounds['read_GBs']:.2f} ms to read at the read "
                     f"bandwidth); in the step: tabulate {r['tabulate']:.2f} ms, rest of the evaluation "
                     f"{r['rest of the evaluation']:.2f} ms, the whole step {r['step']:.2f} ms.")
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--h", default="1/60")
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    h = parse_number(args.h, "h")
    rows, notes = measure(h, args.steps, args.repeats)
    text = table(rows, notes, h, args.steps, args.repeats) + parts_table(
        measure_parts(h, args.steps, args.repeats), measure_skins(h, args.steps, args.repeats),
        measure_bounds(args.repeats), h, args.steps, args.repeats)
    print(text)
    write_report(OUT, text)


if __name__ == "__main__":
    main()
