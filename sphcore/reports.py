"""The reports beyond the paper (issue 5): speed against error, and stability on hard cases.

- :func:`speed_vs_error_table`: one row per run (scheme x extension x h x hdx x
  integrator) with the solve's wall time, the Snakemake benchmark's seconds and
  peak memory, the stationary error max|u - u*|, the slip error |slip| (the
  exact answer has none) and the distance to the scheme's own stationary state;
  :func:`pareto_front` marks the converged runs no other converged run beats in both time and error.
- :func:`stability_table`: each hard case with its outcome, the expected one,
  steps, dt and the bound that set it, and the case's own measurement.

They take opened run Datasets (``sphcore.io.read``) so they are testable on
small runs; the plot functions return the figure for ``plots.save`` (which
stamps the git commit) and the tables go through ``analysis.write_table``.
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

from . import kernels, plots, theory

KEY = ("scheme", "extension", "h", "hdx", "integrator")


def _key(ds) -> dict:
    return {"scheme": ds.attrs["scheme"], "extension": ds.attrs["extension"], "h": float(ds.attrs["h"]),
            "hdx": float(ds.attrs["hdx"]), "integrator": ds.attrs["integrator"]}


def read_benchmark(path) -> dict:
    """Seconds and peak memory (max_rss, MB) from a Snakemake `benchmark:` TSV."""
    table = pd.read_csv(path, sep="\t")
    return {"bench_s": float(table["s"].iloc[0]), "max_rss_mb": float(table["max_rss"].iloc[0])}


def speed_vs_error_table(datasets, benchmarks) -> pd.DataFrame:
    """One row per run; `benchmarks` is a list of dicts (read_benchmark) in the same order.

    dist_steady is max|u - u_steady| against the steady-integrator run with the
    same (scheme, extension, h, hdx) when there is one (NaN otherwise, e.g. 2D).
    """
    rows = []
    for ds, bench in zip(datasets, benchmarks):
        rows.append({**_key(ds), "stop_reason": ds.attrs["stop_reason"], "steps": int(ds["steps"]),
                     "wall_time_s": float(ds["wall_time_s"]), **bench,
                     "err_max": float(ds["err_max"]), "slip_err": abs(float(ds["slip"])),
                     "u_final": ds["u"].values[-1]})
    table = pd.DataFrame(rows)
    steady = {tuple(r[k] for k in KEY[:4]): r["u_final"] for _, r in table.iterrows() if r["integrator"] == "steady"}
    table["dist_steady"] = [float(np.max(np.abs(r["u_final"] - steady[k]))) if (k := tuple(r[c] for c in KEY[:4]))
                            in steady and len(steady[k]) == len(r["u_final"]) else math.nan
                            for _, r in table.iterrows()]
    table = table.drop(columns="u_final")
    stationary = (table["stop_reason"] == "converged").to_numpy()  # first_step_only is no stationary answer
    front = pareto_front(table["wall_time_s"].to_numpy()[stationary], table["err_max"].to_numpy()[stationary])
    table["pareto"] = 0
    table.loc[np.nonzero(stationary)[0][front], "pareto"] = 1
    return table.sort_values(list(KEY)).reset_index(drop=True)


def pareto_front(cost: np.ndarray, error: np.ndarray) -> np.ndarray:
    """True for the points that no other point beats in both cost and error (<= both, < one)."""
    cost, error = np.asarray(cost, float), np.asarray(error, float)
    keep = np.ones(len(cost), dtype=bool)
    for i in range(len(cost)):
        dominated = (cost <= cost[i]) & (error <= error[i]) & ((cost < cost[i]) | (error < error[i]))
        keep[i] = not dominated.any()
    return keep


def cheapest_for(table: pd.DataFrame, error: float) -> pd.Series | None:
    """The cheapest run whose err_max is at most `error` (None if none reaches it)."""
    ok = table[table["err_max"] <= error]
    return None if ok.empty else ok.loc[ok["wall_time_s"].idxmin()]


def stability_row(case: dict, ds) -> dict:
    """One hard case: its outcome against the expected one, plus what it measures.

    case: {"name", "expect", "measure"} from config; measure is one of
    "none", "wall_laplacian" (plug scene: t = 0 wall value against
    theory.discontinuous_wall_laplacian, continuous wall node) or "row_std"
    (lagrangian: the largest row std of u over the snapshots).
    """
    values = [ds[v].values for v in ds.data_vars if ds[v].dtype.kind == "f"]
    row = {"case": case["name"], **_key(ds), "scene": ds.attrs["scene"], "outcome": ds.attrs["stop_reason"],
           "expected": case["expect"], "steps": int(ds["steps"]), "dt": float(ds["dt"]),
           "dt_bound": ds.attrs["dt_bound"], "dt_factor": float(ds.attrs["dt_factor"]),
           "stability_bound": int(ds.attrs["stability_bound"]),
           "any_nan": int(any(np.isnan(v).any() for v in values)),
           "max_abs_u": float(np.max(np.abs(ds["u"].values))), "measured": math.nan, "theory": math.nan}
    row["ok"] = int(row["outcome"] == row["expected"] and not row["any_nan"])
    measure = case.get("measure", "none")
    if measure == "wall_laplacian":
        m = kernels.moments(kernels.make(ds.attrs["kernel"], int(ds.attrs["kernel_dim"]), float(ds.attrs["support"])))
        jump = float(ds.attrs["u_plug"])
        row["measured"] = float(ds["lap_wall"].values[0]) / float(ds.attrs["mu"])
        row["theory"] = theory.discontinuous_wall_laplacian(ds.attrs["extension"], jump, float(ds.attrs["h"]), m)
    elif measure == "row_std":
        row["measured"] = float(np.max(ds["u_std"].values))
    return row


def stability_table(cases, datasets) -> pd.DataFrame:
    return pd.DataFrame([stability_row(c, ds) for c, ds in zip(cases, datasets)])


def plot_speed_vs_error(table: pd.DataFrame):
    """Work-precision diagram of the converged runs: wall time against max|u - u*|, log-log, one panel per scheme,
    one curve per extension x integrator (points along h x hdx); the Pareto front of all
    runs (no run both cheaper and more accurate) drawn on every panel."""
    plt = plots._matplotlib()
    table = table[table["stop_reason"] == "converged"]  # continuous TAK stops after one step
    schemes = [s for s in ("continuous", "eulerian", "lagrangian") if s in set(table["scheme"])]
    fig, axes = plt.subplots(1, len(schemes), figsize=(5.2 * len(schemes), 4.8), sharex=True, sharey=True,
                             squeeze=False)
    markers = {"euler": "o", "implicit": "s", "steady": "^", "leapfrog": "D"}
    colors = dict(zip(("U0M", "ASM", "TAK", "TAKR", "TAKC", "ADAMI"), plt.rcParams["axes.prop_cycle"].by_key()["color"]))
    front = table[table["pareto"] == 1].sort_values("err_max")
    for ax, scheme in zip(axes[0], schemes):
        for (ext, integ), group in table[table.scheme == scheme].groupby(["extension", "integrator"]):
            g = group.sort_values("h")
            ax.loglog(g["err_max"], g["wall_time_s"], marker=markers.get(integ, "x"), ms=4, lw=0.8, alpha=0.85,
                      color=colors.get(ext, "k"), label=f"{ext} {integ}")
        ax.loglog(front["err_max"], front["wall_time_s"], "k-", lw=2.5, alpha=0.3, label="Pareto front (all)")
        ax.set_title(f"{scheme}", fontsize=10)
        ax.set_xlabel(r"stationary error $\max|u-u^*|$ (m/s)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6, ncol=2, loc="lower left")
    axes[0][0].set_ylabel("wall time of the solve (s)")
    fig.suptitle("Speed against error: each point one (h, h/dx); lines join the h of one extension x integrator",
                 fontsize=10)
    fig.tight_layout()
    return fig


def _scene(ds):
    from . import scenes
    from .params import RunParams

    fields = {k: ds.attrs[k] for k in ("scheme", "extension", "scene", "gradp", "mu", "rho", "u_top", "u_plug")}
    return scenes.from_params(RunParams(h=float(ds.attrs["h"]), hdx=float(ds.attrs["hdx_requested"]), **fields))


def startup_errors(ds, times=(0.05, 0.1, 0.2)) -> dict:
    """Max error against the Morris start-up series at the snapshot taken for each of
    `times` (the first step at or after it; NaN if the run stopped before), and at
    stop against u*; all divided by max u*."""
    scene = _scene(ds)
    x2 = ds["x2"].values
    scale = float(np.max(np.abs(ds["u_exact"].values)))
    row = {**_key(ds), "stop_reason": ds.attrs["stop_reason"]}
    for t_req in times:
        taken = np.nonzero((ds["t"].values >= t_req * (1 - 1e-9))
                           & (ds["t"].values <= t_req + float(ds["dt"]) * (1 + 1e-9)))[0]
        if taken.size:
            t = float(ds["t"].values[taken[0]])
            err = float(np.max(np.abs(ds["u"].values[taken[0]] - scene.u_transient(x2, t)))) / scale
        else:
            t = err = math.nan
        row[f"err_t{t_req:g}"] = err
        row[f"t{t_req:g}_used"] = t
    row["err_steady"] = float(ds["err_max"]) / scale
    return row


def couette_row(ds) -> dict:
    """Couette (U_top != 0): the t = 0 wall Laplacian at the moving wall against the
    p = 1 cases of eq. (10)-(12) times the profile's slope (continuous: the wall node;
    eulerian: the first layer, reported as is), and the stationary slips."""
    m = kernels.moments(kernels.make(ds.attrs["kernel"], int(ds.attrs["kernel_dim"]), float(ds.attrs["support"])))
    h, ext, u_top = float(ds.attrs["h"]), ds.attrs["extension"], float(ds.attrs["u_top"])
    try:  # seen from the top wall the profile is U_top - U_top d: slope -U_top in d
        expected = -u_top * theory.boundary_laplacian(ext, 1, h, m)
    except ValueError:
        expected = math.nan
    return {**_key(ds), "lap_top_t0": float(ds["lap_wall_top"].values[0]) / float(ds.attrs["mu"]),
            "theory_p1": expected, "two_M1_over_h": 2 * m.M1 / h, "slip_top": float(ds["slip_top"]),
            "slip_bottom": float(ds["slip_bottom"]), "stop_reason": ds.attrs["stop_reason"]}


def plot_startup(datasets, table: pd.DataFrame, show=("eulerian", "ASM")):
    """(a) start-up profiles of one run against the series at its snapshots;
    (b) error at t = 0.1 against h for every scheme x extension."""
    plt = plots._matplotlib()

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.5))
    pick = [ds for ds in datasets if (ds.attrs["scheme"], ds.attrs["extension"]) == show]
    if pick:
        ds = min(pick, key=lambda d: float(d.attrs["h"]))
        scene = _scene(ds)
        x2 = ds["x2"].values
        fine = np.linspace(0, 1, 201)
        for i, t in enumerate(ds["t"].values):
            line, = a.plot(x2, ds["u"].values[i], "o", ms=2)
            a.plot(fine, scene.u_transient(fine, t), "-", color=line.get_color(), lw=1, label=f"t = {t:.3g} s")
        a.set_title(f"{show[0]} {show[1]}, h = 1/{round(1 / float(ds.attrs['h']))}: dots SPH, lines series")
    a.set_xlabel("$x_2$ (m)")
    a.set_ylabel("u (m/s)")
    a.legend(fontsize=7)
    for (scheme, ext), g in table.groupby(["scheme", "extension"]):
        g = g.sort_values("h")
        b.loglog(g["h"], g["err_t0.1"], "o-", ms=3, label=f"{scheme} {ext}")
    b.set_xlabel("h (m)")
    b.set_ylabel(r"$\max|u-u_{series}|/\max u^*$ at t = 0.1 s")
    b.set_title("Start-up error against the Morris series")
    b.legend(fontsize=7)
    b.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    return fig


def plot_couette(datasets, table: pd.DataFrame):
    """(a) mu*<Lap u> at t = 0 near the moving wall per extension (continuous, finest h),
    with U0M's predicted wall value -mu U_top 2 M1/h; (b) stationary top-wall slip against h."""
    plt = plots._matplotlib()

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.5))
    cont = [ds for ds in datasets if ds.attrs["scheme"] == "continuous"]
    if cont:
        h_min = min(float(ds.attrs["h"]) for ds in cont)
        for ds in cont:
            if float(ds.attrs["h"]) == h_min:
                a.plot(ds["x2"].values, ds["lap"].values[0], lw=1.2, label=ds.attrs["extension"])
        u0m = table[(table.scheme == "continuous") & (table.extension == "U0M") & (table.h == h_min)]
        if not u0m.empty:
            mu = float(cont[0].attrs["mu"])
            a.axhline(mu * u0m["theory_p1"].iloc[0], color="k", ls=":", label=r"$-\mu U_{top}\,2M_1/h$ (eq. 10, p=1)")
        a.set_xlim(1 - 6 * h_min, 1)
        a.set_title(f"Couette, t = 0, continuous, h = 1/{round(1 / h_min)}")
    a.set_xlabel("$x_2$ (m)")
    a.set_ylabel(r"$\mu\langle\Delta u\rangle$ (Pa/m)")
    a.legend(fontsize=7)
    for (scheme, ext), g in table.groupby(["scheme", "extension"]):
        g = g.sort_values("h")
        b.loglog(g["h"], np.abs(g["slip_top"]) + 1e-16, "o-", ms=3, label=f"{scheme} {ext}")
    b.set_xlabel("h (m)")
    b.set_ylabel(r"|slip at the moving wall| (m/s)")
    b.set_title("Couette: stationary slip at the moving wall\n(ASM, TAK, TAKR keep the line exactly: rounding level)", fontsize=9)
    b.legend(fontsize=7)
    b.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    return fig


def tak_question_table(datasets) -> pd.DataFrame:
    """Stationary slips for the paper's open question (sec. VII): one row per run with
    h, hdx, dx, the slip, slip/h^2 and slip/dx^2, and the eq. (32) ASM value."""
    rows = []
    for ds in datasets:
        m = kernels.moments(kernels.make(ds.attrs["kernel"], int(ds.attrs["kernel_dim"]), float(ds.attrs["support"])))
        h, dx = float(ds.attrs["h"]), float(ds.attrs["dx"])
        slip = float(ds["slip"])
        rows.append({**_key(ds), "model": ds.attrs.get("model", "particles"), "c_visc": float(ds.attrs["c_visc"]),
                     "dx": dx, "slip": slip, "slip_over_h2": slip / h ** 2, "slip_over_dx2": slip / dx ** 2,
                     "eq32": theory.asm_residual_slip(float(ds.attrs["gradp"]), float(ds.attrs["mu"]), h, m),
                     "stop_reason": ds.attrs["stop_reason"]})
    return pd.DataFrame(rows).sort_values(["scheme", "extension", "h", "hdx"]).reset_index(drop=True)


def plot_tak_question(table: pd.DataFrame):
    """Diagnostic figure of the Lagrangian TAK residual: (a) slip against h/dx at each h,
    eulerian (lines) and lagrangian (markers), ASM beside it; (b) TAK slip / dx^2 against
    h/dx: the curves for all h collapse, so TAK's slip is a dx effect, ASM's an h effect."""
    plt = plots._matplotlib()

    fig, (a, b) = plt.subplots(1, 2, figsize=(11.5, 4.6))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for n, h in enumerate(sorted(table["h"].unique(), reverse=True)):
        col = colors[n % len(colors)]
        for ext, ls in (("TAK", "-"), ("ASM", "--")):
            e = table[(table.scheme == "eulerian") & (table.extension == ext) & (table.h == h)].sort_values("hdx")
            if not e.empty:
                a.loglog(e["hdx"], np.abs(e["slip"]), ls, color=col, lw=1.2,
                         label=f"eulerian {ext}, h = 1/{round(1 / h)}")
                if ext == "TAK":
                    b.semilogx(e["hdx"], e["slip_over_dx2"], "-", color=col, label=f"eulerian TAK, h = 1/{round(1 / h)}")
            lag = table[(table.scheme == "lagrangian") & (table.extension == ext) & (table.h == h)]
            for model, marker in (("rows", "o"), ("particles", "s")):
                g = lag[lag.model == model].sort_values("hdx")
                if not g.empty:
                    a.loglog(g["hdx"], np.abs(g["slip"]), marker, color=col, mfc="none", ms=7 if marker == "s" else 5,
                             label=f"lagrangian {ext} ({model}), h = 1/{round(1 / h)}" if n == 0 else None)
                    if ext == "TAK":
                        b.semilogx(g["hdx"], g["slip_over_dx2"], marker, color=col, mfc="none")
        a.axhline(float(table[table.h == h]["eq32"].iloc[0]), color=col, ls=":", lw=0.8)
    from matplotlib.ticker import FixedLocator, NullFormatter, ScalarFormatter

    for ax in (a, b):
        ax.xaxis.set_major_locator(FixedLocator(sorted(table["hdx"].round(2).unique())))
        ax.xaxis.set_major_formatter(ScalarFormatter())
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.tick_params(axis="x", labelsize=7)
    a.axvline(2.0, color="grey", lw=0.6)
    a.text(2.05, a.get_ylim()[0] * 2, "paper's lagrangian h/dx = 2", fontsize=7, rotation=90, color="grey")
    a.set_xlabel("h/dx")
    a.set_ylabel("stationary slip (m/s)")
    a.set_title("TAK vs ASM: slip against h/dx (dotted: eq. 32)", fontsize=10)
    a.legend(fontsize=6, ncol=1)
    b.set_xlabel("h/dx")
    b.set_ylabel(r"TAK slip / $dx^2$ (1/(m s))")
    b.set_title("TAK slip scales with dx^2, not h^2", fontsize=10)
    b.legend(fontsize=7)
    for ax in (a, b):
        ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    return fig
