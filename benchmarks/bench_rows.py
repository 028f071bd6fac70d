"""Factored lattice sums of the row model against the direct sums (one exponential per term).

    python -m benchmarks.bench_rows            # writes results/reports/bench_rows.md

The direct sums are the reference of tests/test_rows.py (`direct_run`,
`sum_tables`); the factored ones are the package's `sphcore.schemes.rows`.

1. One lattice sum E(delta, dy): max relative difference factored/direct over
   20000 random (delta, dy) per h/dx, and whether every pair has the same terms.
2. Seconds per leap-frog step against the number of rows, h/dx = 2 and 8,
   h = 1/10 ... 1/80, TAK: factored and direct in the same run, their ratio,
   max |u_factored - u_direct| after the steps and whether the lattice term
   counts are equal.
3. The tak_question run at h = 1/40, h/dx = 8 (TAK, tol = 1e-3) to its stopping
   rule, before (direct sums) and after (factored), one run each.

Every timing is the solve alone (compiled code, no I/O; the factored side is
RunResult.wall_time_s, the direct side times its jitted loop the same way: the
first evaluation and the steps), best of `REPEATS` in part 2 with the two
interleaved, after a warm-up run; ratios are taken within this run. The machine
is shared: the 1-minute load average (os.getloadavg) is given beside every
timing, taken right after it.
"""
from __future__ import annotations

import math
import os
import sys

import numba
import numpy as np

from benchmarks import write_report
import sphcore
from sphcore import RunParams, io
from tests.test_rows import direct_run, sum_tables

REPEATS = 5
STEPS = 100
HDX = (2, 8)
H = (1 / 10, 1 / 20, 1 / 40, 1 / 80)
TAK_RUN = RunParams(scheme="lagrangian", extension="TAK", h=1 / 40, hdx=8, model="rows", tol=1e-3)


def load() -> str:
    return f"{os.getloadavg()[0]:.2f}"


def per_step(h: float, hdx: float):
    """(factored result, direct u, direct terms, best factored s, best direct s) over STEPS steps."""
    base = RunParams(scheme="lagrangian", extension="TAK", h=h, hdx=hdx, model="rows", tol=1e-300)
    dt = sphcore.run(base.replace(t_max=1e-9)).dt
    p = base.replace(t_max=STEPS * dt * (1 - 1e-9))
    sphcore.run(p.replace(t_max=2 * dt * (1 - 1e-9)))  # warm-up: compile / load, touch memory
    direct_run(p, dt, 2)
    runs, direct = [], []
    for _ in range(REPEATS):  # interleaved, so a change of load hits both
        runs.append(sphcore.run(p))
        direct.append(direct_run(p, dt, STEPS))
    fast = min(runs, key=lambda r: r.wall_time_s)
    u, steps, terms, _ = direct[0]
    assert fast.steps == steps == STEPS
    return fast, u, terms, fast.wall_time_s, min(d[3] for d in direct)


def main(out="results/reports/bench_rows.md") -> str:
    lines = ["# Row-model lattice sums (`python -m benchmarks.bench_rows`)", "",
             f"<!-- made by sphcore {sphcore.__version__} git {io.provenance()['git_commit']} -->", "",
             f"Machine: {os.cpu_count()} cores, shared (load = 1-minute load average right after the timing); "
             f"the row model is serial (numba {numba.__version__}). Factored: `rows_loops.lattice_sum`; "
             "direct: one exponential per term (tests/test_rows.py).", "",
             "## 1. one lattice sum, factored vs direct (20000 random (delta, dy) per h/dx)", "",
             "| h/dx | max relative difference of E | same terms in every pair |", "|---|---|---|"]
    for hdx in (1.5, 2, 4, 8, 20):
        worst, same = sum_tables(hdx)
        lines.append(f"| {hdx:g} | {worst:.1e} | {'yes' if same else 'NO'} |")
    lines += ["", f"## 2. seconds per leap-frog step (TAK, {STEPS} steps, best of {REPEATS})", "",
              "| h/dx | h | rows | direct s/step | factored s/step | speedup | max abs(u diff) | same terms | load |",
              "|---|---|---|---|---|---|---|---|---|"]
    for hdx in HDX:
        for h in H:
            fast, u, terms, t_fast, t_direct = per_step(h, hdx)
            diff = float(np.max(np.abs(fast.u[-1] - u)))
            lines.append(f"| {hdx} | 1/{round(1 / h)} | {fast.x2.size} | {t_direct / STEPS:.3e} | "
                         f"{t_fast / STEPS:.3e} | {t_direct / t_fast:.1f} | {diff:.1e} | "
                         f"{'yes' if terms == fast.pairs else 'NO'} | {load()} |")
    lines += ["", "## 3. the tak_question run: TAK, h = 1/40, h/dx = 8, tol = 1e-3, to its stopping rule", "",
              "| sums | steps | stop | seconds | load | seconds / factored |", "|---|---|---|---|---|---|"]
    sphcore.run(TAK_RUN.replace(t_max=1e-6))  # warm-up
    fast = sphcore.run(TAK_RUN)
    load_fast = load()
    max_steps = int(math.ceil(TAK_RUN.t_max / fast.dt - 1e-9))
    u, steps, terms, t_direct = direct_run(TAK_RUN, fast.dt, max_steps)
    lines += [f"| direct (before) | {steps} | {'converged' if steps < max_steps else 't_max'} | {t_direct:.2f} | "
              f"{load()} | {t_direct / fast.wall_time_s:.1f} |",
              f"| factored (after) | {fast.steps} | {fast.stop_reason} | {fast.wall_time_s:.2f} | {load_fast} | 1 |",
              "", f"max abs(u diff) at the stop: {float(np.max(np.abs(fast.u[-1] - u))):.1e}; "
              f"same steps: {'yes' if steps == fast.steps else 'NO'}; "
              f"same lattice terms: {'yes' if terms == fast.pairs else 'NO'} ({fast.pairs} terms)."]
    return write_report(out, "\n".join(lines) + "\n")


if __name__ == "__main__":
    sys.stdout.write(main(*sys.argv[1:]))
