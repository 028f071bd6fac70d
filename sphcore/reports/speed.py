"""Speed against error: the time to an answer against the error of that answer, for every grid run.

Each run is measured at its final state, and the state is named
(:func:`sphcore.selection.state`): the stationary state of the steady solve,
the paper's stop rule (eq. 18), t_max (off the lattice) or the first step. The
stop rule ends a run while its slowest mode still holds about tol/(mu pi^2), so
its error is not the stationary error, and can even lie below it where that
mode cancels part of the kernel floor; the two are never put on one front.
The Pareto front is computed per scheme and per state, with the time to the
answer, build plus solve, as the cost.

Off the lattice (jittered particles) a configuration is run with several seeds;
its row gives the mean over the seeds of the costs and the errors, with the
standard deviation of the error and of the time-mean slip beside them.
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .. import io, plots, selection, writing
from . import KEY

#: what makes one configuration (its seeds averaged)
CONFIG = KEY + ("model", "jitter")


def speed_vs_error_table(runs) -> pd.DataFrame:
    """One row per configuration (scheme, extension, h, hdx, integrator, model, jitter): the state
    of its final measurement, the solve's wall time, the build time (operator assembly, lattices)
    and their sum, the peak memory of the process that ran it, the error max|u - u*| at the final
    state and the slip error |slip| (off the lattice: the time mean over its window), as means over
    the seeds with their standard deviations. `runs`: the run files' scalars along ``run``
    (`sphcore.selection.load_runs`); of them, only the runs that have a steady run of their
    (scheme, extension, h, hdx) are read for their final profile (:func:`final_profiles`).

    err_stationary is the err_max of the steady-integrator run with the same (scheme, extension,
    h, hdx), the stationary error the run approaches, and dist_steady is max|u - u_steady| against
    it (NaN without a steady run, e.g. 2D). ``pareto`` is 1 on the front of its scheme and state
    (:func:`pareto_front` of total_time_s and err_max); runs after one step are on none.
    """
    rows = pd.DataFrame({"scheme": runs["scheme"].values, "extension": runs["extension"].values,
                         "h": runs["h"].values.astype(float), "hdx": runs["hdx_used"].values.astype(float),
                         "integrator": runs["integrator"].values,
                         "hdx_requested": runs["hdx_requested"].values.astype(float), "model": runs["model"].values,
                         "jitter": runs["jitter"].values.astype(float), "stop_reason": runs["stop_reason"].values,
                         "state": selection.state(runs), "steps": runs["steps"].values.astype(int),
                         **{name: runs[name].values.astype(float) for name in
                            ("wall_time_s", "build_time_s", "peak_memory_mb", "err_max")},
                         "slip_err": np.abs(runs["slip"].values.astype(float)),  # off the lattice: a window's mean
                         "path": runs["path"].values})
    configs = [tuple(r[k] for k in KEY[:4]) for _, r in rows.iterrows()]
    steady = {c: r for c, (_, r) in zip(configs, rows.iterrows()) if r["integrator"] == "steady"}
    finals = final_profiles(runs.isel(run=[i for i, c in enumerate(configs) if c in steady]))

    def against_steady(config, r):
        s = steady.get(config)
        if s is None or len(finals[s["path"]]) != len(finals[r["path"]]):
            return math.nan, math.nan
        return float(s["err_max"]), float(np.max(np.abs(finals[r["path"]] - finals[s["path"]])))

    rows[["err_stationary", "dist_steady"]] = [against_steady(c, r) for c, (_, r) in zip(configs, rows.iterrows())]
    grouped = rows.drop(columns="path").groupby(list(CONFIG), sort=False)
    table = grouped.agg(hdx_requested=("hdx_requested", "first"), stop_reason=("stop_reason", "first"),
                        state=("state", "first"), seeds=("steps", "size"), steps=("steps", "mean"),
                        wall_time_s=("wall_time_s", "mean"), build_time_s=("build_time_s", "mean"),
                        peak_memory_mb=("peak_memory_mb", "max"), err_max=("err_max", "mean"),
                        err_max_std=("err_max", "std"), slip_err=("slip_err", "mean"),
                        slip_err_std=("slip_err", "std"), err_stationary=("err_stationary", "mean"),
                        dist_steady=("dist_steady", "mean")).reset_index()
    table[["err_max_std", "slip_err_std"]] = table[["err_max_std", "slip_err_std"]].fillna(0.0)
    table["steps"] = table["steps"].round().astype(int)
    table["total_time_s"] = table["wall_time_s"] + table["build_time_s"]
    table["pareto"] = 0
    for _, group in table[table["state"].isin(selection.ANSWERS)].groupby(["scheme", "state"]):
        front = pareto_front(group["total_time_s"].to_numpy(), group["err_max"].to_numpy())
        table.loc[group.index[front], "pareto"] = 1
    columns = list(CONFIG) + ["hdx_requested", "stop_reason", "state", "seeds", "steps", "wall_time_s",
                              "build_time_s", "total_time_s", "peak_memory_mb", "err_max", "err_max_std",
                              "err_stationary", "dist_steady", "slip_err", "slip_err_std", "pareto"]
    return table[columns].sort_values(list(CONFIG)).reset_index(drop=True)


def pareto_front(cost: np.ndarray, error: np.ndarray) -> np.ndarray:
    """True for the points that no other point beats in both cost and error (<= both, < one)."""
    cost, error = np.asarray(cost, float), np.asarray(error, float)
    keep = np.ones(len(cost), dtype=bool)
    for i in range(len(cost)):
        dominated = (cost <= cost[i]) & (error <= error[i]) & ((cost < cost[i]) | (error < error[i]))
        keep[i] = not dominated.any()
    return keep


MARKERS = {"euler": "o", "implicit": "s", "steady": "^", "leapfrog": "D"}
#: the lagrangian models off the row reduction, by marker (their runs are all leapfrog)
MODEL_MARKERS = {"particles": "h", "wcsph": "*"}
#: how each state is drawn: marker fill and the line of its front
STATE_LOOK = {"steady": dict(fill=True, front="-"), "window": dict(fill=False, front="-."),
              "stop_rule": dict(fill=False, front="--"), "t_max": dict(fill=False, front=":")}


def _marker(integ, model) -> str:
    return MODEL_MARKERS.get(model) or MARKERS.get(integ, "x")


def plot_speed_vs_error(table: pd.DataFrame):
    """Work-precision diagram: build + solve time against max|u - u*| at each run's final state,
    log-log, one panel per scheme and h/dx; colour = extension, marker = integrator (or, for the
    lagrangian particle models, the model), filled = the steady state, hollow = the stop rule,
    t_max or a window, lines join the h of one configuration (one model, one integrator); the
    Pareto front of each state of the panel (solid: steady, dash-dot: window, dashed: stop rule,
    dotted: t_max); off the lattice the mean over seeds with bars of its spread. Runs after one
    step (no answer to the stationary problem) are left out."""
    plt = plots.pyplot()
    shown = table[table["state"].isin(selection.ANSWERS)]
    panels = [(sc, x) for sc in ("continuous", "eulerian", "lagrangian")
              for x in sorted(shown.loc[shown.scheme == sc, "hdx_requested"].unique())]
    ncol = 2 if len(panels) > 2 else len(panels)
    nrow = -(-len(panels) // ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(5.6 * ncol, 4.4 * nrow + 1.4), sharex=True, sharey=True,
                             squeeze=False, layout="constrained")
    for n, (ax, (scheme, hdx)) in enumerate(zip(axes.flat, panels)):
        part = shown[(shown.scheme == scheme) & (shown.hdx_requested == hdx)]
        for (ext, integ, model, jitter, st), g in part.groupby(["extension", "integrator", "model", "jitter",
                                                                "state"]):
            g = g.sort_values("h")
            look = plots.ext_style(ext)
            ax.errorbar(g["err_max"], g["total_time_s"], xerr=g["err_max_std"], marker=_marker(integ, model),
                        ms=6 if model in MODEL_MARKERS else 4.5, lw=0.8, ls="-", color=look["color"], alpha=0.9,
                        mfc=look["color"] if STATE_LOOK[st]["fill"] else "white",
                        mec="k" if look["mec"] == "k" else look["color"], capsize=1.5)
        for st, g in part[part["pareto"] == 1].groupby("state"):
            g = g.sort_values("err_max")
            ax.loglog(g["err_max"], g["total_time_s"], color="0.3", lw=2.4, alpha=0.5, ls=STATE_LOOK[st]["front"],
                      zorder=10, drawstyle="steps-post")
        ax.set_xscale("log")
        ax.set_yscale("log")
        models = [m for m in dict.fromkeys(part["model"]) if m != "column"]
        plots.panel_title(ax, "abcdef"[n], f"{scheme}, h/dx = {selection.fraction_label(hdx)}"
                          + (f": {', '.join(models)} models" if models else ""))
        ax.grid(True, which="both", alpha=0.3)
        ax.tick_params(labelleft=True, labelbottom=True)
    for ax in axes.flat[len(panels):]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel(r"$\max|u-u^*|$ at the run's final state (m/s)")
    for ax in axes[:, 0]:
        ax.set_ylabel("time to the answer: build + solve (s)")
    handles = [plt.Line2D([], [], color=plots.ext_style(e)["color"], lw=2.5, label=plots.ext_label(e))
               for e in plots.ordered_extensions(shown["extension"])]
    grey = dict(color="k", mfc="0.7", ls="none")  # the shape alone: neither filled nor hollow
    column = set(shown.loc[~shown["model"].isin(list(MODEL_MARKERS)), "integrator"])
    handles += [plt.Line2D([], [], marker=m, **grey, label=f"shape: {i}" + (" (lagrangian rows)" if i == "leapfrog"
                                                                             else ""))
                for i, m in MARKERS.items() if i in column]
    handles += [plt.Line2D([], [], marker=m, ms=7, **grey, label=f"shape: {mod} model, leapfrog, off the lattice: "
                           "mean over seeds, bars: std") for mod, m in MODEL_MARKERS.items()
                if (shown["model"] == mod).any()]
    handles += [plt.Line2D([], [], color="k", marker="o", ls="none", label="filled: stationary state (steady)"),
                plt.Line2D([], [], color="k", marker="o", mfc="white", ls="none",
                           label="hollow: stop rule, eq. (18), t_max or a time window")]
    handles += [plt.Line2D([], [], color="0.3", lw=2.4, alpha=0.5, ls=STATE_LOOK[st]["front"],
                           label=f"Pareto front, {plots.STATE_TEXT[st]}") for st in STATE_LOOK
                if (shown["state"] == st).any()]
    fig.legend(handles=handles, loc="outside lower center", ncol=3, fontsize=plots.MIN_FONT)
    fig.suptitle("Speed against error: each point one run (off the lattice: one configuration); runs that stop after "
                 "one step are left out", fontsize=10)
    return fig


def final_profiles(runs) -> dict:
    """{run file path: u at the run's final state} of the runs `runs` (a selection of
    `selection.load_runs`, possibly empty), read from those files alone (`sphcore.io.profiles`)."""
    finals = {}
    if runs.sizes["run"]:
        for group in io.profiles(runs).values():
            snapshots = np.count_nonzero(np.isfinite(group["t"].values), axis=1)  # NaN pads the shorter runs
            for path, u, n in zip(group["path"].values, group["u"].values, snapshots):
                finals[path] = u[n - 1]
    return finals


def make(paths, outputs, options) -> None:
    table = speed_vs_error_table(selection.load_runs(paths))
    writing.write_table(table, outputs["csv"], outputs["md"], "Speed against error, one row per configuration "
                        "(off the lattice: the mean over seeds)",
                        note="state: " + "; ".join(f"{k}, {v}" for k, v in selection.STATES.items())
                        + ". err_max is measured at that state; err_stationary is the steady solve's of the same "
                        "configuration; pareto: on the front of (total_time_s, err_max) of its scheme and state.")
    plots.save(plot_speed_vs_error(table), outputs["pdf"], outputs["png"])
