r"""What a `particles` or `wcsph` run costs: ms per step at 1 and 2 threads, dt, and the fixed cost of a run.

The off-lattice cases a sweep plans with: h/dx = 2, L1 = 1, jitter 0.3 (seed 1), the
paper's gradP = -9.8 and mu = 0.744, wcsph at its default c_sound_factor 10 (continuity
density, no background pressure), extensions U0M, ASM and TAK, h = 1/10 ... 1/40.

- ms/step: `RunResult.wall_time_s / steps` of `sphcore.run` over `--steps` steps
  (measurements and observation included), the best of `--repeats` runs;
- dt and the bound that set it (`RunResult.dt`, `dt_bound`);
- the fixed cost, in this process (numba's loops already loaded): the run's wall time
  minus its stepping, i.e. building the lattice and the Verlet list, the first
  evaluation, the time-step bounds (the Gershgorin radius tabulates the t = 0 lattice
  once more), the driver's warm-up step on a copy and the result; `build_time_s` is the
  part before the time step is known;
- the fixed cost of a fresh process, as a pipeline job pays it: ``python -m sphcore run``
  of one step, its whole wall time (interpreter, imports, numba's cache loaded, the run,
  the netCDF file), measured once per model at the finest h.

Run from the repository root::

    python -m benchmarks.bench_cost [--steps 100] [--repeats 2]

It writes results/reports/bench_cost.md.
"""
from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba

from benchmarks import write_report
import sphcore
from sphcore import RunParams, io

OUT = Path("results/reports/bench_cost.md")
HS = (10, 15, 20, 30, 40)  # 1/h
EXTENSIONS = ("U0M", "ASM", "TAK")
MODELS = ("particles", "wcsph")


def params(model: str, ext: str, inv_h: int, threads: int) -> RunParams:
    return RunParams(scheme="lagrangian", model=model, extension=ext, h=1.0 / inv_h, hdx=2.0, L1=1.0, jitter=0.3,
                     seed=1, gradp=-9.8, mu=0.744, tol=1e-300, threads=threads)


def timed_run(p: RunParams, steps: int) -> dict:
    dt = sphcore.run(p.replace(t_max=1e-9)).dt
    before = os.getloadavg()[0]
    t0 = time.perf_counter()
    r = sphcore.run(p.replace(t_max=steps * dt * (1 - 1e-9)))
    total = time.perf_counter() - t0
    return {"ms": 1e3 * r.wall_time_s / r.steps, "dt": r.dt, "bound": r.dt_bound, "fixed": total - r.wall_time_s,
            "build": r.build_time_s, "n": r.extra_attrs["n_particles"], "load": (before, os.getloadavg()[0])}


def fresh_process(model: str, ext: str, inv_h: int) -> float:
    """Wall seconds of `python -m sphcore run` of one step in a new process (numba's cache warm)."""
    args = ["--scheme", "lagrangian", "--model", model, "--extension", ext, "--h", f"1/{inv_h}", "--hdx", "2",
            "--L1", "1", "--jitter", "0.3", "--seed", "1", "--t-max", "1e-9", "--threads", "1"]
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "sphcore", "run", *args, "--out", str(Path(tmp) / "run.nc")]
        subprocess.run(cmd, check=True, capture_output=True)  # the cache filled, the files in the page cache
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True)
        return time.perf_counter() - t0


def measure(steps: int, repeats: int) -> tuple[list[dict], dict]:
    threads = [t for t in (1, 2) if t <= numba.config.NUMBA_NUM_THREADS]
    rows = []
    for model in MODELS:
        for ext in EXTENSIONS:
            for inv_h in HS:
                row = {"model": model, "ext": ext, "inv_h": inv_h}
                for t in threads:
                    best = min((timed_run(params(model, ext, inv_h, t), steps) for _ in range(repeats)),
                               key=lambda r: r["ms"])
                    row[t] = best
                rows.append(row)
    fresh = {model: fresh_process(model, "U0M", HS[-1]) for model in MODELS}
    return rows, fresh


def table(rows: list[dict], fresh: dict, steps: int, repeats: int) -> str:
    threads = [t for t in (1, 2) if t in rows[0]]
    lines = [
        "# The cost of a particle run (`python -m benchmarks.bench_cost`)",
        "",
        f"<!-- made by sphcore {sphcore.__version__} git {io.provenance()['git_commit']} -->",
        "",
        f"h/dx = 2, L1 = 1, jitter 0.3, gradP = -9.8, mu = 0.744; wcsph with c_sound_factor 10. ms/step: "
        f"`sphcore.run` over {steps} steps, best of {repeats}; fixed: the run's wall time minus its stepping "
        f"(lattice, Verlet list, first evaluation, Gershgorin bound, warm-up step, result), in a process whose "
        f"numba loops are loaded; build: its part before dt is known. `{platform.processor() or platform.machine()}`, "
        f"{os.cpu_count()} CPUs shared with other jobs (load: 1-minute load average before -> after the 1-thread run).",
        "",
        "| model | extension | h | particles | dt (s) | dt bound | " + " | ".join(f"ms/step, {t} thread(s)" for t in threads)
        + " | 2 threads / 1 thread | fixed (s) | build (s) | load |",
        "|---|---|---|---|---|---|" + "---|" * len(threads) + "---|---|---|---|",
    ]
    for r in rows:
        one = r[1]
        speed = f"{one['ms'] / r[2]['ms']:.2f}" if 2 in r else "-"
        lines.append(f"| {r['model']} | {r['ext']} | 1/{r['inv_h']} | {one['n']} | {one['dt']:.4g} | {one['bound']} | "
                     + " | ".join(f"{r[t]['ms']:.3f}" for t in threads)
                     + f" | {speed} | {one['fixed']:.2f} | {one['build']:.2f} "
                     f"| {one['load'][0]:.2f} -> {one['load'][1]:.2f} |")
    lines += ["", "A fresh process (`python -m sphcore run`, one step, U0M, h = 1/" + str(HS[-1]) + ", numba's cache "
              "warm), its whole wall time: " + ", ".join(f"{m} {s:.1f} s" for m, s in fresh.items()) + "."]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=2)
    args = ap.parse_args(argv)
    rows, fresh = measure(args.steps, args.repeats)
    text = table(rows, fresh, args.steps, args.repeats)
    print(text)
    write_report(OUT, text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
