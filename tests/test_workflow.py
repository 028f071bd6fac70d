"""The Snakemake pipeline end to end on the tiny config tests/config.ci.yaml (experiment "ci").

The session's one build of the whole DAG (`snakemake -j2 all`, tests/workflow_build.py),
copied for this module: the tests inspect it, dry-run it, delete a run, add an h
value, reorder the config, run a second experiment beside it, and check the
report, the how-to pages' snippets and the linter; tests/test_workflow_faults.py
kills and damages its own copy. What the plan contains
(runs, jobs, products, config errors) is tested without Snakemake in
tests/test_pipeline.py.
"""
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from sphcore import io, pipeline
from workflow_build import (CFG, CI_CONFIG, EXP, GENERATED, PLAN, ROOT, copy_committed, digests, job_counts,
                            made_runs, output_of, snakemake, write_config)

pytestmark = pytest.mark.slow

#: the CPU seconds the whole DAG may take (numba cache cold; summed over every process it starts):
#: CPU time, not wall time, so that a shared machine's load does not decide the test (the wall time
#: is printed beside it)
DAG_CPU_BUDGET_S = 600

FIGURES = [n for n, p in PLAN.products.items() if p.kind == "figure"]
TABLES = [n for n, p in PLAN.products.items() if p.kind == "table"]
REPORTS = [n for n, p in PLAN.products.items() if p.kind == "report"]
ATTRS = ("scene scheme extension kernel integrator stop_reason dt_bound h hdx hdx_requested dx gradp mu "
         "rho tol t_max c_visc sphcore_version git_commit numba_version created history Conventions title "
         "simulation_code").split()


def frac_label(text) -> str:
    """'1/15' -> '1-15', 6 -> '6' (independent of sphcore.pipeline)."""
    return str(text).replace("/", "-")


def expected_grid_runs(cfg) -> set:
    """The grid's runs as (scheme, extension, integrator, h, hdx) labels, from the config alone."""
    runs = set()
    for scheme in ("continuous", "eulerian", "lagrangian"):
        grid = cfg[scheme]
        if not grid.get("enabled", True):
            continue
        for ext in grid["extensions"]:
            for h in grid["h"]:
                for hdx in grid["hdx"]:
                    for integ in grid.get("integrators", ["leapfrog" if scheme == "lagrangian" else "euler"]):
                        # uncapped Takeda is singular on the continuous wall node: no steady solve
                        if not (scheme == "continuous" and ext in ("TAK", "TAKR") and integ == "steady"):
                            runs.add((scheme, ext, integ, frac_label(h), frac_label(hdx)))
    return runs


def test_the_generated_folders_are_those_gitignore_names():
    assert sorted(GENERATED) == ["benchmarks", "logs", "provenance", "report.html", "runs"]


def test_whole_dag_runs_within_budget(built):
    _, cost, _ = built
    print(f"snakemake -j2 all: {cost['wall_s']:.0f} s wall, {cost['cpu_s']:.0f} s CPU, load "
          f"{cost['load_before']:.1f} -> {cost['load_after']:.1f}")
    assert cost["cpu_s"] < DAG_CPU_BUDGET_S, cost


def test_the_terminal_shows_a_short_progress(built):
    """One line per job (its message: how many runs, which log) and Snakemake's progress; no list of
    files on a line (the workflow profile leaves the reasons out)."""
    _, _, output = built
    lines = output.splitlines()
    assert max(map(len, lines)) < 300, max(lines, key=len)[:300]
    assert len(lines) < 12 * (len(PLAN.jobs()) + len(PLAN.products) + 5)
    for job in PLAN.jobs().values():
        assert sum(job.describe() in line for line in lines) == 1, job.describe()
    assert any(re.search(r"\d+ of \d+ steps \(\d+%\) done", line) for line in lines)


def test_every_expected_output_exists_and_opens(built):
    from PIL import Image

    workdir, _, _ = built
    stamp = re.compile(r"made by sphcore \S+")
    for name in FIGURES:
        pdf, png = workdir / f"{EXP}/figures/{name}.pdf", workdir / f"{EXP}/figures/{name}.png"
        assert pdf.stat().st_size > 1000 and pdf.read_bytes().startswith(b"%PDF")
        assert b"made by sphcore" in pdf.read_bytes() and b"git " not in pdf.read_bytes()
        with Image.open(png) as image:
            image.load()
            assert image.size[0] > 300 and image.size[1] > 200
            assert stamp.fullmatch(image.info["Description"])
    for name in TABLES + REPORTS:
        folder = "tables" if name in TABLES else "reports"
        csv = workdir / f"{EXP}/{folder}/{name}.csv"
        assert stamp.fullmatch(csv.read_text().splitlines()[0].removeprefix("# "))
        assert (workdir / f"{EXP}/{folder}/{name}.md").read_text().startswith("<!-- made by sphcore ")
        assert len(pd.read_csv(csv, comment="#")) > 0
    for product in PLAN.products.values():  # the commit that made it: beside, not in the product
        record = json.loads((workdir / product.provenance).read_text())
        assert record["product"] == product.name and re.fullmatch(r"[0-9a-f]{40}|unknown", record["git_commit"])
        assert record["inputs"] == len(product.inputs)
    made = {p.relative_to(workdir).as_posix() for p in (workdir / EXP / "runs").rglob("*.nc")}
    assert made == set(PLAN.runs)
    ds = io.open_runs(workdir / EXP / "runs")
    grid = ds.sel(study="grid")
    made_grid = {(s, e, i, frac_label(io.label(h)), frac_label(io.label(x))) for s, e, i, h, x in
                 zip(grid.scheme.values, grid.extension.values, grid.integrator.values, grid.h.values, grid.hdx.values)}
    assert made_grid >= expected_grid_runs(CFG)  # and the figures' and tables' runs (fig16: eulerian steady)
    assert len(made_grid) == sum(1 for o in PLAN.origin.values() if o[0] == "grid")
    assert set(ds.experiment.values) == {"ci"} and ds.sizes["run"] == len(PLAN.runs)


def test_every_run_file_meets_the_data_contract(built):
    workdir, _, _ = built
    for path, p in PLAN.runs.items():
        ds = io.read(workdir / path)  # raises if a name of the contract is missing
        for name, var in ds.variables.items():
            assert var.attrs.get("units") and var.attrs.get("long_name"), (path, name)
            if np.issubdtype(var.dtype, np.floating):
                assert not np.isnan(var.values).any(), (path, name)
        assert not [a for a in ATTRS if a not in ds.attrs], path
        assert (ds.attrs["scheme"], ds.attrs["extension"], ds.attrs["integrator"]) == (p.scheme, p.extension,
                                                                                         p.integrator)
        assert ds.attrs["gradp"] == (0.0 if p.scene == "couette" else p.gradp) and ds.attrs["mu"] == p.mu
        # the path's key is its run, as the file records it (a couette run has no gradient)
        assert io.run_params(ds.attrs).replace(threads=1) == io.as_recorded(p).replace(threads=1)
    for job in PLAN.jobs().values():  # one log and one benchmark per job, the log listing each run's command
        log = (workdir / job.log).read_text()
        assert log.count("$ python -m sphcore run") == len(job.runs) and all(p in log for p in job.runs)
        assert (workdir / job.benchmark).exists()


def test_report_cases_hold_and_the_stability_table_is_as_expected(built):
    workdir, _, _ = built
    table = pd.read_csv(workdir / f"{EXP}/reports/stability.csv", comment="#")
    assert len(table) == len(PLAN.products["stability"].inputs)
    assert set(table["case"]) == {PLAN.origin[p][1] for p in PLAN.products["stability"].inputs}
    assert (table["ok"] == 1).all(), table[table["ok"] == 0][["case", "outcome", "expected"]]
    assert "diverged" in set(table["outcome"]) and table["any_nan"].sum() == 0
    plug = table[table["case"] == "plug"].iloc[0]
    assert plug["measured"] == pytest.approx(plug["theory"], rel=1e-9)  # eq. (14), the 1/h^2 term
    speed = pd.read_csv(workdir / f"{EXP}/reports/speed_vs_error.csv", comment="#")
    lattice = speed[speed.jitter == 0]
    assert len(lattice) == len(expected_grid_runs(CFG)) and (lattice.seeds == 1).all()
    seeded = speed[speed.jitter > 0]  # the claims' seeds 0, 1 (not the stability cases off the lattice)
    assert set(seeded.jitter) == {0.1}
    assert len(seeded) and (seeded.seeds == 2).all() and (seeded.slip_err_std > 0).all()
    assert not speed[["wall_time_s", "build_time_s", "err_max", "slip_err"]].isna().any().any()


def test_slip_fits_table_one_row_per_scheme_and_extension(built):
    workdir, _, _ = built
    table = pd.read_csv(workdir / f"{EXP}/tables/slip_fits.csv", comment="#")
    rows = set(zip(table.scheme, table.extension))
    wanted = {(s, e) for s in CFG["tables"]["slip_fits"]["hdx"] for e in CFG["tables"]["slip_fits"]["extensions"]
              if e in CFG[s]["extensions"]} - {("continuous", "TAK")}  # TAK: first step only
    # TAKR started from u* meets eq. (18) at its first step: no residual slip to fit
    wanted = {(s, e) for s, e in wanted if e != "TAKR"}
    assert rows == wanted and len(table) == len(rows)
    asm = table[(table.extension == "ASM") & (table.scheme != "lagrangian")]
    # eq. (32) at gradp -4, mu 1.1; the eulerian column at h/dx = 6 sits 3.5 % below it (a dx^2/h^2 effect)
    assert len(asm) == 2 and np.all(np.abs(asm.a_over_eq32 - 1) < 0.05)
    assert np.all(table[table.extension != "ASM"].a_over_eq32.isna())


def test_the_plug_in_runs_beside_the_paper_s_extensions_in_every_product(built):
    """tests/config.ci.yaml's `extensions: {TAKC2: examples/takeda_clamp2.py}` (docs/extensions.md): its run
    files record the formula, and its rows and curves stand beside U0M's, ASM's and TAK's in the claims
    matrix, the tables, the speed report and Fig. 17."""
    from sphcore import extensions, plots, selection

    workdir, _, _ = built
    example = "examples/takeda_clamp2.py"  # read from the checkout (extensions.CHECKOUT), whatever the working directory
    assert CFG["extensions"] == {"TAKC2": example} and extensions.get("TAKC2").module == example
    mine = [path for path, p in PLAN.runs.items() if p.extension == "TAKC2"]
    assert {PLAN.runs[p].scheme for p in mine} == {"continuous", "eulerian", "lagrangian"}
    attrs = io.read(workdir / mine[0]).attrs
    assert attrs["extension_module"] == example and attrs["extension_beta_max"] == 2.0
    claims = pd.read_csv(workdir / f"{EXP}/reports/lagrangian_claims.csv", comment="#")
    for candidate, group in claims.groupby("candidate"):
        if {"U0M", "ASM", "TAK"} <= set(group.extension) and candidate != "TAKC (the clamp) for TAK":
            assert (group.extension == "TAKC2").any(), candidate  # R beside the paper's three
    steady = claims[(claims.extension == "TAKC2") & (claims.candidate == "the paper's setting: rows, h/dx = 2")
                    & (claims.estimator == "linear")]
    assert len(steady) == 2 and np.all(np.isfinite(steady.ratio))  # both h
    assert "median_TAKC2" in (workdir / f"{EXP}/reports/lagrangian_claims.md").read_text()
    lap = pd.read_csv(workdir / f"{EXP}/tables/laplacian_boundary.csv", comment="#").set_index(["extension", "p", "h"])
    lap = lap.sort_index()
    # clamped at the wall node, TAKC2 is U0M there (docs/extensions.md), and both schemes meet the closed form
    assert np.allclose(lap.loc["TAKC2", "truncated"], lap.loc["U0M", "truncated"], rtol=1e-14)
    assert np.all(np.abs(lap.loc["TAKC2", "continuous_minus_truncated_h2"]) < 1e-12)
    first = pd.read_csv(workdir / f"{EXP}/tables/first_step_slip.csv", comment="#")
    assert set(first[first.extension == "TAKC2"].scheme) == {"continuous", "eulerian"}
    assert np.all(np.isfinite(first[first.extension == "TAKC2"].dv1_over_truncated))
    speed = pd.read_csv(workdir / f"{EXP}/reports/speed_vs_error.csv", comment="#")
    assert {"continuous", "eulerian", "lagrangian"} <= set(speed[speed.extension == "TAKC2"].scheme)
    fig17 = PLAN.products["fig17"]
    figure = plots.fig17(selection.load_runs([workdir / p for p in fig17.inputs]), **fig17.options)
    drawn = [ln for ax in figure.axes for ln in ax.get_lines() if ln.get_color() == plots.ext_style("TAKC2")["color"]]
    assert len(drawn) >= 2 and all(np.all(np.isfinite(ln.get_ydata())) for ln in drawn)  # both panels


def test_all_again_is_a_no_op(built):
    """... and reads no run file the build left settled: the build verified its run files at its
    end (the Snakefile's onsuccess), so their folders' verification records hold them."""
    workdir, _, _ = built
    last = max((workdir / run).stat().st_ctime_ns for run in PLAN.runs)  # the build's last run file
    unrecorded = []
    for run in PLAN.runs:
        path = workdir / run
        record = path.parent / io.RECORD
        files = json.loads(record.read_text())["files"] if record.exists() else {}
        if path.name not in files and last - path.stat().st_ctime_ns > (io.SETTLE_S + 1) * 1e9:
            unrecorded.append(run)
    assert unrecorded == [], unrecorded[:3]
    proc = snakemake(workdir, "all", "-n")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "Nothing to be done" in output_of(proc) and job_counts(output_of(proc)) == {}


def test_forced_figure_dry_run_schedules_no_simulation(built):
    workdir, _, _ = built
    proc = snakemake(workdir, "-n", "-f", "fig10")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert job_counts(output_of(proc)) == {"fig10": 1}


def test_deleting_one_run_makes_that_run_and_what_reads_it(built):
    """Only the deleted run is made again (in its job, alone), then the products that read it;
    every other run file stays as it was."""
    workdir, _, _ = built
    victim = next(p for p, o in PLAN.origin.items() if o == ("convergence_map", "ASM_h1-15_hdx8"))
    job = PLAN.placement[victim].job
    assert len(PLAN.jobs()[job].runs) > 1  # it has siblings, which must not be made again
    readers = {n for n, p in PLAN.products.items() if victim in p.inputs}
    assert readers == {"convergence_map"}
    expected = {f"runs_{job}": 1, "all": 1, **{n: 1 for n in readers}}
    untouched = {p: (workdir / p).stat().st_mtime_ns for p in PLAN.runs if p != victim}
    (workdir / victim).unlink()
    dry = snakemake(workdir, "all", "-n", "-p")
    assert job_counts(output_of(dry)) == expected and made_runs(output_of(dry)) == {victim}
    proc = snakemake(workdir, "all", "-j2")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert (workdir / victim).exists() and job_counts(output_of(proc)) == expected
    assert all((workdir / p).stat().st_mtime_ns == t for p, t in untouched.items())
    assert "Nothing to be done" in output_of(snakemake(workdir, "all", "-n"))


def test_adding_an_h_makes_only_the_new_runs_and_what_reads_them(built, tmp_path):
    """One more h in the continuous grid: its eight runs (U0M, ASM, TAK, TAKR, TAKC2 by euler; U0M, ASM,
    TAKC2 by steady) in the two jobs of those integrators, the three products that read the grid at every
    h, the manifest; no other run, and not the figures of fixed h lists. Reverting remakes no run:
    the products that read the extra runs are drawn again without them."""
    workdir, _, _ = built
    more = yaml.safe_load(CI_CONFIG.read_text())
    more["continuous"]["h"] = more["continuous"]["h"] + ["1/12"]  # a list of its own (the YAML anchor is shared)
    plan = pipeline.load(more)
    new = set(plan.runs) - set(PLAN.runs)
    assert len(new) == 8 and {plan.runs[p].h for p in new} == {1 / 12} and set(PLAN.runs) < set(plan.runs)
    readers = {n for n, p in plan.products.items() if set(p.inputs) & new}
    assert readers == {"speed_vs_error", "first_step_slip", "slip_fits"}
    expected = {"runs_continuous_euler": 1, "runs_continuous_steady": 1, "manifest": 1, "all": 1,
                **{n: 1 for n in readers}}
    config = write_config(tmp_path, more)
    dry = snakemake(workdir, "all", "-n", "-p", config=config)
    assert job_counts(output_of(dry)) == expected and made_runs(output_of(dry)) == new, output_of(dry)[-3000:]
    before = {p: (workdir / p).stat().st_mtime_ns for p in PLAN.runs}
    done = snakemake(workdir, "all", "-j2", config=config)
    assert done.returncode == 0 and job_counts(output_of(done)) == expected, output_of(done)[-3000:]
    assert {p: (workdir / p).stat().st_mtime_ns for p in PLAN.runs} == before
    assert "Nothing to be done" in output_of(snakemake(workdir, "all", "-n", config=config))
    back = snakemake(workdir, "all", "-n", "-p")
    assert job_counts(output_of(back)) == {"manifest": 1, "all": 1, **{n: 1 for n in readers}} and not made_runs(output_of(back))
    assert snakemake(workdir, "all", "-j2").returncode == 0
    with pytest.warns(io.StaleRunsWarning, match="left out 8 run file"):  # the extra runs: kept, not read
        assert io.open_runs(workdir / EXP / "runs").sizes["run"] == len(PLAN.runs)


def test_an_equal_config_in_another_order_reruns_nothing(built, tmp_path):
    """The same config dumped with sorted keys, its mappings reversed and the grids' lists
    reversed: the same runs (their paths are keys of their parameters), jobs and options."""
    workdir, _, _ = built

    def flip(value):
        return {k: flip(value[k]) for k in reversed(list(value))} if isinstance(value, dict) else value

    cfg = flip(yaml.safe_load(CI_CONFIG.read_text()))
    for scheme in ("continuous", "eulerian", "lagrangian"):
        for key in ("extensions", "h", "hdx", "integrators"):
            if key in cfg[scheme]:
                cfg[scheme][key] = list(reversed(cfg[scheme][key]))
    config = tmp_path / "sorted.yaml"
    config.write_text(yaml.safe_dump(cfg, sort_keys=True))
    assert config.read_text() != CI_CONFIG.read_text()
    proc = snakemake(workdir, "all", "-n", config=config)
    assert proc.returncode == 0 and "Nothing to be done" in output_of(proc) and job_counts(output_of(proc)) == {}, \
        output_of(proc)[-3000:]


def test_a_second_experiment_leaves_the_first_and_the_committed_results_untouched(built, tmp_path):
    """Another config beside the first (another mu, no lagrangian runs, one U0M column per scheme, one
    figure, one report: 5 runs, 7 products) in the same working directory, with a copy of the paper's
    committed results there too: it writes only its own folder; every file of the others keeps its
    bytes and its time."""
    workdir, _, _ = built
    copy_committed(ROOT / "results" / "paper", workdir / "results" / "paper")
    second = yaml.safe_load(CI_CONFIG.read_text())
    second.update(experiment="ci_mu", reports={"couette": second["reports"]["couette"]},
                  figures={"fig06": {**second["figures"]["fig06"], "h": "1/10"}})
    second["physics"]["mu"] = 1.3
    second["lagrangian"]["enabled"] = False
    for scheme in ("continuous", "eulerian"):
        second[scheme].update(extensions=["U0M"], h=["1/10"])
    before = {name: digests(workdir / "results" / name) for name in ("ci", "paper")}
    proc = snakemake(workdir, "all", "-j2", config=write_config(tmp_path, second))
    assert proc.returncode == 0, output_of(proc)[-3000:]
    plan = pipeline.load(second)
    assert plan.root == "results/ci_mu" and all((workdir / p).exists() for p in plan.outputs())
    assert {name: digests(workdir / "results" / name) for name in ("ci", "paper")} == before
    assert "Nothing to be done" in output_of(snakemake(workdir, "all", "-n"))  # the first is still complete
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", io.StaleRunsWarning)  # the runs of an h added and taken back before
        both = io.open_runs(workdir / "results")
    assert set(both.experiment.values) == {"ci", "ci_mu"} and both.indexes["run"].is_unique
    assert set(both.sel(experiment="ci_mu").mu.values) == {1.3}


def test_a_partial_config_without_a_name_of_its_own_is_refused(tmp_path):
    """A partial config that changes a value but keeps config.yaml's experiment would write over the
    paper's results: refused before any job, in one line naming the first difference."""
    unnamed = tmp_path / "unnamed.yaml"
    unnamed.write_text("physics:\n  mu: 1.0\n")
    proc = snakemake(tmp_path, "all", "-n", config=unnamed, replace=False, timeout=300)
    assert proc.returncode != 0 and "Traceback" not in output_of(proc)
    assert "config error: experiment: 'paper' is the experiment of config.yaml" in output_of(proc) and \
        "physics.mu (1.0 here, 0.744 in config.yaml)" in output_of(proc), output_of(proc)[-2000:]
    assert not (tmp_path / "results").exists()


#: the how-to pages whose fenced blocks a user runs as they stand, in the order a user reads them
HOWTO_PAGES = ("docs/run.md", "docs/runs.md", "docs/experiments.md", "docs/benchmarks.md")


def howto_blocks() -> list:
    """(language, code) of every fenced block of the how-to pages, in order."""
    return [block for page in HOWTO_PAGES
            for block in re.findall(r"^```(\w+)\n(.*?)^```$", (ROOT / page).read_text(), flags=re.S | re.M)]


def _shell(line: str, cwd: Path, **extra) -> subprocess.CompletedProcess:
    """One shell line of a how-to page, with this test's Python for .venv/bin/python and .venv/bin/snakemake."""
    words = shlex.split(line.split("#")[0])
    if words[0] == ".venv/bin/snakemake":
        words = [sys.executable, "-m", "snakemake", *words[1:], "--snakefile", str(ROOT / "Snakefile")]
    elif words[0] == ".venv/bin/python":
        words = [sys.executable, *words[1:]]
    return subprocess.run(words, cwd=cwd, capture_output=True, text=True, timeout=600, **extra)


def test_every_howto_snippet_runs_and_selects_what_it_says(built, tmp_path):
    """The how-to pages' fenced blocks, in order: the command line, the Python API, reading all runs
    (on this config's runs: results/ci, h/dx 6 for 512/15), an experiment of one's own (its dry
    run, from another working directory) and the reproduction check (in a git repository of the
    committed tables, with one number changed) and the seconds per study of the Results."""
    workdir, _, _ = built
    blocks = howto_blocks()
    assert [lang for lang, _ in blocks] == ["sh", "python", "python", "yaml", "sh", "sh", "python"]
    cli, api, runs, config, explore, reproduce, cost = (code for _, code in blocks)

    for line in cli.splitlines():
        proc = _shell(line, tmp_path)
        assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("run        poiseuille / continuous / ASM   model column")
    here = os.getcwd()
    try:
        os.chdir(tmp_path)
        exec(api, {})
    finally:
        os.chdir(here)
    assert (io.read(tmp_path / "my_runs/y.nc").slip == io.read(tmp_path / "my_runs/x.nc").slip).all()

    names = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", io.StaleRunsWarning)  # the runs of an h added and taken back above
        exec(runs.replace('"results/paper/runs"', repr(str(workdir / EXP / "runs"))).replace("512/15", "6"), names)
    grid = {p for p in PLAN.runs if PLAN.origin[p][0] == "grid" and PLAN.runs[p].scheme == "eulerian"
            and PLAN.runs[p].extension == "ASM"}
    assert {str(Path(p).relative_to(workdir)) for p in names["grid"].path.values} == grid
    euler = names["euler"]
    assert sorted(euler.h.values) == sorted(pipeline.number(h, "h") for h in CFG["eulerian"]["h"])  # one per h
    # levels selected by value become scalar coordinates of the selection
    assert set(np.atleast_1d(euler.integrator.values)) == {"euler"} and set(np.atleast_1d(euler.hdx.values)) == {6.0}
    assert set(names["profiles"]) == {f"eulerian_h{io.label(h)}_hdx6" for h in euler.h.values}
    assert all(g.sizes["run"] == 1 and g.u.ndim == 3 for g in names["profiles"].values())
    assert names["one"].attrs["scheme"] == "eulerian" and names["one"].attrs["integrator"] == "euler"

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", io.StaleRunsWarning)
        exec(cost.replace('"results/paper/runs"', repr(str(workdir / EXP / "runs"))), names)
    seconds = names["seconds"].to_series()
    studies = {PLAN.origin[p][0] for p in set(PLAN.outputs()) & set(PLAN.runs)}
    assert set(seconds.index) == studies and (seconds > 0).all(), seconds
    ds = names["ds"]
    assert np.isclose(seconds.sum(), float(ds.wall_time_s.sum() + ds.build_time_s.sum()))

    (tmp_path / "my.yaml").write_text(config)
    dry, real = explore.strip().splitlines()
    assert shlex.split(real.split("#")[0]) == [w.replace("-n", "-j2") for w in shlex.split(dry.split("#")[0])]
    proc = _shell(dry.split("#")[0] + " -p", tmp_path)  # the whole paper at mu = 0.3: its dry run, not its runs
    assert proc.returncode == 0, output_of(proc)[-3000:]
    made = made_runs(output_of(proc))
    paper = pipeline.load(yaml.safe_load((ROOT / "config.yaml").read_text()))
    made_by_all = set(paper.outputs()) & set(paper.runs)  # the on-demand products' runs left out
    assert len(made) == len(made_by_all) and all(p.startswith("results/mu03/runs/") for p in made), (len(made), len(made_by_all))
    mu03 = pipeline.load({**paper.config, "experiment": "mu03", "physics": {**paper.physics, "mu": 0.3}})
    assert {mu03.runs[p].mu for p in made} == {0.3}

    repo = tmp_path / "repo"
    copy_committed(ROOT / "results" / "paper", repo / "results" / "paper",
                   ignore=lambda folder, names: [n for n in names if n.endswith((".png", ".pdf"))])
    env = {**os.environ, "GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@t", "GIT_COMMITTER_NAME": "t",
           "GIT_COMMITTER_EMAIL": "t@t"}
    for args in (["init", "-q"], ["add", "."], ["commit", "-qm", "results"]):
        subprocess.run(["git", *args], cwd=repo, check=True, env=env)
    (status_line, diff_line) = reproduce.strip().splitlines()
    diff_line = diff_line.replace("tools/diff_results.py", str(ROOT / "tools" / "diff_results.py"))
    assert _shell(status_line, repo).stdout == "" and _shell(diff_line, repo).returncode == 0
    table = repo / "results/paper/tables/slip_fits.csv"
    text = table.read_text().splitlines()
    head, row = text[1].split(","), text[2].split(",")
    row[head.index("a")] = repr(float(row[head.index("a")]) * (1 + 1e-6))
    table.write_text("\n".join(text[:2] + [",".join(row)] + text[3:]) + "\n")
    assert _shell(status_line, repo).stdout.strip() == "M results/paper/tables/slip_fits.csv"
    proc = _shell(diff_line, repo)
    assert proc.returncode == 1 and "tables/slip_fits.csv.a: 1 values differ" in proc.stdout, proc.stdout


@pytest.mark.parametrize("case", ["empty", "binary", "a folder", "a repeated row", "NEW a file", "rtol inf",
                                  "rtol nan", "no such rev", "a dangling link"])
def test_diff_results_says_what_it_cannot_compare_in_one_line(tmp_path, case):
    """A table it cannot read, a revision that is not one, a tolerance that hides everything: exit 2
    (1 for a repeated row: a difference), one line naming it, no traceback."""
    tool = ROOT / "tools" / "diff_results.py"
    old, new = tmp_path / "old", tmp_path / "new"
    for folder in (old, new):
        (folder / "tables").mkdir(parents=True)
        shutil.copy(ROOT / "results/paper/tables/slip_fits.csv", folder / "tables")
    table = new / "tables/slip_fits.csv"
    args = [str(old), str(new)]
    if case == "empty":
        table.write_text("")
    elif case == "binary":
        table.write_bytes(bytes(range(256)) * 4)
    elif case == "a folder":
        table.unlink()
        table.mkdir()
    elif case == "a repeated row":
        table.write_text(table.read_text() + table.read_text().splitlines()[-1] + "\n")
    elif case == "NEW a file":
        args = [str(old), str(table)]
    elif case == "a dangling link":  # a table missing from NEW, not OLD without tables
        table.unlink()
        table.symlink_to(tmp_path / "nowhere.csv")
    elif case.startswith("rtol"):
        args = ["--rtol", case.split()[1], *args]
    else:
        args = ["--rev", "nosuchrev", str(ROOT / "results" / "paper")]
    proc = subprocess.run([sys.executable, str(tool), *args], capture_output=True, text=True, timeout=120)
    said = (proc.stdout + proc.stderr).strip()
    # bytes pandas can split into rows are a table that differs (1), else one it cannot read (2)
    assert proc.returncode in ({1} if case in ("a repeated row", "a dangling link") else {1, 2} if case == "binary"
                               else {2}), said
    assert "no table under" not in said, said
    assert "Traceback" not in said, said
    named = {"a repeated row": "repeat a different number of times", "NEW a file": "NEW", "rtol inf": "--rtol", "rtol nan": "--rtol",
             "no such rev": "nosuchrev", "a dangling link": "tables/slip_fits.csv: missing in"}.get(case, "slip_fits.csv")
    assert named in said, said


def test_diff_results_leaves_round_off_near_zero_alone_and_finds_a_moved_number():
    """tools/diff_results.py: a value is compared to rtol x the larger of the two values or of its
    column's largest finite magnitude; an infinite value does not widen the tolerance."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("diff_results", ROOT / "tools" / "diff_results.py")
    diff_results = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(diff_results)
    old = pd.DataFrame({"scheme": ["a", "b", "c"], "slip": [5.6e-19, 0.045, 1e-3]})
    round_off = old.assign(slip=[2.8e-19, 0.045, 1e-3])
    moved = old.assign(slip=[5.6e-19, 0.045, 1e-3 * (1 + 1e-6)])
    assert diff_results.compare(old, round_off, "t", 1e-9) == []
    assert diff_results.compare(old, moved, "t", 1e-9)[0].startswith("t.slip: 1 values differ")
    with_inf = pd.DataFrame({"scheme": ["a", "b"], "x": [np.inf, 1.0]})
    assert diff_results.compare(with_inf, with_inf.assign(x=[np.inf, 1.001]), "t", 1e-9) != []


def test_editing_plot_code_reruns_products_not_simulations(built, tmp_path):
    """A copy of the workflow with a changed plots.py, then a changed theory.py (simulation code)."""
    workdir, _, _ = built
    clone = tmp_path / "clone"
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    clone.mkdir()
    for part in ("Snakefile", "config.yaml"):
        shutil.copy2(ROOT / part, clone / part)
    for part in ("workflow", "sphcore", "examples"):  # examples/: the tiny config's plug-in
        shutil.copytree(ROOT / part, clone / part, ignore=ignore, copy_function=shutil.copy2)
    with open(clone / "sphcore" / "plots.py", "a") as f:
        f.write("\n# an edit to the plotting code\n")
    counts = job_counts(output_of(snakemake(workdir, "all", "-n", snakefile=clone / "Snakefile")))
    assert not any(rule.startswith("runs_") for rule in counts)
    assert all(counts.get(name) == 1 for name in FIGURES + TABLES)
    with open(clone / "sphcore" / "theory.py", "a") as f:
        f.write("\n# an edit to the simulation code\n")
    counts = job_counts(output_of(snakemake(workdir, "all", "-n", snakefile=clone / "Snakefile")))
    assert sum(n for rule, n in counts.items() if rule.startswith("runs_")) == len(PLAN.jobs())


def test_disabled_lagrangian_schedules_no_lagrangian_run(tmp_path):
    off = yaml.safe_load(CI_CONFIG.read_text())
    off["lagrangian"]["enabled"] = False
    plan = pipeline.load(off)
    assert plan.runs and {r.scheme for r in plan.runs.values()} == {"continuous", "eulerian"}
    # the comparisons with lagrangian runs are not made; the list of stability cases loses its lagrangian ones
    assert "lagrangian_claims" not in plan.products and "tak_question" not in plan.products
    assert plan.products["stability"].inputs and "startup" in plan.products
    path = tmp_path / "off.yaml"
    path.write_text(yaml.safe_dump(off))
    proc = snakemake(tmp_path, "all", "-n", config=path, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "/lagrangian/" not in output_of(proc) and "runs_lagrangian" not in output_of(proc)


def test_all_prints_the_run_files_it_makes_and_the_products_without_the_on_demand_ones(tmp_path):
    """One count: the `all` line is Plan.counts, whose number of run files is that of the files the
    run jobs write (each once), and whose products leave out the one made on demand (and its runs)."""
    cfg = yaml.safe_load(CI_CONFIG.read_text())
    cfg["reports"]["couette"]["on_demand"] = True
    plan = pipeline.load(cfg)
    runs, products = plan.made_by_all()
    assert len(products) == len(plan.products) - 1 and len(runs) < len(plan.runs)
    path = tmp_path / "on_demand.yaml"
    path.write_text(yaml.safe_dump(cfg))
    proc = snakemake(tmp_path, "all", "-n", "-p", config=path, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert f"all: {plan.counts()} in {EXP}" in output_of(proc)
    assert plan.counts().startswith(f"{len(runs)} run files and {len(products)} figures, tables and reports (couette "
                                    f"on demand: {len(plan.runs) - len(runs)} run files more)")
    assert made_runs(output_of(proc)) == set(runs)


def test_the_report_has_every_figure_and_no_rst_error(built):
    """`snakemake --report`: one HTML file with every figure and its caption, no docutils system
    message (a caption's |u - u*| read as a substitution), and a front page on the paper's
    question, with the job graph on a page of its own (the landing page shows the metadata)."""
    workdir, _, _ = built
    report = workdir / f"{EXP}/report.html"
    proc = snakemake(workdir, "--report", str(report))
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert not re.search(r"ERROR/\d|WARNING/\d|SEVERE/\d|Docutils System Messages|system-message",
                         output_of(proc) + report.read_text(errors="replace")), output_of(proc)[-3000:]
    html = report.read_text(errors="replace")
    assert report.stat().st_size > 100_000
    for name in FIGURES:
        assert f"{name}.png" in html
    for phrase in ("eq. (10)", "eq. (32)", "Fig. 17", "no-slip", "h/dx"):
        assert phrase in html, phrase
    metadata = re.search(r"var metadata = (\{.*?\});", html)
    assert metadata and json.loads(metadata.group(1)), "no landing-page metadata: the job graph would fill it"


def test_lint_passes():
    proc = subprocess.run([sys.executable, "-m", "snakemake", "--lint"], cwd=ROOT, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "Congratulations" in output_of(proc)


@pytest.mark.parametrize("edit, key", [
    (lambda c: c["continuous"]["h"].__setitem__(0, -1), "continuous.h[0]"),
    (lambda c: c["reports"]["stability"]["cases"]["plug"].__setitem__("tol", -1), "reports.stability.plug.tol"),
    (lambda c: c["reports"]["startup"]["cases"].__setitem__("x_{", {"scheme": "eulerian", "extension": "ASM",
                                                                      "h": "1/10", "hdx": 6}), "reports.startup.x_{"),
])
def test_bad_config_fails_before_any_job_naming_the_key(edit, key, tmp_path):
    bad = yaml.safe_load(CI_CONFIG.read_text())
    edit(bad)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(bad))
    proc = snakemake(tmp_path, "all", "-j2", config=path, timeout=120)
    assert proc.returncode != 0 and "Traceback" not in output_of(proc)
    assert f"config error: {key}" in output_of(proc), output_of(proc)[-2000:]
    assert not (tmp_path / "results").exists()  # no job ran




def test_conda_env_pins_are_the_requirements():
    """`--sdm conda` runs every rule in workflow/envs/sphcore.yaml (the Snakefile then calls its
    python): the same direct pins as requirements.txt."""
    env = yaml.safe_load((ROOT / "workflow/envs/sphcore.yaml").read_text())
    pins = next(d["pip"] for d in env["dependencies"] if isinstance(d, dict))
    reqs = [line.strip() for line in (ROOT / "requirements.txt").read_text().splitlines()
            if line.strip() and not line.startswith("#")]
    assert sorted(pins) == sorted(reqs)
    rules = "".join(p.read_text() for p in (ROOT / "workflow/rules").glob("*.smk"))
    assert rules.count('"../envs/sphcore.yaml"') == rules.count("shell:") + rules.count("script:")
