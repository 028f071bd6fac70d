"""Scenes beyond the paper: start-up from rest (Morris, Fox & Zhu 1997) and Couette flow."""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .. import extensions, io, kernels, plots, scenes, selection, theory, writing
from ..schemes import probes
from . import key


def _scene(ds):
    return scenes.from_params(io.run_params(ds.attrs))


def startup_errors(ds, times=(0.05, 0.1, 0.2)) -> dict:
    """Max error against the Morris start-up series at the snapshot taken for each of
    `times` (the first step at or after it; NaN if the run stopped before), and at
    the run's final state (``err_final``, its ``state``: the stop rule of eq. 18) against
    u*; all divided by max u*."""
    scene = _scene(ds)
    x2 = ds["x2"].values
    scale = float(np.max(np.abs(ds["u_exact"].values)))
    row = {**key(ds), "stop_reason": ds.attrs["stop_reason"], "state": selection.state(ds)}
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
    row["err_final"] = float(ds["err_max"]) / scale
    return row


def _first_layer_p1(p) -> float:
    """<Lap u> of the continuous operator (the kernel's integral) for the Couette line at the
    eulerian column's first layer, dx/2 from the moving wall, where that column measures its wall
    value. The near-wall probe takes the extensions without mirror or Shepard points (by their
    coefficients, plug-ins too): ASM's odd mirror keeps a line exactly (0); any other form with
    them (ADAMI) has no value here (NaN)."""
    ext = extensions.get(p.extension)
    if ext.k_mirror or ext.k_shepard:
        return 0.0 if ext.coefficients == extensions.get("ASM").coefficients else math.nan
    line = p.replace(scheme="continuous", hdx=max(p.hdx, 20.0))
    x_nodes = np.arange(line.n_cells + 1) * line.dx
    # seen from the bottom wall (U_B = 0) the line rises as U_top x; the top wall sees it fall
    return -float(probes.continuous_near_wall_laplacian(line, p.u_top * x_nodes, [0.5 * p.dx])[0]) / p.mu


def couette_row(ds) -> dict:
    """Couette (U_top != 0): the t = 0 wall Laplacian at the moving wall, where the run measures
    it (``d_wall``: the wall node of the continuous scheme, the first layer of the eulerian
    column, dx/2 from the wall), against the p = 1 case of eq. (10)-(12) at the wall times the
    profile's slope (``theory_p1``) and against the kernel's integral at the run's d_wall
    (``theory_at_d``); for the eulerian column also its discrete sum probed at the wall itself
    (``probe_at_wall``, `probes.eulerian_wall_probe`); the stationary slips."""
    m = kernels.moments(kernels.make(ds.attrs["kernel"], int(ds.attrs["kernel_dim"]), float(ds.attrs["support"])))
    p = io.run_params(ds.attrs)
    try:  # seen from the top wall the profile is U_top - U_top d: slope -U_top in d
        expected = -p.u_top * theory.boundary_laplacian(p.extension, 1, p.h, m)
    except ValueError:
        expected = math.nan
    eulerian = p.scheme == "eulerian"
    probe = (-p.u_top * probes.eulerian_wall_probe(p.extension, 1, p.h, p.hdx, p.kernel, p.kernel_dim, p.support)
             if eulerian else math.nan)
    return {**key(ds), "d_wall": 0.5 * p.dx if eulerian else 0.0,
            "lap_top_t0": float(ds["lap_wall_top"].values[0]) / p.mu, "theory_p1": expected,
            "theory_at_d": _first_layer_p1(p) if eulerian else expected, "probe_at_wall": probe,
            "two_M1_over_h": 2 * m.M1 / p.h,
            "slip_top": float(ds["slip_top"]), "slip_bottom": float(ds["slip_bottom"]),
            "state": selection.state(ds), "stop_reason": ds.attrs["stop_reason"]}


#: how each scheme's series differ where they coincide: line style, marker size and fill
SCHEME_LOOK = {"continuous": dict(ls=":", lw=2.2, ms=3.5, zorder=5),
               "eulerian": dict(ls="-", lw=1.2, ms=9, mfc="white", zorder=3),
               "lagrangian": dict(ls="--", lw=1.2, ms=6.5, fillstyle="left", zorder=4)}
#: the name of a run's final state in a legend
STATE_NAMES = {"stop_rule": "the stop rule, eq. (18)", "steady": "the stationary state", "t_max": "t_max",
               "first_step": "after the first step"}
#: slips below this (m/s) are the round-off of a profile the extension keeps: drawn on the edge
ROUND_OFF = 1e-12


def plot_startup(datasets, table: pd.DataFrame, show=("eulerian", "ASM"), markers=24):
    """(a) start-up profiles of one run (SPH: every few particles, `markers` per profile) against
    the series (lines) at its snapshots, the last one named by the run's state; (b) error at
    t = 0.1 s against h for every scheme x extension (colour and marker: extension; line, marker
    size and fill: scheme, :data:`SCHEME_LOOK`, so that lines that coincide stay apart), with one
    legend for the extensions and one for the schemes and their h/dx."""
    plt = plots.pyplot()

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 5.4), layout="constrained")
    pick = [ds for ds in datasets if (ds.attrs["scheme"], ds.attrs["extension"]) == show]
    if pick:
        ds = min(pick, key=lambda d: float(d.attrs["h"]))
        scene = _scene(ds)
        x2 = ds["x2"].values
        every = max(1, len(x2) // markers)
        fine = np.linspace(0, 1, 201)
        times = ds["t"].values
        styles = plots.h_styles(-np.arange(len(times)))  # one (colour, line) per snapshot
        final = STATE_NAMES.get(ds.attrs.get("state", ""), "")
        for i, t in enumerate(times):
            st = plots.h_style(styles, -float(i))
            last = i == len(times) - 1 and final
            a.plot(fine, scene.u_transient(fine, t), color=st["color"], ls=st["ls"], lw=1.3, zorder=2,
                   label=f"t = {t:.3g} s" + (f" ({final})" if last else ""))
            a.plot(x2[::every], ds["u"].values[i][::every], "o", ms=3.5, mfc="white", color=st["color"], zorder=3)
        a.plot([], [], "o", ms=3.5, mfc="white", color="k", label=f"SPH, every {every}th particle")
        plots.panel_title(a, "a", f"{show[0]} {show[1]}, h = {selection.fraction_label(float(ds.attrs['h']))}, "
                                  f"h/dx = {selection.fraction_label(float(ds.attrs['hdx_requested']))}: "
                                  "SPH (circles) against the series (lines)")
        a.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=2, fontsize=plots.MIN_FONT)
    a.set_xlabel("$x_2$ (m)")
    a.set_ylabel("u (m/s)")
    for (scheme, ext), g in table.groupby(["scheme", "extension"]):
        g = g.sort_values("h")
        look = plots.ext_style(ext)
        b.loglog(g["h"], g["err_t0.1"], marker=look["marker"], color=look["color"],
                 **{"mfc": look["color"], "mec": look["mec"], **SCHEME_LOOK.get(scheme, {})})
    plots.fraction_ticks(b, table["h"])
    b.set_xlabel("h (m)")
    b.set_ylabel(r"$\max|u-u_{series}|/\max u^*$ at t = 0.1 s")
    plots.panel_title(b, "b", "error against the Morris series at t = 0.1 s")
    exts = plots.ordered_extensions(table["extension"])
    ext_handles = [plt.Line2D([], [], ls="none", color=plots.ext_style(e)["color"], marker=plots.ext_style(e)["marker"],
                              mec=plots.ext_style(e)["mec"], label=plots.ext_label(e)) for e in exts]
    hdx = table.groupby("scheme")["hdx"].unique()
    scheme_handles = [plt.Line2D([], [], color="0.3", marker="o", **{"mfc": "0.3", **SCHEME_LOOK[sc]},
                                 label=f"{sc}, h/dx = {', '.join(selection.fraction_label(float(x)) for x in hdx[sc])}")
                      for sc in SCHEME_LOOK if sc in hdx.index]
    first = b.legend(handles=ext_handles, loc="upper left", bbox_to_anchor=(0.0, -0.12), ncol=2,
                     fontsize=plots.MIN_FONT, title="extension: colour, marker", title_fontsize=plots.MIN_FONT)
    b.add_artist(first)
    b.legend(handles=scheme_handles, loc="upper right", bbox_to_anchor=(1.0, -0.12), fontsize=plots.MIN_FONT,
             title="scheme: line, marker size, fill", title_fontsize=plots.MIN_FONT)
    b.grid(True, which="both", alpha=0.3)
    return fig


def plot_couette(datasets, table: pd.DataFrame):
    """(a) <Lap u> at t = 0 near the moving wall per extension at the finest h (the quantity the
    table and the caption give): the continuous scheme (lines) and the eulerian column (hollow
    markers at its layers), with U0M's eq. (10) wall value -U_top 2 M1/h and the kernel's
    integral at the eulerian first layer; (b) the slip at the moving wall at each run's final
    state (named in the title) against h (dotted, filled: continuous; solid, hollow: eulerian),
    slips under :data:`ROUND_OFF` (round-off of a line the extension keeps, or exact zeros) on
    the bottom edge. One legend for both, below."""
    plt = plots.pyplot()

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 5.4), layout="constrained")
    h_min = min(float(ds.attrs["h"]) for ds in datasets)
    mu = float(datasets[0].attrs["mu"])
    for ds in datasets:
        if float(ds.attrs["h"]) != h_min:
            continue
        look = plots.ext_style(ds.attrs["extension"])
        x, lap = ds["x2"].values, ds["lap"].values[0] / mu
        near = x > 1 - 6 * h_min
        if ds.attrs["scheme"] == "continuous":
            a.plot(x[near], lap[near], color=look["color"], ls=look["ls"], lw=1.4)
        else:
            a.plot(x[near][::3], lap[near][::3], ls="none", marker=look["marker"], ms=4.5, color=look["color"],
                   mfc="white", mec=look["color"])
    u0m = table[(table.extension == "U0M") & (np.isclose(table.h, h_min))].set_index("scheme")
    extra = []
    if "continuous" in u0m.index:
        a.axhline(u0m.loc["continuous", "theory_p1"], color="0.4", ls=":", lw=1.2)
        extra.append((plt.Line2D([], [], color="0.4", ls=":", lw=1.2),
                      rf"$-U_{{top}}\,2M_1/h$: eq. (10), p = 1, at the wall: {u0m.loc['continuous', 'theory_p1']:.4g}"))
    if "eulerian" in u0m.index:
        e = u0m.loc["eulerian"]
        a.plot([1 - e["d_wall"]], [e["theory_at_d"]], marker="*", ms=12, color="0.4", ls="none", zorder=6)
        extra.append((plt.Line2D([], [], marker="*", ms=12, color="0.4", ls="none"),
                      f"U0M, the kernel's integral at dx/2 (the eulerian first layer): {e['theory_at_d']:.4g}"))
    a.set_xlim(1 - 6 * h_min, 1)
    plots.panel_title(a, "a", f"t = 0, h = {selection.fraction_label(h_min)}: at the moving wall")
    a.set_xlabel("$x_2$ (m)")
    a.set_ylabel(r"$\langle\Delta u\rangle$ (1/(m s))")
    slips = np.abs(table["slip_top"].to_numpy(float))
    bottom = 0.2 * slips[slips >= ROUND_OFF].min() if (slips >= ROUND_OFF).any() else ROUND_OFF
    for (scheme, ext), g in table.groupby(["scheme", "extension"]):
        g = g.sort_values("h")
        look = plots.ext_style(ext)
        v = np.abs(g["slip_top"].to_numpy(float))
        continuous = scheme == "continuous"  # a filled dot inside the eulerian ring where the two agree
        style = dict(color=look["color"], marker=look["marker"], mec=look["color"], ms=3.5 if continuous else 7.5,
                     mfc=look["color"] if continuous else "white", zorder=5 if continuous else 3)
        seen = v >= ROUND_OFF
        b.loglog(g["h"][seen], v[seen], ls=plots.SCHEME_LINES[scheme], **style)
        if (~seen).any():  # (an empty line off the clip would still count in the layout)
            b.plot(g["h"][~seen], np.full((~seen).sum(), bottom), ls="none", clip_on=False, **style)
    b.set_ylim(bottom=bottom)
    plots.fraction_ticks(b, table["h"])
    b.set_xlabel("h (m)")
    b.set_ylabel(r"|slip at the moving wall| (m/s)")
    states = table.groupby("state")["extension"].unique()
    plots.panel_title(b, "b", "slip at the moving wall at the final state:\n" + "; ".join(
        f"{STATE_NAMES.get(st, st)}: {', '.join(sorted(exts))}" for st, exts in states.items()))
    b.grid(True, which="both", alpha=0.3)
    exts = plots.ordered_extensions(table["extension"])
    handles = [plt.Line2D([], [], color=plots.ext_style(e)["color"], ls=plots.ext_style(e)["ls"],
                          marker=plots.ext_style(e)["marker"],
                          mfc="white", label=plots.ext_label(e)) for e in exts]
    handles += [plt.Line2D([], [], color="k", ls=plots.SCHEME_LINES["continuous"], marker="o", label="continuous: "
                           "line (a), dotted, small filled (b)"),
                plt.Line2D([], [], color="k", ls=plots.SCHEME_LINES["eulerian"], marker="o", mfc="white",
                           label="eulerian: hollow markers (a: every 3rd layer; b: large)"),
                plt.Line2D([], [], color="k", ls="none", marker="o", mfc="white", label="(b) on the bottom edge: "
                           f"|slip| < {ROUND_OFF:g} m/s (round-off or 0)")]
    handles += [h for h, _ in extra]
    labels = [h.get_label() for h in handles[:len(handles) - len(extra)]] + [lb for _, lb in extra]
    fig.legend(handles, labels, loc="outside lower center", ncol=3, fontsize=plots.MIN_FONT)
    fig.suptitle(f"Couette flow, top wall at U_top = {float(datasets[0].attrs['u_top']):g} m/s", fontsize=10)
    return fig


def make_startup(paths, outputs, options) -> None:
    datasets = [io.read(p) for p in paths]
    table = pd.DataFrame([startup_errors(ds) for ds in datasets])
    writing.write_table(table, outputs["csv"], outputs["md"], "Start-up against the Morris series (errors / max u*)",
                        note="err_t*: against the series at the snapshot t*_used; err_final: against u* at the run's "
                             "final state (state: where the stop rule of eq. 18 ended it).")
    plots.save(plot_startup(datasets, table), outputs["pdf"], outputs["png"])


def make_couette(paths, outputs, options) -> None:
    datasets = [io.read(p) for p in paths]
    table = pd.DataFrame([couette_row(ds) for ds in datasets])
    writing.write_table(table, outputs["csv"], outputs["md"], "Couette: wall Laplacian at the moving wall and slips",
                        note="lap_top_t0 = <Lap u> at t = 0 where the run measures its wall value, d_wall from the "
                             "moving wall (the continuous wall node; the eulerian first layer, dx/2); theory_p1: "
                             "eq. (10)-(12), p = 1, at the wall, times the slope -U_top; theory_at_d: the kernel's "
                             "integral for the same line at d_wall; probe_at_wall: the eulerian discrete sum "
                             "evaluated at the wall itself.")
    plots.save(plot_couette(datasets, table), outputs["pdf"], outputs["png"])
