"""The reports (sphcore.reports) on small real runs."""
import numpy as np
import pandas as pd
import pytest

import sphcore
from sphcore import RunParams, io, plots
from sphcore.reports import claims, scenes, speed, stability, tak


def test_pareto_front_keeps_only_undominated_points():
    cost = np.array([1.0, 2.0, 3.0, 1.5, 4.0])
    err = np.array([1.0, 0.5, 0.1, 2.0, 0.1])
    assert speed.pareto_front(cost, err).tolist() == [True, True, True, False, False]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("runs")
    out = []
    for ext in ("U0M", "ASM"):
        for integ in ("euler", "implicit", "steady"):
            for h in (1 / 10, 1 / 20):
                p = RunParams(scheme="eulerian", extension=ext, h=h, hdx=4, integrator=integ, gradp=-3.0, mu=0.9)
                path = folder / f"{ext}_{integ}_{round(1 / h)}.nc"
                out.append(io.write(sphcore.run(p), path))
    return out


def speed_table(paths):
    """The speed report's table of the run files `paths`, read as its product reads them."""
    return speed.speed_vs_error_table(io.scalars(paths))


def test_speed_vs_error_table_has_every_run_and_the_distance_to_steady(runs):
    table = speed_table(runs)
    assert len(table) == len(runs) == 12
    assert not table[["wall_time_s", "build_time_s", "peak_memory_mb", "err_max", "slip_err"]].isna().any().any()
    steady = table[table.integrator == "steady"]
    assert np.allclose(steady["dist_steady"], 0.0)
    # explicit Euler stops at the tolerance, so it sits within ~tol/(mu pi^2) of the stationary state
    euler = table[table.integrator == "euler"]
    assert (euler["dist_steady"] <= 2 * 0.1 / (0.9 * np.pi ** 2)).all()
    assert table["pareto"].sum() >= 1
    # every point names its state; the steady solve is the stationary state the others approach
    assert set(steady.state) == {"steady"} and set(euler.state) <= {"stop_rule", "first_step"}
    for _, r in table.iterrows():
        s = steady[(steady.extension == r.extension) & np.isclose(steady.h, r.h)].iloc[0]
        assert r.err_stationary == pytest.approx(s.err_max, rel=1e-12)
    np.testing.assert_allclose(table.total_time_s, table.wall_time_s + table.build_time_s)
    # one front per state: the cheapest run of each state is on its front, no run after one step on any
    for st, g in table.groupby("state"):
        assert table.loc[g["total_time_s"].idxmin(), "pareto"] == (st != "first_step")
    assert not table[table.state == "first_step"].pareto.any()


def test_the_stationary_error_of_takr_is_the_kernel_floor(tmp_path):
    """TAKR is exact on quadratics at the wall, so its stationary state is the truncated kernel's
    interior profile u*/(2 K2): its error is |1/(2 K2) - 1| u* (to its small wall error), and a
    start from u* stops after one step with an error far below (no answer: state first_step)."""
    from sphcore import kernels
    from sphcore.reports import convergence

    m = kernels.moments(kernels.make())
    gradp, mu = -3.0, 0.9
    paths = []
    for integ in ("steady", "euler"):
        p = RunParams(scheme="eulerian", extension="TAKR", h=1 / 20, hdx=20, integrator=integ, gradp=gradp, mu=mu)
        paths.append(io.write(sphcore.run(p), tmp_path / f"{integ}.nc"))
    runs = [io.read(path) for path in paths]
    floor = abs(1 / (2 * m.K2) - 1) * -gradp / (8 * mu)
    table = speed_table(paths).set_index("integrator")
    assert table.loc["steady", "err_max"] == pytest.approx(floor, rel=0.02)
    assert table.loc["euler", "state"] == "first_step" and table.loc["euler", "err_max"] < 0.01 * floor
    walls = convergence.map_table(runs[:1]).iloc[0]
    assert walls.floor == pytest.approx(floor, rel=1e-5) and walls.err_walls < 0.02 * floor  # max u* on the grid


def test_asm_and_tak_share_their_stationary_state_beyond_the_kernel_reach(tmp_path):
    """The two continue a line identically (ASM's ghost -u(d_b), TAK's -(d_b/d_a) u_a), so their
    stationary states differ only within ~2h of the walls: beyond R h they agree to 1e-6 of u*.
    Below h ~ 1/30 (the kernel floor 1.1e-3 u*_max above half of ASM's eq. (32) slip, whatever
    gradP and mu) the error peaks at the centre, so their err_max agree too, though TAK's slip is
    far smaller."""
    from sphcore.reports import convergence

    runs = [io.read(io.write(sphcore.run(RunParams(scheme="eulerian", extension=ext, h=1 / 40, hdx=8,
                                                   integrator="steady", gradp=-2.5, mu=1.2)), tmp_path / f"{ext}.nc"))
            for ext in ("ASM", "TAK")]
    table = convergence.map_table(runs).set_index("extension")
    u_max = 2.5 / (8 * 1.2)
    assert table.loc["ASM", "interior_minus_asm"] == 0.0
    assert table.loc["TAK", "interior_minus_asm"] < 1e-6 * u_max
    assert table.loc["TAK", "err_max"] == pytest.approx(table.loc["ASM", "err_max"], rel=1e-6)
    assert abs(table.loc["TAK", "slip"]) < 0.1 * table.loc["ASM", "slip"]


def test_orders_are_not_fitted_through_a_change_of_sign():
    from sphcore.reports import convergence

    rows = [{"extension": "TAKR", "h": h, "hdx": hdx, "dx": h / hdx, "slip": s, "err_walls": 1e-3 * h ** 2}
            for h in (0.1, 0.05) for hdx, s in ((2, 1e-6), (4, -5e-8), (8, 2e-8))]
    orders = convergence.orders_table(pd.DataFrame(rows))
    dx = orders[orders.path == "dx"]
    assert dx.order_slip.isna().all() and (dx.slip_sign_changes == 1).all()
    h = orders[orders.path == "h"]
    assert h.order_err_walls.to_numpy() == pytest.approx(2.0)
    summary = convergence.summary_table(orders).set_index("path")
    assert summary.loc["dx", "slip_sign_changes"] == summary.loc["dx", "fits"] == 2


def test_stability_row_measures_the_plug_wall_laplacian(tmp_path):
    p = RunParams(scheme="continuous", extension="U0M", h=1 / 20, hdx=8, scene="plug", u_plug=0.6,
                  gradp=-2.0, mu=0.5)
    io.write(sphcore.run(p), tmp_path / "plug.nc")
    row = stability.stability_row({"name": "plug", "expect": "converged", "measure": "wall_laplacian"},
                                io.read(tmp_path / "plug.nc"))
    assert row["ok"] == 1 and row["any_nan"] == 0
    assert row["measured"] == pytest.approx(row["theory"], rel=1e-9)
    assert row["theory"] == pytest.approx(-0.6 * 2.0 * 400, rel=1e-3)  # -jump M0/h^2


def test_a_diverged_run_is_reported_and_holds_no_nan(tmp_path):
    p = RunParams(scheme="eulerian", extension="TAK", h=1 / 20, hdx=20, stability_bound=False, t_max=0.05)
    io.write(sphcore.run(p), tmp_path / "tak.nc")
    row = stability.stability_row({"name": "tak", "expect": "diverged"}, io.read(tmp_path / "tak.nc"))
    assert row["outcome"] == "diverged" and row["ok"] == 1 and row["any_nan"] == 0
    assert row["max_abs_u"] / row["u_star_max"] > 1e3
    wrong = stability.stability_row({"name": "tak, expected to converge", "expect": "converged"},
                                    io.read(tmp_path / "tak.nc"))
    fig = stability.plot_stability(pd.DataFrame([row, wrong]))
    assert "1 of 2 as expected" in fig._suptitle.get_text()
    red = [ln for ln in fig.axes[0].get_lines() if ln.get_color() == "#c0392b"]
    assert len(red) == 1  # the case that did not come out as expected


def test_startup_error_against_the_morris_series_is_small_and_shrinks_with_h(tmp_path):
    errs = []
    for h in (1 / 10, 1 / 20, 1 / 40):
        p = RunParams(scheme="eulerian", extension="ASM", h=h, hdx=20, scene="poiseuille_startup",
                      snapshot_times=(0.05, 0.1, 0.2))
        io.write(sphcore.run(p), tmp_path / "s.nc")
        errs.append(scenes.startup_errors(io.read(tmp_path / "s.nc")))
    e01 = [e["err_t0.1"] for e in errs]
    assert e01[-1] < 1e-2  # below 1% of max u* at h = 1/40, hdx = 20
    assert e01[0] > e01[1] > e01[2]
    assert all(abs(e["t0.1_used"] - 0.1) < 1e-3 for e in errs)


def test_startup_errors_are_nan_for_snapshots_never_reached(tmp_path):
    """A start-up whose loose stop rule (tol = 9 Pa/m against |gradP| = 9.8) ends it at t = 0.04 s,
    before its snapshot at 0.05 s (a first-step-only run takes no snapshot times at all)."""
    p = RunParams(scheme="continuous", extension="ASM", h=1 / 20, hdx=6, scene="poiseuille_startup", tol=9.0,
                  snapshot_times=(0.05,))
    ds = io.read(io.write(sphcore.run(p), tmp_path / "s.nc"))
    row = scenes.startup_errors(ds)
    assert row["stop_reason"] == "converged" and float(ds["t"][-1]) < 0.05 and np.isnan(row["err_t0.05"])


def test_couette_eulerian_u0m_wall_value_is_the_kernel_integral_at_its_first_layer(tmp_path):
    """The eulerian column measures its wall Laplacian at its first layer, dx/2 from the wall,
    where U0M's value for a line is (2 U_top/h) int_{t > d/h} f1(t) (t - d/h) dt, below the
    wall's 2 U_top M1/h of eq. (10); the discrete sum probed at the wall itself gives eq. (10)."""
    p = RunParams(scheme="eulerian", extension="U0M", h=1 / 25, hdx=12, scene="couette", u_top=1.7, mu=0.6)
    row = scenes.couette_row(io.read(io.write(sphcore.run(p), tmp_path / "c.nc")))
    assert row["d_wall"] == pytest.approx(0.5 / 300)
    assert row["lap_top_t0"] == pytest.approx(row["theory_at_d"], rel=2e-3)
    assert row["probe_at_wall"] == pytest.approx(row["theory_p1"], rel=2e-3)
    assert row["lap_top_t0"] / row["theory_p1"] < 0.97  # the first layer sits dx/2 inside


@pytest.mark.parametrize("ext", ["U0M", "ASM", "TAK"])
def test_couette_wall_laplacian_is_the_p1_case_of_eq_10_12(ext, tmp_path):
    p = RunParams(scheme="continuous", extension=ext, h=1 / 20, hdx=8, scene="couette", u_top=1.7)
    io.write(sphcore.run(p), tmp_path / "c.nc")
    row = scenes.couette_row(io.read(tmp_path / "c.nc"))
    assert row["lap_top_t0"] == pytest.approx(row["theory_p1"], rel=1e-9, abs=1e-9)
    if ext == "U0M":  # 2 M1/h times the slope, visible: ~ -38 for U_top = 1.7, h = 1/20
        assert row["lap_top_t0"] == pytest.approx(-1.7 * row["two_M1_over_h"], rel=1e-9)
        assert abs(row["slip_top"]) > 1e-2
    else:  # a linear profile is kept exactly
        assert abs(row["slip_top"]) < 1e-12


@pytest.mark.slow
def test_tak_residual_slip_is_a_dx_effect(tmp_path):
    """The paper's open question (sec. VII): TAK's stationary slip (unbiased estimator) is
    (-gradP/mu) dx^2 g(h/dx) with g rising with h/dx towards 1 (0.31 at h/dx = 2, 0.90 at 20);
    at the Lagrangian runs' h/dx = 2 it is ~35x its h/dx = 20 value, and the Lagrangian
    motion itself changes it by < 0.5%."""
    gradp, mu = -3.0, 1.4
    runs = []
    for h, hdx, scheme in [(1 / 10, 10, "eulerian"), (1 / 20, 10, "eulerian"), (1 / 20, 2, "eulerian"),
                           (1 / 20, 20, "eulerian"), (1 / 20, 2, "lagrangian")]:
        integ = "steady" if scheme == "eulerian" else "leapfrog"
        p = RunParams(scheme=scheme, extension="TAK", h=h, hdx=hdx, gradp=gradp, mu=mu, integrator=integ,
                      model="rows" if scheme == "lagrangian" else "default", tol=1e-4)
        io.write(sphcore.run(p), tmp_path / "r.nc")
        runs.append(io.read(tmp_path / "r.nc"))
    t = tak.tak_question_table(runs)
    e = t[t.scheme == "eulerian"].set_index(["h", "hdx"])["slip"]
    assert e[(1 / 10, 10.0)] == pytest.approx(4 * e[(1 / 20, 10.0)], rel=1e-8)  # slip ~ dx^2 at fixed h/dx
    g = t[t.scheme == "eulerian"].set_index(["h", "hdx"])["slip_over_dx2"] / (-gradp / mu)
    assert 0.25 < g[(1 / 20, 2.0)] < g[(1 / 20, 10.0)] < g[(1 / 20, 20.0)] < 1.0
    assert e[(1 / 20, 2.0)] / e[(1 / 20, 20.0)] > 30
    np.testing.assert_allclose(t["g"], t["slip"] * mu / (-gradp * t["dx"] ** 2), rtol=1e-14)
    lag = float(t[t.scheme == "lagrangian"]["slip"].iloc[0])
    assert lag == pytest.approx(e[(1 / 20, 2.0)], rel=5e-3)
    plots.save(tak.plot_tak_question(t), tmp_path / "fig.pdf", tmp_path / "fig.png")
    assert (tmp_path / "fig.png").stat().st_size > 10000


def test_speed_vs_error_averages_the_seeds_of_a_run_off_the_lattice(tmp_path):
    runs = []
    for seed in (0, 1, 2):
        p = RunParams(scheme="lagrangian", extension="ASM", h=1 / 10, hdx=2, L1=0.2, jitter=0.2, seed=seed,
                      t_max=0.05, tol=1e-12, gradp=-3.0, mu=0.9)
        runs.append(io.write(sphcore.run(p), tmp_path / f"s{seed}.nc"))
    table = speed_table(runs)
    runs = [io.read(path) for path in runs]
    assert len(table) == 1 and table.seeds.iloc[0] == 3 and table.jitter.iloc[0] == 0.2
    assert table.slip_err.iloc[0] == pytest.approx(np.mean([abs(float(r["slip"])) for r in runs]))
    assert table.slip_err_std.iloc[0] == pytest.approx(np.std([abs(float(r["slip"])) for r in runs], ddof=1))
    assert table.slip_err_std.iloc[0] > 0


# -- the sec. VII claims matrix ------------------------------------------------------------------

def _claims_table(factors: dict, seeds=None):
    """A synthetic slips table: the reference 'eulerian' (steady) and 'eulerian_window' (window), and
    candidates whose slip_<e> is the reference's times factors[label][ext] at every estimator."""
    rows = []
    for h in (0.1, 0.05):
        for ext in ("U0M", "ASM", "TAK", "TAKC"):
            for label, state in (("eulerian", "steady"), ("eulerian_window", "window")):
                rows.append({"label": label, "extension": ext, "h": h, "state": state, "seed": 0, "jitter": 0.0,
                             "L1": 1.0, "hdx_requested": 512 / 15, "wall_offset": 0.0, "wall_volume": 1.0,
                             **{e: h * h for e in claims.ESTIMATORS}})
            for label, by_ext in factors.items():
                state = "window" if label in ("lattice_window", "jitter_0.1") else "steady"
                for seed in (seeds or {}).get(label, [0]):
                    noise = 0.01 * (seed - 4.5) if seeds and label in seeds else 0.0
                    rows.append({"label": label, "extension": ext, "h": h, "state": state, "seed": seed,
                                 "jitter": 0.1 if seeds else 0.0, "L1": 1.0, "hdx_requested": 2.0,
                                 "wall_offset": 0.0, "wall_volume": 1.0,
                                 **{e: h * h * (by_ext.get(ext, 1.0) + noise) for e in claims.ESTIMATORS}})
    return pd.DataFrame(rows)


def test_the_claims_matrix_finds_the_pattern_where_the_ratios_make_it():
    table = _claims_table({"lattice": {"U0M": 1.2, "ASM": 1.02, "TAK": 30.0, "TAKC": 2.0},
                           "eulerian_hdx2": {"U0M": 1.0, "ASM": 0.8, "TAK": 30.0}})
    ratios = claims.ratios_table(table)
    mat = claims.matrix(ratios)
    setting = mat[mat.candidate == "the paper's setting: rows, h/dx = 2"]
    assert len(setting) == len(claims.ESTIMATORS) and setting.pattern.all()
    assert setting.median_TAK.iloc[0] == pytest.approx(30.0)
    assert not mat[mat.candidate == "the eulerian column at h/dx = 2"].pattern.any()
    takc = mat[mat.candidate == "TAKC (the clamp) for TAK"]
    assert takc.median_TAK.iloc[0] == pytest.approx(2.0) and not takc.pattern.any()
    lines = claims.findings(mat)
    assert "The whole pattern appears for 8 of" in lines[0]


def test_disorder_is_judged_by_the_interval_of_its_seeds_against_the_lattice_in_the_same_state():
    """Ten seeds spread by +-0.045 around a factor 1.0 (interval ~+-0.02) against the lattice over the
    same window: a lattice ratio of 1.0 lies inside (no change), one of 1.1 lies outside (a change)."""
    seeds = {"jitter_0.1": list(range(10))}
    for lattice, changed in ((1.0, 0), (1.1, 1)):
        table = _claims_table({"lattice_window": {"U0M": lattice, "ASM": lattice, "TAK": lattice},
                               "jitter_0.1": {"U0M": 1.0, "ASM": 1.0, "TAK": 1.0}}, seeds)
        changes = claims.disorder_changes(claims.ratios_table(table))
        assert len(changes) == 2 * 3 * len(claims.ESTIMATORS)
        assert (changes.seeds == 10).all() and (changes.changed == changed).all()
        low, high = changes.ratio_low.iloc[0], changes.ratio_high.iloc[0]
        assert low < 1.0 < high and high - low == pytest.approx(2 * 2.262 * np.std(np.arange(10) * 0.01, ddof=1)
                                                                  / np.sqrt(10), rel=1e-3)


def test_holms_step_down_adjusts_the_p_values_of_many_cells():
    """Holm 1979: sorted p times (m, m-1, ..., 1), made monotone, in the original order."""
    got = claims.holm(np.array([0.01, 0.04, 0.03, 0.005]))
    assert got == pytest.approx([0.03, 0.06, 0.06, 0.02], rel=1e-12)
    assert claims.holm(np.array([0.5, 0.9])) == pytest.approx([1.0, 1.0])  # capped at 1, then monotone


def test_a_disorder_cell_says_the_seeds_that_would_reach_the_target_interval():
    """Ten seeds of L1 = 1 with a 95 % half-width h_rel of R need 10 (h_rel/0.03)^2 seeds x L1 for +-0.03;
    three cells that differ by chance only are not a change once Holm adjusts for the 48 tested."""
    seeds = {"jitter_0.1": list(range(10))}
    table = _claims_table({"lattice_window": {"U0M": 1.0, "ASM": 1.0, "TAK": 1.0},
                           "jitter_0.1": {"U0M": 1.0, "ASM": 1.0, "TAK": 1.0}}, seeds)
    changes = claims.disorder_changes(claims.ratios_table(table))
    h_rel = changes.half_width_rel.to_numpy()
    assert changes.seeds_L1_for_target.to_numpy() == pytest.approx(np.ceil(10 * (h_rel / claims.TARGET) ** 2))
    assert (changes.p_holm >= changes.p).all() and (changes.changed == 0).all()


def test_a_disorder_cell_is_stationary_where_its_windows_halves_agree_within_the_interval():
    """The headline ruler's window drift over the reference: 0 is stationary (1); a drift of 0.1 R,
    beyond the ~0.02 half-width of ten seeds spread by +-0.045, is not (0); other rulers are not judged."""
    from sphcore import slip

    seeds = {"jitter_0.1": list(range(10))}
    for drift, stationary in ((0.0, 1), (0.1, 0)):
        table = _claims_table({"lattice_window": {"U0M": 1.0, "ASM": 1.0, "TAK": 1.0},
                               "jitter_0.1": {"U0M": 1.0, "ASM": 1.0, "TAK": 1.0}}, seeds)
        table["drift"] = drift * table.h * table.h
        changes = claims.disorder_changes(claims.ratios_table(table))
        head = changes[changes.estimator == slip.HEADLINE]
        assert (head.stationary == stationary).all() and head.drift.to_numpy() == pytest.approx(drift)
        assert (changes[changes.estimator != slip.HEADLINE].stationary == -1).all()


def test_the_answer_is_a_chain_of_single_changes():
    """Q of a step is the quotient of its two sides' R at every h and ruler: rows 1.2 over the column at
    h/dx = 2 at 1.1 gives 1.2/1.1 for the motion, and 1.1 itself for the resolution; with TAK at 30 and
    U0M at 1.2, the paper's setting shows the pattern with ASM within the band only when ASM is."""
    from sphcore.reports import answer

    for asm, inside in ((1.02, (1, 1)), (0.8, (0, 1))):
        table = _claims_table({"lattice": {"U0M": 1.2, "ASM": asm, "TAK": 30.0},
                               "eulerian_hdx2": {"U0M": 1.1, "ASM": 1.1, "TAK": 1.1}})
        ratios = claims.ratios_table(table)
        steps = answer.steps_table(ratios)
        motion = steps[steps.change.str.startswith("motion on the lattice")]
        assert set(motion.ruler) == set(answer.RULERS) and len(motion) == 2 * 3 * 2
        u0m = motion[motion.extension == "U0M"]
        assert u0m.Q.to_numpy() == pytest.approx(1.2 / 1.1)
        res = steps[steps.change == "resolution: eulerian h/dx = 2 / 512/15"]
        assert res.Q.to_numpy() == pytest.approx(1.1)
        pattern = answer.patterns(claims.matrix(ratios)).set_index("candidate").loc[
            "the paper's setting: rows, h/dx = 2"]
        assert (pattern.iloc[-2], pattern.iloc[-1]) == inside
        lines = answer.findings(answer.summary(steps), steps, answer.patterns(claims.matrix(ratios)))
        assert f"they differ by up to {100 * (30 / 1.1 - 1):.2g} %, what the particle motion adds" in lines[0]
        assert lines[1].startswith("(a) Particle motion on the lattice changes the paper's slip")


def test_a_candidate_is_never_set_against_a_reference_in_another_state():
    table = _claims_table({"lattice": {"U0M": 1.2}})
    table.loc[table.label == "eulerian", "state"] = "stop_rule"  # the steady reference is gone
    assert claims.ratios_table(table).empty


def test_a_candidate_whose_runs_diverged_stays_in_the_matrix_with_its_state():
    """WCSPH with the walls out of the density sum diverges at the paper's values: the matrix keeps
    the candidate, in state 'diverged', with no ratio and no claim, instead of dropping it."""
    table = _claims_table({"lattice": {"U0M": 1.2}, "wcsph_fluid_sum": {"U0M": 1.0}})
    table.loc[table.label == "wcsph_fluid_sum", "state"] = "diverged"
    table.loc[(table.label == "wcsph_fluid_sum") & (table.h == 0.05) & (table.extension == "ASM"), "state"] = "window"
    mat = claims.matrix(claims.ratios_table(table))
    rows = mat[mat.candidate == "WCSPH, walls out of the density sum"]
    assert len(rows) == len(claims.ESTIMATORS)
    assert set(rows.state) == {"diverged, window"} or set(rows.state) == {"diverged"}
    assert rows.median_U0M.isna().all() and (rows[["U0M up", "ASM about the same", "TAK much larger"]] == 0).all().all()
    assert not mat[mat.candidate != "WCSPH, walls out of the density sum"].median_U0M.isna().any()


def test_the_matched_distance_view_needs_no_estimator(tmp_path):
    """Steady rows (h/dx = 2) against the steady eulerian column (512/15) at h = 1/20, gradP = -3, mu = 1.3:
    at the same distance from the wall the rows' deviation u - u* lies a little above the column's, by
    2 to 25 %, for U0M, ASM and TAK alike (the linear extrapolation makes TAK's ~100 times larger)."""
    paths, labels = [], {}
    for ext in ("U0M", "ASM", "TAK"):
        for scheme, hdx, label, extra in (("eulerian", 512 / 15, "eulerian", {}), ("lagrangian", 2, "lattice",
                                                                                   {"model": "rows"})):
            p = RunParams(scheme=scheme, extension=ext, h=1 / 20, hdx=hdx, integrator="steady", gradp=-3.0, mu=1.3,
                          **extra)
            path = str(io.write(sphcore.run(p), tmp_path / f"{label}_{ext}.nc"))
            paths.append(path)
            labels[path] = label
    table, profiles = claims.matched_distance_table([(p, io.read(p)) for p in paths], labels)
    assert set(table.extension) == {"U0M", "ASM", "TAK"}
    assert table.d_over_h.min() == pytest.approx(0.25) and table.d_over_h.max() < 3.0
    for ext in ("U0M", "ASM", "TAK"):
        ratio = table[table.extension == ext].ratio.to_numpy()
        assert np.all((1.02 < ratio) & (ratio < 1.25)), (ext, ratio)
    plots.save(claims.plot_matched_distance(profiles), tmp_path / "m.pdf", tmp_path / "m.png")


def _small_text(fig):
    """The visible texts of `fig` under plots.MIN_FONT points, once drawn."""
    from matplotlib.text import Text

    fig.canvas.draw()
    return [(t.get_text(), t.get_fontsize()) for t in fig.findobj(Text)
            if t.get_visible() and t.get_text().strip() and t.get_fontsize() < plots.MIN_FONT]


def _speed_table():
    """Rows (lagrangian, on the lattice) and off-lattice WCSPH runs that share extension,
    integrator, h/dx, jitter and state: only the model tells them apart."""
    rows = []
    for model, time in (("rows", 0.005), ("wcsph", 0.5)):
        for h in (0.1, 0.05):
            rows.append(dict(scheme="lagrangian", extension="ASM", h=h, hdx=2.0, hdx_requested=2.0,
                             integrator="leapfrog", model=model, jitter=0.1, state="window", total_time_s=time / h,
                             err_max=0.01 * h, err_max_std=0.0, pareto=0))
    for integ, st in (("euler", "stop_rule"), ("steady", "steady")):
        for hdx in (20.0, 512 / 15):
            rows.append(dict(scheme="eulerian", extension="U0M", h=0.05, hdx=hdx, hdx_requested=hdx,
                             integrator=integ, model="column", jitter=0.0, state=st, total_time_s=0.02, err_max=0.1,
                             err_max_std=0.0, pareto=1))
    return pd.DataFrame(rows)


def test_speed_vs_error_joins_only_runs_of_one_model_and_says_its_h_dx_in_words():
    fig = speed.plot_speed_vs_error(_speed_table())
    titles = [ax.get_title() for ax in fig.axes if ax.get_visible()]
    assert len(titles) == 3  # one panel per scheme and h/dx
    assert not any(t.rstrip().endswith(("-", "--")) for t in titles)
    lag = next(ax for ax in fig.axes if "lagrangian" in ax.get_title())
    assert "rows, wcsph models" in lag.get_title()
    series = [ln for ln in lag.get_lines() if ln.get_marker() in (speed.MARKERS["leapfrog"], speed.MODEL_MARKERS["wcsph"])]
    times = sorted(tuple(sorted(ln.get_ydata())) for ln in series)
    np.testing.assert_allclose(times, [(0.05, 0.1), (5.0, 10.0)])  # rows with rows, WCSPH with WCSPH, not across
    assert {ln.get_marker() for ln in series} == {speed.MARKERS["leapfrog"], speed.MODEL_MARKERS["wcsph"]}
    # the legend's shapes are grey, neither the filled (steady) nor the hollow (stop rule) of the panels
    shapes = [h for h in fig.legends[0].legend_handles if h.get_label().startswith("shape:")]
    assert shapes and all(h.get_markerfacecolor() == "0.7" for h in shapes)
    assert any("leapfrog" in h.get_label() for h in shapes)
    assert not _small_text(fig)


def test_the_convergence_map_keeps_its_orders_off_the_cells_and_marks_negative_slips_apart():
    from sphcore.reports import convergence

    rows = [{"extension": ext, "h": h, "hdx": hdx, "dx": h / hdx, "slip": s * h ** 2, "err_walls": 1e-3 * h ** 2,
             "floor": 1e-3}
            for ext, signs in (("ASM", (1, 1, 1)), ("TAKR", (1, -1, 1)))
            for h in (0.1, 0.05) for hdx, s in zip((2, 4, 8), signs)]
    table = pd.DataFrame(rows)
    fig = convergence.plot_map(table, convergence.orders_table(table))
    panels = [ax for ax in fig.axes if ax.get_title()]
    assert len(panels) == 4
    for ax in panels:
        assert "order in h" in ax.get_title()  # the orders above the panel, off its cells
        assert not [t for t in ax.texts if "order" in t.get_text()]
    takr = panels[1]
    crosses = [ln for ln in takr.get_lines() if ln.get_marker() == "X"]
    assert len(crosses) == 1 and len(crosses[0].get_xdata()) == 2  # the two negative cells, not a "-" like a contour
    assert not [ln for ln in panels[0].get_lines() if ln.get_marker() == "X" and len(ln.get_xdata())]
    assert not _small_text(fig)


def test_the_stability_panel_says_the_chosen_multiple_of_the_bound():
    rows = [dict(case=f"dt{f}_eulerian_ASM", outcome=o, ok=1, max_abs_u=m, u_star_max=1.0, dt=f * 1e-3,
                 dt_bound="operator", dt_factor=f, stability_bound=1, any_nan=0)
            for f, o, m in ((0.9, "converged", 1.0), (1.1, "diverged", 1e7))]
    fig = stability.plot_stability(pd.DataFrame(rows))
    labels = sorted(t.get_text() for t in fig.axes[1].texts)
    assert labels == ["0.9 x operator", "1.1 x operator"]
    assert not _small_text(fig)


def test_tak_question_names_the_state_of_each_kind_and_draws_eq_32_apart(tmp_path):
    rows = []
    for h in (0.1, 0.05):
        for ext in ("TAK", "ASM"):
            for scheme, model, st, hdxs in (("eulerian", "column", "steady", (2.0, 4.0)),
                                            ("lagrangian", "rows", "stop_rule", (2.0,))):
                for hdx in hdxs:
                    rows.append(dict(scheme=scheme, extension=ext, h=h, hdx=hdx, hdx_requested=hdx, model=model,
                                     state=st, slip=1e-3 * h, g=0.3, eq32=0.33 * h ** 2))
    fig = tak.plot_tak_question(pd.DataFrame(rows))
    a = fig.axes[0]
    assert "eulerian, steady solve" in a.get_title() and "lagrangian, at the stop rule" in a.get_title()
    guides = [ln for ln in a.get_lines() if ln.get_linewidth() == plots.GUIDE["lw"]]
    assert len(guides) == 2 and all(g.get_linestyle() == "-" for g in guides)  # not dotted like a thin line
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "lagrangian TAK, rows model, at the stop rule, eq. (18)" in labels
    assert not _small_text(fig)


def test_couette_draws_the_laplacian_the_caption_quotes_and_names_the_states(tmp_path):
    """(a) draws <Lap u> (the table's lap_top_t0 and the caption's numbers), not mu <Lap u>;
    (b) names each run's final state, and the slips of a kept line (round-off) sit on the edge."""
    datasets = []
    for scheme, ext in (("continuous", "U0M"), ("continuous", "ASM"), ("eulerian", "U0M")):
        p = RunParams(scheme=scheme, extension=ext, h=1 / 20, hdx=8, scene="couette", u_top=1.7, mu=0.6)
        datasets.append(io.read(io.write(sphcore.run(p), tmp_path / f"{scheme}_{ext}.nc")))
    table = pd.DataFrame([scenes.couette_row(ds) for ds in datasets])
    fig = scenes.plot_couette(datasets, table)
    a, b = fig.axes[:2]
    assert "mu" not in a.get_ylabel() and r"\langle\Delta u\rangle" in a.get_ylabel()
    u0m = next(ln for ln in a.get_lines() if len(ln.get_xdata()) > 2 and ln.get_color() == plots.EXT_COLORS["U0M"])
    assert u0m.get_ydata()[-1] == pytest.approx(table.loc[0, "lap_top_t0"], rel=1e-9)  # the wall node
    assert "after the first step: ASM" in b.get_title() and "the stop rule, eq. (18): U0M" in b.get_title()
    assert b.get_ylim()[0] > scenes.ROUND_OFF  # no decades spent on round-off
    assert not _small_text(fig)
