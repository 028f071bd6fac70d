"""Speed against error: the solve's wall time against the stationary error of every grid run.

Off the lattice (jittered particles) a configuration is run with several seeds;
its row gives the mean over the seeds of the costs and the errors, with the
standard deviation of the error and of the time-mean slip beside them.
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .. import io, plots, selection, writing
from . import KEY, key

#: what makes one configuration (its seeds averaged)
CONFIG = KEY + ("model", "jitter")


def speed_vs_error_table(datasets) -> pd.DataFrame:
    """One row per configuration (scheme, extension, h, hdx, integrator, model, jitter): the
    solve's wall time, the build time (operator assembly, lattices), the peak memory of the
    process that ran it, the stationary error max|u - u*| and the slip error |slip| (off the
    lattice: the time mean over its window), as means over the seeds with their standard deviations.

    dist_steady is max|u - u_steady| against the steady-integrator run with the same
    (scheme, extension, h, hdx) when there is one (NaN otherwise, e.g. 2D).
    """
    rows = []
    for ds in datasets:
        slip = float(ds["slip"])  # in the run's state: a time window's mean off the lattice
        rows.append({**key(ds), "hdx_requested": float(ds.attrs["hdx_requested"]), "model": ds.attrs["model"],
                     "jitter": float(ds.attrs["jitter"]),
                     "stop_reason": ds.attrs["stop_reason"], "steps": int(ds["steps"]),
                     "wall_time_s": float(ds["wall_time_s"]), "build_time_s": float(ds["build_time_s"]),
                     "peak_memory_mb": float(ds["peak_memory_mb"]), "err_max": float(ds["err_max"]),
                     "slip_err": abs(slip), "u_final": ds["u"].values[-1]})
    runs = pd.DataFrame(rows)
    steady = {tuple(r[k] for k in KEY[:4]): r["u_final"] for _, r in runs.iterrows() if r["integrator"] == "steady"}
    runs["dist_steady"] = [float(np.max(np.abs(r["u_final"] - steady[k]))) if (k := tuple(r[c] for c in KEY[:4]))
                           in steady and len(steady[k]) == len(r["u_final"]) else math.nan
                           for _, r in runs.iterrows()]
    grouped = runs.drop(columns="u_final").groupby(list(CONFIG), sort=False)
    table = grouped.agg(hdx_requested=("hdx_requested", "first"), stop_reason=("stop_reason", "first"),
                        seeds=("steps", "size"), steps=("steps", "mean"),
                        wall_time_s=("wall_time_s", "mean"), build_time_s=("build_time_s", "mean"),
                        peak_memory_mb=("peak_memory_mb", "max"), err_max=("err_max", "mean"),
                        err_max_std=("err_max", "std"), slip_err=("slip_err", "mean"),
                        slip_err_std=("slip_err", "std"), dist_steady=("dist_steady", "mean")).reset_index()
    table[["err_max_std", "slip_err_std"]] = table[["err_max_std", "slip_err_std"]].fillna(0.0)
    table["steps"] = table["steps"].round().astype(int)
    stationary = (table["stop_reason"] == "converged").to_numpy()  # first_step_only is no stationary answer
    front = pareto_front(table["wall_time_s"].to_numpy()[stationary], table["err_max"].to_numpy()[stationary])
    table["pareto"] = 0
    table.loc[np.nonzero(stationary)[0][front], "pareto"] = 1
    return table.sort_values(list(CONFIG)).reset_index(drop=True)


def pareto_front(cost: np.ndarray, error: np.ndarray) -> np.ndarray:
    """True for the points that no other point beats in both cost and error (<= both, < one)."""
    cost, error = np.asarray(cost, float), np.asarray(error, float)
    keep = np.ones(len(cost), dtype=bool)
    for i in range(len(cost)):
        dominated = (cost <= cost[i]) & (error <= error[i]) & ((cost < cost[i]) | (error < error[i]))
        keep[i] = not dominated.any()
    return keep


MARKERS = {"euler": "o", "implicit": "s", "steady": "^", "leapfrog": "D"}
HDX_STYLES = ["-", "--", ":", "-."]


def plot_speed_vs_error(table: pd.DataFrame):
    """Work-precision diagram: wall time against max|u - u*|, log-log, one panel per scheme; colour
    = extension, marker = integrator, line style = h/dx (points along h), jittered runs with their
    spread over seeds; the Pareto front of the converged lattice runs on top of every panel; the
    legends below the panels."""
    plt = plots.pyplot()
    shown = table[(table["stop_reason"] == "converged") | (table["jitter"] > 0)]  # continuous TAK: one step
    schemes = [s for s in ("continuous", "eulerian", "lagrangian") if s in set(shown["scheme"])]
    fig, axes = plt.subplots(1, len(schemes), figsize=(5.0 * len(schemes), 5.6), sharex=True, sharey=True,
                             squeeze=False, layout="constrained")
    front = table[table["pareto"] == 1].sort_values("err_max")
    for ax, scheme in zip(axes[0], schemes):
        part = shown[shown.scheme == scheme]
        hdxs = sorted(part["hdx_requested"].unique())
        for (ext, integ, hdx, jitter), g in part.groupby(["extension", "integrator", "hdx_requested", "jitter"]):
            g = g.sort_values("h")
            style = HDX_STYLES[hdxs.index(hdx) % len(HDX_STYLES)] if not jitter else (0, (1, 1))
            ax.errorbar(g["err_max"], g["wall_time_s"], xerr=g["err_max_std"], marker=MARKERS.get(integ, "x"),
                        ms=4, lw=0.9, ls=style, color=plots.EXT_COLORS.get(ext, "k"), alpha=0.85,
                        mfc="none" if jitter else None, capsize=1.5)
        ax.loglog(front["err_max"], front["wall_time_s"], "k-", lw=2.2, alpha=0.45, zorder=10)
        ax.set_title(f"{scheme}: " + ", ".join(f"{HDX_STYLES[i % 4]} h/dx = {selection.fraction_label(x)}"
                                               for i, x in enumerate(hdxs)), fontsize=9)
        ax.set_xlabel(r"stationary error $\max|u-u^*|$ (m/s)")
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].set_ylabel("wall time of the solve (s)")
    handles = [plt.Line2D([], [], color=c, lw=2, label=e) for e, c in plots.EXT_COLORS.items()
               if e in set(shown["extension"])]
    handles += [plt.Line2D([], [], color="k", marker=m, ls="none", label=i) for i, m in MARKERS.items()
                if i in set(shown["integrator"])]
    handles.append(plt.Line2D([], [], color="k", lw=2.2, alpha=0.45, label="Pareto front (converged runs)"))
    if (shown["jitter"] > 0).any():
        handles.append(plt.Line2D([], [], color="k", ls=(0, (1, 1)), marker="D", mfc="none",
                                  label="off the lattice (mean over seeds, bars: std)"))
    fig.legend(handles=handles, loc="outside lower center", ncol=6, fontsize=7)
    fig.suptitle("Speed against error: each point one (h, h/dx, integrator); lines join the h", fontsize=10)
    return fig


def make(paths, outputs, options) -> None:
    table = speed_vs_error_table([io.read(p) for p in paths])
    writing.write_table(table, outputs["csv"], outputs["md"], "Speed against error, one row per configuration "
                        "(off the lattice: the mean over seeds)")
    plots.save(plot_speed_vs_error(table), outputs["pdf"], outputs["png"])
