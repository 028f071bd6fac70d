"""sphcore.plots: every figure from small real runs at non-default physics, theory marks, metadata."""
import pathlib

import matplotlib
import numpy as np
import pytest

import sphcore
from sphcore import RunParams, io, kernels, plots, selection, tables, theory

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (after the backend is chosen)

GRADP, MU = -4.0, 1.1
HS = (1 / 10, 1 / 15)
M = kernels.moments(kernels.make())
RC = pathlib.Path(__file__).parents[1] / "workflow" / "matplotlibrc"


@pytest.fixture(autouse=True)
def close_figures():
    """Each test's figures closed after it (pyplot keeps every figure it made open)."""
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("runs")
    paths = []
    for scheme in ("continuous", "eulerian"):
        for ext in ("U0M", "ASM", "TAK"):
            for h in HS:
                for integ in ("euler", "steady") if ext != "TAK" else ("euler",):
                    r = sphcore.run(RunParams(scheme=scheme, extension=ext, h=h, hdx=6, gradp=GRADP, mu=MU,
                                              integrator=integ))
                    paths.append(io.write(r, folder / f"{scheme}_{ext}_{integ}_{round(1 / h)}.nc"))
    return selection.load_runs(paths)


def _lines(fig):
    return [line for ax in fig.axes for line in ax.get_lines()]


def _labels(fig):
    return [line.get_label() for line in _lines(fig)]


FIGS = {
    "fig06": dict(scheme="continuous", extension="U0M", h=1 / 15, hdx=6, integrator="euler"),
    "fig07": dict(scheme="continuous", extension="U0M", h=HS, hdx=6, integrator="euler"),
    "fig08": dict(scheme="continuous", extension="U0M", h=HS, hdx=6, integrator="euler", zoom=(-20, 10)),
    "fig09": dict(scheme="continuous", extension="U0M", h=HS, hdx=6),
    "fig10": dict(scheme="continuous", extensions=["U0M", "ASM"], hdx=6, integrator="euler"),
    "fig11": dict(scheme="continuous", extension="ASM", h=1 / 10, hdx=6, integrator="euler"),
    "fig12": dict(scheme="continuous", extension="ASM", h=HS, hdx=6),
    "fig13": dict(scheme="continuous", extension="ASM", h=HS, hdx=6, integrator="euler"),
    "fig14": dict(scheme="continuous", extension="ASM", h=HS, hdx=6, integrator="euler"),
    "fig15": dict(panels=[dict(scheme="eulerian", extension="U0M", h=1 / 15, hdx=6, integrator="euler"),
                          dict(scheme="continuous", extension="U0M", h=1 / 15, hdx=6, integrator="euler")]),
    "fig16": dict(scheme="eulerian", extension="ASM", h=HS, hdx=6),
    "fig17": dict(panels=[dict(scheme="eulerian", extensions=["U0M", "ASM", "TAK"], hdx=6, integrator="euler")]),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(FIGS))
def test_every_figure_draws_and_saves_with_metadata(runs, name, tmp_path):
    from PIL import Image

    with plots.style(RC):
        fig = plots.FIGURES[name](runs, **FIGS[name])
        for ax in fig.axes:
            assert "(" in ax.get_xlabel() and "(" in ax.get_ylabel()  # units
        prov = {"sphcore_version": "0.1.0", "git_commit": "f00ba7", "git_dirty": 0}
        plots.save(fig, tmp_path / "f.pdf", tmp_path / "f.png", prov)
    assert (tmp_path / "f.pdf").read_bytes().startswith(b"%PDF")
    assert b"made by sphcore 0.1.0" in (tmp_path / "f.pdf").read_bytes()
    assert b"f00ba7" not in (tmp_path / "f.pdf").read_bytes()  # the commit: in the provenance file, not here
    with Image.open(tmp_path / "f.png") as png:
        assert png.info["Description"] == "made by sphcore 0.1.0" and png.info["Software"] == "sphcore 0.1.0"
        assert png.size[0] > 300


def test_legends_name_h(runs):
    fig = plots.fig07(runs, **FIGS["fig07"])
    assert {"h = 1/10", "h = 1/15"} <= set(_labels(fig))


def _constant_lines(ax, value):
    return [ln for ln in ax.get_lines() if len(ln.get_ydata()) == 2 and np.allclose(ln.get_ydata(), value)]


def test_fig08_marks_eq_10_start_values_and_the_gradp_limit(runs):
    fig = plots.fig08(runs, **FIGS["fig08"])
    assert len(fig.axes) == 3  # the transient, the paper's axes, the whole run
    assert fig.axes[1].get_xlim() == (0.0, 0.08) and fig.axes[1].get_ylim() == (-20, 10)
    assert fig.axes[2].get_xscale() == "symlog"
    lines = fig.axes[0].get_lines()
    assert _constant_lines(fig.axes[0], GRADP)  # the limit gradP
    assert any(t.get_text().startswith("limit gradP") for t in fig.legends[0].get_texts())
    starts = sorted(float(ln.get_ydata()[0]) for ln in lines
                    if ln.get_marker() == "D" and len(ln.get_xdata()) == 1 and ln.get_xdata()[0] == 0.0)
    expected = sorted(-GRADP / 2 * (2 * M.M1 / h - 2 * M.K2) for h in HS)  # eq. (10); 2 K2 -> 1
    np.testing.assert_allclose(starts, expected, rtol=1e-12)
    np.testing.assert_allclose(starts, sorted(theory.wall_laplacian_start("U0M", GRADP, MU, h, M) for h in HS))


def test_fig14_draws_one_start_marker_for_the_common_asm_start_value(runs):
    """ASM starts at 0 for every h (eq. 11): one diamond, not one per h on top of each other."""
    fig = plots.fig14(runs, **FIGS["fig14"])
    starts = [ln for ln in fig.axes[0].get_lines() if ln.get_marker() == "D"]
    assert len(starts) == 1 and starts[0].get_ydata()[0] == 0.0
    assert any("start value of every h" in t.get_text() for t in fig.legends[0].get_texts())


def _h_lines(ax):
    return [ln for ln in ax.get_lines() if ln.get_label().startswith("h = ")]


@pytest.mark.parametrize("name", ["fig07", "fig08", "fig13", "fig14"])
def test_the_linear_time_panel_shows_the_transient_not_the_tail(runs, name):
    """(a) ends 2.5 times after the last run has come within 10 % of its final value: the
    transient fills the panel instead of sitting against the y axis."""
    fig = plots.FIGURES[name](runs, **FIGS[name])
    quantity = "lap_wall" if name in ("fig08", "fig14") else "u_wall"
    ends = []
    for one in selection.runs(selection.select(runs, scheme="continuous", extension=FIGS[name]["extension"],
                                               h=list(HS), hdx_requested=6, integrator="euler")):
        t, y = one["t_wall"].values, one[quantity].values
        late = np.abs(y - y[-1]) <= 0.1 * np.max(np.abs(y - y[-1]))
        ends.append(t[np.nonzero(~late)[0][-1] + 1])  # from here on within 10 %
    t_max = max(float(one["t_wall"].values[-1]) for one in selection.runs(selection.select(
        runs, scheme="continuous", extension=FIGS[name]["extension"], integrator="euler", hdx_requested=6)))
    assert fig.axes[0].get_xlim()[1] == pytest.approx(min(2.5 * max(ends), 1.04 * t_max), rel=1e-9)
    assert "transient" in fig.axes[0].get_title() and "paper" not in fig.axes[0].get_title()


@pytest.mark.parametrize("name", ["fig07", "fig08", "fig13", "fig14"])
def test_the_whole_run_panel_starts_every_curve_at_t_0(runs, name):
    """The last panel's time axis is linear to the first step and logarithmic beyond, so every
    curve starts at t = 0, the Laplacian at its eq. (10)/(11) value."""
    fig = plots.FIGURES[name](runs, **FIGS[name])
    whole = fig.axes[-1]
    assert whole.get_xscale() == "symlog" and whole.get_xlim()[0] == 0.0
    ext = FIGS[name]["extension"]
    for ln in _h_lines(whole):
        assert ln.get_xdata()[0] == 0.0
        if name in ("fig08", "fig14"):
            h = 1 / float(ln.get_label().split("/")[1])
            assert ln.get_ydata()[0] == pytest.approx(theory.wall_laplacian_start(ext, GRADP, MU, h, M), abs=1e-9)


def test_the_papers_axes_say_which_start_values_lie_beyond_them(runs):
    fig = plots.fig08(runs, **dict(FIGS["fig08"], zoom=(-20, 10)))
    starts = [theory.wall_laplacian_start("U0M", GRADP, MU, h, M) for h in HS]
    assert min(starts) > 10  # above the axis
    note = " ".join(t.get_text() for t in fig.axes[1].texts)
    assert f"{min(starts):.3g} ... {max(starts):.3g} Pa/m" in note and "above the paper's axis" in note


def test_fig14_marks_the_first_step_value_of_every_h_from_eq_28_29(runs):
    """After ASM's first step the wall value is the friction -2 M0 mu v1/h^2 of v1 = -dt gradP:
    with dt = c_visc h^2/mu, -2 M0 c_visc (-gradP) for every h (what panel (b) starts from)."""
    fig = plots.fig14(runs, **FIGS["fig14"])
    crosses = [ln for ln in fig.axes[0].get_lines() if ln.get_marker() == "x"]
    assert len(crosses) == len(HS)
    for one in selection.runs(selection.select(runs, scheme="continuous", extension="ASM", h=list(HS),
                                               hdx_requested=6, integrator="euler")):
        cross = next(c for c in crosses if c.get_xdata()[0] == one["t_wall"].values[1])
        assert cross.get_ydata()[0] == pytest.approx(float(one["lap_wall"].values[1]), rel=1e-6)
        c_visc = MU * float(one["dt"].item()) / float(one["h"].item()) ** 2
        assert cross.get_ydata()[0] == pytest.approx(2 * M.M0 * c_visc * GRADP, rel=1e-12)
    assert any("after the first step" in t.get_text() for t in fig.legends[0].get_texts())


@pytest.mark.parametrize("name", ["fig06", "fig11", "fig15"])
def test_the_last_step_is_visible_and_its_residual_is_within_the_stop_rule(runs, name):
    """On the scale of the first step the last step lies on gradP; panel (b) draws its residual
    mu <Lap u> - gradP, which the stop rule (eq. 18) holds within tol (0.1 Pa/m)."""
    fig = plots.FIGURES[name](runs, **FIGS[name])
    a, b = fig.axes[:2]
    last = [ln for ln in a.get_lines() if ln.get_label().startswith("last step")]
    assert last and last[0].get_zorder() > max(ln.get_zorder() for ln in _constant_lines(a, GRADP))
    residual = [ln for ln in b.get_lines() if len(ln.get_ydata()) > 2]
    assert len(residual) == 1 and np.max(np.abs(residual[0].get_ydata())) <= 0.1 + 1e-12
    assert np.max(np.abs(residual[0].get_ydata())) > 0.01  # the stop rule's leftover, not a flat line


def _legend_texts(fig):
    return [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()] + \
        [t.get_text() for lg in fig.legends for t in lg.get_texts()]


def _guides(ax):
    return [ln for ln in ax.get_lines() if ln.get_linewidth() == plots.GUIDE["lw"]]


def test_fig15_draws_sums_minus_integrals_and_the_wall_layers(runs):
    """Fig. 15 (c): the eulerian mu <Lap u> minus the continuous one at the same h, first and last
    step; the sums change the first step's boundary layer by far less than its eq. (10) value. The
    figure says how many wall layers the column has: ceil(3 h/dx)."""
    fig = plots.fig15(runs, **FIGS["fig15"])
    diff = [ln for ln in fig.axes[2].get_lines() if ln.get_label().startswith("sums minus integrals")]
    assert len(diff) == 2
    start = theory.wall_laplacian_start("U0M", GRADP, MU, 1 / 15, M)
    assert 0 < np.max(np.abs(diff[0].get_ydata())) < 0.05 * start
    assert any("wall: 18 layers" in t.get_text() for t in fig.texts)  # ceil(3 h/dx), h/dx = 6
    assert any("no particle on the wall" in t for t in _legend_texts(fig))
    with pytest.raises(ValueError, match="extension U0M and h"):
        plots.fig15(runs, panels=[FIGS["fig15"]["panels"][0], dict(FIGS["fig15"]["panels"][1], extension="ASM")])


@pytest.mark.parametrize("name", ["fig10", "fig13", "fig17"])
def test_the_eq_32_guide_is_distinguishable_from_the_asm_runs(runs, name):
    """Eq. (32) is a wide light band and the ASM fit (or run) a thin line on top of it: both stay
    visible where they coincide, in colour and in grey."""
    from matplotlib.colors import to_rgb

    fig = plots.FIGURES[name](runs, **FIGS[name])
    for ax in fig.axes:
        guides = _guides(ax)
        assert guides, ax.get_title()
        asm = [ln for ln in ax.get_lines() if ln not in guides and len(ln.get_xdata()) > 2
               and ln.get_linestyle() != "None"]
        for g in guides:
            assert all(g.get_zorder() < ln.get_zorder() for ln in asm)
            grey = np.dot(to_rgb(g.get_color()), (0.299, 0.587, 0.114))
            for ln in asm:
                assert g.get_linewidth() >= 3 * ln.get_linewidth()
                assert abs(grey - np.dot(to_rgb(ln.get_color()), (0.299, 0.587, 0.114))) > 0.15 or \
                    ln.get_linestyle() != "-"


def test_fig10_draws_the_fits_and_eq_32(runs):
    fig = plots.fig10(runs, **FIGS["fig10"])
    labels = _legend_texts(fig)
    assert any(lb.startswith("U0M: runs and fit") for lb in labels)
    assert any(lb.startswith("ASM: runs and fit") for lb in labels)
    assert any(lb.startswith("eq. (32)") for lb in labels)
    eq32 = _guides(fig.axes[0])[0]
    h, v = eq32.get_xdata(), eq32.get_ydata()
    np.testing.assert_allclose(v, -GRADP * h ** 2 / (2 * M.M0 * MU))
    # the ASM fit follows eq. (32) for these runs too
    asm = selection.select(runs, scheme="continuous", extension="ASM", hdx_requested=6)
    fit = tables.fit_slip(asm.h.values, asm.slip.values)
    assert fit["a"] / tables.asm_coefficient(GRADP, MU, M) == pytest.approx(1.0, abs=0.05)


def test_error_figures_show_the_stop_rule_and_the_true_stationary_state(runs):
    fig = plots.fig09(runs, **FIGS["fig09"])
    stop, steady = fig.axes
    assert "stop rule" in stop.get_title() and "stationary" in steady.get_title()
    assert steady.get_shared_y_axes().joined(stop, steady)
    assert not any(c.get_label().startswith("kernel floor") for c in stop.collections)
    floor = next(c for c in steady.collections if c.get_label().startswith("kernel floor"))
    u_max = -GRADP / (8 * MU)
    top = max(p.vertices[:, 1].max() for p in floor.get_paths())
    assert top == pytest.approx(abs(1 / (2 * M.K2) - 1) * u_max, rel=1e-3)
    # a shaded area, not a line like the h: the h = 1/60 curve may be dotted without a clash
    assert not any(ln.get_label().startswith("kernel floor") for ln in steady.get_lines())


@pytest.mark.parametrize("scheme, ext", [("continuous", "U0M"), ("continuous", "ASM"), ("eulerian", "ASM")])
def test_the_kernel_floor_bounds_the_stationary_error_of_the_figures(runs, scheme, ext):
    """Figs. 9, 12, 16: at the stationary state |u - u*| >= |1/(2 K2) - 1| |u*| everywhere (the
    interior settles at u*/(2 K2), and these walls only add a positive slip); the stop rule's
    state is not bounded by it (its leftover transient cancels part of it)."""
    for h in HS:
        one = next(selection.runs(selection.select(runs, scheme=scheme, extension=ext, h=h, integrator="steady")))
        err = np.abs(one["u"].values[-1] - one["u_exact"].values)
        assert np.all(err >= plots.kernel_floor(one["u_exact"].values, M) * (1 - 1e-9))


def test_the_colours_of_the_extensions_step_in_lightness():
    """Printed in grey the extensions stay apart: their grey levels differ by at least 30 of 255."""
    from matplotlib.colors import to_rgb

    grey = sorted(255 * float(np.dot(to_rgb(c), (0.299, 0.587, 0.114))) for c in plots.EXT_COLORS.values())
    assert min(np.diff(grey)) >= 30
    assert len(set(plots.EXT_MARKERS.values())) == len(set(map(str, plots.EXT_LINES.values()))) == 6


def test_fig17_one_column_per_scheme(runs):
    two = dict(panels=[dict(scheme="eulerian", extensions=["U0M", "ASM", "TAK"], hdx=6, integrator="euler"),
                       dict(scheme="continuous", extensions=["U0M", "ASM"], hdx=6, integrator="euler")])
    assert len(plots.fig17(runs, **FIGS["fig17"]).axes) == 2  # the slip and the slip over h
    fig = plots.fig17(runs, **two)
    assert len(fig.axes) == 4 and fig.axes[0].get_shared_y_axes().joined(fig.axes[0], fig.axes[1])
    assert "U0M, ASM, TAK" in fig.get_suptitle() and "beyond the paper" not in fig.get_suptitle()


def test_slip_over_h_makes_eq_27_a_straight_line_with_intercept_b(runs):
    """Fig. 10's second row: v/h = a h + b, so the fit's line crosses h = 0 at b (U0M's O(h)
    term), and ASM's, eq. (32)'s -gradP h/(2 M0 mu), at 0."""
    fig = plots.fig10(runs, **FIGS["fig10"])
    top, bottom = fig.axes
    assert top.get_xscale() == top.get_yscale() == "log"  # every extension shows, whatever its size
    assert bottom.get_xscale() == "linear" and bottom.get_xlim()[0] == 0.0
    assert bottom.get_xticklabels()[0].get_text() == "0"
    for ext in ("U0M", "ASM"):
        sub = selection.select(runs, scheme="continuous", extension=ext, hdx_requested=6, integrator="euler")
        fit = tables.fit_slip(sub.h.values, sub.slip.values)
        fitted = next(ln for ln in bottom.get_lines() if ln.get_color() == plots.EXT_COLORS[ext]
                      and len(ln.get_xdata()) > 10)
        assert fitted.get_xdata()[0] == 0.0 and fitted.get_ydata()[0] == pytest.approx(fit["b"], abs=1e-12)
    eq32 = _guides(bottom)[0]
    h = eq32.get_xdata()[1:]
    np.testing.assert_allclose(eq32.get_ydata()[1:], -GRADP * h / (2 * M.M0 * MU), rtol=1e-12)


def test_extensions_beyond_the_paper_are_marked(runs):
    assert plots.ext_label("TAKC") == "TAKC (beyond the paper)" and plots.ext_label("TAK") == "TAK"
    assert plots.ext_style("ADAMI")["mfc"] == "white" and plots.ext_style("ASM")["mfc"] == plots.EXT_COLORS["ASM"]


def test_a_missing_run_is_an_error_naming_the_selection(runs):
    with pytest.raises(ValueError, match="no run matches"):
        plots.fig07(runs, scheme="continuous", extension="U0M", h=(1 / 40,), hdx=6)


def _series_look(ln):
    """What tells a line apart in grey: its dash pattern, marker and width (colour left out)."""
    return str(ln.get_linestyle()), str(ln._dash_pattern), ln.get_marker(), round(ln.get_linewidth(), 2)


def _series(ax):
    """The lines of `ax` that are data series: three points or more, not constant."""
    return [ln for ln in ax.get_lines() if len(ln.get_xdata()) > 2 and np.ptp(np.asarray(ln.get_ydata(), float)) > 0]


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(FIGS))
def test_no_two_series_of_one_panel_look_the_same(runs, name):
    """Printed in grey every series of a panel differs from the others by its dash pattern,
    marker or width, not by colour alone."""
    fig = plots.FIGURES[name](runs, **FIGS[name])
    for ax in fig.axes:
        looks = [_series_look(ln) for ln in _series(ax)]
        assert len(looks) == len(set(looks)), (name, ax.get_title())


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(FIGS))
def test_no_text_is_smaller_than_8_points(runs, name):
    from matplotlib.text import Text

    with plots.style(RC):
        fig = plots.FIGURES[name](runs, **FIGS[name])
        fig.canvas.draw()
    small = [(t.get_text(), t.get_fontsize()) for t in fig.findobj(Text)
             if t.get_visible() and t.get_text().strip() and t.get_fontsize() < plots.MIN_FONT]
    assert not small, small
