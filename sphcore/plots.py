r"""The paper's figures 6-17 (SPEC section 10), drawn from run Datasets.

Every figure function takes the runs its pipeline rule lists, stacked by
:func:`sphcore.analysis.load_runs`, selects what it draws by coordinates
(:func:`sphcore.analysis.select`) and returns a matplotlib Figure; :func:`save`
writes the PDF and the PNG with the sphcore version and git commit in their
metadata. The look (fonts, sizes, line widths) is the one ``matplotlibrc`` of
the pipeline, applied with :func:`style`.

Kinds of figure:

- :func:`lap_profiles` (Fig. 6, 11, 15): mu*<Lap u>(x2) at the first and the
  last step, with gradP (the stationary balance) and the eq. (10)/(11) wall value;
- :func:`wall_series` (Fig. 7, 8, 13, 14): velocity or mu*<Lap u> at the wall
  against time, one line per h, with the eq. (10)/(11) start values, the
  gradP limit and, for ASM, the eq. (32) residual slip;
- :func:`error_profiles` (Fig. 9, 12, 16): |u - u*| at the stationary state;
- :func:`slip_panels` (Fig. 10, 17): slip against h with the least-squares fit
  v = a h^2 + b h (eq. 27) per extension and eq. (32) for ASM.
"""
from __future__ import annotations

import contextlib
import math

import numpy as np

from . import analysis, io, theory

EXT_COLORS = {"U0M": "C0", "ASM": "C1", "TAK": "C2", "TAKR": "C3", "TAKC": "C4", "ADAMI": "C5"}
EXT_MARKERS = {"U0M": "o", "ASM": "s", "TAK": "^", "TAKR": "v", "TAKC": "D", "ADAMI": "P"}
EQ_START = {"U0M": "eq. (10)", "ASM": "eq. (11)", "TAK": "eq. (12)", "TAKR": "TAKR"}

LAP_LABEL = r"$\mu\langle\Delta u\rangle$ (Pa/m)"
U_WALL_LABEL = r"velocity at the wall $u(0)$ (m/s)"
LAP_WALL_LABEL = r"$\mu\langle\Delta u\rangle$ at the wall (Pa/m)"


def _matplotlib():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


@contextlib.contextmanager
def style(rcfile=None):
    """Apply the pipeline's matplotlibrc (one look for every figure) inside the block."""
    plt = _matplotlib()
    with plt.rc_context(fname=str(rcfile) if rcfile else None):
        yield


def save(fig, pdf, png, prov: dict | None = None) -> None:
    """Write `fig` to `pdf` and `png`, stamped with the sphcore version and git commit
    (PNG: Software/Description; PDF: Creator/Subject; no PDF creation date, so
    the same data give the same bytes)."""
    prov = io.provenance() if prov is None else prov
    software = f"sphcore {prov['sphcore_version']}"
    commit = f"git {prov['git_commit']}" + (" (dirty)" if prov.get("git_dirty") == 1 else "")
    fig.savefig(pdf, metadata={"Creator": software, "Subject": commit, "CreationDate": None})
    fig.savefig(png, metadata={"Software": software, "Description": commit})
    _matplotlib().close(fig)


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
    return "h/dx = " + ", ".join(analysis.fraction_label(v) for v in values)


def _describe(one) -> str:
    return (f"{one['scheme'].item()}, {one['extension'].item()}, "
            f"h = {analysis.fraction_label(float(one['h'].item()))}, {_hdx_text(one)}")


def _physics(ds) -> str:
    return (f"gradP = {analysis.common(ds, 'gradp'):g} Pa/m, mu = {analysis.common(ds, 'mu'):g} Pa s, "
            f"rho = {analysis.common(ds, 'rho'):g} kg/m$^3$")


def _one(ds, **coords):
    sub = analysis.select(ds, **coords)
    if sub.sizes["run"] != 1:
        raise ValueError(f"expected one run for {coords}, found {sub.sizes['run']}")
    return next(analysis.runs(sub))


def _need(ds, **coords):
    sub = analysis.select(ds, **coords)
    if sub.sizes["run"] == 0:
        raise ValueError(f"no run matches {coords}")
    return sub


# -- Fig. 6, 11, 15 ---------------------------------------------------------------------

def lap_profiles(ds, scheme, extension, h, hdx=None, integrator=None, title=""):
    """mu*<Lap u>(x2) at the first step (t = 0, the exact u*) and the last step."""
    plt = _matplotlib()
    one = _one(ds, scheme=scheme, extension=extension, h=h, hdx_requested=hdx, integrator=integrator)
    m = analysis.moments_of(ds)
    gradp, mu = float(one["gradp"].item()), float(one["mu"].item())
    x2 = one["x2"].values
    fig, ax = plt.subplots()
    lap = one["lap"]
    t_first, t_last = float(one["t"].values[0]), float(one["t"].values[-1])
    ax.plot(x2, lap.isel(t=0).values, color="C3", label=f"first step (t = {t_first:g} s, u = u*)")
    ax.plot(x2, lap.isel(t=-1).values, color="C0",
            label=f"last step (t = {t_last:.3g} s, {one['stop_reason'].item()})")
    ax.axhline(gradp, color="k", ls="--", lw=0.8, zorder=1.5,
               label=f"gradP = {gradp:g} Pa/m (stationary balance)")
    start = theory.wall_laplacian_start(extension, gradp, mu, float(h), m)
    if extension in ("U0M", "ASM", "TAK"):
        ax.plot([0.0, 1.0], [start, start], ls="none", marker="D", mfc="none", color="k",
                label=f"theory at the walls, t = 0, {EQ_START[extension]}: {start:.4g} Pa/m")
    ax.set_xlabel(r"$x_2$ (m)")
    ax.set_ylabel(LAP_LABEL)
    ax.set_xlim(0.0, 1.0)
    ax.set_title(f"{title or _describe(one)}\n{_physics(ds)}")
    ax.legend(loc="best")
    return fig


# -- Fig. 7, 8, 13, 14 -------------------------------------------------------------------

def wall_series(ds, scheme, extension, hs, hdx=None, integrator=None, quantity="u_wall", t_max_plot=None,
                title=""):
    """u_wall(t) (quantity='u_wall') or mu*<Lap u>_wall(t) (quantity='lap_wall'), one line per h.

    lap_wall: the start values of eq. (10)/(11) (theory.wall_laplacian_start)
    are drawn at t = 0 and the limit gradP as a dashed line. u_wall for ASM:
    the eq. (32) residual slip -gradP h^2/(2 M0 mu) of each h, dotted.
    """
    plt = _matplotlib()
    sub = _need(ds, scheme=scheme, extension=extension, h=list(hs), hdx_requested=hdx, integrator=integrator)
    m = analysis.moments_of(sub)
    gradp, mu = analysis.common(sub, "gradp"), analysis.common(sub, "mu")
    colors = _h_colors(sub["h"].values)
    fig, ax = plt.subplots()
    for one in analysis.runs(sub):
        h = float(one["h"].item())
        c = _color(colors, h)
        t = one["t_wall"].values
        ax.plot(t, one[quantity].values, color=c, label=f"h = {analysis.fraction_label(h)}")
        if quantity == "lap_wall":
            start = theory.wall_laplacian_start(extension, gradp, mu, h, m)
            ax.plot([0.0], [start], marker="D", mfc="none", color=c, ls="none")
        elif extension == "ASM":
            ax.axhline(theory.asm_residual_slip(gradp, mu, h, m), color=c, ls=":", lw=1.0)
    if quantity == "lap_wall":
        ax.plot([], [], marker="D", mfc="none", color="k", ls="none",
                label=("start values -gradP/2 (2 M1/h - 1), eq. (10)" if extension == "U0M"
                       else f"start values, {EQ_START.get(extension, '')}"))
        ax.axhline(gradp, color="k", ls="--", lw=0.8, zorder=1.5, label=f"limit gradP = {gradp:g} Pa/m")
        ax.set_ylabel(LAP_WALL_LABEL)
    else:
        if extension == "ASM":
            ax.plot([], [], color="k", ls=":", label=r"eq. (32): $-\nabla P\, h^2/(2 M_0 \mu)$")
        ax.axhline(0.0, color="0.6", lw=0.6)
        ax.set_ylabel(U_WALL_LABEL)
    # the first steps decide the story (Fig. 8 moves within ~10 dt): a time axis
    # linear over the first step and logarithmic after it
    dt_min = float(np.nanmin(np.asarray(sub["dt"].values, dtype=float)))
    ax.set_xscale("symlog", linthresh=dt_min, linscale=0.25)
    ax.set_xlabel(f"time t (s); linear up to the first step dt = {dt_min:.2g} s, logarithmic after")
    right = float(t_max_plot) if t_max_plot else 1.3 * float(np.nanmax(sub["t_wall"].values))
    ax.set_xlim(0.0, right)
    decades = range(math.ceil(math.log10(3.0 * dt_min)), math.floor(math.log10(right)) + 1)
    ax.set_xticks([0.0] + [10.0 ** k for k in decades], ["0"] + [f"$10^{{{k}}}$" for k in decades])
    ax.set_title(f"{title or scheme + ', ' + extension}, {_hdx_text(sub)}\n{_physics(sub)}")
    ax.legend(loc="best")
    return fig


# -- Fig. 9, 12, 16 ---------------------------------------------------------------------

def error_profiles(ds, scheme, extension, hs, hdx=None, integrator=None, title=""):
    """|u - u*|(x2) at the last (stationary) step, one line per h, log scale."""
    plt = _matplotlib()
    sub = _need(ds, scheme=scheme, extension=extension, h=list(hs), hdx_requested=hdx, integrator=integrator)
    colors = _h_colors(sub["h"].values)
    fig, ax = plt.subplots()
    floor, top = math.inf, 0.0
    for one in analysis.runs(sub):
        h = float(one["h"].item())
        err = np.abs(one["u"].isel(t=-1).values - one["u_exact"].values)
        top = max(top, float(np.max(err)))
        positive = err[err > 0]
        floor = min(floor, 0.5 * float(positive.min()) if len(positive) else math.inf)
        ax.plot(one["x2"].values, np.maximum(err, 1e-300), color=_color(colors, h),
                label=f"h = {analysis.fraction_label(h)}  (max {np.max(err):.2g} m/s)")
    ax.set_yscale("log")
    ax.set_ylim(bottom=max(floor, 1e-4 * top))
    ax.set_xlim(0.0, 1.0)
    ax.set_xlabel(r"$x_2$ (m)")
    ax.set_ylabel(r"$|u - u^*|$ at the stationary state (m/s)")
    ax.set_title(f"{title or scheme + ', ' + extension}, {_hdx_text(sub)}\n{_physics(sub)}")
    ax.legend(loc="best")
    return fig


# -- Fig. 10, 17 -----------------------------------------------------------------------------

def _fit_label(ext, fit) -> str:
    sign = "+" if fit["b"] >= 0 else "-"
    return (f"{ext} fit {fit['a']:.4g} h$^2$ {sign} {abs(fit['b']):.3g} h  "
            f"(R$^2$ = {fit['r2']:.6f}, eq. 27)")


def _fraction_ticks(ax, hs):
    """Ticks at the h of the runs, labelled 1/10, 1/20, ..."""
    from matplotlib.ticker import NullFormatter, NullLocator

    hs = sorted(set(float(h) for h in hs))
    ax.xaxis.set_minor_locator(NullLocator())
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xticks(hs, [analysis.fraction_label(h) for h in hs])


def _slip_axes(ax, sub, extensions, panel_title):
    m = analysis.moments_of(sub)
    gradp, mu = analysis.common(sub, "gradp"), analysis.common(sub, "mu")
    h_all = np.asarray(sub["h"].values, dtype=float)
    lo, hi = 0.85 * h_all.min(), 1.15 * h_all.max()
    hh = np.geomspace(lo, hi, 200)
    positive = True
    for ext in extensions:
        part = analysis.select(sub, extension=ext)
        if part.sizes["run"] == 0:
            continue
        stationary = part.isel(run=np.isin(part["stop_reason"].values, list(analysis.STATIONARY)))
        h, v = np.asarray(part["h"].values, dtype=float), np.asarray(part["slip"].values, dtype=float)
        positive &= bool(np.all(v > 0))
        c, mk = EXT_COLORS.get(ext, "k"), EXT_MARKERS.get(ext, "o")
        ax.plot(h, v, ls="none", marker=mk, color=c, label=f"{ext} runs")
        if len(np.unique(stationary["h"].values)) >= 2:
            fit = analysis.fit_slip(stationary["h"].values, stationary["slip"].values)
            ax.plot(hh, theory.slip_model(hh, fit["a"], fit["b"]), color=c, lw=1.0, label=_fit_label(ext, fit))
        if ext == "ASM":
            ax.plot(hh, theory.asm_residual_slip(gradp, mu, hh, m), color="k", ls="--", lw=0.9,
                    label=rf"eq. (32): $-\nabla P h^2/(2 M_0 \mu)$ = "
                          rf"{analysis.asm_coefficient(gradp, mu, m):.4g} h$^2$")
    if positive:
        ax.set_xscale("log")
        ax.set_yscale("log")
    ax.set_xlim(lo, hi)
    _fraction_ticks(ax, h_all)
    ax.set_xlabel("smoothing length h (m)")
    ax.set_ylabel("stationary slip at the wall (m/s)")
    ax.set_title(panel_title)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=1, fontsize="x-small")


def slip_panels(ds, panels, title=""):
    """Slip against h, one panel per entry of `panels` (dicts with scheme,
    extensions, hdx, title), with the eq. (27) fits and eq. (32) for ASM."""
    plt = _matplotlib()
    width, height = plt.rcParams["figure.figsize"]
    fig, axes = plt.subplots(1, len(panels), squeeze=False, figsize=(width * len(panels), height * 1.4))
    for ax, panel in zip(axes[0], panels):
        sub = _need(ds, scheme=panel["scheme"], extension=list(panel["extensions"]),
                    hdx_requested=panel.get("hdx"), integrator=panel.get("integrator"))
        _slip_axes(ax, sub, panel["extensions"], panel.get("title") or f"{panel['scheme']}, {_hdx_text(sub)}")
    fig.suptitle(f"{title}\n{_physics(ds)}" if title else _physics(ds))
    return fig


# -- the paper's numbering ---------------------------------------------------------------

def fig06(ds, scheme="continuous", extension="U0M", h=1 / 15, hdx=None, integrator=None):
    return lap_profiles(ds, scheme, extension, h, hdx, integrator,
                        title=f"Fig. 6: {scheme} {extension}, h = {analysis.fraction_label(h)}: "
                              r"$\mu\langle\Delta u\rangle$ first and last step")


def fig07(ds, scheme="continuous", extension="U0M", h=(1 / 20, 1 / 30, 1 / 40, 1 / 60), hdx=None,
          integrator=None, t_max_plot=None):
    return wall_series(ds, scheme, extension, h, hdx, integrator, "u_wall", t_max_plot,
                       title=f"Fig. 7: {scheme} {extension}: velocity at the wall")


def fig08(ds, scheme="continuous", extension="U0M", h=(1 / 20, 1 / 30, 1 / 40, 1 / 60), hdx=None,
          integrator=None, t_max_plot=None):
    return wall_series(ds, scheme, extension, h, hdx, integrator, "lap_wall", t_max_plot,
                       title=rf"Fig. 8: {scheme} {extension}: $\mu\langle\Delta u\rangle$ at the wall")


def fig09(ds, scheme="continuous", extension="U0M", h=(1 / 20, 1 / 30, 1 / 40, 1 / 60), hdx=None,
          integrator=None):
    return error_profiles(ds, scheme, extension, h, hdx, integrator,
                          title=f"Fig. 9: {scheme} {extension}: stationary error")


def fig10(ds, scheme="continuous", extensions=("U0M", "ASM"), hdx=None, integrator=None):
    return slip_panels(ds, [dict(scheme=scheme, extensions=extensions, hdx=hdx, integrator=integrator)],
                       title=f"Fig. 10: stationary slip against h, {scheme} scheme")


def fig11(ds, scheme="continuous", extension="ASM", h=1 / 20, hdx=None, integrator=None):
    return lap_profiles(ds, scheme, extension, h, hdx, integrator,
                        title=f"Fig. 11: {scheme} {extension}, h = {analysis.fraction_label(h)}: "
                              r"$\mu\langle\Delta u\rangle$ first and last step")


def fig12(ds, scheme="continuous", extension="ASM", h=(1 / 20, 1 / 30, 1 / 40, 1 / 60), hdx=None,
          integrator=None):
    return error_profiles(ds, scheme, extension, h, hdx, integrator,
                          title=f"Fig. 12: {scheme} {extension}: stationary error")


def fig13(ds, scheme="continuous", extension="ASM", h=(1 / 20, 1 / 30, 1 / 40, 1 / 60), hdx=None,
          integrator=None, t_max_plot=None):
    return wall_series(ds, scheme, extension, h, hdx, integrator, "u_wall", t_max_plot,
                       title=f"Fig. 13: {scheme} {extension}: velocity at the wall")


def fig14(ds, scheme="continuous", extension="ASM", h=(1 / 20, 1 / 30, 1 / 40, 1 / 60), hdx=None,
          integrator=None, t_max_plot=None):
    return wall_series(ds, scheme, extension, h, hdx, integrator, "lap_wall", t_max_plot,
                       title=rf"Fig. 14: {scheme} {extension}: $\mu\langle\Delta u\rangle$ at the wall")


def fig15(ds, scheme="eulerian", extension="U0M", h=1 / 15, hdx=512 / 15, integrator=None):
    return lap_profiles(ds, scheme, extension, h, hdx, integrator,
                        title=f"Fig. 15: {scheme} {extension}, h = {analysis.fraction_label(h)}, "
                              f"h/dx = {analysis.fraction_label(hdx)}: "
                              r"$\mu\langle\Delta u\rangle$ first and last step")


def fig16(ds, scheme="eulerian", extension="ASM", h=(1 / 20, 1 / 30, 1 / 40, 1 / 60), hdx=None,
          integrator=None):
    return error_profiles(ds, scheme, extension, h, hdx, integrator,
                          title=f"Fig. 16: {scheme} {extension}: stationary error")


def fig17(ds, panels):
    return slip_panels(ds, panels, title="Fig. 17: slip against h, U0M, ASM and TAK")


FIGURES = {f"fig{n:02d}": globals()[f"fig{n:02d}"] for n in range(6, 18)}
