r"""Pair-loop throughput of the `lagrangian` scheme: numba at 1 and 2 threads vs plain numpy.

One evaluation of mu <Lap u> (eq. 3 with the extension's wall values,
`sphcore.schemes.particles.Neighbours`) is timed at h = 1/40 and 1/80 (hdx = 2,
L1 = 1) on a sheared state (rows shifted by random fractions of dx, u = u* plus
noise), so no lattice symmetry helps: at new positions (the Verlet list rebuilt:
cell sort and spans; kernel tables, wall values, pair sums) and from the tables
(wall values, pair sums: the second evaluation of a leap-frog step). A step's
first evaluation usually keeps the list (`benchmarks.bench_particles` times whole steps). The baseline is the
same formula over the same pairs in vectorised numpy (gather, np.exp,
np.bincount); its pair list comes from a k-d tree built outside the timing, so
numpy is *not* charged for the neighbour search while numba is. Both must agree
to 1e-12 of max |mu Lap u|. Warm-up outside the timings, best of several
repeats. The whole step against main's loop: `benchmarks.bench_particles`.

Run from the repository root::

    python -m benchmarks.bench_lagrangian [--extension ASM] [--repeats 7]

prints a Markdown table and writes it to results/reports/bench_lagrangian.md.
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import time
from pathlib import Path

import numba
import numpy as np
from scipy.spatial import cKDTree

from benchmarks import write_report
from sphcore import RunParams, extensions, kernels, scenes
from sphcore.schemes import particle_data
from sphcore.schemes import particles as lg

OUT = Path("results/reports/bench_lagrangian.md")
H = (1 / 40, 1 / 80)
#: cells at least reach/s1 x reach/s2, reach = R h + the Verlet skin
SPLITS = {"cells >= reach": (1, 1), "cells reach/2 x reach/3": (2, 3), "cells reach/2 x reach/12 (default)": lg.CELL_SPLIT,
          "cells reach/3 x reach/12": (3, 12)}


@dataclasses.dataclass
class Case:
    """A sorted particle state, its kernel tables and wall values."""

    lat: lg.Lattice
    fluid: particle_data.Fluid
    walls: particle_data.Walls
    neighbours: lg.Neighbours
    lap: np.ndarray
    mu: float

    def evaluate(self) -> int:
        """At new positions: rebuild the Verlet list (sort, spans), tabulate, evaluate."""
        self.neighbours.refresh(self.fluid, self.walls)
        return self.reevaluate()

    def reevaluate(self) -> int:
        """From the tables of the current positions."""
        return self.neighbours.laplacian(self.fluid, self.walls, self.mu, self.lap)


def make_case(h: float, ext_name: str, split: tuple, seed: int = 1) -> Case:
    p = RunParams(scheme="lagrangian", extension=ext_name, h=h, hdx=2.0, gradp=-3.0, mu=1.3)
    scene = scenes.from_params(p)
    lat = lg.build(p, kernels.make(p.kernel, p.kernel_dim, p.support), extensions.get(ext_name), scene, split)
    rng = np.random.default_rng(seed)
    fluid, walls = lat.copy_fluid(), lat.copy_walls()
    row = fluid.ids // lat.m1
    fluid.x1[:] = np.mod(fluid.x1 + rng.random(lat.n_rows)[row] * lat.dx, lat.grid.period)
    fluid.u[:] += 0.01 * rng.standard_normal(lat.n_particles)
    case = Case(lat, fluid, walls, lg.Neighbours(lat, walls.x1.size), np.empty(lat.n_particles), p.mu)
    case.evaluate()  # sorts the state, builds ghosts and wall values
    return case


def pair_list(case: Case):
    """(a, b, shift) of every fluid-fluid and fluid-wall pair within the cutoff (k-d tree)."""
    P, cut2 = case.lat.grid.period, case.lat.kc.cut2
    targets = np.c_[case.fluid.x1, case.fluid.x2 + 2.0]
    box = [P, 10.0]  # periodic in x1 only: x2 + 2 stays far from the x2 "period"

    def pairs(src_x1, src_x2, exclude_self):
        tree = cKDTree(np.c_[np.mod(src_x1, P), src_x2 + 2.0], boxsize=box)
        lists = cKDTree(targets, boxsize=box).query_ball_tree(tree, r=np.sqrt(cut2) * (1 + 1e-6))
        a = np.repeat(np.arange(len(lists)), [len(x) for x in lists])
        b = np.concatenate([np.asarray(x, dtype=np.int64) for x in lists])
        raw = src_x1[b] - case.fluid.x1[a]
        shift = np.where(raw > P / 2, -P, np.where(raw < -P / 2, P, 0.0))
        d1, d2 = src_x1[b] + shift - case.fluid.x1[a], src_x2[b] - case.fluid.x2[a]
        keep = (d1 * d1 + d2 * d2 < cut2) & ~(exclude_self & (a == b))
        return a[keep], b[keep], shift[keep]

    return pairs(case.fluid.x1, case.fluid.x2, True), pairs(case.walls.x1, case.walls.x2, False)


def numpy_laplacian(case: Case, fluid_pairs, wall_pairs) -> np.ndarray:
    """The pair sums of `particle_loops.pair_sums` over a pair list, vectorised."""
    f, w, kc, coef = case.fluid, case.walls, case.lat.kc, case.lat.coef
    n = f.x1.size
    a, b, shift = fluid_pairs
    d1, d2 = f.x1[b] + shift - f.x1[a], f.x2[b] - f.x2[a]
    e = np.exp(-(d1 * d1 + d2 * d2) * kc.inv_h2)
    s = np.bincount(a, e * (f.u[b] - f.u[a]), n)
    gam = np.bincount(a, e, n) + 1.0  # the self pair
    a, b, shift = wall_pairs
    d1, d2 = w.x1[b] + shift - f.x1[a], w.x2[b] - f.x2[a]
    e = np.exp(-(d1 * d1 + d2 * d2) * kc.inv_h2)
    beta = np.minimum(coef[4], 1.0 + w.db[b] / np.abs(f.x2[a] - w.yw[b]))
    ua = f.u[a]
    term = case.neighbours.val[b] + coef[3] * ((1.0 - beta) * ua + beta * w.ub[b]) - ua
    s += np.bincount(a, e * term, n)
    return case.mu * kc.C * s / (1.0 + coef[5] * (kc.gamma_scale * gam - 1.0))


def best_of(fn, repeats: int) -> float:
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def measure(ext_name: str, repeats: int) -> list[dict]:
    rows = []
    threads = [t for t in (1, 2) if t <= numba.config.NUMBA_NUM_THREADS]
    for h in H:
        base = make_case(h, ext_name, lg.CELL_SPLIT)
        fp, wp = pair_list(base)
        pairs = base.evaluate()
        if pairs != fp[0].size + wp[0].size:
            raise AssertionError(f"pair counts differ: numba {pairs}, numpy {fp[0].size + wp[0].size}")
        ref = numpy_laplacian(base, fp, wp)
        err = float(np.max(np.abs(ref - base.lap)) / np.max(np.abs(ref)))
        if err > 1e-12:
            raise AssertionError(f"numpy and numba Laplacians differ by {err:.2e} of max|lap| at h = {h:g}")
        t_np = best_of(lambda: numpy_laplacian(base, fp, wp), repeats)
        rows.append(dict(h=h, n=base.lat.n_particles, pairs=pairs, code="numpy (pairs given)", threads=1,
                         time=t_np, rate=pairs / t_np, err=err))
        for label, split in SPLITS.items():
            case = make_case(h, ext_name, split)
            for how, fn in (("new positions", case.evaluate), ("from the tables", case.reevaluate)):
                for t in threads:
                    numba.set_num_threads(t)
                    t_nb = best_of(fn, repeats)
                    rows.append(dict(h=h, n=case.lat.n_particles, pairs=pairs, code=f"numba, {label}, {how}",
                                     threads=t, time=t_nb, rate=pairs / t_nb, err=err))
        numba.set_num_threads(threads[-1])
    return rows


def table(rows: list[dict], ext_name: str, repeats: int, load: float) -> str:
    lines = [
        f"# Lagrangian pair-loop throughput ({ext_name}, hdx = 2, L1 = 1)",
        "",
        f"One evaluation of mu <Lap u>, best of {repeats}; `{platform.processor() or platform.machine()}`, "
        f"{os.cpu_count()} CPUs (1-min load average {load:.2f} before the run: other processes share "
        f"them), numba {numba.__version__}, numpy {np.__version__}. "
        "numba at new positions includes the rebuild of the Verlet list (cell sort, spans), the kernel tables and "
        "the wall values, from the tables the wall values; numpy is given the pair list (its neighbour search is "
        "not timed). "
        "Pairs: fluid-fluid and fluid-wall within the cutoff, self excluded.",
        "",
        "| h | particles | pairs | code | threads | time (ms) | pairs/s | pairs/s/thread "
        "| vs numpy | vs 1 thread | max rel. diff to numpy |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        same = [q for q in rows if q["h"] == r["h"]]
        numpy_rate = next(q["rate"] for q in same if q["code"].startswith("numpy"))
        one = next(q["rate"] for q in same if q["code"] == r["code"] and q["threads"] == 1)
        lines.append(
            f"| 1/{round(1 / r['h'])} | {r['n']} | {r['pairs']} | {r['code']} | {r['threads']} "
            f"| {1e3 * r['time']:.2f} | {r['rate']:.3g} | {r['rate'] / r['threads']:.3g} "
            f"| {r['rate'] / numpy_rate:.1f} | {r['rate'] / one:.2f} | {r['err']:.1e} |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--extension", default="ASM", choices=sorted(extensions.REGISTRY))
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args(argv)
    load = os.getloadavg()[0]
    text = table(measure(args.extension, args.repeats), args.extension, args.repeats, load)
    print(text)
    write_report(OUT, text)


if __name__ == "__main__":
    main()
