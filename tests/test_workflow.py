"""The Snakemake pipeline (SPEC section 10) on the tiny config tests/config.ci.yaml.

One module-scoped build runs the whole DAG (`snakemake -j2 all`) in a
temporary working directory; the other tests inspect it, dry-run it, delete a
run, and check config validation, the report and the linter.
"""
import copy
import re
import shutil
import subprocess
import sys
import time
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
import yaml

from sphcore import analysis, io

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
CI_CONFIG = ROOT / "tests" / "config.ci.yaml"
DAG_BUDGET_S = 180  # the whole DAG on 2 cores
FIGURES = [f"fig{n:02d}" for n in range(6, 18)]
TABLES = ["laplacian_boundary", "first_step_slip", "slip_fits"]
SPEC_ATTRS = ("scene scheme extension kernel integrator stop_reason dt_bound h hdx hdx_requested dx gradp mu "
              "rho tol t_max c_visc sphcore_version git_commit numba_version created history Conventions").split()


def snakemake(workdir, *args, config=CI_CONFIG, snakefile=ROOT / "Snakefile", timeout=DAG_BUDGET_S):
    """Run snakemake on `workdir` (the config last: --configfile takes several values)."""
    cmd = [sys.executable, "-m", "snakemake", *args, "--snakefile", str(snakefile), "--directory", str(workdir)]
    if config is not None:
        cmd += ["--configfile", str(config)]
    return subprocess.run(cmd, cwd=workdir, capture_output=True, text=True, timeout=timeout)


def _out(proc) -> str:
    return proc.stdout + proc.stderr


def job_counts(output: str) -> dict:
    """{rule: count} from the 'Job stats' table of a (dry-)run; {} when nothing is to be done."""
    counts = {}
    lines = output.splitlines()
    for i, line in enumerate(lines):
        if line.startswith("Job stats"):
            for row in lines[i + 3:]:
                parts = row.split()
                if len(parts) != 2 or parts[0] == "total":
                    break
                counts[parts[0]] = int(parts[1])
            break
    return counts


def frac_label(text) -> str:
    """'1/15' -> '1-15', 6 -> '6' (independent of workflow/rules/common.smk)."""
    return str(text).replace("/", "-")


REPORT_FIGURES = ["speed_vs_error", "startup", "couette", "tak_question"]
REPORT_TABLES = ["speed_vs_error", "stability", "startup", "couette", "tak_question"]


def expected_cases(cfg) -> set:
    """The report case files of the CI config (workflow/rules/reports.smk names them)."""
    rep = cfg["reports"]
    out = {f"stability/{name}" for name in rep["stability"]["cases"]}
    lim = rep["stability"]["dt_limit"]
    out |= {f"stability/dt{f}_{lim['scheme']}_{e}" for e in lim["extensions"] for f in ("0.9", "1.1")}
    for group in ("startup", "couette"):
        out |= {f"{group}/{b['scheme']}_{e}_h{frac_label(h)}" for b in rep[group]["runs"]
                for e in b["extensions"] for h in b["h"]}
    tq = rep["tak_question"]
    for e in tq["extensions"]:
        for h in tq["h"]:
            out |= {f"tak/eulerian_{e}_h{frac_label(h)}_hdx{frac_label(x)}" for x in tq["eulerian_hdx"]}
            out |= {f"tak/rows_{e}_h{frac_label(h)}_hdx{frac_label(x)}" for x in tq["lagrangian_hdx"]}
        out |= {f"tak/particles_{e}_h{frac_label(h)}_hdx2" for h in tq["particles_h"]}
    return {f"results/runs/cases/{c}.nc" for c in out}


def expected_runs(cfg) -> set:
    """The run files the CI config implies: the grids plus what figures and tables select."""
    runs = set()
    scene = cfg["physics"]["scene"]
    default = {"continuous": "euler", "eulerian": "euler", "lagrangian": "leapfrog"}

    def add(scheme, ext, h, hdx, integ=None):
        runs.add(f"results/runs/{scene}/{scheme}/{ext}/{integ or default[scheme]}/"
                 f"h{frac_label(h)}_hdx{frac_label(hdx)}.nc")

    for scheme in ("continuous", "eulerian", "lagrangian"):
        grid = cfg[scheme]
        if not grid.get("enabled", True):
            continue
        for ext in grid["extensions"]:
            for h in grid["h"]:
                for hdx in grid["hdx"]:
                    for integ in grid.get("integrators", [default[scheme]]):
                        # uncapped Takeda is singular on the continuous wall node: no steady solve
                        if not (scheme == "continuous" and ext in ("TAK", "TAKR") and integ == "steady"):
                            add(scheme, ext, h, hdx, integ)
    for name, fig in cfg["figures"].items():
        for panel in fig.get("panels", [fig]):
            if not cfg[panel["scheme"]].get("enabled", True):
                continue
            for ext in panel.get("extensions", [panel.get("extension")]):
                for h in panel["h"] if isinstance(panel["h"], list) else [panel["h"]]:
                    add(panel["scheme"], ext, h, panel["hdx"], panel.get("integrator"))
    return runs


@pytest.fixture(scope="module")
def cfg():
    return yaml.safe_load(CI_CONFIG.read_text())


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    workdir = tmp_path_factory.mktemp("pipeline")
    t0 = time.perf_counter()
    proc = snakemake(workdir, "all", "-j2")
    elapsed = time.perf_counter() - t0
    assert proc.returncode == 0, proc.stderr[-4000:]
    return workdir, elapsed


def test_whole_dag_runs_within_budget(built):
    _, elapsed = built
    assert elapsed < DAG_BUDGET_S, f"snakemake -j2 all took {elapsed:.0f} s"


def test_every_expected_output_exists_and_opens(built, cfg):
    from PIL import Image

    workdir, _ = built
    for name in FIGURES:
        pdf, png = workdir / f"results/figures/{name}.pdf", workdir / f"results/figures/{name}.png"
        assert pdf.stat().st_size > 1000 and pdf.read_bytes().startswith(b"%PDF")
        assert re.search(rb"git [0-9a-f]{7,40}|git unknown", pdf.read_bytes())
        with Image.open(png) as image:
            image.load()
            assert image.size[0] > 300 and image.size[1] > 200
            assert re.fullmatch(r"git ([0-9a-f]{40}|unknown)( \(dirty\))?", image.info["Description"])
        assert (workdir / f"results/logs/figures/{name}.log").exists()
    for name in TABLES:
        csv, md = workdir / f"results/tables/{name}.csv", workdir / f"results/tables/{name}.md"
        assert csv.read_text().startswith("# made by sphcore ")
        assert md.read_text().startswith("<!-- made by sphcore ")
        assert len(analysis.read_table(csv)) > 0
    made = {p.relative_to(workdir).as_posix() for p in (workdir / "results/runs").rglob("*.nc")}
    assert {p for p in made if "/cases/" not in p} == expected_runs(cfg)
    assert {p for p in made if "/cases/" in p} == expected_cases(cfg)
    for name in REPORT_FIGURES:
        with Image.open(workdir / f"results/reports/{name}.png") as image:
            image.load()
            assert re.fullmatch(r"git ([0-9a-f]{40}|unknown)( \(dirty\))?", image.info["Description"])
        assert (workdir / f"results/reports/{name}.pdf").read_bytes().startswith(b"%PDF")
    for name in REPORT_TABLES:
        assert (workdir / f"results/reports/{name}.csv").read_text().startswith("# made by sphcore ")


def test_every_run_file_meets_the_data_contract(built, cfg):
    workdir, _ = built
    paths = sorted(p for p in (workdir / "results/runs").rglob("*.nc") if "cases" not in p.parts)
    assert paths
    for path in paths:
        ds = io.read(path)  # raises if a SPEC-8 name is missing
        for name, var in ds.variables.items():
            assert var.attrs.get("units") and var.attrs.get("long_name"), (path, name)
            if np.issubdtype(var.dtype, np.floating):
                assert not np.isnan(var.values).any(), (path, name)
        missing = [a for a in SPEC_ATTRS if a not in ds.attrs]
        assert not missing, (path, missing)
        assert ds.attrs["stop_reason"] in ("converged", "first_step_only"), path
        assert ds.attrs["gradp"] == cfg["physics"]["gradp"] and ds.attrs["mu"] == cfg["physics"]["mu"]
        scene, scheme, ext, integ = path.relative_to(workdir / "results/runs").parts[:4]
        assert (ds.attrs["scene"], ds.attrs["scheme"], ds.attrs["extension"], ds.attrs["integrator"]) == \
            (scene, scheme, ext, integ)
        h, hdx = re.fullmatch(r"h(.+)_hdx(.+)\.nc", path.name).groups()
        assert float(ds["h"]) == pytest.approx(float(Fraction(h.replace("-", "/"))), rel=1e-12)
        assert ds.attrs["hdx_requested"] == pytest.approx(float(Fraction(hdx.replace("-", "/"))), rel=1e-12)
        rel = path.relative_to(workdir / "results/runs").with_suffix("")
        assert (workdir / "results/benchmarks/runs" / rel.with_suffix(".tsv")).exists()
        assert "sphcore run" in (workdir / "results/logs/runs" / rel.with_suffix(".log")).read_text()


def test_report_cases_meet_the_contract_and_the_stability_table_holds(built, cfg):
    workdir, _ = built
    for path in sorted((workdir / "results/runs/cases").rglob("*.nc")):
        ds = io.read(path)
        for name, var in ds.variables.items():
            if np.issubdtype(var.dtype, np.floating):
                assert not np.isnan(var.values).any(), (path, name)
    table = analysis.read_table(workdir / "results/reports/stability.csv")
    assert len(table) == len([c for c in expected_cases(cfg) if "/stability/" in c])
    assert (table["ok"] == 1).all(), table[table["ok"] == 0][["case", "outcome", "expected"]]
    assert "diverged" in set(table["outcome"]) and table["any_nan"].sum() == 0
    plug = table[table["case"] == "plug"].iloc[0]
    assert plug["measured"] == pytest.approx(plug["theory"], rel=1e-9)  # eq. (14), the 1/h^2 term
    speed = analysis.read_table(workdir / "results/reports/speed_vs_error.csv")
    assert len(speed) == len(expected_runs(cfg)) and not speed[["wall_time_s", "bench_s", "max_rss_mb"]].isna().any().any()


def test_killed_pipeline_completes_with_rerun_incomplete(built, tmp_path):
    """SIGKILL the whole snakemake process group while a run is in flight: no run file is left
    half-written, and `snakemake --unlock; snakemake all --rerun-incomplete` then completes (issue 6)."""
    import os
    import signal

    workdir, _ = built
    victims = sorted((workdir / "results/runs/poiseuille/eulerian").rglob("*.nc"))
    for path in victims:
        path.unlink()
    cmd = [sys.executable, "-m", "snakemake", "all", "-j1", "--snakefile", str(ROOT / "Snakefile"),
           "--directory", str(workdir), "--configfile", str(CI_CONFIG)]
    proc = subprocess.Popen(cmd, cwd=workdir, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)
    deadline = time.time() + 120
    try:
        for line in proc.stdout:  # wait until a simulate job has started
            if "rule simulate:" in line or time.time() > deadline:
                break
        time.sleep(1.0)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    for path in victims:  # none half-written: each is either absent or a complete, readable file
        if path.exists():
            io.read(path)
    # a SIGKILLed snakemake cannot remove its lock: --unlock first (README, "A killed run")
    assert snakemake(workdir, "--unlock").returncode == 0
    done = snakemake(workdir, "all", "-j2", "--rerun-incomplete")
    assert done.returncode == 0, done.stderr[-3000:]
    assert all(p.exists() for p in victims)
    assert "Nothing to be done" in _out(snakemake(workdir, "all", "-n"))


def test_all_again_is_a_no_op(built):
    workdir, _ = built
    proc = snakemake(workdir, "all", "-n")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "Nothing to be done" in proc.stdout + proc.stderr
    assert job_counts(proc.stdout + proc.stderr) == {}


def test_forced_figure_dry_run_schedules_no_simulation(built):
    workdir, _ = built
    proc = snakemake(workdir, "-n", "-f", "fig10")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert job_counts(proc.stdout + proc.stderr) == {"fig10": 1}


def test_slip_fits_table_one_row_per_scheme_and_extension(built, cfg):
    workdir, _ = built
    table = analysis.read_table(workdir / "results/tables/slip_fits.csv")
    rows = set(zip(table.scheme, table.extension))
    schemes = [s for s in cfg["tables"]["slip_fits"]["hdx"] if cfg[s].get("enabled", True)]
    wanted = {(s, e) for s in schemes for e in cfg["tables"]["slip_fits"]["extensions"]
              if e in cfg[s]["extensions"]} - {("continuous", "TAK")}  # TAK: first step only
    assert rows == wanted and len(table) == len(rows)
    assert {"a", "b", "r2", "h_min", "h_max", "h_range", "a_over_eq32"} <= set(table.columns)
    asm = table[(table.extension == "ASM") & (table.scheme != "lagrangian")]
    assert len(asm) == 2 and np.all(np.abs(asm.a_over_eq32 - 1) < 0.02)  # eq. (32) at gradp -4, mu 1.1
    assert table[table.extension == "ASM"].a_over_eq32.notna().all()
    assert np.all(table[table.extension != "ASM"].a_over_eq32.isna())
    assert np.allclose(table.h_min, 1 / 15) and np.allclose(table.h_max, 1 / 10)


def test_deleting_one_run_reruns_it_and_only_what_uses_it(built):
    workdir, _ = built
    victim = workdir / "results/runs/poiseuille/continuous/ASM/euler/h1-15_hdx6.nc"
    victim.unlink()
    proc = snakemake(workdir, "all", "-n")
    expected = {"simulate": 1, "fig10": 1, "fig12": 1, "fig13": 1, "fig14": 1,
                "first_step_slip": 1, "slip_fits": 1, "speed_vs_error": 1, "all": 1}
    assert job_counts(proc.stdout + proc.stderr) == expected
    proc = snakemake(workdir, "all", "-j2")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert victim.exists()
    assert job_counts(proc.stdout + proc.stderr) == expected
    assert "Nothing to be done" in _out(snakemake(workdir, "all", "-n"))


def test_editing_plot_code_reruns_figures_not_simulations(built, tmp_path):
    """A copy of the workflow with a changed plots.py, then a changed theory.py (simulation code)."""
    workdir, _ = built
    clone = tmp_path / "clone"
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    clone.mkdir()
    for part in ("Snakefile", "config.yaml"):
        shutil.copy2(ROOT / part, clone / part)
    for part in ("workflow", "sphcore"):
        shutil.copytree(ROOT / part, clone / part, ignore=ignore, copy_function=shutil.copy2)
    with open(clone / "sphcore" / "plots.py", "a") as f:
        f.write("\n# an edit to the plotting code\n")
    counts = job_counts(_out(snakemake(workdir, "all", "-n", snakefile=clone / "Snakefile")))
    assert "simulate" not in counts
    assert all(counts.get(name) == 1 for name in FIGURES)
    with open(clone / "sphcore" / "theory.py", "a") as f:
        f.write("\n# an edit to the simulation code\n")
    counts = job_counts(_out(snakemake(workdir, "all", "-n", snakefile=clone / "Snakefile")))
    runs = list((workdir / "results/runs").rglob("*.nc"))
    assert counts.get("simulate") == len([p for p in runs if "cases" not in p.parts])
    assert counts.get("simulate_case") == len([p for p in runs if "cases" in p.parts])


def test_disabled_lagrangian_schedules_no_lagrangian_run(cfg, tmp_path):
    off = copy.deepcopy(cfg)
    off["lagrangian"]["enabled"] = False
    path = tmp_path / "off.yaml"
    path.write_text(yaml.safe_dump(off))
    proc = snakemake(tmp_path, "all", "-n", config=path, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    counts = job_counts(_out(proc))
    assert counts["simulate"] == len(expected_runs(off)) < len(expected_runs(cfg))
    assert "/lagrangian/" not in _out(proc)


def test_report_puts_every_figure_with_its_caption_in_one_html_file(built):
    workdir, _ = built
    report = workdir / "results/report.html"
    proc = snakemake(workdir, "--report", str(report))
    assert proc.returncode == 0, proc.stderr[-2000:]
    html = report.read_text(errors="replace")
    assert report.stat().st_size > 100_000
    for name in FIGURES:
        assert f"{name}.png" in html
    for phrase in ("eq. (10)", "eq. (32)", "Fig. 17"):
        assert phrase in html


def test_lint_passes():
    proc = subprocess.run([sys.executable, "-m", "snakemake", "--lint"], cwd=ROOT, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "Congratulations" in proc.stdout + proc.stderr


def _bad(cfg, edit):
    bad = copy.deepcopy(cfg)
    edit(bad)
    return bad


BAD = {
    "negative h": (lambda c: c["continuous"]["h"].__setitem__(0, -1), "continuous.h[0]"),
    "unknown extension": (lambda c: c["eulerian"].__setitem__("extensions", ["XYZ"]), "eulerian.extensions[0]"),
    "hdx below 1": (lambda c: c["eulerian"].__setitem__("hdx", [0.5]), "eulerian.hdx[0]"),
    "missing key": (lambda c: c["physics"].pop("mu"), "physics.mu"),
    "string for a number": (lambda c: c["physics"].__setitem__("gradp", "steep"), "physics.gradp"),
    "h too large as a fraction": (lambda c: c["figures"]["fig06"].__setitem__("h", "2/3"), "figures.fig06.h"),
    "unknown key": (lambda c: c["physics"].__setitem__("gradP", -1.0), "physics.gradP"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_config_fails_before_any_job_naming_the_key(case, cfg, tmp_path):
    edit, key = BAD[case]
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(_bad(cfg, edit)))
    proc = snakemake(tmp_path, "all", "-j2", config=path, timeout=120)
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0
    assert f"config error: {key}" in out, out[-2000:]
    assert not (tmp_path / "results").exists()  # no job ran


def test_conda_env_pins_are_the_requirements():
    env = yaml.safe_load((ROOT / "workflow/envs/sphcore.yaml").read_text())
    pins = next(d["pip"] for d in env["dependencies"] if isinstance(d, dict))
    reqs = [line.strip() for line in (ROOT / "requirements.txt").read_text().splitlines()
            if line.strip() and not line.startswith("#")]
    assert sorted(pins) == sorted(reqs)


def test_slurm_profile_uses_the_executor_plugin():
    prof = yaml.safe_load((ROOT / "profiles/slurm/config.yaml").read_text())
    assert prof["executor"] == "slurm"
    assert "default-resources" in prof and "set-threads" in prof

