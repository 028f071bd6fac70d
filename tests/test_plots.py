"""sphcore.plots: every figure from small real runs at non-default physics, theory marks, metadata."""
import pathlib

import matplotlib
import numpy as np
import pytest

import sphcore
from sphcore import RunParams, io, kernels, plots, selection, tables, theory

matplotlib.use("Agg")

GRADP, MU = -4.0, 1.1
HS = (1 / 10, 1 / 15)
M = kernels.moments(kernels.make())
RC = pathlib.Path(__file__).parents[1] / "workflow" / "matplotlibrc"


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
    "fig15": dict(scheme="eulerian", extension="U0M", h=1 / 15, hdx=6, integrator="euler"),
    "fig16": dict(scheme="eulerian", extension="ASM", h=HS, hdx=6),
    "fig17": dict(panels=[dict(scheme="eulerian", extensions=["U0M", "ASM", "TAK"], hdx=6, integrator="euler")]),
}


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
    assert len(fig.axes) == 3  # linear time, the paper's axes, the whole run
    assert fig.axes[0].get_xlim() == (0.0, 0.08) and fig.axes[1].get_ylim() == (-20, 10)
    assert fig.axes[2].get_xscale() == "log"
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


@pytest.mark.parametrize("name", ["fig07", "fig13", "fig14"])
def test_wall_series_without_the_papers_axes_span_the_runs_not_a_fixed_range(runs, name):
    fig = plots.FIGURES[name](runs, **FIGS[name])
    linear = fig.axes[0]
    ends = [ln.get_xdata()[-1] for ln in linear.get_lines() if ln.get_label().startswith("h = ")]
    assert linear.get_xlim()[1] == pytest.approx(1.04 * max(ends), rel=0.03)
    assert "paper" not in " ".join(ax.get_title() for ax in fig.axes)


@pytest.mark.parametrize("name", ["fig06", "fig11", "fig15"])
def test_the_last_step_is_visible_and_its_residual_is_within_the_stop_rule(runs, name):
    """On the scale of the first step the last step lies on gradP; panel (b) draws its residual
    mu <Lap u> - gradP, which the stop rule (eq. 18) holds within tol (0.1 Pa/m)."""
    fig = plots.FIGURES[name](runs, **FIGS[name])
    a, b = fig.axes
    last = [ln for ln in a.get_lines() if ln.get_label().startswith("last step")]
    assert last and last[0].get_zorder() > max(ln.get_zorder() for ln in _constant_lines(a, GRADP))
    residual = [ln for ln in b.get_lines() if len(ln.get_ydata()) > 2]
    assert len(residual) == 1 and np.max(np.abs(residual[0].get_ydata())) <= 0.1 + 1e-12
    assert np.max(np.abs(residual[0].get_ydata())) > 0.01  # the stop rule's leftover, not a flat line


def test_fig10_draws_the_fits_and_eq_32(runs):
    fig = plots.fig10(runs, **FIGS["fig10"])
    labels = _labels(fig)
    assert any(lb.startswith("U0M fit") for lb in labels) and any(lb.startswith("ASM fit") for lb in labels)
    eq32 = next(ln for ln in _lines(fig) if ln.get_label().startswith("eq. (32)"))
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
    assert not any(ln.get_label().startswith("kernel floor") for ln in stop.get_lines())
    floor = next(ln for ln in steady.get_lines() if ln.get_label().startswith("kernel floor"))
    u_max = -GRADP / (8 * MU)
    assert np.max(floor.get_ydata()) == pytest.approx(abs(1 / (2 * M.K2) - 1) * u_max, rel=1e-9)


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
    assert top.get_xscale() == bottom.get_xscale() == "linear" and top.get_yscale() == "linear"
    for ext in ("U0M", "ASM"):
        sub = selection.select(runs, scheme="continuous", extension=ext, hdx_requested=6, integrator="euler")
        fit = tables.fit_slip(sub.h.values, sub.slip.values)
        fitted = next(ln for ln in bottom.get_lines() if ln.get_color() == plots.EXT_COLORS[ext]
                      and len(ln.get_xdata()) > 10)
        assert fitted.get_xdata()[0] == 0.0 and fitted.get_ydata()[0] == pytest.approx(fit["b"], abs=1e-12)
    eq32 = next(ln for ln in bottom.get_lines() if ln.get_color() == "0.35")
    h = eq32.get_xdata()[1:]
    np.testing.assert_allclose(eq32.get_ydata()[1:], -GRADP * h / (2 * M.M0 * MU), rtol=1e-12)


def test_extensions_beyond_the_paper_are_marked(runs):
    assert plots.ext_label("TAKC") == "TAKC (beyond the paper)" and plots.ext_label("TAK") == "TAK"
    assert plots.ext_style("ADAMI")["mfc"] == "white" and plots.ext_style("ASM")["mfc"] == plots.EXT_COLORS["ASM"]


def test_a_missing_run_is_an_error_naming_the_selection(runs):
    with pytest.raises(ValueError, match="no run matches"):
        plots.fig07(runs, scheme="continuous", extension="U0M", h=(1 / 40,), hdx=6)
