"""Run files pass the IOOS compliance checker's CF-1.10 test with no error, warning or note
(docs/data.md), for every scheme and model.

The checker is not in the project's lock (its dependencies would pin ours): it lives in a venv of
its own, found at $SPHCORE_CF_CHECKER, on PATH, or at /tmp/ccvenv/bin/compliance-checker
(`.ci/run` installs it and exports SPHCORE_CF_CHECKER). Without it these tests are skipped.
"""
import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

import sphcore
from sphcore import RunParams, io

#: one run file of each scheme, model and integrator kind (tiny runs)
CASES = {
    "continuous_euler": dict(scheme="continuous", extension="ASM", h=0.1, hdx=2),
    "continuous_steady": dict(scheme="continuous", extension="U0M", h=0.1, hdx=2, integrator="steady"),
    "eulerian_euler": dict(scheme="eulerian", extension="TAK", h=0.1, hdx=2, snapshot_times=(0.01,)),
    "eulerian_steady": dict(scheme="eulerian", extension="ADAMI", h=0.1, hdx=2, integrator="steady"),
    "lagrangian_rows": dict(scheme="lagrangian", model="rows", extension="TAK", h=0.1, hdx=2, L1=0.2, t_max=0.02),
    "lagrangian_particles": dict(scheme="lagrangian", model="particles", extension="ASM", h=0.1, hdx=2, L1=0.2,
                                 t_max=0.02),
    "lagrangian_jittered": dict(scheme="lagrangian", model="particles", extension="U0M", h=0.1, hdx=2, L1=0.3,
                                t_max=0.02, jitter=0.2, seed=3),
    "lagrangian_wcsph": dict(scheme="lagrangian", model="wcsph", extension="ADAMI", h=0.1, hdx=2, L1=0.3,
                             t_max=0.02, jitter=0.2, seed=3),
    "lagrangian_wcsph_diverged": dict(scheme="lagrangian", model="wcsph", extension="U0M", h=0.1, hdx=2, L1=0.3,
                                      t_max=0.5, c_sound_factor=40.0, c_visc=1.0, cfl=1.0),
}


def checker() -> str | None:
    for candidate in (os.environ.get("SPHCORE_CF_CHECKER"), shutil.which("compliance-checker"),
                      "/tmp/ccvenv/bin/compliance-checker"):
        if candidate and Path(candidate).is_file() and os.access(candidate, os.X_OK):
            return candidate
    return None


CHECKER = checker()
pytestmark = pytest.mark.skipif(
    CHECKER is None, reason="the IOOS compliance checker is not installed: set SPHCORE_CF_CHECKER, or "
                            "`python3 -m venv /tmp/ccvenv && /tmp/ccvenv/bin/pip install compliance-checker`")


def check(paths) -> dict:
    """{file name: (scored, possible, issues)} of the CF-1.10 test at the strict criteria
    (errors, warnings and notes alike)."""
    out = Path(paths[0]).parent / "cf.json"
    proc = subprocess.run([CHECKER, "--test=cf:1.10", "--criteria=strict", "--format=json_new", "-o", str(out),
                           *map(str, paths)], capture_output=True, text=True, timeout=300)
    assert out.exists(), proc.stdout + proc.stderr
    report = {}
    for name, tests in json.loads(out.read_text()).items():
        cf = tests["cf:1.10"]
        issues = [f"{x['name']}: {'; '.join(x['msgs'])}" for level in ("high", "medium", "low")
                  for x in cf.get(f"{level}_priorities", []) if x["value"][0] != x["value"][1]]
        report[Path(name).name] = (cf["scored_points"], cf["possible_points"], issues)
    return report


@pytest.fixture(scope="module")
def run_files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cf")
    return [io.write(sphcore.run(RunParams(**kw)), folder / f"{name}.nc") for name, kw in CASES.items()]


@pytest.mark.slow
def test_every_scheme_and_model_passes_cf_1_10(run_files):
    report = check(run_files)
    assert sorted(report) == sorted(f"{name}.nc" for name in CASES)
    for name, (scored, possible, issues) in report.items():
        assert issues == [] and scored == possible, (name, issues)


@pytest.mark.slow
def test_the_checker_does_flag_a_bad_unit(run_files, tmp_path):
    """The test above would pass vacuously if the checker found nothing: it finds a unit UDUNITS lacks."""
    import netCDF4

    bad = tmp_path / "bad.nc"
    shutil.copy(run_files[0], bad)
    with netCDF4.Dataset(bad, "a") as nc:
        nc.variables["peak_memory_mb"].units = "Mibyte"
    (_, _, issues), = check([bad]).values()
    assert any("Mibyte" in issue for issue in issues), issues
