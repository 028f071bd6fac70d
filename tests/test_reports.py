"""Speed-vs-error and stability reports on small real runs."""
import numpy as np
import pytest

import sphcore
from sphcore import RunParams, io, reports


def test_pareto_front_keeps_only_undominated_points():
    cost = np.array([1.0, 2.0, 3.0, 1.5, 4.0])
    err = np.array([1.0, 0.5, 0.1, 2.0, 0.1])
    assert reports.pareto_front(cost, err).tolist() == [True, True, True, False, False]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("runs")
    out = []
    for ext in ("U0M", "ASM"):
        for integ in ("euler", "implicit", "steady"):
            for h in (1 / 10, 1 / 20):
                p = RunParams(scheme="eulerian", extension=ext, h=h, hdx=4, integrator=integ, gradp=-3.0, mu=0.9)
                path = folder / f"{ext}_{integ}_{round(1 / h)}.nc"
                io.write(sphcore.run(p), path)
                out.append(io.read(path))
    return out


def test_speed_vs_error_table_has_every_run_and_the_distance_to_steady(runs):
    bench = [{"bench_s": 1.0, "max_rss_mb": 100.0}] * len(runs)
    table = reports.speed_vs_error_table(runs, bench)
    assert len(table) == len(runs) == 12
    assert not table[["wall_time_s", "err_max", "slip_err", "bench_s", "max_rss_mb"]].isna().any().any()
    steady = table[table.integrator == "steady"]
    assert np.allclose(steady["dist_steady"], 0.0)
    # explicit Euler stops at the tolerance, so it sits within ~tol/(mu pi^2) of the stationary state
    euler = table[table.integrator == "euler"]
    assert (euler["dist_steady"] <= 2 * 0.1 / (0.9 * np.pi ** 2)).all()
    assert table["pareto"].sum() >= 1
    best = reports.cheapest_for(table, error=table["err_max"].max())
    assert best["wall_time_s"] == table["wall_time_s"].min()


def test_stability_row_measures_the_plug_wall_laplacian(tmp_path):
    p = RunParams(scheme="continuous", extension="U0M", h=1 / 20, hdx=8, scene="plug", u_plug=0.6,
                  gradp=-2.0, mu=0.5)
    io.write(sphcore.run(p), tmp_path / "plug.nc")
    row = reports.stability_row({"name": "plug", "expect": "converged", "measure": "wall_laplacian"},
                                io.read(tmp_path / "plug.nc"))
    assert row["ok"] == 1 and row["any_nan"] == 0
    assert row["measured"] == pytest.approx(row["theory"], rel=1e-9)
    assert row["theory"] == pytest.approx(-0.6 * 2.0 * 400, rel=1e-3)  # -jump M0/h^2


def test_a_diverged_run_is_reported_and_holds_no_nan(tmp_path):
    p = RunParams(scheme="eulerian", extension="TAK", h=1 / 20, hdx=20, stability_bound=False, t_max=0.05)
    io.write(sphcore.run(p), tmp_path / "tak.nc")
    row = reports.stability_row({"name": "tak", "expect": "diverged"}, io.read(tmp_path / "tak.nc"))
    assert row["outcome"] == "diverged" and row["ok"] == 1 and row["any_nan"] == 0


def test_markdown_has_a_header_comment_and_one_line_per_row():
    import pandas as pd
    md = reports.to_markdown(pd.DataFrame({"a": [1.0, 2.5], "b": ["x", "y"]}), header="made by test")
    lines = md.strip().splitlines()
    assert lines[0] == "<!-- made by test -->" and len(lines) == 5
