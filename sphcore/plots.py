r"""The paper's figures 6-17, drawn from run files (docs/pipeline.md, products).

Every figure function takes the runs its pipeline rule lists (the scalars of
:func:`sphcore.selection.load_runs`), selects what it draws by coordinates
(:func:`sphcore.selection.select`), reads the profiles of those runs
(:func:`sphcore.selection.runs`) and returns a matplotlib Figure; :func:`save`
writes the PDF and the PNG with the sphcore version and git commit in their
metadata. The look (fonts, sizes, line widths) is the pipeline's
``matplotlibrc``, applied with :func:`style`.

Kinds of figure (:data:`FIGURES` names each one):

- :func:`lap_profiles` (Fig. 6, 11, 15): mu*<Lap u>(x2) at the first and the
  last step, with gradP (the stationary balance) and the eq. (10)/(11) wall value;
- :func:`wall_series` (Fig. 7, 8, 13, 14): velocity or mu*<Lap u> at the wall
  against time, one line per h, on the paper's linear time range (and, for the
  Laplacian, zoomed to the paper's axis) beside the whole run on a log time
  axis, with the eq. (10)/(11) start values, the gradP limit and, for ASM, the
  eq. (32) residual slip;
- :func:`error_profiles` (Fig. 9, 12, 16): |u - u*| at the paper's stop rule
  (eq. 18) and at the true stationary state (the steady solve), side by side;
- :func:`slip_panels` (Fig. 10, 17): slip against h with the least-squares fit
  v = a h^2 + b h (eq. 27) per extension and eq. (32) for ASM.
"""
from __future__ import annotations

import contextlib
import math

import numpy as np

from . import io, selection, tables, theory, writing

EXT_COLORS = {"U0M": "C0", "ASM": "C1", "TAK": "C2", "TAKR": "C3", "TAKC": "C4", "ADAMI": "C5"}
EXT_MARKERS = {"U0M": "o", "ASM": "s", "TAK": "^", "TAKR": "v", "TAKC": "D", "ADAMI": "P"}
EQ_START = {"U0M": "eq. (10)", "ASM": "eq. (11)", "TAK": "eq. (12)", "TAKR": "TAKR"}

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


def _h_colors(hs):
    """One colour per h, dark for small h."""
    import matplotlib

    cmap = matplotlib.colormaps["viridis"]
    hs = sorted(set(float(h) for h in hs), reverse=True)
    n = max(len(hs) - 1, 1)
    return {h: cmap(0.85 * i / n) for i, h in enumerate(hs)}


def _color(colors, h):
    return min(colors.items(), key=lambda kv: abs(kv[0] - h))[1]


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

def lap_profiles(ds, scheme, extension, h, hdx=None, integrator=None, title=""):
    """mu*<Lap u>(x2) at the first step (t = 0, the exact u*) and the last step."""
    plt = pyplot()
    one = _one(ds, scheme=scheme, extension=extension, h=h, hdx_requested=hdx, integrator=integrator)
    m = selection.moments_of(ds)
    gradp, mu = float(one["gradp"].item()), float(one["mu"].item())
    x2 = one["x2"].values
    fig, ax = plt.subplots()
    lap = one["lap"]
    t_first, t_last = float(one["t"].values[0]), float(one["t"].values[-1])
    ax.plot(x2, lap.isel(t=0).values, color="C3", label=f"first step (t = {t_first:g} s, u = u*)")
    ax.plot(x2, lap.isel(t=-1).values, color="C0",
            label=f"last step (t = {t_last:.3g} s, {one['stop_reason'].item()})")
    ax.axhline(gradp, color="k", ls="--", lw=0.9, zorder=5,
               label=f"gradP = {gradp:g} Pa/m (stationary balance)")
    start = theory.wall_laplacian_start(extension, gradp, mu, float(h), m)
    values = [lap.values.min(), lap.values.max(), gradp]
    if extension in EQ_START:
        ax.plot([0.0, 1.0], [start, start], ls="none", marker="D", mfc="none", color="k", zorder=6, clip_on=False,
                label=f"theory at the walls, t = 0, {EQ_START[extension]}: {start:.4g} Pa/m")
        values.append(start)
    lo, hi = min(values), max(values)
    ax.set_ylim(lo - 0.06 * (hi - lo), hi + 0.06 * (hi - lo))
    ax.set_xlabel(r"$x_2$ (m)")
    ax.set_ylabel(LAP_LABEL)
    ax.set_xlim(0.0, 1.0)
    ax.set_title(f"{title or _describe(one)}\n{_physics(ds)}")
    ax.legend(loc="best")
    return fig


# -- Fig. 7, 8, 13, 14 -------------------------------------------------------------------

def wall_series(ds, scheme, extension, h, hdx=None, integrator=None, quantity="u_wall", t_max_plot=0.08,
                zoom=None, title=""):
    """u_wall(t) (quantity='u_wall') or mu*<Lap u>_wall(t) (quantity='lap_wall'), one line per h.

    Panels: the paper's linear time range [0, t_max_plot]; for the Laplacian the same
    zoomed to the paper's axis `zoom` = (low, high) Pa/m; the whole run on a logarithmic
    time axis from the first step. lap_wall: the start values of eq. (10)/(11)
    (theory.wall_laplacian_start) at t = 0 and the limit gradP; u_wall of ASM: the
    eq. (32) residual slip of each h, dotted.
    """
    plt = pyplot()
    sub = _need(ds, scheme=scheme, extension=extension, h=list(h), hdx_requested=hdx, integrator=integrator)
    m = selection.moments_of(sub)
    gradp, mu = selection.common(sub, "gradp"), selection.common(sub, "mu")
    colors = _h_colors(sub["h"].values)
    runs = list(selection.runs(sub))
    views = ["paper", "zoom", "log"] if quantity == "lap_wall" and zoom else ["paper", "log"]
    width, height = plt.rcParams["figure.figsize"]
    fig, axes = plt.subplots(1, len(views), figsize=(0.62 * width * len(views), 1.05 * height), squeeze=False)
    for ax, view in zip(axes[0], views):
        for one in runs:
            hh = float(one["h"].item())
            c = _color(colors, hh)
            t, y = one["t_wall"].values, one[quantity].values
            keep = t > 0 if view == "log" else t <= 1.02 * t_max_plot
            ax.plot(t[keep], y[keep], color=c, label=f"h = {selection.fraction_label(hh)}")
            if quantity == "lap_wall" and view != "log":
                ax.plot([0.0], [theory.wall_laplacian_start(extension, gradp, mu, hh, m)], marker="D", mfc="none",
                        color=c, ls="none", clip_on=view == "zoom", zorder=6)
            elif quantity == "u_wall" and extension == "ASM":
                ax.axhline(theory.asm_residual_slip(gradp, mu, hh, m), color=c, ls=":", lw=1.0)
        if quantity == "lap_wall":
            ax.axhline(gradp, color="k", ls="--", lw=0.9, zorder=5)
        else:
            ax.axhline(0.0, color="0.6", lw=0.6)
        if view == "log":
            ax.set_xscale("log")
            ax.set_xlabel("time t (s), from the first step")
            ax.set_title("the whole run", fontsize=9)
        else:
            ax.set_xlim(0.0, t_max_plot)
            ax.set_xlabel("time t (s)")
            ax.set_title(f"the paper's range, t <= {t_max_plot:g} s" if view == "paper" else
                         f"zoomed to the paper's axis, {zoom[0]:g} ... {zoom[1]:g} Pa/m", fontsize=9)
        if view == "zoom":
            ax.set_ylim(*zoom)
        ax.set_ylabel(LAP_WALL_LABEL if quantity == "lap_wall" else U_WALL_LABEL)
    if quantity == "lap_wall":
        axes[0][0].plot([], [], marker="D", mfc="none", color="k", ls="none",
                        label=("start values -gradP/2 (2 M1/h - 1), eq. (10)" if extension == "U0M"
                               else f"start values, {EQ_START.get(extension, '')}"))
        axes[0][0].plot([], [], color="k", ls="--", lw=0.9, label=f"limit gradP = {gradp:g} Pa/m")
    elif extension == "ASM":
        axes[0][0].plot([], [], color="k", ls=":", label=r"eq. (32): $-\nabla P\, h^2/(2 M_0 \mu)$")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=min(len(labels), 4), fontsize=8)
    fig.suptitle(f"{title or scheme + ', ' + extension}, {_hdx_text(sub)}\n{_physics(sub)}")
    return fig


# -- Fig. 9, 12, 16 ---------------------------------------------------------------------

def error_profiles(ds, scheme, extension, h, hdx=None, integrators=("euler", "steady"), title=""):
    """|u - u*|(x2), one line per h, log scale: at the paper's stop rule (eq. 18, the
    time-stepping integrator) beside the true stationary state (the steady solve), with the
    floor of the stationary error, |1/(2 K2) - 1| u*(x2): the truncated kernel's interior
    <Lap x^2> = 4 K2 differs from 2 (`theory.interior_laplacian_x2`)."""
    plt = pyplot()
    integrators = [i for i in integrators if selection.select(ds, integrator=i).sizes["run"]]
    width, height = plt.rcParams["figure.figsize"]
    fig, axes = plt.subplots(1, len(integrators), figsize=(0.75 * width * len(integrators), 1.35 * height),
                             sharey=True, squeeze=False)
    m = selection.moments_of(ds)
    floor_factor = abs(2.0 / theory.interior_laplacian_x2(m) - 1.0)
    top, low = 0.0, math.inf
    for ax, integ in zip(axes[0], integrators):
        sub = _need(ds, scheme=scheme, extension=extension, h=list(h), hdx_requested=hdx, integrator=integ)
        colors = _h_colors(sub["h"].values)
        for one in selection.runs(sub):
            hh = float(one["h"].item())
            err = np.abs(one["u"].isel(t=-1).values - one["u_exact"].values)
            top = max(top, float(np.max(err)))
            positive = err[err > 0]
            low = min(low, 0.5 * float(positive.min()) if len(positive) else math.inf)
            ax.plot(one["x2"].values, np.maximum(err, 1e-300), color=_color(colors, hh),
                    label=f"h = {selection.fraction_label(hh)}  (max {np.max(err):.2g} m/s)")
        x = np.linspace(0.0, 1.0, 201)
        ax.plot(x, floor_factor * np.abs(one["u_exact"].values).max() * 4.0 * x * (1.0 - x), "k:", lw=1.0,
                label=rf"floor $|1/(2K_2) - 1|\,u^*$ ($\langle\Delta x^2\rangle = 4K_2$ = "
                      rf"{theory.interior_laplacian_x2(m):.5f}, not 2)")
        if integ == "steady":
            ax.set_title("the true stationary state (steady solve)", fontsize=9)
        else:
            ax.set_title(f"at the paper's stop rule: eq. (18), tol = {selection.common(sub, 'tol'):g} Pa/m "
                         f"({integ})", fontsize=9)
        ax.set_xlim(0.0, 1.0)
        ax.set_xlabel(r"$x_2$ (m)")
        ax.set_ylabel(r"$|u - u^*|$ (m/s)")
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), fontsize=7)
    axes[0][0].set_yscale("log")
    floor_max = floor_factor * float(np.abs(one["u_exact"].values).max())
    axes[0][0].set_ylim(bottom=max(min(low, 0.3 * floor_max), 1e-5 * top), top=3.0 * top)
    fig.suptitle(f"{title or scheme + ', ' + extension}, {_hdx_text(ds)}\n{_physics(ds)}")
    return fig


# -- Fig. 10, 17 -----------------------------------------------------------------------------

def _fit_label(ext, fit) -> str:
    sign = "+" if fit["b"] >= 0 else "-"
    return (f"{ext} fit {fit['a']:.4g} h$^2$ {sign} {abs(fit['b']):.3g} h  "
            f"(R$^2$ = {fit['r2']:.6f}, eq. 27)")


def fraction_ticks(ax, hs):
    """Ticks at the h of the runs, labelled 1/10, 1/20, ..."""
    from matplotlib.ticker import NullFormatter, NullLocator

    hs = sorted(set(float(h) for h in hs))
    ax.xaxis.set_minor_locator(NullLocator())
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xticks(hs, [selection.fraction_label(h) for h in hs])


def _slip_axes(ax, sub, extensions, panel_title):
    m = selection.moments_of(sub)
    gradp, mu = selection.common(sub, "gradp"), selection.common(sub, "mu")
    h_all = np.asarray(sub["h"].values, dtype=float)
    lo, hi = 0.85 * h_all.min(), 1.15 * h_all.max()
    hh = np.geomspace(lo, hi, 200)
    positive = True
    for ext in extensions:
        part = selection.select(sub, extension=ext)
        if part.sizes["run"] == 0:
            continue
        stationary = part.isel(run=np.isin(part["stop_reason"].values, list(selection.STATIONARY)))
        h, v = np.asarray(part["h"].values, dtype=float), np.asarray(part["slip"].values, dtype=float)
        positive &= bool(np.all(v > 0))
        c, mk = EXT_COLORS.get(ext, "k"), EXT_MARKERS.get(ext, "o")
        ax.plot(h, v, ls="none", marker=mk, color=c, label=f"{ext} runs")
        if len(np.unique(stationary["h"].values)) >= 2:
            fit = tables.fit_slip(stationary["h"].values, stationary["slip"].values)
            ax.plot(hh, theory.slip_model(hh, fit["a"], fit["b"]), color=c, lw=1.0, label=_fit_label(ext, fit))
        if ext == "ASM":
            ax.plot(hh, theory.asm_residual_slip(gradp, mu, hh, m), color="k", ls="--", lw=0.9,
                    label=rf"eq. (32): $-\nabla P h^2/(2 M_0 \mu)$ = "
                          rf"{tables.asm_coefficient(gradp, mu, m):.4g} h$^2$")
    if positive:
        ax.set_xscale("log")
        ax.set_yscale("log")
    ax.set_xlim(lo, hi)
    fraction_ticks(ax, h_all)
    ax.set_xlabel("smoothing length h (m)")
    ax.set_ylabel("stationary slip at the wall (m/s)")
    ax.set_title(panel_title)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=1, fontsize="x-small")


def slip_panels(ds, panels, title=""):
    """Slip against h, one panel per entry of `panels` (dicts with scheme, extensions, hdx,
    title) on one shared y axis, with the eq. (27) fits and eq. (32) for ASM."""
    plt = pyplot()
    width, height = plt.rcParams["figure.figsize"]
    fig, axes = plt.subplots(1, len(panels), squeeze=False, figsize=(width * len(panels), height * 1.4), sharey=True)
    for ax, panel in zip(axes[0], panels):
        sub = _need(ds, scheme=panel["scheme"], extension=list(panel["extensions"]),
                    hdx_requested=panel.get("hdx"), integrator=panel.get("integrator"))
        _slip_axes(ax, sub, panel["extensions"], panel.get("title") or f"{panel['scheme']}, {_hdx_text(sub)}")
    for ax in axes[0][1:]:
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


def fig07(ds, scheme, extension, h, hdx=None, integrator=None, t_max_plot=0.08):
    return wall_series(ds, scheme, extension, h, hdx, integrator, "u_wall", t_max_plot,
                       title=_title(7, scheme, extension, "velocity at the wall"))


def fig08(ds, scheme, extension, h, hdx=None, integrator=None, t_max_plot=0.08, zoom=(-50.0, 30.0)):
    return wall_series(ds, scheme, extension, h, hdx, integrator, "lap_wall", t_max_plot, zoom,
                       title=_title(8, scheme, extension, r"$\mu\langle\Delta u\rangle$ at the wall"))


def fig09(ds, scheme, extension, h, hdx=None, integrators=("euler", "steady")):
    return error_profiles(ds, scheme, extension, h, hdx, integrators,
                          title=_title(9, scheme, extension, "error of the stop-rule and the stationary state"))


def fig10(ds, scheme, extensions, h=None, hdx=None, integrator=None):
    return slip_panels(ds, [dict(scheme=scheme, extensions=extensions, hdx=hdx, integrator=integrator)],
                       title=f"Fig. 10: stationary slip against h, {scheme} scheme, {', '.join(extensions)}")


def fig11(ds, scheme, extension, h, hdx=None, integrator=None):
    return lap_profiles(ds, scheme, extension, h, hdx, integrator, _title(11, scheme, extension, LAP_FIRST_LAST, h))


def fig12(ds, scheme, extension, h, hdx=None, integrators=("euler", "steady")):
    return error_profiles(ds, scheme, extension, h, hdx, integrators,
                          title=_title(12, scheme, extension, "error of the stop-rule and the stationary state"))


def fig13(ds, scheme, extension, h, hdx=None, integrator=None, t_max_plot=0.08):
    return wall_series(ds, scheme, extension, h, hdx, integrator, "u_wall", t_max_plot,
                       title=_title(13, scheme, extension, "velocity at the wall"))


def fig14(ds, scheme, extension, h, hdx=None, integrator=None, t_max_plot=0.08, zoom=None):
    return wall_series(ds, scheme, extension, h, hdx, integrator, "lap_wall", t_max_plot, zoom,
                       title=_title(14, scheme, extension, r"$\mu\langle\Delta u\rangle$ at the wall"))


def fig15(ds, scheme, extension, h, hdx=None, integrator=None):
    return lap_profiles(ds, scheme, extension, h, hdx, integrator,
                        f"Fig. 15: {scheme} {extension}, h = {selection.fraction_label(h)}, "
                        f"h/dx = {selection.fraction_label(hdx)}: {LAP_FIRST_LAST}")


def fig16(ds, scheme, extension, h, hdx=None, integrators=("euler", "steady")):
    return error_profiles(ds, scheme, extension, h, hdx, integrators,
                          title=_title(16, scheme, extension, "error of the stop-rule and the stationary state"))


def fig17(ds, panels):
    drawn = list(dict.fromkeys(e for panel in panels for e in panel["extensions"]))
    return slip_panels(ds, panels, title=f"Fig. 17: slip against h, {', '.join(drawn)}")


FIGURES = {f"fig{n:02d}": globals()[f"fig{n:02d}"] for n in range(6, 18)}
