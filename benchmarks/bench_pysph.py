r"""sphcore against PySPH 1.0b2 on the same two scenes: ms per step, pair evaluations per second, agreement.

The scenes are those of `benchmarks/pysph_peer.py` (its docstring gives the formulas
PySPH computes; benchmarks/PYSPH_NOTES.md the earlier measurements): h = 1/60, h/dx = 2,
L1 = 1 (14400 fluid particles, 1440 wall points), U0M dummy walls, the truncated
Gaussian of the same normalisation on both sides, Morris's regulariser 0.01 h^2
(PySPH's LaminarViscosity eta; sphcore's --regulariser) unless --regulariser says otherwise.

- **viscous**: v = 0, PySPH's LaminarViscosity and BodyForce; sphcore's `particles` model.
- **wcsph**: PySPH's TaitEOS (gamma = 1), SolidWallPressureBC,
  MomentumEquationPressureGradient, ContinuityEquation and LaminarViscosity; sphcore's
  `wcsph` model (c0 = 10 u_max, continuity density, p_bg = 0).

**Each code's cheapest correct step**, the same kick-drift-kick (kick dt/2, drift dt,
evaluate, kick dt/2):

- sphcore: `sphcore.run` with its `leapfrog` integrator, two evaluations per step from one
  tabulation of the kernel: the rates at the drifted state for the second kick, then at
  the kicked state for the next first kick (`integrators.kick_drift_kick` and the closing
  evaluation; with the continuity equation the closing evaluation is what keeps sound
  waves bounded, docs/design.md, "Why the leap-frog evaluates twice");
- PySPH: ``LeapFrogIntegrator`` with pysph_peer.py's two-stage kick-drift-kick stepper
  (``--integrator leapfrog-kdk``), one evaluation per step, the step a PySPH user writes
  (correct for the viscous scene; for wcsph its density lags, as above), set up as a
  competent user would: only the particle
  properties the equations and the stepper use, periodic ghosts as deep as the scene
  needs (1 layer of radius_scale h for viscous, 2 for wcsph, whose wall pressure is
  evaluated on ghosts too), fixed h, and the neighbour search that was fastest here among
  those that give LinkedListNNPS's result: a trial runs every CPU NNPS of PySPH 1.0b2
  `--trial-repeats` times for `--trial-steps` timed steps, interleaved, and takes the lowest
  median (an NNPS whose run is wrong, or 5 times as long as LinkedListNNPS's, is not run
  again: it cannot be the one). At 1 thread PySPH gets the faster (by the median of as many interleaved trial
  runs) of its serial build and its OpenMP build on one thread.

The identical scheme on both sides, for the agreement (and a time): PySPH's
``EPECIntegrator`` with the same stepper (``--integrator kdk``, two evaluations per step,
sphcore's `leapfrog` operation for operation), at 1 thread in the first round.

Same dt, same number of steps; after them the two codes' slips (the deviation u - u* of
the two layers nearest each wall extrapolated to it, both walls averaged), binned
profiles (layer means of width dx), v_rms/u_max and max |rho - rho0|/rho0 are compared.

Timing: one run's mean ms per step over its timed steps (sphcore: `RunResult.wall_time_s /
steps`, compilation and the first evaluation outside, the measurement and observation of
every step inside; PySPH: its timed `integrator.step` calls, compilation, the first
evaluation and 5 warm-up steps outside). `--repeats` rounds, each running every
configuration once in the order (scene, threads, sphcore then PySPH), both scenes in this
one process; the tables give the median over the rounds, the spread (min - max), and the
1-minute load average (lowest before - highest after the rounds; every run's own in the
last table).

Pair evaluations per second count the ordered pairs (a, b) a fluid particle a sums (fluid
and wall b within the cutoff, self excluded), once per evaluation, times the evaluations
per step each code does (counted: sphcore 2, PySPH 1 with its leap-frog, 2 with EPEC), over the step's time: the whole step,
neighbour search, kernel and everything else included. sphcore's count is its own
(`RunResult.pairs`, every evaluation of the run), PySPH's is recounted from its
neighbour lists at the start and at the end of its first round's runs (their mean). The wcsph wall-pressure sums (wall <- fluid) are
not counted on either side.

2 threads: sphcore's 2-thread step against its own 1-thread step (medians of the same
rounds), and its 2-thread results against the 1-thread ones, bitwise: the `sphcore.run`
results (layer profiles, wall series, slips, v_rms, rho) and the particle arrays (x1, x2,
u, and v, rho for wcsph) after the same leap-frog steps.

The compile flags of both sides are read from what ran: numba's target CPU and features
and the fastmath flags of sphcore's pair loops; the compiler and flags in the debug
information of PySPH's generated module (compyle) and of its prebuilt NNPS module.

Run from the repository root::

    python -m benchmarks.bench_pysph [--steps 200] [--repeats 5] [--trial-steps 20] [--trial-repeats 3]

It writes results/reports/bench_pysph.md. Without PySPH (/tmp/pysphvenv/bin/python,
or $PYSPH_PYTHON) it prints one line and stops.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import llvmlite.binding
import numba
import numpy as np

from benchmarks import write_report
from benchmarks.bench_particles import EVALUATIONS_PER_STEP, pairs_per_evaluation
from benchmarks.bench_particles import steps as leapfrog_steps
import sphcore
from sphcore import RunParams, driver, io
from sphcore.schemes import particle_loops

OUT = Path("results/reports/bench_pysph.md")
PEER = Path(__file__).with_name("pysph_peer.py")
PYSPH_PYTHON = os.environ.get("PYSPH_PYTHON", "/tmp/pysphvenv/bin/python")
SETUP = "bash /work/shared/tools/setup_pysph.sh /tmp/pysphvenv"
H, HDX, L1 = 1 / 60, 2.0, 1.0
SCENES = ("viscous", "wcsph")
WARMUP = 5  # PySPH's untimed steps after its first evaluation
NNPS = ("ll", "box", "sh", "esh", "ci", "sfc", "strat_hash", "strat_sfc", "tree", "comp_tree")
#: a neighbour search counts as correct when both walls' slips and every layer mean of u after the
#: trial equal LinkedListNNPS's to this fraction of u_max (the others agree to rounding; PySPH 1.0b2's
#: ZOrderNNPS and StratifiedSFCNNPS are about 1e-2 u_max off here after a few steps)
NNPS_AGREEMENT = 1e-6
#: the CPU features that decide how numba's loops vectorise, as LLVM names them
VECTOR_FEATURES = ("sse4.2", "avx", "avx2", "fma", "avx512f")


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


def say(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def sphcore_params(scene: str, regulariser: float, threads: int) -> RunParams:
    model = "particles" if scene == "viscous" else "wcsph"
    return RunParams(scheme="lagrangian", model=model, integrator="leapfrog", extension="U0M", h=H, hdx=HDX, L1=L1,
                     tol=1e-300, regulariser=regulariser, threads=threads)


def u_max_of(scene: str, regulariser: float) -> float:
    p = sphcore_params(scene, regulariser, 1)
    return abs(p.gradp) / (8 * p.mu)


def run_sphcore(p: RunParams, steps: int, dt: float) -> dict:
    """`sphcore.run` of p for exactly `steps` steps: ms per step, the result, the load before and after,
    and the ordered pairs per evaluation (`bench_particles.pairs_per_evaluation`)."""
    before = loadavg()
    r = sphcore.run(p.replace(t_max=steps * dt * (1 - 1e-9)))
    if r.steps != steps:
        raise AssertionError(f"sphcore took {r.steps} steps, not {steps}")
    return {"ms": 1e3 * r.wall_time_s / r.steps, "load": (before, loadavg()), "result": r,
            "evals": EVALUATIONS_PER_STEP, "pairs_per_eval": pairs_per_evaluation(r)}


def run_pysph(scene: str, threads: int, steps: int, dt: float, regulariser: float, nnps: str,
              count_pairs: bool = True, timeout: float = 3600.0, integrator: str = "leapfrog-kdk") -> dict:
    """pysph_peer.py as a subprocess for `steps` steps in all (WARMUP of them untimed) with `integrator`:
    ms per step (the mean of its timed steps), its JSON, the load before and after it, the subprocess's
    wall seconds; stopped after `timeout` seconds."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "peer.json"
        cmd = [PYSPH_PYTHON, str(PEER), "--scene", scene, "--h", "1/60", "--hdx", str(HDX), "--L1", str(L1),
               "--steps", str(steps - WARMUP), "--warmup", str(WARMUP), "--threads", str(threads), "--dt", repr(dt),
               "--eta", repr(regulariser if regulariser > 0 else 1e-12), "--integrator", integrator,
               "--nnps", nnps, "--out", str(out)]
        if not count_pairs:
            cmd.append("--no-pair-count")
        before, t0 = loadavg(), time.perf_counter()
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            return {"error": f"stopped after {timeout:.0f} s", "load": (before, loadavg())}
        seconds, after = time.perf_counter() - t0, loadavg()
        if proc.returncode != 0:
            return {"error": (proc.stderr.strip().splitlines() or ["no output"])[-1][:200], "load": (before, after)}
        data = json.loads(out.read_text())
    res = {"ms": data["ms_per_step"]["mean"], "load": (before, after), "peer": data, "seconds": seconds,
           "evals": data["integrator"]["evaluations_per_step_counted"]}
    if count_pairs:
        res["pairs_per_eval"] = 0.5 * (data["pairs_t0"]["pairs_fluid_dest"] + data["pairs_end"]["pairs_fluid_dest"])
    return res


def spread(runs: list[dict]) -> dict:
    """Median, min and max ms per step of the runs that ran, the load (lowest before, highest after)."""
    ok = [r for r in runs if "error" not in r]
    if not ok:
        return {"error": runs[0]["error"], "n": 0}
    ms = [r["ms"] for r in ok]
    return {"median": statistics.median(ms), "min": min(ms), "max": max(ms), "n": len(ms),
            "load": (min(r["load"][0] for r in ok), max(r["load"][1] for r in ok))}


def profile_of(peer: dict) -> np.ndarray:
    prof = peer["snapshots"][-1]["profile"]
    return np.asarray(prof["u_exact_centre"]) + np.asarray(prof["u_minus_uexact_mean"])


def wall_slips(peer: dict) -> np.ndarray:
    snap = peer["snapshots"][-1]
    return np.array([snap["slip_bottom"], snap["slip_top"]])


#: a trial run of a neighbour search is stopped after this many times LinkedListNNPS's first run
#: (PySPH 1.0b2's StratifiedHashNNPS takes 50-60 times as long a step here)
TRIAL_TIMEOUT = 5.0


def nnps_trial(scene: str, dt: float, regulariser: float, steps: int, repeats: int) -> tuple[str, int, list[dict]]:
    """Every CPU NNPS of PySPH at 1 thread (OpenMP build), `repeats` interleaved rounds of `steps`
    timed steps (after WARMUP untimed ones), LinkedListNNPS first in each. A run must give
    LinkedListNNPS's slips and layer means (NNPS_AGREEMENT) and finish within TRIAL_TIMEOUT times
    LinkedListNNPS's first run (which compiles PySPH's module if needed); an NNPS one of whose runs
    does not is not run again. The fastest by its median of those that passed every round; then
    that one's OpenMP build on 1 thread against its serial build, `repeats` interleaved pairs. Returns (the NNPS, the faster thread mode by the
    pairs' medians: 1 OpenMP, 0 serial, the trial's rows)."""
    u_max = u_max_of(scene, regulariser)
    reference = None

    def run(name, threads, timed=True):
        timeout = TRIAL_TIMEOUT * reference["seconds"] if timed and reference is not None else 3600.0
        r = run_pysph(scene, threads, steps + WARMUP, dt, regulariser, name, count_pairs=False, timeout=timeout)
        if "error" not in r and reference is not None:
            r["diff"] = max(float(np.max(np.abs(wall_slips(r["peer"]) - wall_slips(reference["peer"])))),
                            float(np.max(np.abs(profile_of(r["peer"]) - profile_of(reference["peer"]))))) / u_max
            if r["diff"] > NNPS_AGREEMENT:
                r["error"] = f"wrong result: {r['diff']:.2g} u_max off LinkedListNNPS's"
        say(f"  trial {scene} {name} threads {threads}: {r.get('ms', float('nan')):.1f} ms/step {r.get('error', '')}")
        return r

    nnps_runs = {name: [] for name in NNPS}
    for _ in range(repeats):
        for name in NNPS:
            if any("error" in r for r in nnps_runs[name]):
                continue
            nnps_runs[name].append(run(name, 1))
            if reference is None:
                if "error" in nnps_runs["ll"][0]:
                    raise SystemExit(f"bench_pysph: PySPH's LinkedListNNPS run failed: {nnps_runs['ll'][0]['error']}")
                reference = nnps_runs["ll"][0]
    rows = [{"stage": "NNPS", "nnps": name, "threads": 1, "runs": rs, **spread(rs)} for name, rs in nnps_runs.items()]
    fastest = min((r for r in rows if r["n"] == repeats), key=lambda r: r["median"])["nnps"]
    mode_runs = {1: [], 0: []}
    for _ in range(repeats):
        for threads, rs in mode_runs.items():
            rs.append(run(fastest, threads, timed=False))  # the serial build may compile first
    modes = [{"stage": "build", "nnps": fastest, "threads": t, "runs": rs, **spread(rs)} for t, rs in mode_runs.items()]
    mode = min((r for r in modes if r["n"] == repeats), key=lambda r: r["median"])["threads"]
    return fastest, mode, rows + modes


def compare(r, peer: dict) -> dict:
    """Slip, binned profile, v_rms and the density of both codes after the same steps."""
    snap = peer["snapshots"][-1]
    u_max = abs(r.gradp) / (8 * r.params.mu)
    slip_peer = 0.5 * (snap["slip_bottom"] + snap["slip_top"])
    out = {"slip": r.slip, "slip_pysph": slip_peer, "dslip": abs(r.slip - slip_peer) / u_max,
           "dprofile": float(np.max(np.abs(r.u[-1] - profile_of(peer))) / u_max),
           "v_rms": r.v_rms_rel, "v_rms_pysph": snap["v_rms_over_umax"],
           "rho": r.rho_dev_max, "rho_pysph": snap["max_rho_err"], "steps": snap["step"]}
    if r.v_rms_rel is not None:
        out["dv_rms"] = abs(r.v_rms_rel - snap["v_rms_over_umax"])
        out["drho"] = abs(r.rho_dev_max - snap["max_rho_err"])
    return out


#: what `run_equal` compares of two `sphcore.run` results
RESULT_FIELDS = ("u", "lap", "u_wall", "lap_wall", "u_wall_top", "lap_wall_top", "slip_bottom", "slip_top",
                 "residual", "v_rms_rel", "rho_dev_max")


def max_diff(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b))) if a.size else 0.0


def run_equal(a, b) -> tuple[bool, float]:
    """(bitwise equal, max abs difference) of two sphcore.run results over RESULT_FIELDS."""
    pairs = [(getattr(a, f), getattr(b, f)) for f in RESULT_FIELDS if getattr(a, f) is not None]
    equal = all(np.array_equal(np.asarray(x), np.asarray(y)) for x, y in pairs)
    return equal, max(max_diff(x, y) for x, y in pairs)


def particle_state(p: RunParams, steps: int) -> dict:
    """The particle arrays after `steps` leap-frog steps (`bench_particles.steps`) on sphcore.run's
    model of p (`driver.build`: the model evaluated at its initial state), on p.threads threads."""
    numba.set_num_threads(p.threads)
    model, _, (dt, _, _) = driver.build(p, driver.resolve(p))
    leapfrog_steps(model, dt, steps)
    state = {name: getattr(model.fluid, name).copy() for name in ("x1", "x2", "u")}
    if p.model == "wcsph":
        state.update(v=model.v.copy(), rho=model.rho.copy())
    return state


def threads_check(scene: str, regulariser: float, steps: int, results: dict) -> dict:
    """sphcore's 2-thread results against its 1-thread ones: every round's sphcore.run result, and the
    particle arrays after `steps` steps."""
    one = results[1][0]
    runs = [run_equal(one, r) for t in results for r in results[t]]
    states = {t: particle_state(sphcore_params(scene, regulariser, t), steps) for t in (1, 2)}
    arrays = {k: (bool(np.array_equal(states[1][k], states[2][k])), max_diff(states[1][k], states[2][k]))
              for k in states[1]}
    return {"runs_equal": all(e for e, _ in runs), "runs_max_diff": max(d for _, d in runs), "n_runs": len(runs),
            "arrays": arrays}


def measure(steps: int, repeats: int, regulariser: float, trial_steps: int, trial_repeats: int) -> dict:
    if numba.config.NUMBA_NUM_THREADS < 2:
        raise SystemExit(f"bench_pysph: numba has {numba.config.NUMBA_NUM_THREADS} thread; the benchmark needs 2")
    res = {}
    for scene in SCENES:
        dt = sphcore.run(sphcore_params(scene, regulariser, 1).replace(t_max=1e-9)).dt  # also compiles
        say(f"{scene}: dt = {dt:.6g}; NNPS trial")
        nnps, mode, trial = nnps_trial(scene, dt, regulariser, trial_steps, trial_repeats)
        res[scene] = {"dt": dt, "nnps": nnps, "pysph_threads_1": mode, "trial": trial,
                      "runs": {(code, t): [] for t in (1, 2) for code in ("sphcore", "pysph")}}
    for k in range(repeats):
        for scene in SCENES:
            s = res[scene]
            for t in (1, 2):
                sp = run_sphcore(sphcore_params(scene, regulariser, t), steps, s["dt"])
                py = run_pysph(scene, s["pysph_threads_1"] if t == 1 else t, steps, s["dt"], regulariser, s["nnps"],
                               count_pairs=k == 0)  # the same pairs in every round: counted in the first
                s["runs"]["sphcore", t].append(sp)
                s["runs"]["pysph", t].append(py)
                if k == 0 and t == 1:  # the identical scheme, for the agreement
                    s["kdk"] = run_pysph(scene, s["pysph_threads_1"], steps, s["dt"], regulariser, s["nnps"],
                                         integrator="kdk")
                say(f"round {k + 1} {scene} {t} thread(s): sphcore {sp['ms']:.2f}, PySPH "
                    f"{py.get('ms', float('nan')):.1f} ms/step {py.get('error', '')}")
    for scene in SCENES:
        s = res[scene]
        for (code, t), runs in s["runs"].items():
            if any("error" in r for r in runs):
                raise SystemExit(f"bench_pysph: PySPH failed on {scene}, {t} thread(s): "
                                 f"{next(r for r in runs if 'error' in r)['error']}")
        if "error" in s["kdk"]:
            raise SystemExit(f"bench_pysph: PySPH's EPEC run failed on {scene}: {s['kdk']['error']}")
        s["agreement"] = compare(s["runs"]["sphcore", 1][0]["result"], s["kdk"]["peer"])
        s["agreement_leapfrog"] = compare(s["runs"]["sphcore", 1][0]["result"], s["runs"]["pysph", 1][0]["peer"])
        s["threads"] = threads_check(scene, regulariser, steps,
                                     {t: [r["result"] for r in s["runs"]["sphcore", t]] for t in (1, 2)})
        s["peer"] = s["runs"]["pysph", 1][0]["peer"]
    return res


def compile_flags(res: dict) -> list[str]:
    """The compile flags of both sides, from what ran."""
    cpu = numba.config.CPU_NAME or llvmlite.binding.get_host_cpu_name()
    features = llvmlite.binding.get_host_cpu_features()
    have = [f for f in VECTOR_FEATURES if features.get(f)]
    lacks = [f for f in VECTOR_FEATURES if not features.get(f)]
    peer = res[SCENES[0]]["peer"]
    generated = {scene: s["peer"]["compiled_modules"]["generated"]["compiler"] for scene, s in res.items()}
    prebuilt = peer["compiled_modules"]["nnps"]
    producers = set(generated.values()) | {prebuilt["compiler"]}
    generic = all(p and "-march=x86-64" in p and "-march=native" not in p for p in producers)
    lines = [
        f"- sphcore: numba {numba.__version__} (LLVM via llvmlite {llvmlite.__version__}) compiles for the CPU "
        f"`{cpu}` ({'NUMBA_CPU_NAME' if numba.config.CPU_NAME else 'the host'}; features "
        f"{', '.join(have) or 'none of ' + ', '.join(VECTOR_FEATURES)}"
        f"{'; not ' + ', '.join(lacks) if lacks else ''}), NUMBA_OPT = {numba.config.OPT}; its pair loops "
        f"(`sphcore.schemes.particle_loops`, `wcsph_loops`) with fastmath = "
        f"{{{', '.join(sorted(particle_loops.FAST))}}} (reassociated reductions and fused multiply-adds; no "
        "nnan/ninf/arcp), some with error_model='numpy' (no ZeroDivisionError branch); threading layer "
        f"{numba.threading_layer()}.",
        "- PySPH: compyle builds the generated module of the equations and the integrator with Python's "
        "distutils flags plus `-O3` (and `-fopenmp` for the OpenMP build); its debug information records: "
        + "; ".join(f"{scene}: `{g}`" for scene, g in generated.items())
        + f". Its prebuilt NNPS module ({Path(prebuilt['path']).name}): `{prebuilt['compiler']}`."
        + (" So PySPH's C++ runs for a generic x86-64 target (SSE2 vectors, no AVX, no FMA) and without "
           "fast-math, while numba targets this CPU." if generic else ""),
    ]
    return lines


def fmt_load(load) -> str:
    return f"{load[0]:.2f} - {load[1]:.2f}"


def fmt_ms(s: dict, digits: int) -> str:
    return f"{s['median']:.{digits}f} ({s['min']:.{digits}f} - {s['max']:.{digits}f})"


def ratios(num: list[dict], den: list[dict]) -> tuple[float, float]:
    """min and max over the rounds of num's ms / den's ms (the two runs of a round ran one after the other)."""
    r = [a["ms"] / b["ms"] for a, b in zip(num, den)]
    return min(r), max(r)


def rate(ms: float, pairs_per_eval: float, evals: float) -> float:
    """Ordered pair evaluations per second of a step."""
    return evals * pairs_per_eval / (ms * 1e-3)


def table(res: dict, steps: int, repeats: int, regulariser: float, trial_steps: int, trial_repeats: int,
          version: str) -> str:
    eta = regulariser if regulariser > 0 else 1e-12
    lines = [
        "# sphcore against PySPH 1.0b2 (`python -m benchmarks.bench_pysph`)",
        "",
        f"<!-- made by sphcore {sphcore.__version__} git {io.provenance()['git_commit']}, PySPH {version} -->",
        "",
        f"h = 1/60, h/dx = 2, L1 = 1 (14400 fluid particles, 1440 wall points), U0M, regulariser {regulariser:g} "
        f"(PySPH eta {eta:g}). Each code's cheapest correct kick-drift-kick: sphcore.run's `leapfrog` (two "
        "evaluations per step from one tabulation), PySPH's LeapFrogIntegrator with pysph_peer.py's KDK stepper "
        f"(one evaluation per step), {steps} steps at the same dt. Each timing is one run's mean ms per step; the "
        f"median over {repeats} rounds "
        "that run every configuration once, interleaved (scene, threads, sphcore then PySPH), both scenes in one "
        f"process, with the spread (min - max) in brackets. `{platform.processor() or platform.machine()}`, "
        f"{os.cpu_count()} CPUs; load: the 1-minute load average, lowest before - highest after the rounds "
        "(the benchmark's own process included).",
        "",
        "## ms per step and pair evaluations per second",
        "",
        "Pair evaluations/s: the ordered pairs (a, b) a fluid particle a sums (fluid and wall b within the cutoff, "
        "self excluded), once per evaluation, times the evaluations per step (counted: sphcore 2, PySPH 1), over the "
        "median step time (neighbour search, kernel and everything else in the step included).",
        "",
        "| scene | threads | sphcore ms/step | PySPH ms/step | PySPH / sphcore (rounds' range) "
        "| sphcore pair evaluations/s | PySPH pair evaluations/s | PySPH setup | load (sphcore) | load (PySPH) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for scene, s in res.items():
        for t in (1, 2):
            sp_runs, py_runs = s["runs"]["sphcore", t], s["runs"]["pysph", t]
            sp, py = spread(sp_runs), spread(py_runs)
            lo, hi = ratios(py_runs, sp_runs)
            mode = "serial build" if (t == 1 and s["pysph_threads_1"] == 0) else f"OpenMP, {t} thread(s)"
            sp_rate = rate(sp["median"], statistics.median(r["pairs_per_eval"] for r in sp_runs), sp_runs[0]["evals"])
            py_rate = rate(py["median"], py_runs[0]["pairs_per_eval"], py_runs[0]["evals"])
            lines.append(f"| {scene} | {t} | {fmt_ms(sp, 2)} | {fmt_ms(py, 1)} | **{py['median'] / sp['median']:.1f}** "
                         f"({lo:.1f} - {hi:.1f}) | {sp_rate:.3g} | {py_rate:.3g} | {s['nnps']}, "
                         f"{s['peer']['nnps']['domain_n_layers']:g} ghost layer(s), {mode} | {fmt_load(sp['load'])} "
                         f"| {fmt_load(py['load'])} |")
    lines += ["", "Per thread, the 2-thread rows' pair evaluations/s are half the above. What each code counts "
              "per evaluation (sphcore: its own count, the median over the rounds; PySPH: recounted from its neighbour "
              "lists in the first round), and unique pairs (each fluid pair once plus "
              "the fluid-wall pairs, from PySPH's lists), for comparison with other codes' counts:", "",
              "| scene | sphcore ordered pairs/evaluation | PySPH ordered pairs/evaluation | of them fluid-wall "
              "| unique pairs/evaluation | evaluations/step sphcore, PySPH |", "|---|---|---|---|---|---|"]
    for scene, s in res.items():
        sp_runs, py_runs = s["runs"]["sphcore", 1], s["runs"]["pysph", 1]
        pe = s["peer"]["pairs_end"]
        unique = pe["fluid<-fluid"]["pairs"] // 2 + pe["fluid<-wall"]["pairs"]
        lines.append(f"| {scene} | {statistics.median(r['pairs_per_eval'] for r in sp_runs):.0f} "
                     f"| {py_runs[0]['pairs_per_eval']:.0f} | {pe['fluid<-wall']['pairs']} "
                     f"| {unique} | {sp_runs[0]['evals']:g}, {py_runs[0]['evals']:g} |")
    lines += ["", "## Agreement after the same steps (1 thread)", "",
              "Against PySPH with the identical scheme (EPECIntegrator and the same KDK stepper, two evaluations "
              "per step; its time in the last column) and against PySPH's one-evaluation leap-frog of the table "
              "above (the schemes differ at O(dt) in the transient):", "",
              "| scene | PySPH step | dt (s) | steps | slip sphcore | slip PySPH | slip diff / u_max "
              "| max profile diff / u_max | v_rms/u_max sphcore, PySPH (diff) "
              "| max abs(rho - rho0)/rho0 sphcore, PySPH (diff) | PySPH ms/step |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    for scene, s in res.items():
        for label, key, ms in (("EPEC + KDK (identical)", "agreement", s["kdk"]["ms"]),
                               ("LeapFrog + KDK", "agreement_leapfrog", spread(s["runs"]["pysph", 1])["median"])):
            a = s[key]
            v = "-" if a["v_rms"] is None else f"{a['v_rms']:.6e}, {a['v_rms_pysph']:.6e} ({a['dv_rms']:.1e})"
            rho = "-" if a["rho"] is None else f"{a['rho']:.6e}, {a['rho_pysph']:.6e} ({a['drho']:.1e})"
            lines.append(f"| {scene} | {label} | {s['dt']:.4e} | {a['steps']} | {a['slip']:.10e} "
                         f"| {a['slip_pysph']:.10e} | {a['dslip']:.1e} | {a['dprofile']:.1e} | {v} | {rho} | {ms:.1f} |")
    lines += ["", "## sphcore on 2 threads", "",
              "The 2-thread step against the 1-thread step of the same rounds; the results of every 2-thread "
              "run against the first 1-thread run (layer profiles, wall series, slips, residual, v_rms, rho), and "
              f"the particle arrays after {steps} leap-frog steps at 2 against 1 thread.", "",
              "| scene | 1 thread ms/step | 2 threads ms/step | speed-up (rounds' range) | PySPH's own speed-up "
              "| sphcore.run results | particle arrays |", "|---|---|---|---|---|---|---|"]
    for scene, s in res.items():
        one, two = spread(s["runs"]["sphcore", 1]), spread(s["runs"]["sphcore", 2])
        lo, hi = ratios(s["runs"]["sphcore", 1], s["runs"]["sphcore", 2])
        py1, py2 = spread(s["runs"]["pysph", 1]), spread(s["runs"]["pysph", 2])
        c = s["threads"]
        runs = (f"bitwise equal ({c['n_runs']} runs)" if c["runs_equal"]
                else f"differ: max {c['runs_max_diff']:.1e}")
        arrays = ", ".join(f"{k} {'equal' if e else f'differs by {d:.1e}'}" for k, (e, d) in c["arrays"].items())
        lines.append(f"| {scene} | {fmt_ms(one, 2)} | {fmt_ms(two, 2)} | **{one['median'] / two['median']:.2f}** "
                     f"({lo:.2f} - {hi:.2f}) | {py1['median'] / py2['median']:.2f} | {runs} | {arrays} |")
    lines += ["", "## Compile flags", ""] + compile_flags(res)
    lines += ["", f"## PySPH's trial at 1 thread ({trial_steps} timed steps a run after {WARMUP} untimed; median "
              f"(min - max) of {trial_repeats} interleaved runs)", "",
              "First every CPU neighbour search (OpenMP build on 1 thread), each run's slips and layer means "
              f"checked against LinkedListNNPS's (to {NNPS_AGREEMENT:g} u_max); then the fastest one's OpenMP build "
              "on 1 thread against its serial build, in interleaved pairs.", "",
              "| scene | stage | NNPS | threads (0: serial build) | ms/step | load | result |",
              "|---|---|---|---|---|---|---|"]
    for scene, s in res.items():
        for r in s["trial"]:
            wrong = next((x["error"] for x in r["runs"] if "error" in x), None)
            ms = fmt_ms(r, 1) if r["n"] else ", ".join(f"{x['ms']:.1f}" for x in r["runs"] if "ms" in x) or "-"
            used = (" **(used)**" if r["stage"] == "build" and r["threads"] == s["pysph_threads_1"]
                    else (" (fastest)" if r["stage"] == "NNPS" and r["nnps"] == s["nnps"] else ""))
            lines.append(f"| {scene} | {r['stage']} | {r['nnps']}{used} | {r['threads']} | {ms} "
                         f"| {fmt_load(r['load']) if r['n'] else '-'} | {wrong or 'as LinkedListNNPS'} |")
    lines += ["", "## Every run", "", "| scene | threads | code | round | ms/step | load before - after |",
              "|---|---|---|---|---|---|"]
    for scene, s in res.items():
        for (code, t), runs in s["runs"].items():
            for k, r in enumerate(runs):
                lines.append(f"| {scene} | {t} | {'PySPH' if code == 'pysph' else code} | {k + 1} | {r['ms']:.2f} "
                             f"| {fmt_load(r['load'])} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=200, help="steps of every timed run (PySPH: 5 of them untimed)")
    ap.add_argument("--repeats", type=int, default=5, help="interleaved rounds of the timed runs")
    ap.add_argument("--trial-steps", type=int, default=20, help="timed steps of each trial run (after 5 untimed)")
    ap.add_argument("--trial-repeats", type=int, default=3, help="interleaved rounds of the NNPS trial")
    ap.add_argument("--regulariser", type=float, default=0.01)
    args = ap.parse_args(argv)
    for name, low in (("steps", WARMUP + 1), ("trial_steps", 1), ("repeats", 1), ("trial_repeats", 1)):
        if getattr(args, name) < low:
            raise SystemExit(f"bench_pysph: --{name.replace('_', '-')}: {getattr(args, name)} is below {low}"
                             + (f" (PySPH's {WARMUP} untimed steps are part of a run)" if name == "steps" else ""))
    if not args.regulariser >= 0:
        raise SystemExit(f"bench_pysph: --regulariser: {args.regulariser:g} is not a number >= 0")
    why = pysph_missing()
    if why:
        print(f"bench_pysph: skipped, PySPH is absent: {why} (build it with: {SETUP})")
        return 0
    version = subprocess.run([PYSPH_PYTHON, "-c", "import pysph; print(pysph.__version__)"], capture_output=True,
                             text=True).stdout.strip()
    res = measure(args.steps, args.repeats, args.regulariser, args.trial_steps, args.trial_repeats)
    text = table(res, args.steps, args.repeats, args.regulariser, args.trial_steps, args.trial_repeats, version)
    print(text)
    write_report(OUT, text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
