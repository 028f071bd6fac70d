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


def test_fig08_marks_eq_10_start_values_and_the_gradp_limit(runs):
    fig = plots.fig08(runs, **FIGS["fig08"])
    assert len(fig.axes) == 3  # the paper's range, zoomed to the paper's axis, the whole run
    assert fig.axes[0].get_xlim() == (0.0, 0.08) and fig.axes[1].get_ylim() == (-20, 10)
    assert fig.axes[2].get_xscale() == "log"
    lines = fig.axes[0].get_lines()
    limit = [ln for ln in lines if ln.get_label().startswith("limit gradP")]
    assert limit and all(np.allclose(ln.get_ydata(), GRADP) for ln in lines if ln.get_linestyle() == "--")
    starts = sorted(float(ln.get_ydata()[0]) for ln in lines
                    if ln.get_marker() == "D" and len(ln.get_xdata()) == 1 and ln.get_xdata()[0] == 0.0)
    expected = sorted(-GRADP / 2 * (2 * M.M1 / h - 2 * M.K2) for h in HS)  # eq. (10); 2 K2 -> 1
    np.testing.assert_allclose(starts, expected, rtol=1e-12)
    np.testing.assert_allclose(starts, sorted(theory.wall_laplacian_start("U0M", GRADP, MU, h, M) for h in HS))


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
    floor = next(ln for ln in steady.get_lines() if ln.get_label().startswith("floor"))
    u_max = -GRADP / (8 * MU)
    assert np.max(floor.get_ydata()) == pytest.approx(abs(1 / (2 * M.K2) - 1) * u_max, rel=1e-9)


def test_fig17_one_panel_per_scheme(runs):
    two = dict(panels=[dict(scheme="eulerian", extensions=["U0M", "ASM", "TAK"], hdx=6, integrator="euler"),
                       dict(scheme="continuous", extensions=["U0M", "ASM"], hdx=6, integrator="euler")])
    assert len(plots.fig17(runs, **FIGS["fig17"]).axes) == 1
    fig = plots.fig17(runs, **two)
    assert len(fig.axes) == 2 and fig.axes[0].get_shared_y_axes().joined(*fig.axes)
    assert "U0M, ASM, TAK" in fig.get_suptitle()


def test_a_missing_run_is_an_error_naming_the_selection(runs):
    with pytest.raises(ValueError, match="no run matches"):
        plots.fig07(runs, scheme="continuous", extension="U0M", h=(1 / 40,), hdx=6)
