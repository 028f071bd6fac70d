r"""The paper's figures 6-17, drawn from run files (docs/pipeline.md, products).

Every figure function takes the runs its pipeline rule lists (the scalars of
:func:`sphcore.selection.load_runs`), selects what it draws by coordinates
(:func:`sphcore.selection.select`), reads the profiles of those runs
(:func:`sphcore.selection.runs`) and returns a matplotlib Figure; :func:`save`
writes the PDF and the PNG with the sphcore version and git commit in their
metadata. The look (fonts, sizes, line widths) is the pipeline's
``matplotlibrc``, applied with :func:`style`. Every series differs from its
neighbours by line style or marker as well as by colour, and the colours of
the extensions and of the smoothing lengths step in lightness, so a figure
printed in grey reads the same; legends sit below the panels.

Kinds of figure (:data:`FIGURES` names each one):

- :func:`lap_profiles` (Fig. 6, 11, 15): mu*<Lap u>(x2) at the first and the
  last step, with gradP (the stationary balance, a wide grey band under the last
  step) and the eq. (10)/(11) wall value, beside the last step's residual
  mu*<Lap u> - gradP against the band of the stop rule (eq. 18); Fig. 15 adds
  the sums minus the integrals (the eulerian run minus the continuous one) and
  the number of wall layers;
- :func:`wall_series` (Fig. 7, 8, 13, 14): velocity or mu*<Lap u> at the wall
  against time, one line per h: the transient on a linear time axis, (Fig. 8)
  the paper's axes, the only ones its text gives, saying which start values lie
  beyond them, and the whole run from t = 0 on a time axis linear to the first
  step and logarithmic beyond; with the eq. (10)/(11) start values, the gradP
  limit and, for ASM, the first step's value (eq. 28-29) and the eq. (32)
  residual slip;
- :func:`error_profiles` (Fig. 9, 12, 16): |u - u*| at the paper's stop rule
  (eq. 18) and at the true stationary state (the steady solve), side by side,
  the latter with the truncated kernel's floor (a grey area);
- :func:`slip_panels` (Fig. 10, 17): slip against h on log-log axes, where every
  extension shows and the slope gives the order of eq. (27)'s v = a h^2 + b h,
  and v/h against h on linear axes from h = 0, where the same fit is the
  straight line a h + b, with eq. (32) for ASM.

A theory guide that a run should meet (gradP, eq. 32) is a wide light band
(:data:`GUIDE`) under the run's thin line, so both stay visible where they
coincide; no text is smaller than :data:`MIN_FONT` points.
"""
from __future__ import annotations

import contextlib
import math

import numpy as np

from . import extensions, io, selection, tables, theory, writing

#: one colour per extension, stepping in lightness (grey 0, 56, 96, 132, 165, 196 of 255), one
#: marker and one line style each
EXT_COLORS = {"U0M": "#000000", "ASM": "#0b3d91", "TAK": "#c0392b", "TAKR": "#3cb44b", "TAKC": "#ef9f00",
              "ADAMI": "#a6cee3"}
EXT_MARKERS = {"U0M": "o", "ASM": "s", "TAK": "^", "TAKR": "v", "TAKC": "D", "ADAMI": "P"}
EXT_LINES = {"U0M": "-", "ASM": (0, (5, 2)), "TAK": (0, (5, 2, 1, 2)), "TAKR": (0, (1, 1.5)),
             "TAKC": (0, (9, 2, 1, 2, 1, 2)), "ADAMI": (0, (2, 3))}
#: the plug-ins' looks (docs/extensions.md), taken in turn in registry order: a plug-in never
#: takes a built-in's colour, and keeps its look from figure to figure
PLUGIN_COLORS = ("#8e44ad", "#16a085", "#d35400", "#7f8c8d", "#b03a7a", "#2c3e50")
PLUGIN_MARKERS = ("X", "*", "h", "<", ">", "d")
PLUGIN_LINES = ((0, (4, 1, 1, 1, 1, 1)), (0, (7, 3)), (0, (1, 3)), (0, (3, 1)), (0, (6, 1, 1, 1)), (0, (2, 1)))
#: the line style of each scheme where several share a panel
SCHEME_LINES = {"continuous": ":", "eulerian": "-", "lagrangian": "--"}
EQ_START = {"U0M": "eq. (10)", "ASM": "eq. (11)", "TAK": "eq. (12)", "TAKR": "TAKR"}
FIRST, LAST, BALANCE = "#c0392b", "#0b3d91", "0.45"  # the first and last step, and gradP
#: a theory guide that a run should meet (gradP in the profiles, eq. (32)): a wide light band under
#: the run's thin line, so that both stay visible where they coincide, in colour and in grey
GUIDE = dict(color="0.78", ls="-", lw=6.0, alpha=0.9, zorder=1, solid_capstyle="butt")
#: the smallest text of a figure (points): legible at 100 % zoom
MIN_FONT = 8

LAP_LABEL = r"$\mu\langle\Delta u\rangle$ (Pa/m)"
U_WALL_LABEL = r"velocity at the wall $u(0)$ (m/s)"
LAP_WALL_LABEL = r"$\mu\langle\Delta u\rangle$ at the wall (Pa/m)"


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


@contextlib.contextmanager
def style(rcfile=None):
    """Apply the pipeline's matplotlibrc (one look for every figure) inside the block."""
    plt = pyplot()
    with plt.rc_context(fname=str(rcfile) if rcfile else None):
        yield


def save(fig, pdf, png, prov: dict | None = None) -> None:
    """Write `fig` to `pdf` and `png`, stamped with the sphcore version (`writing.stamp`; PNG:
    Software/Description; PDF: Creator/Subject; no PDF creation date, so the same data give the
    same bytes, whatever the commit)."""
    prov = io.provenance() if prov is None else prov
    software = f"sphcore {prov['sphcore_version']}"
    fig.savefig(pdf, metadata={"Creator": software, "Subject": writing.stamp(prov), "CreationDate": None})
    fig.savefig(png, metadata={"Software": software, "Description": writing.stamp(prov)})
    pyplot().close(fig)


def ext_label(ext: str) -> str:
    """'TAKC (beyond the paper)' for the extensions the paper does not have, 'MINE (plug-in)' for a
    user's own."""
    if ext in extensions.PAPER:
        return ext
    return f"{ext} (beyond the paper)" if ext in extensions.BUILTIN else f"{ext} (plug-in)"


def ordered_extensions(names) -> list:
    """The distinct extensions of `names` in registry order (the built-ins, then the plug-ins as
    loaded), any not registered after them by name: how every legend and table lists them."""
    present = set(map(str, names))
    return [e for e in extensions.REGISTRY if e in present] + sorted(present - set(extensions.REGISTRY))


def ext_style(ext: str) -> dict:
    """Colour, marker and line style of an extension; hollow markers beyond the paper. A plug-in
    takes the PLUGIN_* looks in turn, by its place among the plug-ins loaded (registry order)."""
    if ext in EXT_COLORS:
        color, marker, line = EXT_COLORS[ext], EXT_MARKERS[ext], EXT_LINES[ext]
    else:
        plugins = [e for e in extensions.REGISTRY if e not in EXT_COLORS]
        i = plugins.index(ext) if ext in plugins else len(plugins)
        color, marker, line = (looks[i % len(looks)] for looks in (PLUGIN_COLORS, PLUGIN_MARKERS, PLUGIN_LINES))
    return {"color": color, "marker": marker, "ls": line,
            "mfc": color if ext in extensions.PAPER else "white", "mec": "k" if color == EXT_COLORS["ADAMI"] else color}


#: the line styles of the h of a figure, in turn with its colours
H_LINES = ["-", "--", "-.", ":", (0, (6, 2)), (0, (2, 1, 2, 3))]


def h_styles(hs) -> dict:
    """One (colour, line style) per h: dark and solid for the largest h, lighter with every
    smaller h (viridis 0 ... 0.85, so the last stays visible on white)."""
    import matplotlib

    cmap = matplotlib.colormaps["viridis"]
    hs = sorted({float(h) for h in hs}, reverse=True)
    n = max(len(hs) - 1, 1)
    return {h: {"color": cmap(0.85 * i / n), "ls": H_LINES[i % len(H_LINES)]} for i, h in enumerate(hs)}


def h_style(styles, h):
    """The entry of `styles` (a dict keyed by h) nearest to h."""
    return min(styles.items(), key=lambda kv: abs(kv[0] - h))[1]


def below(fig, handles=None, labels=None, ncol=3, **kwargs):
    """The figure's legend below its panels (it covers no data)."""
    if handles is None:
        handles, labels = [], []
        for ax in fig.axes:
            for hd, lb in zip(*ax.get_legend_handles_labels()):
                if lb not in labels:
                    handles.append(hd)
                    labels.append(lb)
    if handles:
        fig.legend(handles, labels, loc="outside lower center", ncol=min(ncol, len(handles)), **kwargs)


def panel_title(ax, letter: str, text: str, **kwargs):
    ax.set_title(f"({letter}) {text}", **{"fontsize": 9, **kwargs})


def _hdx_text(runs) -> str:
    """'h/dx = 512/15' (the requested ratio; 1/dx = round(hdx/h) makes the used one differ slightly)."""
    values = np.unique(np.asarray(runs["hdx_requested"].values, dtype=float))
    return "h/dx = " + ", ".join(selection.fraction_label(v) for v in values)


def _describe(one) -> str:
    return (f"{one['scheme'].item()}, {one['extension'].item()}, "
            f"h = {selection.fraction_label(float(one['h'].item()))}, {_hdx_text(one)}")


def _physics(ds) -> str:
    return (f"gradP = {selection.common(ds, 'gradp'):g} Pa/m, mu = {selection.common(ds, 'mu'):g} Pa s, "
            f"rho = {selection.common(ds, 'rho'):g} kg/m$^3$")


STATE_TEXT = {"steady": "stationary state (steady solve)", "window": "time mean over the window",
              "stop_rule": "at the stop rule, eq. (18)",
              "first_step": "after the first step", "t_max": "at t_max", "diverged": "diverged"}


def _one(ds, **coords):
    sub = selection.select(ds, **coords)
    if sub.sizes["run"] != 1:
        raise ValueError(f"expected one run for {coords}, found {sub.sizes['run']}")
    return next(selection.runs(sub))


def _need(ds, **coords):
    sub = selection.select(ds, **coords)
    if sub.sizes["run"] == 0:
        raise ValueError(f"no run matches {coords}")
    return sub


# -- Fig. 6, 11, 15 ---------------------------------------------------------------------

def _wall_layers(one) -> int:
    """The wall layers of a run: as given, or enough to fill the kernel's support R h (docs/schemes.md)."""
    given = int(one["wall_layers"].item())
    return given if given > 0 else math.ceil(float(one["support"].item()) * float(one["h"].item())
                                             / float(one["dx"].item()) - 1e-9)


def lap_profiles(ds, scheme, extension, h, hdx=None, integrator=None, title="", reference=None):
    """(a) mu*<Lap u>(x2) at the first step (t = 0, the exact u*) and at the last step, with
    gradP (a wide grey band under the last step, which lies on it) and the eq. (10)/(11) wall
    value; (b) the last step's residual mu*<Lap u> - gradP, which the stop rule (eq. 18) holds
    within +-tol. With `reference` (the selection of a continuous run of the same extension and
    h), (c): the sums minus the integrals, this run's mu*<Lap u> minus the reference's
    (interpolated to this run's nodes) at the first and the last step."""
    plt = pyplot()
    one = _one(ds, scheme=scheme, extension=extension, h=h, hdx_requested=hdx, integrator=integrator)
    m = selection.moments_of(ds)
    gradp, mu, tol = (float(one[k].item()) for k in ("gradp", "mu", "tol"))
    x2 = one["x2"].values
    width, height = plt.rcParams["figure.figsize"]
    ncol = 3 if reference else 2
    fig, axes = plt.subplots(1, ncol, figsize=(0.85 * width * ncol, 1.2 * height))
    a, b = axes[0], axes[1]
    lap = one["lap"]
    t_first, t_last = float(one["t"].values[0]), float(one["t"].values[-1])
    last = f"last step (t = {t_last:.3g} s, {STATE_TEXT[selection.state(one)]})"
    a.axhline(gradp, **GUIDE, label=f"gradP = {gradp:g} Pa/m, the stationary balance (wide grey)")
    a.plot(x2, lap.isel(t=0).values, color=FIRST, ls="-", zorder=3, label=f"first step (t = {t_first:g} s, u = u*)")
    a.plot(x2, lap.isel(t=-1).values, color=LAST, ls=(0, (4, 2)), lw=1.4, zorder=4, label=last)
    start = theory.wall_laplacian_start(extension, gradp, mu, float(h), m)
    values = [lap.values.min(), lap.values.max(), gradp]
    if extension in EQ_START:
        where = ("theory: the column has no particle on the wall" if scheme != "continuous"
                 else "the wall node's theory value")
        a.plot([0.0, 1.0], [start, start], ls="none", marker="D", mfc="none", color="k", zorder=6, clip_on=False,
               label=f"wall value at t = 0, {EQ_START[extension]} (truncated kernel; {where}): {start:.4g} Pa/m")
        values.append(start)
    lo, hi = min(values), max(values)
    a.set_ylim(lo - 0.06 * (hi - lo), hi + 0.06 * (hi - lo))
    a.set_ylabel(LAP_LABEL)
    panel_title(a, "a", "first and last step")
    a.text(0.5, 0.55, "the last step lies on gradP:\nits residual is (b)", transform=a.transAxes, ha="center",
           fontsize=MIN_FONT, color=LAST)
    residual = lap.isel(t=-1).values - gradp
    b.axhspan(-tol, tol, color="0.88", zorder=0, label=f"eq. (18): |residual| <= tol = {tol:g} Pa/m")
    b.axhline(0.0, color=BALANCE, ls=":", lw=1.0)
    b.plot(x2, residual, color=LAST, ls=(0, (4, 2)), lw=1.4)
    reach = max(float(np.max(np.abs(residual))), tol)
    b.set_ylim(-1.25 * reach, 1.25 * reach)
    b.set_ylabel(r"last step: $\mu\langle\Delta u\rangle - \nabla P$ (Pa/m)")
    panel_title(b, "b", "the last step's residual")
    if reference:
        _sums_minus_integrals(axes[2], one, _one(ds, extension=extension, h=h, **reference))
    for ax in axes:
        ax.set_xlabel(r"$x_2$ (m)")
        ax.set_xlim(0.0, 1.0)
    if scheme != "continuous":
        fig.text(0.01, 0.99, f"wall: {_wall_layers(one)} layers of wall particles each side", ha="left", va="top",
                 fontsize=MIN_FONT + 1)
    fig.suptitle(f"{title or _describe(one)}\n{_physics(ds)}")
    below(fig, ncol=2)
    return fig


def _sums_minus_integrals(ax, one, ref):
    """This run's mu<Lap u> minus the continuous reference's, at the first and the last step, at
    this run's nodes (the reference interpolated by a cubic spline between its nodes: a linear one
    leaves f'' dq^2/8 ~ 0.1 Pa/m in the boundary layer, more than the difference)."""
    from scipy.interpolate import CubicSpline

    x2, xr = one["x2"].values, ref["x2"].values
    for k, (color, ls, marker, what) in enumerate([(FIRST, "-", "o", "first step"),
                                                   (LAST, (0, (4, 2)), "s", "last step")]):
        i = 0 if k == 0 else -1
        diff = one["lap"].isel(t=i).values - CubicSpline(xr, ref["lap"].isel(t=i).values)(x2)
        ax.plot(x2, diff, color=color, ls=ls, marker=marker, markevery=max(1, len(x2) // 12), ms=4,
                label=f"sums minus integrals, {what}: max |.| = {np.max(np.abs(diff)):.2g} Pa/m")
    ax.axhline(0.0, color=BALANCE, ls=":", lw=1.0)
    ax.set_ylabel(r"$\mu\langle\Delta u\rangle$ sums $-$ integrals (Pa/m)")
    panel_title(ax, "c", f"minus the continuous scheme ({_hdx_text(ref)})")


# -- Fig. 7, 8, 13, 14 -------------------------------------------------------------------

def _starts(ax, extension, gradp, mu, hs, m, styles, clip):
    """The t = 0 wall values of eq. (10)/(11), one diamond per h; one for all when they coincide
    (ASM: 0 for every h)."""
    values = {hh: theory.wall_laplacian_start(extension, gradp, mu, hh, m) for hh in hs}
    spread = max(values.values()) - min(values.values())
    if spread <= 1e-9 * max(1.0, max(abs(v) for v in values.values())):
        ax.plot([0.0], [next(iter(values.values()))], marker="D", mfc="none", color="k", ls="none", ms=7,
                clip_on=clip, zorder=6)
        return True
    for hh, v in values.items():
        ax.plot([0.0], [v], marker="D", mfc="none", color=h_style(styles, hh)["color"], ls="none", clip_on=clip,
                zorder=6)
    return False


def transient_end(t, y, share: float = 0.1) -> float:
    """The time after which y stays within `share` of its whole change from its last value."""
    dev = np.abs(np.asarray(y, dtype=float) - float(y[-1]))
    away = np.nonzero(dev > share * dev.max())[0] if dev.max() > 0 else np.array([], dtype=int)
    return float(t[min(away[-1] + 1, len(t) - 1)]) if len(away) else float(t[0])


def asm_first_step_wall_laplacian(gradp, mu, rho, h, dt, m) -> float:
    """mu <Lap u> at the wall after ASM's first step: the friction -2 M0 mu v1/h^2 (eq. 29) of the
    constant slip v1 = -dt gradP/rho (eq. 28); with dt = c_visc h^2/mu the same for every h."""
    return -2.0 * m.M0 * mu * theory.first_step_slip("ASM", gradp, mu, rho, h, dt, m) / h ** 2


def wall_series(ds, scheme, extension, h, hdx=None, integrator=None, quantity="u_wall", t_max_plot=None,
                zoom=None, title=""):
    """u_wall(t) (quantity='u_wall') or mu*<Lap u>_wall(t) (quantity='lap_wall'), one line per h.

    Panels: (a) a linear time axis over the transient, to 2.5 times the time after which every
    run stays within 10 % of its change (:func:`transient_end`); for the Laplacian with `zoom` =
    (low, high) Pa/m, the paper's axes, t <= `t_max_plot` and that y range, saying which start
    values lie beyond it; last, the whole run on a time axis linear to the first step and
    logarithmic beyond (symlog), so that every curve starts at t = 0. lap_wall: the start values
    of eq. (10)/(11) (theory.wall_laplacian_start) at t = 0, for ASM the first step's value
    (:func:`asm_first_step_wall_laplacian`), and the limit gradP; u_wall of ASM: the eq. (32)
    residual slip of each h, a wide grey band under its curve.
    """
    plt = pyplot()
    sub = _need(ds, scheme=scheme, extension=extension, h=list(h), hdx_requested=hdx, integrator=integrator)
    m = selection.moments_of(sub)
    gradp, mu, rho = (selection.common(sub, k) for k in ("gradp", "mu", "rho"))
    styles = h_styles(sub["h"].values)
    runs = list(selection.runs(sub))
    t_end = max(float(one["t_wall"].values[-1]) for one in runs)
    t_lin = min(1.04 * t_end, 2.5 * max(transient_end(one["t_wall"].values, one[quantity].values) for one in runs))
    dt_first = min(float(one["t_wall"].values[1]) for one in runs if len(one["t_wall"].values) > 1)
    views = ["linear", "zoom", "log"] if quantity == "lap_wall" and zoom else ["linear", "log"]
    width, height = plt.rcParams["figure.figsize"]
    fig, axes = plt.subplots(1, len(views), figsize=(0.66 * width * len(views), 1.15 * height), squeeze=False)
    hs = [float(x) for x in sub["h"].values]
    starts = {hh: theory.wall_laplacian_start(extension, gradp, mu, hh, m) for hh in hs}
    one_start = False
    for n, (ax, view) in enumerate(zip(axes[0], views)):
        t_view = t_max_plot if view == "zoom" and t_max_plot else t_lin
        for one in runs:
            hh = float(one["h"].item())
            st = h_style(styles, hh)
            t, y = one["t_wall"].values, one[quantity].values
            keep = np.ones(len(t), bool) if view == "log" else t <= 1.02 * t_view
            ax.plot(t[keep], y[keep], color=st["color"], ls=st["ls"], zorder=3,
                    label=f"h = {selection.fraction_label(hh)}")
            if quantity == "u_wall" and extension == "ASM":
                ax.axhline(theory.asm_residual_slip(gradp, mu, hh, m), **GUIDE)
            if quantity == "lap_wall" and extension == "ASM" and view != "zoom" and len(t) > 1:
                ax.plot([t[1]], [asm_first_step_wall_laplacian(gradp, mu, rho, hh, float(one["dt"].item()), m)],
                        marker="x", ms=7, mew=1.5, color="k", ls="none", zorder=7)
        if quantity == "lap_wall":
            one_start = _starts(ax, extension, gradp, mu, hs, m, styles, clip=view == "zoom")
            ax.axhline(gradp, color=BALANCE, ls=":", lw=1.2, zorder=5)
        else:
            ax.axhline(0.0, color="0.6", lw=0.6)
        letter = "abc"[n]
        if view == "log":
            ax.set_xscale("symlog", linthresh=dt_first, linscale=0.4)
            ax.set_xlim(0.0, 1.3 * t_end)
            decades = range(math.ceil(math.log10(dt_first)), math.floor(math.log10(1.3 * t_end)) + 1)
            ax.set_xticks([0.0] + [10.0 ** k for k in decades], ["0"] + [f"$10^{{{k}}}$" for k in decades])
            ax.set_xlabel(f"time t (s): linear to the first step ({dt_first:.2g} s), then log")
            panel_title(ax, letter, "the whole run, from t = 0")
        else:
            ax.set_xlim(0.0, t_view)
            ax.set_xlabel("time t (s)")
            if view == "zoom":
                ax.set_ylim(*zoom)
                panel_title(ax, letter, f"the paper's axes: t <= {t_view:g} s, {zoom[0]:g} ... {zoom[1]:g} Pa/m")
                _beyond(ax, starts, zoom)
            else:
                panel_title(ax, letter, f"the transient, linear time: t <= {t_view:.2g} s")
        ax.set_ylabel(LAP_WALL_LABEL if quantity == "lap_wall" else U_WALL_LABEL)
    handles, labels = axes[0][0].get_legend_handles_labels()
    if quantity == "lap_wall":
        start = "start values at t = 0 -gradP/2 (2 M1/h - 2 K2), eq. (10)" if extension == "U0M" else \
            f"start values at t = 0, {EQ_START.get(extension, '')}"
        if one_start:
            start = f"start value of every h at t = 0, {EQ_START.get(extension, '')}: {starts[hs[0]]:.3g} Pa/m"
        handles += [plt.Line2D([], [], marker="D", mfc="none", color="k", ls="none"),
                    plt.Line2D([], [], color=BALANCE, ls=":", lw=1.2)]
        labels += [start, f"limit gradP = {gradp:g} Pa/m"]
        if extension == "ASM":
            first = asm_first_step_wall_laplacian(gradp, mu, rho, hs[0], float(runs[0]["dt"].item()), m)
            handles.append(plt.Line2D([], [], marker="x", ms=7, mew=1.5, color="k", ls="none"))
            labels.append(f"after the first step, every h: friction $-2M_0\\mu v_1/h^2$ of the slip "
                          f"$v_1 = -dt\\,\\nabla P$ (eq. 28-29) = {first:.3g} Pa/m, since dt $\\propto h^2$")
    elif extension == "ASM":
        handles.append(plt.Line2D([], [], **{**GUIDE, "zorder": None}))
        labels.append(r"eq. (32): $-\nabla P\, h^2/(2 M_0 \mu)$, one per h (wide grey)")
    below(fig, handles, labels, ncol=3)
    fig.suptitle(f"{title or scheme + ', ' + extension}, {_hdx_text(sub)}\n{_physics(sub)}")
    return fig


def _beyond(ax, starts, zoom):
    """Say on axes clipped to `zoom` which start values lie above or below it."""
    above = [v for v in starts.values() if v > zoom[1]]
    under = [v for v in starts.values() if v < zoom[0]]
    for values, y, va, arrow in ((above, 0.97, "top", (0.02, 1.0)), (under, 0.03, "bottom", (0.02, 0.0))):
        if values:
            span = f"{min(values):.3g} ... {max(values):.3g}" if len(values) > 1 else f"{values[0]:.3g}"
            ax.annotate(f"start values {span} Pa/m (diamonds in the other panels)\n"
                        f"lie {'above' if va == 'top' else 'below'} the paper's axis", xy=arrow,
                        xycoords="axes fraction", xytext=(0.12, y - (0.1 if va == "top" else -0.1)),
                        textcoords="axes fraction", va=va, fontsize=MIN_FONT,
                        arrowprops=dict(arrowstyle="->", color="k", lw=0.8),
                        bbox=dict(boxstyle="round", fc="white", ec="0.6", alpha=0.9))


# -- Fig. 9, 12, 16 ---------------------------------------------------------------------

def kernel_floor(u_exact, m):
    """|1/(2 K2) - 1| |u*|: the stationary error the truncated kernel leaves in the interior,
    whatever h (`theory.interior_stationary_factor`)."""
    return abs(theory.interior_stationary_factor(m) - 1.0) * np.abs(np.asarray(u_exact, dtype=float))


def error_profiles(ds, scheme, extension, h, hdx=None, integrators=("euler", "steady"), title=""):
    """|u - u*|(x2), one line per h, log scale: at the paper's stop rule (eq. 18, the
    time-stepping integrator) beside the true stationary state (the steady solve); the latter
    with the floor of the stationary error, |1/(2 K2) - 1| u*(x2), which no h removes: the
    truncated kernel's interior <Lap x^2> = 4 K2 differs from 2 (`theory.interior_laplacian_x2`).
    The stop rule's state is not bounded by that floor (its remaining transient can cancel it)."""
    plt = pyplot()
    integrators = [i for i in integrators if selection.select(ds, integrator=i).sizes["run"]]
    width, height = plt.rcParams["figure.figsize"]
    fig, axes = plt.subplots(1, len(integrators), figsize=(0.75 * width * len(integrators), 1.3 * height),
                             sharey=True, squeeze=False)
    m = selection.moments_of(ds)
    top, low = 0.0, math.inf
    for n, (ax, integ) in enumerate(zip(axes[0], integrators)):
        sub = _need(ds, scheme=scheme, extension=extension, h=list(h), hdx_requested=hdx, integrator=integ)
        styles = h_styles(sub["h"].values)
        states = set()
        for one in selection.runs(sub):
            hh = float(one["h"].item())
            states.add(selection.state(one))
            err = np.abs(one["u"].isel(t=-1).values - one["u_exact"].values)
            top = max(top, float(np.max(err)))
            positive = err[err > 0]
            low = min(low, 0.5 * float(positive.min()) if len(positive) else math.inf)
            st = h_style(styles, hh)
            ax.plot(one["x2"].values, np.maximum(err, 1e-300), color=st["color"], ls=st["ls"],
                    label=f"h = {selection.fraction_label(hh)}  (max {np.max(err):#.2g} m/s)")
        if states == {"steady"}:
            x = np.linspace(0.0, 1.0, 201)
            floor = kernel_floor(theory.poiseuille(x, selection.common(sub, "gradp"), selection.common(sub, "mu")), m)
            low = min(low, 0.3 * float(floor.max()))
            ax.fill_between(x, 1e-300, floor, color="0.82", lw=0, zorder=0,
                            label=rf"kernel floor (grey area) $|1/(2K_2) - 1|\,u^*$ ($\langle\Delta x^2\rangle = "
                                  rf"4K_2$ = {theory.interior_laplacian_x2(m):.5f}, not 2)")
            panel_title(ax, "ab"[n], "the true stationary state (steady solve)")
        else:
            panel_title(ax, "ab"[n], f"at the paper's stop rule: eq. (18), tol = {selection.common(sub, 'tol'):g} "
                                     f"Pa/m ({integ})")
        ax.set_xlim(0.0, 1.0)
        ax.set_xlabel(r"$x_2$ (m)")
        ax.set_ylabel(r"$|u - u^*|$ (m/s)")
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), fontsize=MIN_FONT)
    axes[0][0].set_yscale("log")
    axes[0][0].set_ylim(bottom=max(low, 1e-5 * top), top=3.0 * top)
    fig.suptitle(f"{title or scheme + ', ' + extension}, {_hdx_text(ds)}\n{_physics(ds)}")
    return fig


# -- Fig. 10, 17 -----------------------------------------------------------------------------

def _fit_label(ext, fit) -> str:
    sign = "+" if fit["b"] >= 0 else "-"
    return (f"{ext_label(ext)}: runs and fit {fit['a']:.4g} h$^2$ {sign} {abs(fit['b']):.3g} h  "
            f"(R$^2$ = {fit['r2']:.6f}, eq. 27)")


def fraction_ticks(ax, hs, axis="x", zero=False):
    """Ticks at the h of the runs, labelled 1/10, 1/20, ... (and 0 with `zero`)."""
    from matplotlib.ticker import NullFormatter, NullLocator

    hs = sorted(set(float(h) for h in hs))
    which = ax.xaxis if axis == "x" else ax.yaxis
    which.set_minor_locator(NullLocator())
    which.set_minor_formatter(NullFormatter())
    labels = [selection.fraction_label(h) for h in hs]
    (ax.set_xticks if axis == "x" else ax.set_yticks)(([0.0] if zero else []) + hs, (["0"] if zero else []) + labels)


def scheme_text(sub) -> str:
    """'eulerian' or 'lagrangian, rows model' (the lagrangian runs' model, docs/registry.md)."""
    scheme = "/".join(dict.fromkeys(str(s) for s in np.atleast_1d(sub["scheme"].values)))
    if scheme != "lagrangian":
        return scheme
    return f"{scheme}, {'/'.join(dict.fromkeys(str(x) for x in np.atleast_1d(sub['model'].values)))} model"


def _slip_axes(top, bottom, sub, extensions_, panel_title_text, letters):
    """Slip against h on log-log axes (top), where every extension shows and a h^2 + b h has the
    slope 2 or 1, and slip/h against h on linear axes from h = 0 (bottom), where eq. (27) is the
    straight line a h + b, for the runs of `sub` whose state answers the stationary problem
    (selection.ANSWERS): markers and the eq. (27) fit in one legend entry per extension; for ASM
    eq. (32) as a wide grey band under the fit. Returns the legend (handles, labels)."""
    plt = pyplot()
    m = selection.moments_of(sub)
    gradp, mu = selection.common(sub, "gradp"), selection.common(sub, "mu")
    h_all = np.asarray(sub["h"].values, dtype=float)
    h_lin = np.linspace(0.0, 1.08 * h_all.max(), 200)
    h_log = np.geomspace(0.85 * h_all.min(), 1.15 * h_all.max(), 200)
    drawn, handles, labels, hidden = set(), [], [], []
    for ext in extensions_:
        part = selection.select(sub, extension=ext)
        if part.sizes["run"] == 0:
            continue
        states = selection.state(part)
        part = part.isel(run=np.nonzero(np.isin(states, list(selection.ANSWERS)))[0])
        drawn |= set(states[np.isin(states, list(selection.ANSWERS))])
        h, v = np.asarray(part["h"].values, dtype=float), np.asarray(part["slip"].values, dtype=float)
        st = ext_style(ext)
        mark = dict(marker=st["marker"], color=st["color"], mfc=st["mfc"], mec=st["mec"])
        top.plot(h[v > 0], v[v > 0], ls="none", zorder=4, **mark)
        bottom.plot(h, v / h, ls="none", zorder=4, **mark)
        hidden += [ext] * int(np.sum(v <= 0))
        label = f"{ext_label(ext)} runs"
        if len(np.unique(h)) >= 2:
            fit = tables.fit_slip(h, v)
            line = dict(color=st["color"], ls=st["ls"], lw=1.2, zorder=3)
            top.plot(h_log, theory.slip_model(h_log, fit["a"], fit["b"]), **line)
            bottom.plot(h_lin, fit["a"] * h_lin + fit["b"], **line)
            label = _fit_label(ext, fit)
        handles.append(plt.Line2D([], [], ls=st["ls"] if len(np.unique(h)) >= 2 else "none", lw=1.2, **mark))
        labels.append(label)
        if ext == "ASM":
            top.plot(h_log, theory.asm_residual_slip(gradp, mu, h_log, m), **GUIDE)
            bottom.plot(h_lin, theory.asm_residual_slip(gradp, mu, h_lin, m) / np.maximum(h_lin, 1e-300), **GUIDE)
            handles.append(plt.Line2D([], [], **{**GUIDE, "zorder": None}))
            labels.append(rf"eq. (32), wide grey: $-\nabla P h^2/(2 M_0 \mu)$ = "
                          rf"{tables.asm_coefficient(gradp, mu, m):.4g} h$^2$")
    top.set_xscale("log")
    top.set_yscale("log", nonpositive="mask")
    top.set_xlim(h_log[0], h_log[-1])
    bottom.set_xlim(0.0, h_lin[-1])
    bottom.axhline(0.0, color="0.6", lw=0.6)
    fraction_ticks(top, h_all)
    fraction_ticks(bottom, h_all, zero=True)
    for ax in (top, bottom):
        ax.tick_params(axis="x", labelsize=MIN_FONT)
        ax.set_xlabel("smoothing length h (m)")
    if hidden:
        top.text(0.98, 0.03, f"not on the log axis (slip <= 0): {', '.join(sorted(set(hidden)))}",
                 transform=top.transAxes, ha="right", fontsize=MIN_FONT)
    which = " and ".join(STATE_TEXT[s] for s in selection.ANSWERS if s in drawn)
    top.set_ylabel(f"slip at the wall (m/s), log scale,\n{which}")
    bottom.set_ylabel("slip / h (1/s): eq. (27) is\nthe line a h + b")
    panel_title(top, letters[0], f"{panel_title_text}: slip, log-log (slope 2: h$^2$, slope 1: h)")
    panel_title(bottom, letters[1], f"{panel_title_text}: slip / h, intercept b (the O(h) term)")
    return handles, labels


def slip_panels(ds, panels, title=""):
    """Slip against h, one column per entry of `panels` (dicts with scheme, extensions, hdx,
    title), two rows (the slip on log-log axes, and the slip over h on linear ones) each on one
    shared y axis, with the eq. (27) fits and eq. (32) for ASM."""
    plt = pyplot()
    width, height = plt.rcParams["figure.figsize"]
    fig, axes = plt.subplots(2, len(panels), squeeze=False, figsize=(0.95 * width * len(panels), 1.9 * height),
                             sharey="row")
    for col, panel in enumerate(panels):
        sub = _need(ds, scheme=panel["scheme"], extension=list(panel["extensions"]),
                    hdx_requested=panel.get("hdx"), integrator=panel.get("integrator"))
        handles, labels = _slip_axes(axes[0][col], axes[1][col], sub, panel["extensions"],
                                     panel.get("title") or f"{scheme_text(sub)}, {_hdx_text(sub)}",
                                     "abcd"[col::len(panels)])
        axes[1][col].legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, -0.16), fontsize=MIN_FONT)
    for ax in axes.flat:
        ax.tick_params(labelleft=True)
    fig.suptitle(f"{title}\n{_physics(ds)}" if title else _physics(ds))
    return fig


# -- the paper's numbering ---------------------------------------------------------------

def _title(number, scheme, extension, what, h=None):
    where = f", h = {selection.fraction_label(h)}" if h is not None else ""
    return f"Fig. {number}: {scheme} {extension}{where}: {what}"


LAP_FIRST_LAST = r"$\mu\langle\Delta u\rangle$ first and last step"


def fig06(ds, scheme, extension, h, hdx=None, integrator=None):
    return lap_profiles(ds, scheme, extension, h, hdx, integrator, _title(6, scheme, extension, LAP_FIRST_LAST, h))


def fig07(ds, scheme, extension, h, hdx=None, integrator=None, t_max_plot=None):
    return wall_series(ds, scheme, extension, h, hdx, integrator, "u_wall", t_max_plot,
                       title=_title(7, scheme, extension, "velocity at the wall"))


def fig08(ds, scheme, extension, h, hdx=None, integrator=None, t_max_plot=0.08, zoom=(-50.0, 30.0)):
    return wall_series(ds, scheme, extension, h, hdx, integrator, "lap_wall", t_max_plot, zoom,
                       title=_title(8, scheme, extension, r"$\mu\langle\Delta u\rangle$ at the wall"))


def fig09(ds, scheme, extension, h, hdx=None, integrators=("euler", "steady")):
    return error_profiles(ds, scheme, extension, h, hdx, integrators,
                          title=_title(9, scheme, extension, "error at the stop rule and at the stationary state"))


def fig10(ds, scheme, extensions, h=None, hdx=None, integrator=None):
    return slip_panels(ds, [dict(scheme=scheme, extensions=extensions, hdx=hdx, integrator=integrator)],
                       title=f"Fig. 10: slip against h, {scheme} scheme, {', '.join(extensions)}")


def fig11(ds, scheme, extension, h, hdx=None, integrator=None):
    return lap_profiles(ds, scheme, extension, h, hdx, integrator, _title(11, scheme, extension, LAP_FIRST_LAST, h))


def fig12(ds, scheme, extension, h, hdx=None, integrators=("euler", "steady")):
    return error_profiles(ds, scheme, extension, h, hdx, integrators,
                          title=_title(12, scheme, extension, "error at the stop rule and at the stationary state"))


def fig13(ds, scheme, extension, h, hdx=None, integrator=None, t_max_plot=None):
    return wall_series(ds, scheme, extension, h, hdx, integrator, "u_wall", t_max_plot,
                       title=_title(13, scheme, extension, "velocity at the wall"))


def fig14(ds, scheme, extension, h, hdx=None, integrator=None, t_max_plot=None, zoom=None):
    return wall_series(ds, scheme, extension, h, hdx, integrator, "lap_wall", t_max_plot, zoom,
                       title=_title(14, scheme, extension, r"$\mu\langle\Delta u\rangle$ at the wall"))


def fig15(ds, panels):
    """The eulerian run of panels[0] as Fig. 6, with the continuous run of panels[1] (same
    extension and h) for the panel of sums minus integrals."""
    run, *ref = panels
    scheme, extension, h, hdx = (run[k] for k in ("scheme", "extension", "h", "hdx"))
    for r in ref:
        if (r["extension"], r["h"]) != (extension, h):
            raise ValueError(f"fig15: the reference panel must have the run's extension {extension} and "
                             f"h {h}, got {r['extension']}, {r['h']}")
    return lap_profiles(ds, scheme, extension, h, hdx, run.get("integrator"),
                        f"Fig. 15: {scheme} {extension}, h = {selection.fraction_label(h)}, "
                        f"h/dx = {selection.fraction_label(hdx)}: {LAP_FIRST_LAST}",
                        reference=dict(scheme=ref[0]["scheme"], hdx_requested=ref[0].get("hdx"),
                                       integrator=ref[0].get("integrator", run.get("integrator"))) if ref else None)


def fig16(ds, scheme, extension, h, hdx=None, integrators=("euler", "steady")):
    return error_profiles(ds, scheme, extension, h, hdx, integrators,
                          title=_title(16, scheme, extension, "error at the stop rule and at the stationary state"))


def fig17(ds, panels):
    drawn = list(dict.fromkeys(e for panel in panels for e in panel["extensions"]))
    names = ", ".join(e for e in drawn if e in extensions.PAPER)
    beyond = [e for e in drawn if e not in extensions.PAPER]
    return slip_panels(ds, panels, title=f"Fig. 17: slip against h, {names}"
                       + (f" and, beyond the paper, {', '.join(beyond)}" if beyond else ""))


FIGURES = {f"fig{n:02d}": globals()[f"fig{n:02d}"] for n in range(6, 18)}
