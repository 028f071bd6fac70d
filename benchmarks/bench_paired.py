"""One lever at a time: the particle step of this checkout against the same step of a git revision, paired.

    python -m benchmarks.bench_paired --base REV [--rounds 30] [--steps 20] [--threads 1 [2 ...]] [--out PATH]
    # writes results/reports/bench_paired.md, or PATH (a lever's report of its own)

The machine's speed moves by up to 2x within minutes (docs/benchmarks.md), so two runs one after
the other compare the machine as much as the code. Here both codes step at once, in turn: the
revision `--base` (exported with `git archive` into a temporary folder) and this checkout each
run in a process of their own (`python benchmarks/bench_paired.py --worker` with its tree first
on the path, numba's cache folder its own, `sphcore.cache`), build the same case, take 20
untimed steps, and then `--rounds` times each takes `--steps` timed leap-frog steps while the
other waits (the order alternating round by round). Every round gives one ratio of the two
step times measured within a second of each other; the report gives their median and quartiles
and each side's median ms per step, with the 1-minute load average before and after.

A step is what `sphcore.run`'s leap-frog repeats: save, kick, drift, evaluate, kick, the
bound check, the closing evaluation and the layers' measurement (`integrators.particle_steps`),
at h = 1/60, h/dx = 2, L1 = 1, U0M, the size of `benchmarks.bench_pysph`'s case (wcsph with its
regulariser 0.01 h^2; the particles model without one, as `benchmarks.bench_particles`' first
case), as one pair of processes per model and per thread count of `--threads` (1 by default;
both sides on that many).
"""
from __future__ import annotations

import argparse
import os
import pathlib
import subprocess
import sys
import tempfile
import time

import numpy as np

#: the cases: the model and its options (RunParams keywords) beside h = 1/60, h/dx = 2, L1 = 1, U0M
CASES = {"wcsph": {"model": "wcsph", "regulariser": 0.01}, "particles": {"model": "particles"}}
WARM_UP = 20  # untimed steps before the first round


def worker(case: str, threads: int) -> None:
    """Build the case, step WARM_UP times, then per line of stdin (a number of steps) step that
    often and print the mean ms per step."""
    import numba

    from sphcore import driver, integrators
    from sphcore.params import RunParams

    numba.set_num_threads(threads)
    p = RunParams(scheme="lagrangian", extension="U0M", h="1/60", hdx=2, L1=1.0, threads=threads, **CASES[case])
    model, _, (dt, *_) = driver.build(p, driver.resolve(p))

    def step():
        model.save()
        integrators.kick_drift_kick(model, dt)
        model.bounded(1e9)
        model.evaluate()
        model.measure()

    for _ in range(WARM_UP):
        step()
    print("ready", flush=True)
    for line in sys.stdin:
        n = int(line)
        t0 = time.perf_counter()
        for _ in range(n):
            step()
        print(f"{1e3 * (time.perf_counter() - t0) / n:.6f}", flush=True)


def paired(trees: list[pathlib.Path], case: str, rounds: int, steps: int, threads: int) -> list[list[float]]:
    """ms per step of each tree, round by round (`worker`)."""
    procs = [subprocess.Popen([sys.executable, __file__, "--worker", case, "--threads", str(threads)],
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                              env={**os.environ, "PYTHONPATH": str(tree)})
             for tree in trees]
    try:
        for proc in procs:
            if proc.stdout.readline().strip() != "ready":
                raise SystemExit(f"bench_paired: the worker of {case} did not start (exit {proc.wait()})")
        ms = [[], []]
        for r in range(rounds):
            for i in ((0, 1) if r % 2 == 0 else (1, 0)):
                procs[i].stdin.write(f"{steps}\n")
                procs[i].stdin.flush()
                ms[i].append(float(procs[i].stdout.readline()))
        return ms
    finally:
        for proc in procs:
            proc.stdin.close()
            proc.wait()


def quartiles(values) -> tuple[float, float, float]:
    return tuple(float(q) for q in np.percentile(values, [50, 25, 75]))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.bench_paired", description=__doc__.splitlines()[0])
    ap.add_argument("--base", help="the git revision to compare this checkout with (required)")
    ap.add_argument("--rounds", type=int, default=30)
    ap.add_argument("--steps", type=int, default=20, help="timed steps of each side in a round")
    ap.add_argument("--threads", type=int, nargs="+", default=[1], help="numba threads of both sides, "
                    "one pair of processes for each count")
    ap.add_argument("--out", default="results/reports/bench_paired.md",
                    help="the report, relative to the repository root")
    ap.add_argument("--worker", choices=sorted(CASES), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        worker(args.worker, args.threads[0])
        return 0
    if not args.base:
        ap.error("--base: give the git revision to compare this checkout with")
    for name in ("rounds", "steps"):
        if getattr(args, name) < 1:
            ap.error(f"--{name}: {getattr(args, name)} must be at least 1")
    for threads in args.threads:
        if threads < 1:
            ap.error(f"--threads: {threads} must be at least 1")
    root = pathlib.Path(__file__).resolve().parents[1]
    commit = subprocess.run(["git", "rev-parse", "--verify", "--quiet", f"{args.base}^{{commit}}"], cwd=root,
                            capture_output=True, text=True).stdout.strip()
    if not commit:
        ap.error(f"--base: {args.base!r} is not a git revision of {root}")
    head = subprocess.run(["git", "describe", "--always", "--dirty"], cwd=root, capture_output=True,
                          text=True).stdout.strip()
    with tempfile.TemporaryDirectory(prefix="bench_paired-") as tmp:
        base = pathlib.Path(tmp)
        archive = subprocess.run(["git", "archive", commit], cwd=root, capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", str(base)], input=archive, check=True)
        lines = ["# One lever at a time: this checkout against a revision, paired (`python -m benchmarks.bench_paired`)",
                 "", f"<!-- this checkout: git {head}; base: {commit[:7]} -->", "",
                 f"h = 1/60, h/dx = 2, L1 = 1, U0M; {args.rounds} rounds of {args.steps} timed leap-frog "
                 f"steps each side, in turn, after {WARM_UP} untimed; ratio = this checkout's ms per step over "
                 f"{commit[:7]}'s in the same round.", "",
                 f"| case | threads | {commit[:7]} ms/step (median) | this checkout | ratio median | quartiles "
                 "| load |", "|---|---|---|---|---|---|---|"]
        for case in CASES:
            for threads in args.threads:
                load = os.getloadavg()[0]
                ms = paired([base, root], case, args.rounds, args.steps, threads)
                ratio = quartiles([b / a for a, b in zip(*ms)])
                lines.append(f"| {case} | {threads} | {quartiles(ms[0])[0]:.3f} | {quartiles(ms[1])[0]:.3f} | "
                             f"{ratio[0]:.3f} | {ratio[1]:.3f} - {ratio[2]:.3f} | {load:.2f} - "
                             f"{os.getloadavg()[0]:.2f} |")
                print(f"bench_paired: {case} on {threads} thread(s) done", file=sys.stderr, flush=True)
    from benchmarks import write_report  # here: a worker runs this file as a script, beside no package

    print(write_report(root / args.out, "\n".join(lines) + "\n"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
