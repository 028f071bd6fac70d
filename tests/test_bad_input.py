"""Bad input campaign: every bad input gets one clear line naming it, a non-zero exit where a
process is involved, and leaves no output file behind.

Cases: the CLI (`python -m sphcore run/inspect`, run in-process through `cli.main`), the Python
API (`RunParams`, `io.read`, `open_runs`), run files damaged or edited for every reader and the
pipeline's check, and (here and in tests/test_workflow.py's config section) the pipeline config.
"""
import contextlib
import dataclasses
import decimal
import io as text_io
import os
import pathlib
import shutil
import stat
import subprocess
from fractions import Fraction

import netCDF4
import numpy as np
import pytest

import sphcore
from sphcore import ParameterError, RunParams, cli, io, pipeline
from sphcore import params as params_module
from conftest import fake_result  # tests/ is on sys.path (pytest imports conftest.py from there)

GOOD = {"--scheme": "eulerian", "--extension": "ASM", "--h": "1/10", "--hdx": "2"}
PARTICLES = {"--scheme": "lagrangian", "--model": "particles"}
WCSPH = {"--scheme": "lagrangian", "--model": "wcsph"}
ROWS = {"--scheme": "lagrangian", "--model": "rows"}

# (id, changes to GOOD (None deletes), words the one-line message must contain)
CLI_CASES = [
    ("unknown scheme", {"--scheme": "sph3d"}, ["--scheme", "sph3d"]),
    ("unknown extension", {"--extension": "XYZ"}, ["--extension", "XYZ"]),
    ("unknown scene", {"--scene": "tunnel"}, ["--scene", "tunnel"]),
    ("unknown integrator", {"--integrator": "rk4"}, ["--integrator", "rk4"]),
    ("integrator of another scheme", {"--integrator": "leapfrog"}, ["--integrator", "leapfrog"]),
    ("steady for the singular continuous TAK", {"--scheme": "continuous", "--extension": "TAK",
                                                "--integrator": "steady"}, ["--integrator", "steady"]),
    ("unknown kernel", {"--kernel": "cubic"}, ["--kernel", "cubic"]),
    ("unknown model", {"--model": "fluid"}, ["--model", "fluid"]),
    ("unknown stability estimate", {"--stability-estimate": "guess"}, ["--stability-estimate"]),
    ("h zero", {"--h": "0"}, ["--h", "0"]),
    ("h negative", {"--h": "-1/20"}, ["--h", "-0.05"]),
    ("h half", {"--h": "0.5"}, ["--h", "0.5"]),
    ("h not a number", {"--h": "small"}, ["--h", "small"]),
    ("h division by zero", {"--h": "1/0"}, ["--h", "1/0"]),
    ("h NaN", {"--h": "nan"}, ["--h", "nan"]),
    ("hdx below one", {"--hdx": "0.5"}, ["--hdx", "0.5"]),
    ("hdx gives fewer than 8 cells", {"--h": "0.3", "--hdx": "2"}, ["--hdx", "7"]),
    ("hdx infinite", {"--hdx": "inf"}, ["--hdx", "inf"]),
    ("tol zero", {"--tol": "0"}, ["--tol", "0"]),
    ("tol negative", {"--tol": "-0.1"}, ["--tol", "-0.1"]),
    ("wall volume 1e308, implicit", {"--extension": "U0M", "--wall-volume": "1e308", "--integrator": "implicit"},
     ["--wall-volume", "1e+308"]),
    ("wall volume 1e-9", {"--extension": "U0M", "--wall-volume": "1e-9"}, ["--wall-volume", "1e-09"]),
    ("tol the default above a tiny gradp", {"--gradp": "-1e-5", "--mu": "0.01"}, ["--tol", "0.1", "1e-05"]),
    ("tol equal to |gradp|", {"--gradp": "-0.5", "--tol": "0.5"}, ["--tol", "0.5"]),
    ("tol above |gradp| for wcsph", {**WCSPH, "--gradp": "-1e-3"}, ["--tol", "0.001"]),
    ("t_max zero", {"--t-max": "0"}, ["--t-max", "0"]),
    ("t_max infinite", {"--t-max": "inf"}, ["--t-max", "inf"]),
    ("mu zero", {"--mu": "0"}, ["--mu", "0"]),
    ("rho negative", {"--rho": "-1"}, ["--rho", "-1"]),
    ("gradp NaN", {"--gradp": "NaN"}, ["--gradp", "NaN"]),
    ("threads zero", {"--threads": "0"}, ["--threads", "0"]),
    ("threads not an integer", {"--threads": "1.5"}, ["--threads", "1.5"]),
    ("wall layers zero", {"--wall-layers": "0"}, ["--wall-layers", "0"]),
    ("support too small", {"--support": "0.5"}, ["--support", "0.5"]),
    ("1D kernel for the 2D scheme", {"--scheme": "lagrangian", "--kernel-dim": "1"}, ["--kernel-dim", "1"]),
    ("L1 negative", {"--L1": "-1", "--scheme": "lagrangian"}, ["--L1", "-1"]),
    ("snapshot after t_max", {"--t-max": "0.1", "--snapshot-times": "0.2"}, ["--snapshot-times"]),
    ("missing h", {"--h": None}, ["--h"]),
    ("unknown flag", {"--speed": "9"}, ["--speed"]),
    # numbers past the float range, or that overflow the run's own numbers (time steps, velocity scale)
    ("t_max of 1e300 s", {"--t-max": "1e300"}, ["--t-max", "time steps"]),
    ("c_visc of 1e-300", {"--c-visc": "1e-300"}, ["--c-visc", "time steps"]),
    ("c_force of 1e-300", {"--c-force": "1e-300"}, ["--c-force", "time steps"]),
    ("mu of 1e300", {"--mu": "1e300"}, ["--mu", "time steps"]),
    ("rho of 1e-300", {"--rho": "1e-300"}, ["--rho", "time steps"]),
    ("gradp of 1e308", {"--gradp": "1e308"}, ["--gradp", "overflows"]),
    ("hdx of 1e308", {"--hdx": "1e308"}, ["--hdx", "cells"]),
    ("a 400-digit fraction", {"--h": "1" * 400 + "/3"}, ["--h", "finite", "404 characters"]),
    ("dt_factor of 1e-300 (found with the operator bound)", {"--extension": "TAK", "--dt-factor": "1e-300"},
     ["--dt-factor", "time steps"]),
    # sizes past this machine's memory (params.estimate)
    ("h of 1e-8", {"--h": "1e-8"}, ["--h"]),
    ("hdx of 1e6", {"--hdx": "1e6"}, ["--hdx", "GiB", "band entries"]),
    ("L1 of 1e6", {"--scheme": "lagrangian", "--L1": "1e6"}, ["--L1", "GiB", "particles"]),
    ("a billion wall layers", {"--extension": "U0M", "--wall-layers": "1000000000"}, ["--wall-layers", "GiB"]),
    # the rest
    ("ASM wall layers beyond the fluid, rows", {"--scheme": "lagrangian", "--model": "rows", "--wall-layers": "100"},
     ["--wall-layers", "100", "at most 20"]),
    ("ASM wall layers beyond the fluid, particles", {"--scheme": "lagrangian", "--model": "particles",
                                                     "--wall-layers": "100"}, ["--wall-layers", "at most 20"]),
    ("L1 below dx", {"--scheme": "lagrangian", "--L1": "0.01"}, ["--L1", "dx = 0.05"]),
    ("kernel_dim not an integer", {"--kernel-dim": "2.0"}, ["--kernel-dim", "2.0"]),
    ("snapshot time not a number", {"--snapshot-times": "0.1,abc"}, ["--snapshot-times", "abc"]),
    # numbers a model cannot compute: refused before any work, naming the parameter (wcsph.check)
    ("wcsph: c_sound_factor 1e-300, c0^2 underflows", {**WCSPH, "--c-sound-factor": "1e-300"},
     ["--c-sound-factor", "c0^2 = 0"]),
    ("wcsph: c_sound_factor 1e308, c0^2 overflows", {**WCSPH, "--c-sound-factor": "1e308"},
     ["--c-sound-factor", "c0^2 = inf"]),
    ("wcsph: background pressure 1e200", {**WCSPH, "--background-pressure": "1e200"},
     ["--background-pressure", "rounds"]),
    ("wcsph: background pressure 1e200, summation density", {**WCSPH, "--background-pressure": "1e200",
                                                              "--density": "summation"},
     ["--background-pressure", "rounds"]),
    ("wcsph: couette u_top 1e300", {**WCSPH, "--scene": "couette", "--u-top": "1e300"}, ["--u-top", "overflows"]),
    ("couette u_top 1e300 (velocities squared overflow)", {"--scene": "couette", "--u-top": "1e300"},
     ["--u-top", "overflows"]),
    # every bound that sets dt goes through the step budget, naming the parameter that made dt small
    ("particles: a gap of 1e-12 for TAK (the operator bound, before the build)",
     {**PARTICLES, "--extension": "TAK", "--gap": "1e-12", "--t-max": "0.05"}, ["--gap", "years", "30 days"]),
    ("particles: a gap of 1e-300 for TAK", {**PARTICLES, "--extension": "TAK", "--gap": "1e-300"},
     ["--gap", "time steps"]),
    ("wcsph: cfl of 1e-300", {**WCSPH, "--cfl": "1e-300"}, ["--cfl", "time steps"]),
    ("dt_factor of 1e-6 on a fine grid (past the time budget, found with the operator bound)",
     {"--extension": "TAK", "--h": "1/60", "--hdx": "20", "--dt-factor": "1e-6"}, ["--dt-factor", "30 days"]),
    ("L1 of 1e300 (a count of 300 digits)", {**PARTICLES, "--L1": "1e300"}, ["--L1", "GiB", "4e+302 particles"]),
    # options a run would ignore or change silently, and the parameter each refusal blames
    ("a support of 400 h, wider than the channel (the support blamed, not h)", {"--support": "400"},
     ["--support", "400h = 40 exceeds the channel width"]),
    ("a support of 1e300 h", {"--support": "1e300"}, ["--support", "exceeds the channel width"]),
    ("snapshot times of the steady solve (once 'not reached' in the file)",
     {"--integrator": "steady", "--snapshot-times": "0.1"}, ["--snapshot-times", "steady solve has no time"]),
    ("L1 for an eulerian run (no strip)", {"--L1": "0.5"}, ["--L1", "not an option of the eulerian column model"]),
    ("L1 for a continuous run", {"--scheme": "continuous", "--L1": "2"}, ["--L1", "not an option"]),
    ("L1 not a whole number of particle spacings", {**PARTICLES, "--L1": "0.074"},
     ["--L1", "0.074 is 1.48 of them", "0.05 or 0.1"]),
    ("L1 not a whole number of spacings, rows", {**ROWS, "--L1": "0.26"}, ["--L1", "5.2 of them"]),
    ("wall volume 1e300, steady (the rule of every integrator)", {"--extension": "U0M", "--wall-volume": "1e300",
                                                                 "--integrator": "steady"}, ["--wall-volume", "1e+300"]),
    ("wall volume 1e300, rows' steady solve", {**ROWS, "--extension": "U0M", "--wall-volume": "1e300",
                                              "--integrator": "steady"}, ["--wall-volume", "1e+300"]),
    ("walls beyond the support: wall offset 4", {"--extension": "U0M", "--hdx": "1", "--wall-offset": "4",
                                                 "--wall-layers": "1"}, ["--wall-offset", "5 h", "beyond the support"]),
    ("walls beyond the support: wall offset 2, rows", {**ROWS, "--extension": "TAK", "--hdx": "1", "--wall-offset": "2"},
     ["--wall-offset", "3 h"]),
    ("walls at the support's rim: support 1.0000001", {"--extension": "U0M", "--hdx": "1", "--support": "1.0000001"},
     ["--support", "1 h", "0.000894 dx, less than one spacing"]),
    ("walls at the support's rim: support 1.0000001, ASM particles", {**PARTICLES, "--hdx": "1",
                                                                     "--support": "1.0000001"},
     ["--support", "ASM wall row"]),
]


def argv_of(changes, out):
    args = {**GOOD, **changes}
    argv = ["run"]
    for flag, value in args.items():
        if value is not None:
            argv += [flag, value]
    return argv + ["--out", str(out)]


@pytest.mark.parametrize("changes, words", [c[1:] for c in CLI_CASES], ids=[c[0] for c in CLI_CASES])
def test_cli_bad_argument(changes, words, tmp_path, capsys):
    out = tmp_path / "run.nc"
    code = cli.main(argv_of(changes, out))
    captured = capsys.readouterr()
    assert code == 2
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and len(lines[0]) < 400, captured.err
    for word in words:
        assert word in lines[0], (word, lines[0])
    assert "Traceback" not in captured.err
    assert list(tmp_path.iterdir()) == []


UNWRITABLE_CASES = ["procfs", "a file as folder", "an existing folder"]


@pytest.mark.parametrize("target", UNWRITABLE_CASES)
def test_cli_unwritable_output(target, tmp_path, capsys):
    (tmp_path / "plain").write_text("x")
    out = {"procfs": "/proc/sphcore-nowhere/run.nc",  # read-only even for root
           "a file as folder": str(tmp_path / "plain" / "run.nc"),
           "an existing folder": str(tmp_path)}[target]
    code = cli.main(argv_of({}, out))
    err = capsys.readouterr().err.strip().splitlines()
    assert code != 0 and len(err) == 1 and "--out" in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plain"]


#: --out onto something that is not a regular file: (id, how to make it in tmp_path, words of the message)
OUTPUT_CASES = [
    ("standard output '-'", None, ["--out", "give a file name"]),
    ("a named pipe", lambda path: os.mkfifo(path), ["--out", "not a regular file"]),
    ("a symlink to a file", lambda path: path.symlink_to(path.with_name("target")), ["--out", "symbolic link"]),
    ("a dangling symlink", lambda path: path.symlink_to(path.with_name("nowhere")), ["--out", "symbolic link"]),
    ("a device", "/dev/null", ["--out", "not a regular file"]),
]


@pytest.mark.parametrize("make, words", [c[1:] for c in OUTPUT_CASES], ids=[c[0] for c in OUTPUT_CASES])
def test_cli_refuses_an_output_that_is_not_a_regular_file(make, words, tmp_path, capsys):
    """Refused before any work (the pipe is never opened: a reader would block), nothing touched."""
    (tmp_path / "target").write_text("keep me")
    if make is None:
        out = "-"
    elif isinstance(make, str):
        out = make
        before = os.stat(out)
        assert stat.S_ISCHR(before.st_mode)
    else:
        out = tmp_path / "out.nc"
        make(out)
    before_files = sorted(p.name for p in tmp_path.iterdir())
    code = cli.main(argv_of({}, out))
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and captured.out == "", captured.err
    for word in words:
        assert word in lines[0], (word, lines[0])
    assert sorted(p.name for p in tmp_path.iterdir()) == before_files
    assert (tmp_path / "target").read_text() == "keep me"
    if isinstance(make, str):  # still the same device
        after = os.stat(out)
        assert stat.S_ISCHR(after.st_mode) and after.st_rdev == before.st_rdev
    elif make is not None and not out.is_symlink():
        assert stat.S_ISFIFO(out.stat().st_mode)


#: --out names the file system cannot take, found before the run: (id, path in tmp_path, words)
LONG_NAME_CASES = [
    ("a file name of 300 characters", lambda tmp: tmp / ("a" * 297 + ".nc"), ["--out", "300 bytes long"]),
    ("a new folder name of 260 characters", lambda tmp: tmp / ("b" * 260) / "run.nc", ["--out", "260 bytes long"]),
]


@pytest.mark.parametrize("where, words", [c[1:] for c in LONG_NAME_CASES], ids=[c[0] for c in LONG_NAME_CASES])
def test_cli_refuses_a_name_too_long_before_the_run(where, words, tmp_path, capsys):
    code = cli.main(argv_of({}, where(tmp_path)))
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and captured.out == "", captured.err
    for word in words:
        assert word in lines[0], (word, lines[0])
    assert list(tmp_path.iterdir()) == []


def test_a_name_that_fits_is_written_whatever_its_temporary_name(tmp_path, capsys):
    """250 characters fit a file name (255 bytes), '.NAME.XXXXXXXX.tmp' would not: the temporary
    name is cut to fit, and the run is written."""
    out = tmp_path / ("c" * 247 + ".nc")
    assert cli.main(argv_of({}, out)) == 0, capsys.readouterr().err
    assert sorted(tmp_path.iterdir()) == [out]
    io.read(out)


def test_cli_refuses_an_immutable_output_before_the_run(tmp_path, capsys):
    """A file that cannot be replaced (chattr +i) is refused before any work, the file untouched."""
    out = tmp_path / "run.nc"
    out.write_text("keep me")
    if subprocess.run(["chattr", "+i", str(out)], capture_output=True).returncode != 0:
        pytest.skip("chattr +i is not permitted here (needs root with CAP_LINUX_IMMUTABLE on ext4, xfs, btrfs)")
    try:
        code = cli.main(argv_of({}, out))
        captured = capsys.readouterr()
    finally:
        subprocess.run(["chattr", "-i", str(out)], check=True)
    lines = captured.err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and "immutable" in lines[0] and captured.out == "", captured.err
    assert out.read_text() == "keep me" and sorted(tmp_path.iterdir()) == [out]


QUICK = "--scheme eulerian --extension ASM --h 1/10 --hdx 2"
#: bad batches: (id, the run strings ({tmp}: the test's folder), words of the one line, files left)
BATCH_CASES = [
    ("an unclosed quote", [f"{QUICK} --out '{{tmp}}/a.nc"], ["run 1 of 1", "No closing quotation"], []),
    ("two runs onto one file", [f"{QUICK} --out {{tmp}}/a.nc", f"{QUICK} --tol 0.05 --out {{tmp}}/./a.nc"],
     ["run 2 of 2", "--out", "also the output of run 1"], []),
    ("a run's file inside another's", [f"{QUICK} --out {{tmp}}/a.nc", f"{QUICK} --tol 0.05 --out {{tmp}}/a.nc/b.nc"],
     ["run 2 of 2", "--out", "lies inside the output of run 1"], []),
    ("a run's file the folder of another's", [f"{QUICK} --out {{tmp}}/x/b.nc", f"{QUICK} --tol 0.05 --out {{tmp}}/x"],
     ["run 2 of 2", "--out", "is a folder of the output of run 1"], []),
    ("a bad value in the second run", [f"{QUICK} --out {{tmp}}/a.nc", f"{QUICK} --h 1/0 --out {{tmp}}/b.nc"],
     ["run 2 of 2", "--h", "1/0"], []),
    ("a run refused once its problem is built", [f"{QUICK} --out {{tmp}}/a.nc",
                                                  "--scheme eulerian --extension TAK --h 1/60 --hdx 20 "
                                                  "--dt-factor 1e-6 --out {tmp}/b.nc"],
     ["run 2 of 2", "--dt-factor"], ["a.nc"]),
]


@pytest.mark.parametrize("runs, words, left", [c[1:] for c in BATCH_CASES], ids=[c[0] for c in BATCH_CASES])
def test_a_bad_batch_is_one_line_naming_the_run(runs, words, left, tmp_path, capsys):
    code = cli.main(["batch", *(run.format(tmp=tmp_path) for run in runs)])
    err = [line for line in capsys.readouterr().err.strip().splitlines() if line.startswith("sphcore")]
    assert code == 2 and len(err) == 1 and err[0].startswith("sphcore batch: error: "), err
    for word in words:
        assert word in err[0], (word, err[0])
    assert sorted(p.name for p in tmp_path.iterdir()) == left


@pytest.fixture(scope="module")
def good_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("good") / "good.nc"
    io.write(sphcore.run(RunParams(scheme="eulerian", extension="ASM", h=0.1, hdx=2)), path)
    return path


DAMAGED_CASES = ["garbage", "truncated", "empty", "missing", "not netcdf text", "a NaN written in place"]


@pytest.mark.parametrize("damage", DAMAGED_CASES)
def test_inspect_and_open_runs_refuse_damaged_files(damage, good_file, tmp_path, capsys):
    bad = tmp_path / "bad.nc"
    if damage == "garbage":
        bad.write_bytes(b"\x89HDF\r\n\x1a\n" + bytes(range(256)) * 8)
    elif damage == "truncated":
        data = good_file.read_bytes()
        bad.write_bytes(data[: len(data) // 2])
    elif damage == "empty":
        bad.write_bytes(b"")
    elif damage == "not netcdf text":
        bad.write_text("h,slip\n0.1,0.3\n")
    elif damage == "a NaN written in place":
        nan_in_place(bad, good_file, "u")
    code = cli.main(["inspect", str(bad)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code != 0 and len(err) == 1 and "bad.nc" in err[0]
    if damage != "missing":
        shutil.copy(good_file, tmp_path / "good.nc")
        with pytest.raises(io.RunFileError, match="bad.nc"):
            sphcore.open_runs(tmp_path)


def _contract_edit(edit):
    def make(path, good):
        edit(io.to_dataset(fake_result())).to_netcdf(path)
    return make


def in_append_mode(path, good, edit):
    """A copy of `good` at `path` changed by edit(nc) with netCDF4 in append mode (its checksums not
    updated)."""
    shutil.copy(good, path)
    with netCDF4.Dataset(path, "a") as nc:
        edit(nc)


def nan_in_place(path, good, name, value=np.nan):
    """A copy of `good` with `value` written in place into the first entry of `name` by netCDF4
    (the file's structure intact, its checksums not updated)."""
    def edit(nc):
        nc.variables[name][(0,) * nc.variables[name].ndim] = value

    in_append_mode(path, good, edit)


def bytes_in_place(path, good, name, value=np.nan):
    """A copy of `good` with the bytes of the first float of `name` overwritten by those of `value`
    (as a disk or a tool that knows nothing of netCDF would)."""
    data = bytearray(good.read_bytes())
    with netCDF4.Dataset(good) as nc:
        first = np.asarray(nc.variables[name][...], dtype="<f8").ravel()[:2].tobytes()
    at = data.find(first)
    assert at > 0 and data.find(first, at + 1) < 0, "the first two values must be unique in the file"
    data[at:at + 8] = np.array([value], dtype="<f8").tobytes()
    path.write_bytes(bytes(data))


def _set_attribute(path, good, **attrs):
    in_append_mode(path, good, lambda nc: nc.setncatts(attrs))


def _edit(edit):
    return lambda path, good: in_append_mode(path, good, edit)


def _swap(a, b):
    """Variables `a` and `b` swapped by three renames: each name then holds the other's data."""
    def edit(nc):
        for old, new in ((a, "swapped"), (b, a), ("swapped", b)):
            nc.renameVariable(old, new)

    return _edit(edit)


def _set_on(name, **attrs):
    return _edit(lambda nc: nc.variables[name].setncatts(attrs))


def _copied_in(nc):
    """slip_apparent_bulk, which the file does not hold, added as sphcore would write it in another file
    (its own checksum right): only the file's list of its variables tells."""
    var = nc.createVariable("slip_apparent_bulk", "f8", ())
    own = {"units": "m/s", "long_name": io.VARIABLES["slip_apparent_bulk"][1], "coordinates": " ".join(io.RUN_KEY)}
    var.setncatts({**own, io.CHECKSUM: io.checksum("slip_apparent_bulk", (), np.float64(0.01), own)})
    var[...] = 0.01


def _of_an_older_sphcore(nc):
    """The file as an older sphcore wrote it: no list of its variables (its checksums covered the
    data alone), the global attributes' checksum right for the rest."""
    nc.delncattr(io.VARIABLE_NAMES)
    nc.setncattr(io.ATTRIBUTES_CHECKSUM, io.attributes_checksum(nc.__dict__))


def _without_checksums(path, good):
    ds = io.to_dataset(fake_result())
    for var in ds.variables.values():
        var.attrs.pop(io.CHECKSUM)
    ds.attrs.pop(io.ATTRIBUTES_CHECKSUM)
    ds.to_netcdf(path)


#: damaged run files: (id, make(path, good_file)); every reader must name the file in one line
READ_CASES = [
    ("garbage", lambda path, good: path.write_bytes(b"\x89HDF\r\n\x1a\n" + bytes(range(256)) * 8)),
    ("truncated", lambda path, good: path.write_bytes(good.read_bytes()[:3000])),
    ("empty", lambda path, good: path.write_bytes(b"")),
    ("text", lambda path, good: path.write_text("h,slip\n0.1,0.3\n")),
    ("a folder named .nc", lambda path, good: path.mkdir()),
    ("a variable missing", _contract_edit(lambda ds: ds.drop_vars("residual"))),
    ("a scalar with a dimension", _contract_edit(lambda ds: ds.assign(steps=("t", np.arange(ds.sizes["t"]))))),
    ("a 1D profile", _contract_edit(lambda ds: ds.drop_vars("u").assign(u=("x2", np.zeros(ds.sizes["x2"]))))),
    ("text for a number", _contract_edit(lambda ds: ds.assign_coords(h="small"))),
]
#: files whose structure is intact but whose data is not what sphcore wrote: (id, make, the name
#: the message must give besides the file)
CONTRACT_CASES = [
    ("a NaN written in place into u", lambda path, good: nan_in_place(path, good, "u"), "u"),
    ("an inf written in place into slip", lambda path, good: nan_in_place(path, good, "slip", np.inf), "slip"),
    ("a finite value changed in place in lap", lambda path, good: nan_in_place(path, good, "lap", 1.5), "lap"),
    ("a NaN in the bytes of t_wall", lambda path, good: bytes_in_place(path, good, "t_wall"), "t_wall"),
    ("a changed value in the bytes of x2", lambda path, good: bytes_in_place(path, good, "x2", 0.5), "x2"),
    ("an attribute changed in place", lambda path, good: _set_attribute(path, good, tol=0.2), "attributes"),
    ("no checksums (not written by sphcore)", _without_checksums, "checksum"),
    # renames: a checksum covers its variable's name, dimensions, type and attributes too, the
    # global one the list of the variables (docs/data.md); the message names what comes first
    ("u and lap swapped", _swap("u", "lap"), "lap does not match its checksum"),
    ("err_max and err_l2 swapped", _swap("err_max", "err_l2"), "err_l2 does not match its checksum"),
    ("slip_linear and slip_quadratic swapped", _swap("slip_linear", "slip_quadratic"),
     "slip_quadratic does not match its checksum"),
    ("slip_bottom and slip_top swapped", _swap("slip_bottom", "slip_top"), "slip_top does not match its checksum"),
    ("slip_naive renamed away", _edit(lambda nc: nc.renameVariable("slip_naive", "slip_old")),
     "slip_naive is gone, slip_old was added"),
    ("u_std renamed away", _edit(lambda nc: nc.renameVariable("u_std", "u_spread")), "u_std is gone"),
    ("a variable added", _edit(lambda nc: nc.createVariable("extra", "f8", ())), "extra was added"),
    ("a variable of another file copied in with its checksum", _edit(_copied_in), "slip_apparent_bulk was added"),
    ("a dimension renamed", _edit(lambda nc: nc.renameDimension("x2", "y")), "x2 has dimensions ('y',)"),
    ("the list of the variables removed", _edit(lambda nc: nc.delncattr(io.VARIABLE_NAMES)),
     "the global attributes do not match"),
    ("a checksum removed", _edit(lambda nc: nc.variables["lap"].delncattr(io.CHECKSUM)), "lap has no checksum"),
    # attributes: edited, removed, or the CF decoding ones sphcore never writes (which would make
    # xarray read other numbers than netCDF4)
    ("units of u edited", _set_on("u", units="km/s"), "u does not match its checksum"),
    ("long_name of slip edited", _set_on("slip", long_name="slip"), "slip does not match its checksum"),
    ("coordinates of lap removed", _edit(lambda nc: nc.variables["lap"].delncattr("coordinates")),
     "lap does not match its checksum"),
    ("u:scale_factor 2", _set_on("u", scale_factor=2.0), "u does not match its checksum"),
    ("u:scale_factor 1 (the same numbers decoded)", _set_on("u", scale_factor=1.0), "u does not match its checksum"),
    ("u:missing_value", _set_on("u", missing_value=0.0), "u does not match its checksum"),
    ("slip:add_offset", _set_on("slip", add_offset=1.0), "slip does not match its checksum"),
    ("t:units in days since a date", _set_on("t", units="days since 2000-01-01"), "t does not match its checksum"),
    ("t:calendar", _set_on("t", calendar="noleap"), "t does not match its checksum"),
    ("a file of an older sphcore", _edit(_of_an_older_sphcore), "not a run file of this sphcore (run it again)"),
]
READ_CASES += [case[:2] for case in CONTRACT_CASES]
#: the slip estimators a particle run's file holds (fake_result has none): some cases swap them
SLIPS = {"naive": 0.011, "linear": 0.012, "quadratic": 0.013}


def good_result():
    """A 2D run with u_std and slip estimators: a file with every kind of variable an edit may touch."""
    return dataclasses.replace(fake_result(two_d=True), slips=dict(SLIPS))


def _inspect(good, bad):
    """`python -m sphcore inspect` (in-process): its one error line, as the RunFileError it reports."""
    err = text_io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(text_io.StringIO()):
        code = cli.main(["inspect", str(bad)])
    lines = err.getvalue().splitlines()
    assert code == 1 and len(lines) == 1 and lines[0].startswith("sphcore inspect: error: "), err.getvalue()
    raise io.RunFileError(lines[0].removeprefix("sphcore inspect: error: "))


READERS = {
    "read": lambda good, bad: io.read(bad),
    "inspect": _inspect,
    "check": lambda good, bad: io.check(bad),
    "scalars": lambda good, bad: io.scalars([good, bad]),
    "open_runs": lambda good, bad: sphcore.open_runs(bad.parent),
    "profiles": lambda good, bad: io.profiles(io.scalars([good, bad])),
}


@pytest.mark.slow
@pytest.mark.parametrize("reader", sorted(READERS))
@pytest.mark.parametrize("make", [c[1] for c in READ_CASES], ids=[c[0] for c in READ_CASES])
def test_every_reader_names_a_damaged_file(make, reader, tmp_path):
    good = io.write(good_result(), tmp_path / "good.nc")
    bad = tmp_path / "bad.nc"
    make(bad, good)
    with pytest.raises(io.RunFileError) as info:
        READERS[reader](good, bad)
    message = str(info.value)
    assert str(bad) in message and "\n" not in message, message


@pytest.mark.slow
@pytest.mark.parametrize("reader", sorted(READERS))
@pytest.mark.parametrize("make, name", [c[1:] for c in CONTRACT_CASES], ids=[c[0] for c in CONTRACT_CASES])
def test_every_reader_names_the_file_and_the_variable_of_a_changed_file(make, name, reader, tmp_path):
    good = io.write(good_result(), tmp_path / "good.nc")
    bad = tmp_path / "bad.nc"
    make(bad, good)
    with pytest.raises(io.RunFileError) as info:
        READERS[reader](good, bad)
    message = str(info.value)
    assert message.startswith(f"{bad}: ") and name in message and "\n" not in message, message


#: the readers that take an unchanged file's reading from its folder's verification record
RECORDED_READERS = ("check", "scalars", "open_runs")


@pytest.mark.slow
@pytest.mark.parametrize("reader", RECORDED_READERS)
@pytest.mark.parametrize("make, name", [c[1:] for c in CONTRACT_CASES], ids=[c[0] for c in CONTRACT_CASES])
def test_a_file_changed_after_it_was_recorded_is_refused_alike(make, name, reader, tmp_path, monkeypatch):
    """The same changes made to a file the verification record holds (read and verified once, in
    place where the change allows): every reader that trusts the record refuses it as before."""
    import time

    monkeypatch.setattr(io, "SETTLE_S", 0.02)
    good = io.write(good_result(), tmp_path / "good.nc")
    bad = io.write(good_result(), tmp_path / "bad.nc")
    time.sleep(0.03)
    io.scalars([good, bad])
    assert (tmp_path / io.RECORD).read_text().count('.nc"') == 2
    make(bad, good)
    with pytest.raises(io.RunFileError) as info:
        READERS[reader](good, bad)
    message = str(info.value)
    assert message.startswith(f"{bad}: ") and name in message and "\n" not in message, message


@pytest.fixture(scope="module")
def ci_plan():
    return pipeline.load(_ci_config())


def quick_run(plan) -> str:
    """A run of the plan that takes milliseconds (eulerian, h = 1/10)."""
    return sorted(run for run, p in plan.runs.items() if p.scheme == "eulerian" and p.h == 0.1)[0]


def result_of(p: RunParams):
    """:func:`good_result` as a run of `p` (what the pipeline's check holds a file against)."""
    return dataclasses.replace(good_result(), params=p, gradp=p.gradp)


@pytest.mark.slow
@pytest.mark.parametrize("make, name", [c[1:] for c in CONTRACT_CASES], ids=[c[0] for c in CONTRACT_CASES])
def test_the_pipeline_remakes_every_changed_file_the_readers_refuse(make, name, ci_plan, tmp_path):
    """The pipeline's check (`pipeline.check_runs`, what the Snakefile runs when it is read) refuses
    what every reader refuses, naming the variable, and marks the file's job to make it again; no
    file passes it to fail every figure after (the next test runs such a job)."""
    run = quick_run(ci_plan)
    good = io.write(result_of(ci_plan.runs[run]), tmp_path / "good.nc")
    bad = tmp_path / run
    bad.parent.mkdir(parents=True)
    make(bad, good)
    stream = text_io.StringIO()
    found = pipeline.check_runs(ci_plan, tmp_path, stream, paths=[run])
    assert found[run].startswith(f"damaged ({bad}: ") and name in found[run] and "\n" not in found[run], found
    assert stream.getvalue().count("\n") == 1 and name in stream.getvalue()
    assert ci_plan.jobs(found)[ci_plan.placement[run].job].remake


def test_a_file_the_check_refuses_is_made_again_by_its_job(ci_plan, tmp_path, monkeypatch, capsys):
    """A run file changed after it was written (err_max and err_l2 swapped) is refused by the
    pipeline's check; its job, marked to remake, replaces it with its own command (`sphcore
    batch`), and the next check finds nothing to make: a refused file is made again once, not
    failed on at every `snakemake all`."""
    from sphcore import sources

    run = quick_run(ci_plan)
    monkeypatch.chdir(tmp_path)
    code, stream = sources.hashes()["sim"], text_io.StringIO()
    good = io.write(result_of(ci_plan.runs[run]), tmp_path / "good.nc")
    pathlib.Path(run).parent.mkdir(parents=True)
    shutil.copy(good, run)
    assert pipeline.check_runs(ci_plan, ".", stream, code=code, paths=[run]) == {}
    _swap("err_max", "err_l2")(run, good)
    found = pipeline.check_runs(ci_plan, ".", stream, code=code, paths=[run])
    assert found[run].startswith(f"damaged ({run}: err_l2 does not match its checksum"), found
    job = ci_plan.jobs(found)[ci_plan.placement[run].job]
    assert job.remake and job.runs == [run]
    assert cli.main(["batch", *(ci_plan.argv(r) for r in job.runs)]) == 0, capsys.readouterr().err
    assert pipeline.check_runs(ci_plan, ".", stream, code=code, paths=[run]) == {}
    remade = io.read(run)
    assert remade.err_max.item() >= remade.err_l2.item() and "note" not in remade.attrs  # the run, not the fake


#: open_runs on what is not a folder of run files: (id, make(tmp_path) -> the path, words)
FOLDER_CASES = [
    ("an empty folder", lambda tmp: tmp, ["no run files"]),
    ("a missing folder", lambda tmp: tmp / "missing_dir", ["missing_dir", "no such folder"]),
    ("a file", lambda tmp: io.write(fake_result(), tmp / "one.nc"), ["one.nc", "not a folder"]),
    ("an empty path (the working directory, .venv and all)", lambda tmp: "", ["empty path ''", "'.' for"]),
    ("a blank path", lambda tmp: "  ", ["empty path '  '"]),
]


@pytest.mark.parametrize("make, words", [c[1:] for c in FOLDER_CASES], ids=[c[0] for c in FOLDER_CASES])
def test_open_runs_says_what_the_folder_is(make, words, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # an empty path would read the working directory
    with pytest.raises(io.RunFileError) as info:
        sphcore.open_runs(make(tmp_path))
    for word in words:
        assert word in str(info.value), (word, str(info.value))


# -- an experiment's manifest, checked against its files ----------------------------------------

def _experiment(tmp, edit=lambda rows: rows):
    """results/x/runs of three runs and their manifest; `edit` changes the manifest's rows (after
    its checksum was taken, as a hand would) or the files. Returns the runs folder."""
    folder = tmp / "results" / "x" / "runs"
    rows = []
    for h in (1 / 10, 1 / 15, 1 / 20):
        result = fake_result(h=h)
        name = f"grid/h{io.label(h)}_{io.run_key(result.params)}.nc"
        io.write(result, folder / name)
        rows.append((name, "x", "grid", "", io.recorded_key(result.params)))
    text = io.manifest_text(rows)
    head, body = text.split("\n", 1)
    lines = body.splitlines()
    (folder / io.MANIFEST).write_text("\n".join([head, *edit(lines)]) + "\n")
    return folder


def _copy_onto(folder):
    """The h = 1/10 file copied onto the h = 1/15 path, the manifest as written."""
    one, other = sorted((folder / "grid").glob("*.nc"))[:2]
    shutil.copy(one, other)
    return folder


#: manifests the readers refuse in one line naming the file: (id, the folder, words)
MANIFEST_CASES = [
    ("a manifest cut to fewer rows", lambda tmp: _experiment(tmp, lambda lines: lines[:2]),
     ["manifest.csv", "changed after it was written", "says 3 runs", "lists 1"]),
    ("a row with missing fields", lambda tmp: _experiment(tmp, lambda lines: lines[:2] + [lines[2].rsplit(",", 2)[0]]),
     ["manifest.csv", "line 4", "5 fields"]),
    ("a row with a field more", lambda tmp: _experiment(tmp, lambda lines: lines[:2] + [lines[2] + ",extra"]),
     ["manifest.csv", "line 4", "5 fields"]),
    ("a row with an empty study", lambda tmp: _experiment(tmp, lambda lines: lines[:2] + [
        lines[2].replace(",grid,", ",,")]), ["manifest.csv", "line 4", "only case may be empty"]),
    ("a row's key edited", lambda tmp: _experiment(tmp, lambda lines: lines[:2] + [lines[2][:-1] + "0"]),
     ["manifest.csv", "changed after it was written"]),
    ("a manifest without its first line", lambda tmp: _experiment(tmp).joinpath(io.MANIFEST).write_text(
        "\n".join((tmp / "results/x/runs" / io.MANIFEST).read_text().splitlines()[1:]) + "\n") and
     tmp / "results/x/runs", ["manifest.csv", "not a manifest of sphcore runs"]),
    ("a file copied onto another run's path", lambda tmp: _copy_onto(_experiment(tmp)),
     ["h1-15", "holds another run than the manifest lists", "copied"]),
]


@pytest.mark.parametrize("make, words", [c[1:] for c in MANIFEST_CASES], ids=[c[0] for c in MANIFEST_CASES])
def test_open_runs_refuses_a_manifest_that_is_not_its_files(make, words, tmp_path):
    """Cut short, a row without its fields, an edited row, a file on another run's path: refused
    in one line, not read as the manifest of fewer runs (no run silently left out)."""
    folder = make(tmp_path)
    with pytest.raises(io.RunFileError) as info:
        sphcore.open_runs(folder)
    message = str(info.value)
    assert "\n" not in message, message
    for word in words:
        assert word in message, (word, message)


def test_the_pipeline_refuses_a_manifest_cut_short_naming_it(tmp_path):
    """The Snakefile's check (pipeline.check_manifest) refuses what open_runs refuses, saying what
    to do, so that `snakemake all` never says 'Nothing to be done' over a manifest cut short."""
    plan = pipeline.load(_ci_config())
    path = tmp_path / plan.manifest
    path.parent.mkdir(parents=True)
    text = plan.manifest_text()
    path.write_text(text)
    pipeline.check_manifest(plan, tmp_path)  # the plan's own manifest
    path.write_text("\n".join(text.splitlines()[:30]) + "\n")
    with pytest.raises(io.RunFileError, match=r"manifest.csv: changed after it was written .*remove it, and "
                                              r"`snakemake all` writes it again"):
        pipeline.check_manifest(plan, tmp_path)
    path.write_text("\n".join(text.splitlines()[1:]) + "\n")  # a manifest of an earlier sphcore: its rule rewrites it
    pipeline.check_manifest(plan, tmp_path)


def test_open_runs_says_which_runs_of_the_manifest_have_no_file(tmp_path):
    folder = _experiment(tmp_path)
    victim = sorted((folder / "grid").glob("*.nc"))[0]
    victim.unlink()
    with pytest.warns(io.MissingRunsWarning, match=r"1 run\(s\) .* have no file \(e.g. .*h1-10"):
        assert sphcore.open_runs(folder).sizes["run"] == 2


# -- the experiment's folder: nothing written through a link ------------------------------------

def _linked(tmp, make):
    """`make(tmp)` sets up a working directory's results/; returns the refusal of experiment 'mine'."""
    (tmp / "results" / "paper" / "figures").mkdir(parents=True)
    make(tmp)
    config = _ci_config()
    config["experiment"] = "mine"
    with pytest.raises(pipeline.ConfigError) as info:
        pipeline.check_folder(pipeline.load(config), tmp)
    return str(info.value)


#: working directories whose experiment 'mine' would be written through a link: (id, setup, words)
LINK_CASES = [
    ("results/mine -> paper", lambda tmp: (tmp / "results/mine").symlink_to("paper"),
     ["results/mine is a symbolic link (to paper)"]),
    ("results/mine -> an absolute path", lambda tmp: (tmp / "results/mine").symlink_to(tmp / "results/paper"),
     ["results/mine is a symbolic link"]),
    ("a figures folder linked to the paper's", lambda tmp: [(tmp / "results/mine").mkdir(),
                                                            (tmp / "results/mine/figures").symlink_to("../paper/figures")],
     ["results/mine/figures is a symbolic link (to ../paper/figures)"]),
    ("a figure linked to the paper's", lambda tmp: [(tmp / "results/mine/figures").mkdir(parents=True),
                                                   (tmp / "results/mine/figures/fig06.pdf").symlink_to(
                                                       tmp / "results/paper/figures/fig06.pdf")],
     ["results/mine/figures/fig06.pdf is a symbolic link"]),
    ("a dangling link among the runs", lambda tmp: [(tmp / "results/mine/runs").mkdir(parents=True),
                                                    (tmp / "results/mine/runs/grid").symlink_to("/nonexistent")],
     ["results/mine/runs/grid is a symbolic link"]),
    ("results/ itself inside the committed paper folder", lambda tmp: [
        shutil.rmtree(tmp / "results"), (tmp / "results").symlink_to(pipeline.ROOT / "results" / "paper")],
     ["inside", "results/paper, the folder of experiment 'paper'"]),
]


@pytest.mark.parametrize("make, words", [c[1:] for c in LINK_CASES], ids=[c[0] for c in LINK_CASES])
def test_the_pipeline_refuses_to_write_an_experiment_through_a_link(make, words, tmp_path):
    """Refused before any job (the Snakefile calls pipeline.check_folder), in one line naming the link."""
    message = _linked(tmp_path, make)
    assert message.startswith("config error: experiment: ") and "\n" not in message, message
    for word in words:
        assert word in message, (word, message)


def test_a_fraction_in_a_case_name_is_labelled_as_the_number_it_is():
    """{tol} written "1/1000", as the docs allow for any number, names the case as 0.001 does
    ('t1-1000'), and the run's tol is 0.001."""
    names = {}
    for tol in ("1/1000", 0.001):
        config = _ci_config()
        _case("t{tol}_{extension}", tol=tol)(config)
        plan = pipeline.load(config)
        names[tol] = [(path, p.tol) for path, p in plan.runs.items() if "/startup/t" in path]
    assert names["1/1000"] == names[0.001] and len(names[0.001]) == 1
    assert "/startup/t1-1000_ASM_" in names[0.001][0][0] and names[0.001][0][1] == 0.001


#: numbers the config may write as fractions, as config.yaml says of every number: (where, set it)
FRACTIONS = [
    ("physics.tol", lambda c, v: c["physics"].__setitem__("tol", v), "1/1000", 0.001),
    ("physics.mu", lambda c, v: c["physics"].__setitem__("mu", v), "11/10", 1.1),
    ("physics.gradp", lambda c, v: c["physics"].__setitem__("gradp", v), "-4/1", -4.0),
    ("physics.support", lambda c, v: c["physics"].__setitem__("support", v), "7/2", 3.5),
    ("a case's t_max_modes", lambda c, v: c["reports"]["lagrangian_claims"]["cases"][
        "rowsw_{extension}_h{h}"].__setitem__("t_max_modes", v), "13/2", 6.5),
]


@pytest.mark.slow
@pytest.mark.parametrize("edit, fraction, decimal", [c[1:] for c in FRACTIONS], ids=[c[0] for c in FRACTIONS])
def test_a_number_written_as_a_fraction_plans_what_its_decimal_plans(edit, fraction, decimal):
    """The schema took only numbers for the physics and t_max_modes: '1/1000' was refused."""
    plans = []
    for value in (fraction, decimal):
        config = _ci_config()
        edit(config, value)
        plans.append(pipeline.load(config))
    assert plans[0].same_as(plans[1]) and plans[0].manifest_text() == plans[1].manifest_text()


def test_a_results_folder_on_another_disk_is_written(tmp_path):
    """A link above the experiments (results -> a scratch disk) is how one puts them elsewhere: taken."""
    (tmp_path / "scratch" / "results").mkdir(parents=True)
    (tmp_path / "work").mkdir()
    (tmp_path / "work" / "results").symlink_to(tmp_path / "scratch" / "results")
    plan = pipeline.load(_ci_config())
    pipeline.check_folder(plan, tmp_path / "work")
    (tmp_path / "scratch" / "results" / "ci" / "runs").mkdir(parents=True)
    pipeline.check_folder(plan, tmp_path / "work")


API_CASES = [
    ("h as text", dict(h="tiny"), "h"),
    ("hdx None", dict(hdx=None), "hdx"),
    ("mu infinite", dict(mu=float("inf")), "mu"),
    ("tol NaN", dict(tol=float("nan")), "tol"),
    ("kernel_dim 4", dict(kernel_dim=4), "kernel_dim"),
    ("threads float", dict(threads=2.0), "threads"),
    ("boolean h", dict(h=True), "h"),
    ("unknown scene", dict(scene="Poiseuille"), "scene"),
    ("boolean threads", dict(threads=True), "threads"),
    ("boolean wall_layers", dict(wall_layers=True), "wall_layers"),
    ("boolean kernel_dim", dict(kernel_dim=True), "kernel_dim"),
    ("float kernel_dim", dict(kernel_dim=2.0), "kernel_dim"),
    ("float seed", dict(seed=1.0), "seed"),
    ("stability_bound as text", dict(stability_bound="false"), "stability_bound"),
    ("stability_bound as 0", dict(stability_bound=0), "stability_bound"),
    ("extension as a list", dict(extension=["ASM"]), "extension"),
    ("scheme as a number", dict(scheme=1), "scheme"),
    ("snapshot_times as a dict", dict(snapshot_times={"t": 0.1}), "snapshot_times"),
    ("snapshot_times as words", dict(snapshot_times="early,late"), "snapshot_times"),
    ("h of 10**400", dict(h=10 ** 400), "h"),
    ("hdx of 1e308", dict(hdx=1e308), "hdx"),
    ("t_max of 1e300", dict(t_max=1e300), "t_max"),
    ("mu of 1e-308 (the velocity scale overflows)", dict(mu=1e-308), "mu"),
    ("a seed past int64 (the file could not hold it)", dict(seed=10 ** 30), "seed"),
    ("wcsph: c_sound_factor 1e-300", dict(scheme="lagrangian", model="wcsph", c_sound_factor=1e-300),
     "c_sound_factor"),
    ("wcsph: background pressure 1e200", dict(scheme="lagrangian", model="wcsph", background_pressure=1e200),
     "background_pressure"),
    ("couette: u_top 1e300", dict(scene="couette", u_top=1e300), "u_top"),
]

#: what sphcore.run refuses before any work: (id, the argument, the exception, words of its message)
RUN_CASES = [
    ("a dict", dict(scheme="eulerian", extension="ASM", h=0.1, hdx=2), TypeError, ["RunParams", "dict"]),
    ("None", None, TypeError, ["RunParams", "NoneType"]),
    ("a string", "x", TypeError, ["RunParams", "'x'"]),
    ("a TAK gap of 1e-12 (27 years)", RunParams(scheme="lagrangian", model="particles", extension="TAK", h=0.1,
                                                hdx=2, gap=1e-12, t_max=0.05), ParameterError, ["gap:", "years"]),
]


@pytest.mark.parametrize("argument, error, words", [c[1:] for c in RUN_CASES], ids=[c[0] for c in RUN_CASES])
def test_run_refuses_before_any_work(argument, error, words):
    with pytest.raises(error) as info:
        sphcore.run(argument)
    message = str(info.value)
    assert "\n" not in message and type(info.value) is error, message
    for word in words:
        assert word in message, (word, message)


def test_the_config_refuses_the_case_the_cli_refuses():
    """The pipeline checks every run as the CLI does (`params.check_resources`): the TAK gap too."""
    fields = dict(scheme="lagrangian", model="particles", extension="TAK", h=0.1, hdx=2, gap=1e-12, t_max=0.05)
    with pytest.raises(pipeline.ConfigError, match=r"cases\.gap_case\.gap: .*years"):
        pipeline.params(fields, {}, "cases.gap_case")

#: what the Python API accepts beyond plain floats and ints: (id, changes, field, value RunParams keeps)
API_ACCEPTS = [
    ("numpy integer threads", dict(threads=np.int64(2)), "threads", 2),
    ("numpy integer wall_layers", dict(wall_layers=np.int32(3)), "wall_layers", 3),
    ("numpy boolean stability_bound", dict(stability_bound=np.bool_(False)), "stability_bound", False),
    ("one snapshot time", dict(snapshot_times=0.1), "snapshot_times", (0.1,)),
    ("snapshot times as text", dict(snapshot_times="0.2, 1/10"), "snapshot_times", (0.1, 0.2)),
    ("snapshot times as a list", dict(snapshot_times=[0.2, "1/10"]), "snapshot_times", (0.1, 0.2)),
    ("snapshot times as an array", dict(snapshot_times=np.array([0.1])), "snapshot_times", (0.1,)),
    ("a Fraction jitter", dict(scheme="lagrangian", jitter=Fraction(1, 10)), "jitter", 0.1),
    ("a Decimal h", dict(h=decimal.Decimal("0.1")), "h", 0.1),
    ("Fraction snapshot times", dict(snapshot_times=[Fraction(1, 5), Fraction(1, 10)]), "snapshot_times", (0.1, 0.2)),
]


@pytest.mark.parametrize("changes, name", [c[1:] for c in API_CASES], ids=[c[0] for c in API_CASES])
def test_api_bad_parameter_names_itself(changes, name):
    with pytest.raises(ParameterError) as info:
        RunParams(**{"scheme": "eulerian", "extension": "ASM", "h": 0.1, "hdx": 2, **changes})
    message = str(info.value)
    assert message.startswith(f"{name}:") and "\n" not in message


@pytest.mark.parametrize("changes, field, value", [c[1:] for c in API_ACCEPTS], ids=[c[0] for c in API_ACCEPTS])
def test_api_accepts_numpy_scalars_and_time_lists(changes, field, value):
    p = RunParams(**{"scheme": "eulerian", "extension": "ASM", "h": 0.1, "hdx": 2, **changes})
    kept = getattr(p, field)
    assert kept == value and type(kept) is type(value)


def test_api_support_wider_than_the_channel():
    with pytest.raises(ParameterError, match="^h:"):
        sphcore.run(RunParams(scheme="eulerian", extension="ASM", h=0.4, hdx=20))


def test_the_walls_reach_rule_takes_the_first_support_that_crosses_a_wall_row_over_one_spacing():
    """At h/dx = 1 the nearest wall row lies 1 h from the first fluid row: the support reaches it over
    one spacing from R = sqrt(5/4) = 1.118 h on (params.wall_reach). Just below, refused; just above,
    the run converges with the walls acting (a slip of a fraction of the 17-20 m/s of a fluid the
    walls do not hold)."""
    base = dict(scheme="eulerian", extension="U0M", h=0.1, hdx=1)
    with pytest.raises(ParameterError, match=r"^support: 1\.11 leaves the walls out of the kernel's reach"):
        RunParams(**base, support=1.11)
    result = sphcore.run(RunParams(**base, support=1.12))
    assert result.stop_reason == "converged" and abs(result.slip) < 1.0, (result.stop_reason, result.slip)


EULERIAN = dict(scheme="eulerian", extension="ASM", h=0.1, hdx=2)
SHORT_PARTICLES = dict(scheme="lagrangian", model="particles", extension="U0M", h=0.1, hdx=2, L1=0.2, t_max=0.01)
#: (id, a run, a field it ignores and a value, the run's change under which the field acts)
IGNORED_FIELDS = [
    ("ASM: wall_volume", EULERIAN, ("wall_volume", 2.0), dict(extension="U0M")),
    ("ASM: wall_offset", EULERIAN, ("wall_offset", 0.5), dict(extension="U0M")),
    ("no jitter: seed", SHORT_PARTICLES, ("seed", 3), dict(jitter=0.1)),
    ("poiseuille: u_top", EULERIAN, ("u_top", 5.0), dict(scene="couette")),
    ("couette: u_plug", {**EULERIAN, "scene": "couette"}, ("u_plug", 2.0), dict(scene="plug")),
]


@pytest.mark.parametrize("fields, field, acts", [c[1:] for c in IGNORED_FIELDS], ids=[c[0] for c in IGNORED_FIELDS])
def test_a_field_a_run_ignores_changes_none_of_its_numbers_nor_its_key(fields, field, acts):
    """RunParams.ignored: the field leaves every number of the run as it was, so its key leaves it out
    (one file for one run); where the field acts, it changes the numbers and the key."""
    name, value = field
    run = RunParams(**fields)
    assert name in run.ignored
    assert io.run_key(run.replace(**{name: value})) == io.run_key(run)
    np.testing.assert_array_equal(sphcore.run(run.replace(**{name: value})).u, sphcore.run(run).u)
    used = run.replace(**acts)
    assert name not in used.ignored and io.run_key(used.replace(**{name: value})) != io.run_key(used)
    assert not np.array_equal(sphcore.run(used.replace(**{name: value})).u, sphcore.run(used).u)


def test_a_file_of_the_same_run_under_another_ignored_value_is_neither_remade_nor_refused(tmp_path):
    """At a keyed path (the key leaves u_top out for poiseuille) a file of u_top = 5 is the run of
    u_top = 1: the pipeline's check finds no other run in it and batch's writer does not refuse to
    replace it (it would, for ever, had the check sent its job to make it again)."""
    run = RunParams(**EULERIAN)
    path = io.write(sphcore.run(run.replace(u_top=5.0)), tmp_path / "a.nc")
    assert io.other_parameters(io.stored_params(path, io.check(path)), io.as_recorded(run)) == []
    io.check_replace(path, run)
    with pytest.raises(ParameterError, match="holds another run .mu"):
        io.check_replace(path, run.replace(mu=1.0))


#: options a run takes and ignores: (id, changes to GOOD, the field, the note's words); each runs,
#: says so in one note line, records the value asked for and keys its file as the run without it
IGNORED_CASES = [
    ("wall volume for ASM", {"--wall-volume": "2"}, "wall_volume",
     "--wall-volume 2 changes nothing: ASM's ghosts are the fluid's mirror images, at its depths with its volume"),
    ("wall offset for ASM, rows", {**ROWS, "--wall-offset": "0.25"}, "wall_offset",
     "--wall-offset 0.25 changes nothing: ASM's"),
    ("a seed without a jitter", {**PARTICLES, "--seed": "3", "--t-max": "0.01"}, "seed",
     "--seed 3 changes nothing: the seed draws the jitter, and the run has none (jitter 0)"),
    ("u_top for poiseuille", {"--u-top": "5"}, "u_top",
     "--u-top 5 changes nothing: only the couette scene moves the top wall"),
    ("u_plug for couette", {"--scene": "couette", "--u-plug": "2"}, "u_plug",
     "--u-plug 2 changes nothing: only the plug scene"),
]


@pytest.mark.parametrize("changes, name, note", [c[1:] for c in IGNORED_CASES], ids=[c[0] for c in IGNORED_CASES])
def test_an_option_the_run_ignores_is_said_in_one_note_and_left_out_of_the_key(changes, name, note, tmp_path, capsys,
                                                                               monkeypatch):
    monkeypatch.setattr(cli, "_SAID", set())  # a note is said once a process
    assert cli.main(argv_of(changes, tmp_path / "a.nc")) == 0
    notes = [line for line in capsys.readouterr().err.splitlines() if "note:" in line]
    assert len(notes) == 1 and notes[0].startswith(f"sphcore run: note: {note}"), notes
    assert notes[0].endswith("(the run's key leaves it out)")
    p = io.run_params(io.read(tmp_path / "a.nc").attrs)
    default = {f.name: f.default for f in dataclasses.fields(RunParams)}[name]
    assert getattr(p, name) != default and io.run_key(p) == io.run_key(p.replace(**{name: default}))


# -- size and time: params.estimate ---------------------------------------------------------

def test_a_long_run_says_what_it_will_cost_before_it_starts(capsys, tmp_path):
    """The start-up run at h = 1e-3 (hours to days, by the band model): one note line on stderr before any
    work, in the unit that suits its length."""
    args = cli._run_parser().parse_args(["--scheme", "eulerian", "--extension", "ASM", "--h", "1e-3", "--hdx", "20",
                                         "--scene", "poiseuille_startup", "--out", str(tmp_path / "run.nc")])
    params, _ = cli._prepare(args, "sphcore run")
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("sphcore run: note: ") and " may take about " in err[0], err
    assert " h " in err[0] or " days " in err[0], err
    assert "20000 unknowns x 123 band entries" in err[0] and "11904000 steps" in err[0]
    assert params_module.estimate(params).seconds > 3600
    assert list(tmp_path.iterdir()) == []


def test_a_short_run_says_nothing(capsys, tmp_path):
    args = cli._run_parser().parse_args([*sum(([k, v] for k, v in GOOD.items()), []), "--out", str(tmp_path / "x")])
    cli._prepare(args, "sphcore run")
    assert capsys.readouterr().err == ""


def test_the_api_refuses_a_run_past_the_memory_before_any_work():
    with pytest.raises(ParameterError, match=r"^hdx: the run needs about .* GiB of memory"):
        sphcore.run(RunParams(scheme="eulerian", extension="ASM", h=0.1, hdx=1e6))


def test_the_estimate_is_within_a_factor_of_the_cost():
    """Calibrated on the project's machine (benchmarks/calibrate_estimate.py, which records the
    ratio of every scheme x model); shared and noisy, so only a factor of 5 is asked for, of the
    run's CPU time (the machine's load inflates its wall time)."""
    import time

    p = RunParams(scheme="eulerian", extension="U0M", h=0.01, hdx=20, t_max=0.05, tol=1e-12)
    sphcore.run(p.replace(t_max=1e-9))  # numba's cache loads: outside the timing
    cpu = time.process_time()
    result = sphcore.run(p)
    cpu = time.process_time() - cpu
    cost = params_module.estimate(p, result.dt)
    assert cost.steps == result.steps
    assert 0.2 < cpu / cost.seconds < 5, (cpu, cost.seconds)
    assert result.peak_memory_mb * 2 ** 20 < 3 * cost.memory


# -- the pipeline config: every path stays in the experiment's folder, every key is checked ----------

def _ci_config() -> dict:
    import pathlib

    import yaml

    return yaml.safe_load((pathlib.Path(__file__).parent / "config.ci.yaml").read_text())


def _case(name, **spec):
    return lambda c: c["reports"]["startup"]["cases"].__setitem__(
        name, {"scheme": "eulerian", "extension": "ASM", "h": "1/10", "hdx": 6, **spec})


#: bad configs: (id, edit of the tiny config, the key its one line names, words the line holds)
CONFIG_CASES = [
    ("a case name that climbs out of the folder", _case("../../../../../ESCAPED_{extension}"),
     "reports.startup.../../../../../ESCAPED_{extension}", ["letters, digits, '_', '-' and '.'"]),
    ("a case name with an unclosed brace", _case("x_{"), "reports.startup.x_{", ["'x_{'"]),
    ("a case name with a slash", _case("a/{extension}"), "reports.startup.a/{extension}", ["letters, digits"]),
    ("a case name starting with a dot", _case(".{extension}"), "reports.startup..{extension}", ["letters, digits"]),
    ("a case name with a format spec", _case("x_{h:>99}"), "reports.startup.x_{h:>99}", ["not a run option"]),
    ("a case name with a conversion", _case("{extension!r}"), "reports.startup.{extension!r}", ["not a run option"]),
    ("a case name with an empty field", _case("x{}"), "reports.startup.x{}", ["{}", "not a run option"]),
    ("a case name with a lone closing brace", _case("x_}"), "reports.startup.x_}", ["'x_}'"]),
    ("a case name with a space", _case("a b_{extension}"), "reports.startup.a b_{extension}", ["letters, digits"]),
    ("a case name starting with a dash", _case("-x_{extension}"), "reports.startup.-x_{extension}",
     ["letters, digits"]),
    ("an experiment that climbs out", lambda c: c.__setitem__("experiment", "../../x"), "experiment",
     ["letters, digits"]),
    ("an empty experiment name", lambda c: c.__setitem__("experiment", ""), "experiment", ["letters, digits"]),
    ("a stability case without expect", lambda c: c["reports"]["stability"]["cases"]["plug"].pop("expect"),
     "reports.stability.cases.plug.expect", ["missing", "converged, t_max, diverged"]),
    ("a report sphcore does not make", lambda c: c["reports"].__setitem__(
        "nosuch", {"cases": {"a": {"scheme": "eulerian", "extension": "ASM", "h": "1/10", "hdx": 6}}}),
     "reports.nosuch", ["unknown key", "stability"]),
    ("an experiment named after the committed reports", lambda c: c.__setitem__("experiment", "reports"),
     "experiment", ["'reports' is reserved", "results/reports/", "benchmarks"]),
    ("the reports' name in capitals", lambda c: c.__setitem__("experiment", "Reports"), "experiment",
     ["'Reports' is reserved"]),
    ("the paper's experiment in capitals", lambda c: c.__setitem__("experiment", "Paper"), "experiment",
     ["'Paper' differs from 'paper'", "only in case"]),
    # every path the config makes fits the file system (255 bytes a name), found before any job
    ("an experiment name of 300 characters", lambda c: c.__setitem__("experiment", "e" * 300), "experiment",
     ["300 bytes long", "more than the 255"]),
    ("a case name of 250 characters", _case("c" * 250 + "_{extension}"), f"reports.startup.{'c' * 250}_{{extension}}",
     ["_ASM_", "bytes long", "more than the 255"]),
    ("a {tol} of 1e-300 in a case name (a label of 300 digits)",
     _case("t{tol}_{extension}", tol=1e-300), "reports.startup.t{tol}_{extension}", ["322 bytes long"]),
    ("a heavy case whose job's log name is too long, its run file's not",
     lambda c: c["reports"]["tak_question"]["cases"].__setitem__("p" * 236 + "_{extension}", {
         "scheme": "lagrangian", "model": "particles", "extension": "TAK", "h": "1/10", "hdx": 2, "L1": 13,
         "tol": 1e-3}), f"reports.tak_question.{'p' * 236}_{{extension}}", ["tak_question_ppp", ".log'", "257 bytes"]),
    ("a figure sphcore does not draw", lambda c: c["figures"].__setitem__(
        "fig99", {"scheme": "eulerian", "extension": "ASM", "h": "1/10", "hdx": 6}), "figures.fig99",
     ["unknown key", "fig17"]),
]


@pytest.mark.slow
@pytest.mark.parametrize("edit, key, words", [c[1:] for c in CONFIG_CASES], ids=[c[0] for c in CONFIG_CASES])
def test_a_bad_config_is_one_line_naming_the_key(edit, key, words):
    """Refused when the config is read (the Snakefile calls pipeline.load before any job), one line."""
    from sphcore import pipeline

    config = _ci_config()
    edit(config)
    with pytest.raises(pipeline.ConfigError) as info:
        pipeline.load(config)
    message = str(info.value)
    assert message.startswith(f"config error: {key}: ") and "\n" not in message, message
    for word in words:
        assert word in message, (word, message)


#: the distinct bad inputs of this module, table by table (docs/reliability.md
#: quotes the total); READ_CASES go through READERS, so each is len(READERS) checks
CAMPAIGN = {
    "CLI arguments (CLI_CASES)": lambda: len(CLI_CASES),
    "unwritable --out (UNWRITABLE_CASES)": lambda: len(UNWRITABLE_CASES),
    "--out not a regular file (OUTPUT_CASES)": lambda: len(OUTPUT_CASES),
    "--out names too long (LONG_NAME_CASES)": lambda: len(LONG_NAME_CASES),
    "--out immutable": lambda: 1,
    "bad batches (BATCH_CASES)": lambda: len(BATCH_CASES),
    "damaged files for inspect and open_runs (DAMAGED_CASES)": lambda: len(DAMAGED_CASES),
    "damaged files for every reader (READ_CASES, CONTRACT_CASES among them)": lambda: len(READ_CASES),
    "the pipeline: a refused file made again by its job": lambda: 1,
    "not a folder of runs for open_runs (FOLDER_CASES)": lambda: len(FOLDER_CASES),
    "API parameters (API_CASES)": lambda: len(API_CASES),
    "API: what run refuses (RUN_CASES)": lambda: len(RUN_CASES),
    "API: the support wider than the channel": lambda: 1,
    "API: a run past the memory": lambda: 1,
    "config: the TAK gap": lambda: 1,
    "pipeline configs (CONFIG_CASES)": lambda: len(CONFIG_CASES),
    "manifests not of their files (MANIFEST_CASES)": lambda: len(MANIFEST_CASES),
    "the pipeline: a manifest cut short": lambda: 1,
    "open_runs: a listed run without its file": lambda: 1,
    "experiments written through a link (LINK_CASES)": lambda: len(LINK_CASES),
    "walls just out of reach (the rule's edge)": lambda: 1,
    "options a run ignores, said in one note (IGNORED_CASES)": lambda: len(IGNORED_CASES),
    "the PySPH benchmark's arguments (BENCH_CASES)": lambda: len(BENCH_CASES),
}


#: (argv of `python -m benchmarks.bench_pysph`, words of its one-line refusal)
BENCH_CASES = [
    ("steps within PySPH's warm-up", ["--steps", "5"], ["--steps", "5", "below 6", "untimed"]),
    ("no repeats", ["--repeats", "0"], ["--repeats", "0", "below 1"]),
    ("no trial steps", ["--trial-steps", "0"], ["--trial-steps", "0"]),
    ("no trial rounds", ["--trial-repeats", "-1"], ["--trial-repeats", "-1"]),
    ("negative regulariser", ["--regulariser", "-0.01"], ["--regulariser", "-0.01"]),
    ("regulariser not a number", ["--regulariser", "nan"], ["--regulariser", "nan"]),
]


@pytest.mark.parametrize("argv, words", [c[1:] for c in BENCH_CASES], ids=[c[0] for c in BENCH_CASES])
def test_the_pysph_benchmark_refuses_bad_arguments_before_any_run(argv, words, monkeypatch, tmp_path):
    """One line naming the argument and its value, before PySPH is looked for or anything is run
    or written."""
    import sys
    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))  # the benchmarks package
    from benchmarks import bench_pysph

    monkeypatch.setattr(bench_pysph, "OUT", tmp_path / "bench_pysph.md")
    monkeypatch.setattr(bench_pysph, "pysph_missing", lambda: pytest.fail("PySPH looked for before the check"))
    with pytest.raises(SystemExit) as refused:
        bench_pysph.main(argv)
    message = str(refused.value.code)
    assert len(message.splitlines()) == 1, message
    for word in words:
        assert word in message, (word, message)
    assert list(tmp_path.iterdir()) == []


def test_campaign_size():
    """Count the bad inputs so that the campaign cannot shrink unnoticed (101 before the
    checksums, the model checks and the step budget of every bound; 137 with them; 152 with the
    pipeline configs; 174 with the renames, attribute edits and CF decoding attributes of a run
    file; 192 with the manifests, the links and the reserved experiment names; 197 with the tol
    and wall-volume bounds; 224 with the options ignored or silently changed, the walls out of the
    kernel's reach, the paths too long for the file system, nested batch outputs and an empty path
    for open_runs; tests/test_faults.py holds the read-only experiment folders)."""
    counts = {name: count() for name, count in CAMPAIGN.items()}
    assert sum(counts.values()) >= 224, counts


def test_a_velocity_scale_just_below_the_limit_runs_linearly(tmp_path):
    """Couette is linear in u_top: at u_top = 1e140 (below the limit of 1.3e147 m/s; tol scaled with
    it) the run is the u_top = 1 run times 1e140, to rounding, and its file is finite."""
    base = RunParams(scheme="eulerian", extension="ASM", h=0.1, hdx=2, scene="couette", u_top=1.0)
    big = sphcore.run(base.replace(u_top=1e140, tol=base.tol * 1e140))
    small = sphcore.run(base)
    assert big.steps == small.steps and big.stop_reason == small.stop_reason
    np.testing.assert_allclose(big.u[-1] / 1e140, small.u[-1], rtol=1e-12, atol=1e-14)
    io.read(io.write(big, tmp_path / "big.nc"))
