r"""Continuous TAK is singular at the wall once a slip appears (the paper's sec. III.D, eq. 13).

Takeda's extension of a field u with wall value V_B != U_B is, seen from a point
at distance d_a, U_B - (d_b/d_a)(u_a - U_B): its Laplacian there picks up

    -2 mu M1 (V_B - U_B) / (h d_a)

on top of the regular eq. (12) value, which grows without bound as d_a -> 0, so
the wall node has no value (eq. 13). The continuous scheme therefore runs TAK for
its first step only. This report probes mu <Lap u> between the nodes next to
the wall (`sphcore.schemes.probes.continuous_near_wall_laplacian`) on the
state at step 0 (u*: bounded, tending to eq. 12's value) and after the first
step (the eq. (35) slip v1 = -dt gradP/2: the 1/d_a law), for TAK and for
TAKR, whose renormalisation keeps u^1 so close to u^0 (a first-step slip about
1e-3 of TAK's) that the same law shows only at 1e-3 of the distance.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from .. import extensions, io, kernels, plots, selection, theory, writing
from ..schemes import probes

DISTANCES = np.geomspace(1e-4, 1.0, 17)  # d_a / h


def singular_table(datasets) -> pd.DataFrame:
    """One row per run x step (0, 1) x distance: the probed mu <Lap u>, its regular eq. (12)
    value and the 1/d_a law of the wall slip."""
    rows = []
    for ds in datasets:
        p = io.run_params(ds.attrs)
        m = kernels.moments(kernels.make(p.kernel, p.kernel_dim, p.support))
        regular = theory.wall_laplacian_start(p.extension, p.gradp, p.mu, p.h, m)
        # renormalised (TAKR): divided by the half kernel at the wall
        gamma = m.C0 / 2.0 if extensions.get(p.extension).renormalise else 1.0
        for step in (0, 1):
            u = ds["u"].values[step]
            v = float(u[0])  # the wall node: U_B = 0
            lap = probes.continuous_near_wall_laplacian(p, u, DISTANCES * p.h)
            law = -2.0 * p.mu * m.M1 * v / (p.h * DISTANCES * p.h) / gamma
            for d, value, growth in zip(DISTANCES, lap, law):
                rows.append({"extension": p.extension, "h": p.h, "step": step, "wall_velocity": v,
                             "d_over_h": d, "lap": value, "regular_eq12": regular, "slip_law": growth,
                             "lap_minus_regular_over_law": (value - regular) / growth if v else np.nan})
    return pd.DataFrame(rows)


def plot_singular(table: pd.DataFrame):
    """mu <Lap u> between the nodes against d_a/h (log), at step 0 and after step 1, with the
    eq. (12) value and the 1/d_a law of eq. (13). The values are negative: TAK's span decades
    and are drawn as -mu <Lap u> on a log axis, TAKR's stay within a few per cent of the eq. (12)
    value and are drawn as they are, on a linear axis."""
    plt = plots.pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11.5, 5.0), layout="constrained")
    for n, (ax, ext) in enumerate(zip(axes, ("TAK", "TAKR"))):
        g = table[table.extension == ext]
        first = g[g.step == 1]
        law = first["regular_eq12"] + first["slip_law"]
        spans_decades = ext == "TAK" and (g["lap"] < 0).all() and (law < 0).all()
        sign = -1.0 if spans_decades else 1.0
        for step, color, ls, marker in ((0, "#0b3d91", "-", "o"), (1, "#c0392b", "--", "s")):
            s = g[g.step == step]
            v = float(s["wall_velocity"].iloc[0])
            ax.plot(s["d_over_h"], sign * s["lap"], ls=ls, marker=marker, ms=3.5, color=color, zorder=3,
                    label=f"step {step}: wall velocity {v:.3g} m/s")
        ax.plot(first["d_over_h"], sign * law, **plots.GUIDE,
                label=r"eq. (12) value + the slip's $-2\mu M_1 v_1/(h\,d_a)$ (eq. 13), wide grey")
        ax.axhline(sign * float(g["regular_eq12"].iloc[0]), color="k", ls=(0, (6, 2, 1, 2)), lw=0.9, zorder=5,
                   label="eq. (12) value")
        ax.set_xscale("log")
        if spans_decades:
            ax.set_yscale("log")
            ax.set_ylabel(r"$-\mu\langle\Delta u\rangle$ next to the wall (Pa/m; the values are negative)")
        else:
            ax.set_ylabel(r"$\mu\langle\Delta u\rangle$ next to the wall (Pa/m)")
        ax.set_xlabel("distance to the wall d_a / h")
        v1 = abs(float(first["wall_velocity"].iloc[0]))
        plots.panel_title(ax, "ab"[n], "TAK: after one step the value diverges as 1/d_a (eq. 13)" if ext == "TAK"
                          else f"TAKR: the same 1/d_a law; its first-step slip {v1:.3g} m/s is tiny")
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), fontsize=plots.MIN_FONT)
    h = float(table["h"].iloc[0])
    fig.suptitle(f"Continuous scheme, h = {selection.fraction_label(h)}: {plots.LAP_LABEL.removesuffix(' (Pa/m)')} "
                 r"between the nodes as $d_a \to 0$", fontsize=10)
    return fig


def make(paths, outputs, options) -> None:
    table = singular_table([io.read(p) for p in paths])
    writing.write_table(table, outputs["csv"], outputs["md"], "Continuous TAK and TAKR next to the wall, "
                        "steps 0 and 1 (eq. 12, 13)", md_formats={"lap": ".6g", "slip_law": ".4g"})
    plots.save(plot_singular(table), outputs["pdf"], outputs["png"])
