r"""sphcore against PySPH 1.0b2, side by side on the same two scenes: ms per step, throughput, agreement.

The scenes are those of `benchmarks/pysph_peer.py` (its docstring gives the formulas
PySPH computes; benchmarks/PYSPH_NOTES.md the measurements): h = 1/60, h/dx = 2,
L1 = 1 (14400 fluid particles, 1440 wall points), U0M dummy walls, the truncated
Gaussian of the same normalisation on both sides, Morris's regulariser 0.01 h^2
(PySPH's LaminarViscosity eta; sphcore's --regulariser) unless --regulariser says otherwise.

- **viscous**: v = 0, PySPH's LaminarViscosity and BodyForce; sphcore's `particles` model.
- **wcsph**: PySPH's TaitEOS (gamma = 1), SolidWallPressureBC,
  MomentumEquationPressureGradient, ContinuityEquation and LaminarViscosity; sphcore's
  `wcsph` model (c0 = 10 u_max, continuity density, p_bg = 0).

**The leading table sets each code's cheapest correct scheme for the scene side by
side**, each set up as its competent user would:

- sphcore: `sphcore.run`, i.e. its `leapfrog` integrator (kick-drift-kick, the paper's
  scheme): two evaluations per step, both from one tabulation of the kernel;
- PySPH: its own leap-frog, ``LeapFrogIntegrator`` with ``LeapFrogStep``
  (drift-kick-drift, one evaluation per step: correct here, it changes PySPH's slip by
  ~1e-6 u_max); only the particle properties the equations and the step use; periodic
  ghosts as deep as the scene needs (1 layer of radius_scale h for viscous, 2 for wcsph,
  whose wall pressure is evaluated on ghosts too); fixed h; and the neighbour search that
  was fastest here among those that give LinkedListNNPS's result, chosen by a trial run of
  every CPU NNPS of PySPH 1.0b2 in this same benchmark (its table is in the report). At 1 thread PySPH gets the faster of its serial
  build and its OpenMP build on one thread.

Secondary rows, labelled with what each side does: the identical kick-drift-kick scheme
(PySPH's EPECIntegrator with pysph_peer.py's KDKStep, two evaluations per step, against
`sphcore.run`), the identical drift-kick-drift scheme (PySPH's leap-frog against sphcore's
model primitives driven in that order, one tabulation and one evaluation per step), and
PySPH as this benchmark ran it before (19 extra properties, 2 ghost layers,
LinkedListNNPS, EPEC).

Timing, the same on both sides: the mean ms per step of one fresh run over its timed
steps, compilation, the first evaluation and PySPH's warm-up steps excluded; the best
of `--repeats` runs, interleaved (sphcore, PySPH, sphcore, ...) in one process of this
benchmark, the 1-minute load average read before and after every run (the machine is
shared). sphcore's time is `RunResult.wall_time_s` (measurements and observation at
every step included); PySPH's the script's timed steps (integrator.step only).

Throughput counts what is timed: full-step pairs per second per thread, the exponential,
the tabulation, the neighbour search and everything else in the step included.
"ordered": every (a, b) pair a fluid particle sums (fluid and wall sources, self
excluded), counted in each evaluation; "unique": each fluid pair once, plus the fluid-wall
pairs, per evaluation. Both codes are charged their own evaluations per step.

After the same steps at the same dt the two codes' slips (the deviation u - u* of the two
layers nearest each wall extrapolated to it, both walls averaged) and binned profiles
(layer means of width dx) are compared, as v_rms/u_max and max |rho - rho0|/rho0.

Run from the repository root::

    python -m benchmarks.bench_pysph [--steps 200] [--repeats 3] [--regulariser 0.01]

It writes results/reports/bench_pysph.md. Without PySPH (/tmp/pysphvenv/bin/python,
or $PYSPH_PYTHON) it prints one line and stops.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

from benchmarks import write_report
import sphcore
from sphcore import RunParams, extensions, integrators, io, kernels, scenes, schemes

OUT = Path("results/reports/bench_pysph.md")
PEER = Path(__file__).with_name("pysph_peer.py")
PYSPH_PYTHON = os.environ.get("PYSPH_PYTHON", "/tmp/pysphvenv/bin/python")
SETUP = "bash /work/shared/tools/setup_pysph.sh /tmp/pysphvenv"
H, HDX, L1 = 1 / 60, 2.0, 1.0
WARMUP = 5  # PySPH's untimed steps after its first evaluation
NNPS = ("ll", "box", "sh", "esh", "ci", "sfc", "strat_hash", "strat_sfc", "tree", "comp_tree")
#: PySPH as this benchmark ran it before: EPEC, the script's 19 extra properties, 2 ghost layers
FORMER = {"integrator": "kdk", "props": "all", "n_layers": 2.0, "nnps": "ll"}
UNIQUE_FLUID_PAIRS = 761_160  # the lattice's fluid pairs within the cutoff, each once (half of the ordered 1,522,320)


def pysph_missing() -> str | None:
    """Why PySPH cannot run, or None."""
    if not Path(PYSPH_PYTHON).exists():
        return f"no {PYSPH_PYTHON}"
    probe = subprocess.run([PYSPH_PYTHON, "-c", "import pysph; print(pysph.__version__)"], capture_output=True,
                           text=True, timeout=120)
    if probe.returncode != 0:
        return f"{PYSPH_PYTHON} cannot import pysph ({probe.stderr.strip().splitlines()[-1:]})"
    return None


def loadavg() -> float:
    return os.getloadavg()[0]


def sphcore_params(scene: str, regulariser: float, threads: int) -> RunParams:
    model = "particles" if scene == "viscous" else "wcsph"
    return RunParams(scheme="lagrangian", model=model, extension="U0M", h=H, hdx=HDX, L1=L1, tol=1e-300,
                     regulariser=regulariser, threads=threads)


def run_sphcore(p: RunParams, steps: int) -> dict:
    """`sphcore.run` of p for exactly `steps` steps: ms per step, the result, the load before and after;
    and the process CPU ms per step, from the CPU time of this run less that of a one-step run."""
    c0 = time.process_time()
    dt = sphcore.run(p.replace(t_max=1e-9)).dt
    c1 = time.process_time()
    before = loadavg()
    r = sphcore.run(p.replace(t_max=steps * dt * (1 - 1e-9)))
    c2 = time.process_time()
    if r.steps != steps:
        raise AssertionError(f"sphcore took {r.steps} steps, not {steps}")
    return {"ms": 1e3 * r.wall_time_s / r.steps, "load": (before, loadavg()), "result": r,
            "cpu_ms": 1e3 * ((c2 - c1) - (c1 - c0)) / (steps - 1),
            "ordered": 2 * r.pairs / (2 * r.steps + 1), "evals": 2}  # the model's first evaluation counted too


def run_sphcore_dkd(p: RunParams, steps: int) -> dict:
    """sphcore's model primitives driven as PySPH's leap-frog (drift dt/2, evaluate, kick dt,
    drift dt/2: one tabulation and one evaluation per step), timed over `steps` steps after one
    untimed step (the model built and its loops loaded outside the timing)."""
    numba.set_num_threads(p.threads)
    scene = scenes.from_params(p)
    model = schemes.get(p.scheme).model(p.model).build(p, kernels.make(p.kernel, p.kernel_dim, p.support),
                                                       extensions.get(p.extension), scene)
    dt = integrators.leapfrog_step(model, p, scene)[0]

    def step():
        model.drift(0.5 * dt)
        model.evaluate()
        model.kick(dt)
        model.drift(0.5 * dt)

    step()
    pairs0 = model.pairs
    before = loadavg()
    t0 = time.perf_counter()
    for _ in range(steps):
        step()
    seconds = time.perf_counter() - t0
    return {"ms": 1e3 * seconds / steps, "load": (before, loadavg()), "ordered": (model.pairs - pairs0) / steps,
            "evals": 1}


def run_pysph(scene: str, threads: int, steps: int, dt: float, regulariser: float, integrator: str = "leapfrog",
              nnps: str = "ll", props: str = "minimal", n_layers: float | None = None) -> dict:
    """pysph_peer.py as a subprocess: ms per step (the mean of its timed steps), its JSON, the load
    before and after it."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "peer.json"
        cmd = [PYSPH_PYTHON, str(PEER), "--scene", scene, "--h", "1/60", "--hdx", str(HDX), "--L1", str(L1),
               "--steps", str(steps), "--warmup", str(WARMUP), "--threads", str(threads), "--dt", repr(dt),
               "--eta", repr(regulariser if regulariser > 0 else 1e-12), "--integrator", integrator,
               "--nnps", nnps, "--props", props, "--out", str(out)]
        if n_layers is not None:
            cmd += ["--n-layers", repr(n_layers)]
        before = loadavg()
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=3600)
        after = loadavg()
        if proc.returncode != 0:
            return {"error": (proc.stderr.strip().splitlines() or ["no output"])[-1][:200]}
        data = json.loads(out.read_text())
    evals = data["integrator"]["evaluations_per_step_counted"]
    return {"ms": data["ms_per_step"]["mean"], "load": (before, after), "peer": data,
            "cpu_ms": data["cpu_ms_per_step"]["mean"],
            "ordered": evals * data["pairs_per_evaluation"], "evals": evals}


def best_of(runs: list[dict]) -> dict:
    ok = [r for r in runs if "error" not in r]
    return min(ok, key=lambda r: r["ms"]) if ok else runs[0]


#: a neighbour search counts as correct when both walls' slips after the trial equal LinkedListNNPS's
#: to this fraction of u_max (rounding: ~1e-9 measured; PySPH 1.0b2's StratifiedSFCNNPS gives the
#: wcsph scene's top wall a slip 0.012 u_max off after 40 steps, 0.013 after 200)
NNPS_AGREEMENT = 1e-6


def _wall_slips(peer: dict) -> np.ndarray:
    snap = peer["snapshots"][-1]
    return np.array([snap["slip_bottom"], snap["slip_top"]])


def nnps_trial(scene: str, dt: float, regulariser: float, steps: int) -> tuple[str, int, list[dict]]:
    """Every CPU NNPS of PySPH with its leap-frog at 1 thread, each checked against LinkedListNNPS
    (NNPS_AGREEMENT), then the fastest correct one serial (threads 0) too: (the fastest correct
    NNPS, its faster thread mode, the trial's rows)."""
    rows = []
    for name in NNPS:
        r = run_pysph(scene, 1, steps, dt, regulariser, nnps=name)
        rows.append({"nnps": name, "threads": 1, **r})
    reference = next(r for r in rows if r["nnps"] == "ll" and "error" not in r)
    u_max = abs(sphcore_params(scene, regulariser, 1).gradp) / (8 * sphcore_params(scene, regulariser, 1).mu)
    for r in rows:
        if "error" not in r:
            r["wall_slip_diff"] = float(np.max(np.abs(_wall_slips(r["peer"]) - _wall_slips(reference["peer"]))) / u_max)
            if r["wall_slip_diff"] > NNPS_AGREEMENT:
                r["error"] = f"wrong result: a wall slip {r['wall_slip_diff']:.2g} u_max off LinkedListNNPS's"
    fastest = min((r for r in rows if "error" not in r), key=lambda r: r["ms"])["nnps"]
    serial = run_pysph(scene, 0, steps, dt, regulariser, nnps=fastest)
    rows.append({"nnps": fastest, "threads": 0, **serial})
    best = min((r for r in rows if "error" not in r and r["nnps"] == fastest), key=lambda r: r["ms"])
    return fastest, best["threads"], rows


def compare(r, peer: dict) -> dict:
    """Slip, binned profile, v_rms and the density of both codes after the same steps."""
    snap = peer["snapshots"][-1]
    prof = snap["profile"]
    u_peer = np.asarray(prof["u_exact_centre"]) + np.asarray(prof["u_minus_uexact_mean"])
    u_max = abs(r.gradp) / (8 * r.params.mu)
    slip_peer = 0.5 * (snap["slip_bottom"] + snap["slip_top"])
    return {"slip": r.slip, "slip_pysph": slip_peer, "dslip": abs(r.slip - slip_peer) / u_max,
            "dprofile": float(np.max(np.abs(r.u[-1] - u_peer)) / u_max),
            "v_rms": r.v_rms_rel, "v_rms_pysph": snap["v_rms_over_umax"],
            "rho": r.rho_dev_max, "rho_pysph": snap["max_rho_err"], "steps": snap["step"]}


def measure(steps: int, repeats: int, regulariser: float, trial_steps: int) -> dict:
    threads = [t for t in (1, 2) if t <= numba.config.NUMBA_NUM_THREADS]
    out = {}
    for scene in ("viscous", "wcsph"):
        dt = sphcore.run(sphcore_params(scene, regulariser, 1).replace(t_max=1e-9)).dt
        fastest, serial_or_omp, trial = nnps_trial(scene, dt, regulariser, trial_steps)
        rows = {}
        for t in threads:
            runs = {k: [] for k in ("sphcore", "pysph", "pysph_kdk", "sphcore_dkd", "pysph_former")}
            pysph_threads = serial_or_omp if t == 1 else t
            for _ in range(repeats):
                runs["sphcore"].append(run_sphcore(sphcore_params(scene, regulariser, t), steps))
                runs["pysph"].append(run_pysph(scene, pysph_threads, steps - WARMUP, dt, regulariser, nnps=fastest))
                runs["sphcore_dkd"].append(run_sphcore_dkd(sphcore_params(scene, regulariser, t), steps))
                runs["pysph_kdk"].append(run_pysph(scene, pysph_threads, steps - WARMUP, dt, regulariser,
                                                   integrator="kdk", nnps=fastest))
                if t == 1:
                    runs["pysph_former"].append(run_pysph(scene, 1, steps - WARMUP, dt, regulariser, **FORMER))
            rows[t] = {k: best_of(v) for k, v in runs.items() if v}
        one = rows[1]
        out[scene] = {"dt": dt, "nnps": fastest, "pysph_threads_1": serial_or_omp, "trial": trial, "rows": rows,
                      "agreement": compare(one["sphcore"]["result"], one["pysph"]["peer"]),
                      "agreement_kdk": compare(one["sphcore"]["result"], one["pysph_kdk"]["peer"]),
                      "fluid_wall_pairs": one["pysph"]["peer"]["pairs_t0"]["fluid<-wall"]["pairs"]}
    return out


def fmt_load(load) -> str:
    return f"{load[0]:.2f} -> {load[1]:.2f}"


def throughput(row: dict, threads: int, wall_pairs: int) -> tuple[float, float]:
    """(ordered, unique) full-step pairs per second per thread of a timed row."""
    seconds = row["ms"] * 1e-3
    unique = row["evals"] * (UNIQUE_FLUID_PAIRS + wall_pairs)
    return row["ordered"] / seconds / threads, unique / seconds / threads


def table(res: dict, steps: int, repeats: int, regulariser: float, trial_steps: int, version: str) -> str:
    eta = regulariser if regulariser > 0 else 1e-12
    lines = [
        "# sphcore against PySPH 1.0b2 (`python -m benchmarks.bench_pysph`)",
        "",
        f"<!-- made by sphcore {sphcore.__version__} git {io.provenance()['git_commit']}, PySPH {version} -->",
        "",
        f"h = 1/60, h/dx = 2, L1 = 1 (14400 fluid particles, 1440 wall points), U0M, {steps} steps at the same dt "
        f"on both sides, regulariser {regulariser:g} (PySPH eta {eta:g}). Each timing is the mean ms per step of one "
        f"fresh run (compilation, first evaluation and warm-up excluded); the best of {repeats} runs, interleaved; "
        f"`{platform.processor() or platform.machine()}`, {os.cpu_count()} CPUs shared with other jobs (load: the "
        "1-minute load average before -> after the best run). Throughput: full-step pairs per second per thread "
        "(ordered: every pair a fluid particle sums, in each evaluation; unique: each fluid pair once plus the "
        "fluid-wall pairs, per evaluation; the exponential, the tabulation, the neighbour search included).",
        "",
        "## Each code's cheapest correct scheme",
        "",
        "sphcore: `sphcore.run` (kick-drift-kick, 2 evaluations per step from one tabulation, measurements "
        "included). PySPH: LeapFrogIntegrator + LeapFrogStep (1 evaluation per step), minimal properties, ghosts "
        "as deep as the scene needs, fixed h, the fastest NNPS of the trial below that gives LinkedListNNPS's result.",
        "",
        "| scene | threads | sphcore ms/step | PySPH ms/step | PySPH / sphcore | PySPH setup | load (sphcore) "
        "| load (PySPH) | slip diff / u_max | max profile diff / u_max |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for scene, s in res.items():
        a = s["agreement"]
        for t, rows in s["rows"].items():
            sp, py = rows["sphcore"], rows["pysph"]
            mode = "serial build" if (t == 1 and s["pysph_threads_1"] == 0) else f"OpenMP {t} thread(s)"
            lines.append(f"| {scene} | {t} | {sp['ms']:.2f} | {py['ms']:.1f} | **{py['ms'] / sp['ms']:.1f}** "
                         f"| leap-frog, {s['nnps']}, {py['peer']['nnps']['domain_n_layers']:g} ghost layer(s), "
                         f"{mode} | {fmt_load(sp['load'])} | {fmt_load(py['load'])} | {a['dslip']:.1e} "
                         f"| {a['dprofile']:.1e} |")
    lines += ["", "The same runs' process CPU time per step (1 thread; on a shared machine it counts only the time "
              "the process ran, not the time it waited for a core): "
              + "; ".join(f"{scene} sphcore {s['rows'][1]['sphcore']['cpu_ms']:.2f} ms, PySPH "
                          f"{s['rows'][1]['pysph']['cpu_ms']:.1f} ms "
                          f"({s['rows'][1]['pysph']['cpu_ms'] / s['rows'][1]['sphcore']['cpu_ms']:.1f}x)"
                          for scene, s in res.items()) + "."]
    lines += ["", "Slip and profile differences after the same steps (1 thread); the schemes differ (sphcore "
              "kick-drift-kick, PySPH drift-kick-drift), so they agree to the schemes' O(dt) difference in the "
              "transient:", "",
              "| scene | dt (s) | steps | slip sphcore | slip PySPH | v_rms/u_max sphcore, PySPH "
              "| max abs(rho - rho0)/rho0 sphcore, PySPH |", "|---|---|---|---|---|---|---|"]
    for scene, s in res.items():
        a = s["agreement"]
        v = "-" if a["v_rms"] is None else f"{a['v_rms']:.2e}, {a['v_rms_pysph']:.2e}"
        rho = "-" if a["rho"] is None else f"{a['rho']:.2e}, {a['rho_pysph']:.2e}"
        lines.append(f"| {scene} | {s['dt']:.4e} | {a['steps']} | {a['slip']:.8e} | {a['slip_pysph']:.8e} | {v} "
                     f"| {rho} |")
    lines += ["", "## Throughput of the same runs", "",
              "| scene | threads | code | evaluations/step | ordered pairs/step | full-step ordered pairs/s/thread "
              "| full-step unique pairs/s/thread |", "|---|---|---|---|---|---|---|"]
    for scene, s in res.items():
        for t, rows in s["rows"].items():
            for key, label in (("sphcore", "sphcore (run)"), ("pysph", "PySPH (leap-frog)")):
                row = rows[key]
                o, u = throughput(row, t, s["fluid_wall_pairs"])
                lines.append(f"| {scene} | {t} | {label} | {row['evals']:g} | {row['ordered']:.0f} | {o:.3g} "
                             f"| {u:.3g} |")
    lines += ["", "## Secondary: identical schemes, and PySPH as this benchmark ran it before", "",
              "| scene | threads | comparison | sphcore ms/step | PySPH ms/step | PySPH / sphcore | load (sphcore) "
              "| load (PySPH) |", "|---|---|---|---|---|---|---|---|"]
    for scene, s in res.items():
        for t, rows in s["rows"].items():
            pairs = [("kick-drift-kick, 2 evaluations per step (sphcore.run; PySPH EPECIntegrator + KDKStep)",
                      rows["sphcore"], rows["pysph_kdk"]),
                     ("drift-kick-drift, 1 evaluation per step (sphcore's model primitives; PySPH LeapFrog)",
                      rows["sphcore_dkd"], rows["pysph"])]
            if "pysph_former" in rows:
                pairs.append(("sphcore.run against PySPH as run before: EPEC, 19 extra properties, 2 ghost layers, "
                              "LinkedListNNPS", rows["sphcore"], rows["pysph_former"]))
            for label, sp, py in pairs:
                if "error" in py:
                    lines.append(f"| {scene} | {t} | {label} | {sp['ms']:.2f} | failed: {py['error']} | - "
                                 f"| {fmt_load(sp['load'])} | - |")
                    continue
                lines.append(f"| {scene} | {t} | {label} | {sp['ms']:.2f} | {py['ms']:.1f} | {py['ms'] / sp['ms']:.1f} "
                             f"| {fmt_load(sp['load'])} | {fmt_load(py['load'])} |")
    lines += ["", "With the identical kick-drift-kick scheme the two codes compute the same thing: after the same "
              "steps (1 thread)", "",
              "| scene | slip diff / u_max | max profile diff / u_max |", "|---|---|---|"]
    for scene, s in res.items():
        a = s["agreement_kdk"]
        lines.append(f"| {scene} | {a['dslip']:.1e} | {a['dprofile']:.1e} |")
    lines += ["", f"## PySPH's neighbour searches ({trial_steps} leap-frog steps each, 1 thread)", "",
              "| scene | NNPS | threads (0: serial build) | ms/step | load |", "|---|---|---|---|---|"]
    for scene, s in res.items():
        for r in s["trial"]:
            ms = f"{r['ms']:.1f}, not used: {r['error']}" if "ms" in r and "error" in r else (
                f"failed: {r['error']}" if "error" in r else f"{r['ms']:.1f}")
            load = fmt_load(r["load"]) if "load" in r else "-"
            lines.append(f"| {scene} | {r['nnps']} | {r['threads']} | {ms} | {load} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--trial-steps", type=int, default=30, help="timed steps of each NNPS trial run")
    ap.add_argument("--regulariser", type=float, default=0.01)
    args = ap.parse_args(argv)
    why = pysph_missing()
    if why:
        print(f"bench_pysph: skipped, PySPH is absent: {why} (build it with: {SETUP})")
        return 0
    version = subprocess.run([PYSPH_PYTHON, "-c", "import pysph; print(pysph.__version__)"], capture_output=True,
                             text=True).stdout.strip()
    res = measure(args.steps, args.repeats, args.regulariser, args.trial_steps)
    text = table(res, args.steps, args.repeats, args.regulariser, args.trial_steps, version)
    print(text)
    write_report(OUT, text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
