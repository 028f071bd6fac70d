"""The run-time estimate (`sphcore.params.estimate`) against measured runs, one case per scheme x model.

    python -m benchmarks.calibrate_estimate        # writes results/reports/bench_estimate.md

Each case runs to t_max (tol 1e-12: no early convergence, so the run takes the steps the
estimate counts) in a process of its own, after a warm-up run that keeps numba's compile or
cache load out of the timing. Measured: the CPU time of the run (build and solve, compiled
code, one thread for numba and the BLAS), which a shared machine's load does not inflate as it
does the wall time (printed beside). Estimated: `estimate(p)` before any work, as the CLI
prints it (its dt the largest the viscous, force and acoustic bounds allow), and `estimate(p, dt)`
with the run's own dt (the cost model alone). The ratio measured / estimated should lie within
[0.5, 2] on the project's 2-core machine; the load average is printed beside (the machine is
shared). docs/cli.md lists these cases.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time

from benchmarks import write_report

OUT = "results/reports/bench_estimate.md"
TIGHT = dict(tol=1e-12)
#: (scheme x model x integrator, RunParams) of every case docs/cli.md lists
CASES = [
    ("continuous column euler", dict(scheme="continuous", extension="U0M", h=0.01, hdx=20, t_max=0.1, **TIGHT)),
    ("continuous column implicit", dict(scheme="continuous", extension="ASM", h=0.005, hdx=20, integrator="implicit",
                                        t_max=2.0, **TIGHT)),
    ("continuous column steady", dict(scheme="continuous", extension="ASM", h=0.002, hdx=20, integrator="steady")),
    ("continuous column euler, ADAMI build", dict(scheme="continuous", extension="ADAMI", h=0.05, hdx=40,
                                                  t_max=1e-9)),
    ("eulerian column euler", dict(scheme="eulerian", extension="U0M", h=0.002, hdx=20, t_max=0.003, **TIGHT)),
    ("eulerian column implicit", dict(scheme="eulerian", extension="ASM", h=0.002, hdx=20, integrator="implicit",
                                      t_max=2.0, **TIGHT)),
    ("eulerian column steady", dict(scheme="eulerian", extension="ASM", h=0.001, hdx=20, integrator="steady")),
    ("eulerian column euler, ADAMI build", dict(scheme="eulerian", extension="ADAMI", h=0.05, hdx=100, t_max=1e-9)),
    ("lagrangian rows leapfrog", dict(scheme="lagrangian", model="rows", extension="TAK", h=0.01, hdx=2, t_max=0.02,
                                      **TIGHT)),
    ("lagrangian particles leapfrog", dict(scheme="lagrangian", model="particles", extension="TAK", h=0.02, hdx=2,
                                           L1=1, t_max=0.02, **TIGHT)),
    ("lagrangian particles leapfrog, jitter", dict(scheme="lagrangian", model="particles", extension="ASM", h=0.05,
                                                   hdx=2, L1=20, jitter=0.1, t_max=0.01, **TIGHT)),
    ("lagrangian wcsph leapfrog", dict(scheme="lagrangian", model="wcsph", extension="ASM", h=0.05, hdx=2, L1=1,
                                       t_max=0.1, **TIGHT)),
    ("lagrangian wcsph leapfrog, jitter", dict(scheme="lagrangian", model="wcsph", extension="U0M", h=1 / 30, hdx=2,
                                               L1=0.5, jitter=0.1, seed=1, t_max=0.05, **TIGHT)),
]

ONE = """
import json, sys, time
import sphcore
from sphcore import RunParams, params
kw = json.loads(sys.argv[1])
p = RunParams(**kw)
sphcore.run(p.replace(t_max=1e-9))  # warm-up: compile or load
cpu = time.process_time()
r = sphcore.run(p)
cpu = time.process_time() - cpu
before, model = params.estimate(p), params.estimate(p, r.dt)
print(json.dumps(dict(solve=r.wall_time_s, build=r.build_time_s, cpu=cpu, steps=r.steps, dt=r.dt,
                      before=before.seconds, before_steps=before.steps, before_dt=before.dt, model=model.seconds,
                      what=before.what)))
"""
#: one thread everywhere: numba's and the BLAS's (the banded LU of the implicit and steady solves)
ONE_THREAD = {"NUMBA_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def measure(kw: dict) -> dict:
    proc = subprocess.run([sys.executable, "-c", ONE, json.dumps(kw)], capture_output=True, text=True, check=True,
                          env={**os.environ, **ONE_THREAD})
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> str:
    lines = ["# The run-time estimate against measured runs", "",
             f"`python -m benchmarks.calibrate_estimate`, one thread, load average {os.getloadavg()[0]:.1f} at the "
             "start. measured = the CPU time of building and solving a run to t_max (warm numba cache; the wall time "
             "of the same, which the machine's load inflates, beside); before = `estimate(p)` as the CLI prints it "
             "before any work; model = `estimate(p, dt)` with the run's own dt.", "",
             "| case | steps (estimated) | measured s (wall s) | before s | measured / before | model s | "
             "measured / model |", "|---|---|---|---|---|---|---|"]
    t0 = time.perf_counter()
    for name, kw in CASES:
        m = measure(kw)
        lines.append(f"| {name}: {m['what']} | {m['steps']} ({m['before_steps']}) | {m['cpu']:.3g} "
                     f"({m['build'] + m['solve']:.3g}) | {m['before']:.3g} | {m['cpu'] / m['before']:.2f} | "
                     f"{m['model']:.3g} | {m['cpu'] / m['model']:.2f} |")
        print(lines[-1], flush=True)
    lines += ["", f"{time.perf_counter() - t0:.0f} s in all; load average {os.getloadavg()[0]:.1f} at the end.", ""]
    return write_report(OUT, "\n".join(lines))


if __name__ == "__main__":
    main()
