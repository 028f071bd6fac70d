"""sphcore.io: the netCDF data contract (docs/data.md)."""
from __future__ import annotations

import dataclasses
import json
import pathlib

import numpy as np
import pytest
import xarray as xr

from sphcore import io
from sphcore.params import ParameterError, RunParams

CONTRACT_COORDS = ("x2", "t", "t_wall")
CONTRACT_DATA = ("u", "lap", "u_exact", "u_wall", "lap_wall")
CONTRACT_SCALARS = ("slip", "slip_bottom", "slip_top", "err_max", "err_l2", "residual", "steps",
                 "dt", "wall_time_s", "pairs")
CONTRACT_ATTRS = ("scene", "scheme", "extension", "kernel", "integrator", "stop_reason", "dt_bound",
               "h", "hdx", "hdx_requested", "dx", "gradp", "mu", "rho", "tol", "t_max", "c_visc",
               "sphcore_version", "git_commit", "numba_version", "created", "history", "Conventions")


def test_round_trip_keeps_every_spec8_name(make_result, tmp_path):
    result = make_result(scheme="lagrangian", hdx=2.0, two_d=True, gradp=-5.0, mu=0.5)
    path = io.write(result, tmp_path / "run.nc", command="python -m sphcore run --fake")
    ds = io.read(path)

    for name in CONTRACT_COORDS:
        assert name in ds.coords and ds[name].dims == (name,)
    for name in CONTRACT_DATA + ("u_std", "u_wall_top", "lap_wall_top"):
        assert name in ds.data_vars
    assert ds.u.dims == ds.lap.dims == ds.u_std.dims == ("t", "x2")
    assert ds.u_wall.dims == ds.lap_wall.dims == ("t_wall",)
    for name in CONTRACT_SCALARS + ("peak_memory_mb",):
        assert ds[name].ndim == 0
    for name in CONTRACT_ATTRS:
        assert name in ds.attrs, name

    np.testing.assert_array_equal(ds.u.values, result.u)
    np.testing.assert_array_equal(ds.x2.values, result.x2)
    assert ds.slip.item() == pytest.approx(result.slip)
    assert ds.err_max.item() == pytest.approx(result.err_max)
    assert ds.steps.item() == 123 and ds.pairs.item() == 4567
    assert ds.attrs["gradp"] == -5.0 and ds.attrs["mu"] == 0.5  # not the paper's defaults
    assert ds.attrs["Conventions"] == "CF-1.10"
    assert ds.attrs["history"].endswith("python -m sphcore run --fake")
    assert ds.attrs["stability_bound"] == 1 and ds.attrs["wall_layers"] == -1  # bool, None
    assert ds.attrs["note"] == "fake" and ds.attrs["flag"] == 1  # extra_attrs merged
    assert ds.dt.dtype == np.float64  # units "s" is not decoded as a timedelta


def test_hdx_used_and_requested(make_result):
    ds = io.to_dataset(make_result(h=1 / 15, hdx=512 / 15))  # N = round(512) = 512
    assert ds.attrs["hdx_requested"] == pytest.approx(512 / 15)
    assert ds.attrs["hdx"] == ds.hdx.item() == pytest.approx((1 / 15) * 512)
    assert ds.attrs["dx"] == pytest.approx(1 / 512)
    assert ds.scene.item() == "poiseuille" and ds.h.item() == pytest.approx(1 / 15)


def test_units_and_long_name_everywhere(make_result):
    ds = io.to_dataset(make_result(two_d=True))
    for name, var in ds.variables.items():
        assert var.attrs.get("units") and var.attrs.get("long_name"), name
    assert ds.lap.attrs["units"] == "Pa/m" and ds.x2.attrs["units"] == "m"


def test_u_std_only_for_2d(make_result):
    assert "u_std" not in io.to_dataset(make_result())


def test_provenance_fields():
    import numba  # noqa: F401  the threads are recorded when numba is loaded, as in every run

    prov = io.provenance()
    for key in ("sphcore_version", "git_commit", "git_dirty", "numpy_version", "numba_version",
                "xarray_version", "netcdf4_version", "scipy_version", "host_cores", "threads",
                "created", "Conventions"):
        assert key in prov
    assert prov["git_dirty"] in (-1, 0, 1)
    assert prov["created"].endswith("Z")


def test_nan_refused_naming_the_variable(make_result, tmp_path):
    result = make_result()
    result.lap[-1, 3] = np.nan
    with pytest.raises(ValueError, match="'lap'"):
        io.write(result, tmp_path / "run.nc")
    assert list(tmp_path.iterdir()) == []


def test_an_inf_attribute_is_refused_naming_it(make_result, tmp_path):
    result = make_result()
    result.extra_attrs["dt_force"] = float("inf")
    with pytest.raises(ValueError, match="inf in its attribute 'dt_force'"):
        io.write(result, tmp_path / "run.nc")
    assert list(tmp_path.iterdir()) == []


def test_a_bound_that_does_not_apply_is_not_written(tmp_path):
    """Couette has no force: its file has the bounds that apply and no inf attribute."""
    import math

    import netCDF4

    import sphcore

    path = io.write(sphcore.run(RunParams(scheme="continuous", scene="couette", extension="U0M", h=1 / 10, hdx=6)),
                    tmp_path / "couette.nc")
    with netCDF4.Dataset(path) as nc:
        attrs = {k: nc.getncattr(k) for k in nc.ncattrs()}
    assert "dt_force" not in attrs and "dt_viscous" in attrs
    assert not [k for k, v in attrs.items() if isinstance(v, float) and not math.isfinite(v)]


def test_atomic_write_leaves_only_the_file(make_result, tmp_path):
    path = io.write(make_result(), tmp_path / "deep" / "er" / "run.nc")
    assert [p.name for p in path.parent.iterdir()] == ["run.nc"]
    io.write(make_result(), path)  # overwrite in place
    assert [p.name for p in path.parent.iterdir()] == ["run.nc"]


def test_failed_write_removes_temp_file(make_result, tmp_path, monkeypatch):
    def boom(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(io, "_netcdf", boom)
    with pytest.raises(OSError, match="disk full"):
        io.write(make_result(), tmp_path / "run.nc")
    assert list(tmp_path.iterdir()) == []


def test_file_equals_to_dataset_and_has_no_fill_values(make_result, tmp_path):
    """The netCDF4 writer and the in-memory Dataset agree; coordinates carry no _FillValue (CF)."""
    import netCDF4

    result = make_result(scheme="lagrangian", hdx=2.0, two_d=True)
    path = io.write(result, tmp_path / "run.nc")
    xr.testing.assert_identical(io.read(path).drop_attrs(), io.to_dataset(result).drop_attrs())
    with netCDF4.Dataset(path) as nc:
        assert all("_FillValue" not in v.ncattrs() for v in nc.variables.values())
        assert nc.getncattr("title").startswith("sphcore run: poiseuille flow, lagrangian scheme")


def test_every_reader_reads_the_bytes_as_stored(make_result, tmp_path):
    """One reading (docs/data.md): io.read, io.scalars and io.profiles give what netCDF4 reads with
    no decoding, and the file lists every variable it holds."""
    import netCDF4

    path = io.write(make_result(two_d=True), tmp_path / "run.nc")
    ds, runs = io.read(path), io.scalars([path])
    (grid,) = io.profiles(runs).values()
    with netCDF4.Dataset(path) as nc:
        nc.set_auto_maskandscale(False)
        assert nc.getncattr(io.VARIABLE_NAMES).split() == list(nc.variables)
        for name, var in nc.variables.items():
            np.testing.assert_array_equal(ds[name].values, var[...])
            assert ds[name].dims == var.dimensions, name
            assert ds[name].attrs == {k: v for k, v in var.__dict__.items() if k != "coordinates"}, name
    for name in io.SCALARS:
        if name in ds:
            assert runs[name].item() == ds[name].item(), name
    np.testing.assert_array_equal(grid.u.isel(run=0).values, ds.u.values)


def test_check_output_path(tmp_path):
    io.check_output_path(tmp_path / "new" / "dir" / "run.nc")  # creatable: fine
    assert list(tmp_path.iterdir()) == []  # ... and nothing created
    with pytest.raises(ParameterError, match="^out: cannot write to .*is a directory"):
        io.check_output_path(tmp_path)
    (tmp_path / "file").write_text("x")
    with pytest.raises(ParameterError, match="is not a directory"):
        io.check_output_path(tmp_path / "file" / "run.nc")


@pytest.mark.parametrize("damage", ["missing", "garbage", "truncated", "incomplete"])
def test_bad_files_raise_run_file_error(make_result, tmp_path, damage):
    path = tmp_path / "run.nc"
    if damage == "garbage":
        path.write_bytes(b"not a netCDF file\n" * 10)
    elif damage == "truncated":
        io.write(make_result(), path)
        path.write_bytes(path.read_bytes()[:2000])
    elif damage == "incomplete":
        io.to_dataset(make_result()).drop_vars("slip").to_netcdf(path)
    with pytest.raises(io.RunFileError) as info:
        io.read(path)
    message = str(info.value)
    assert str(path) in message and "\n" not in message
    if damage == "incomplete":
        assert "slip" in message


def test_open_runs_stacks_scalars_and_keeps_profiles_per_h_and_hdx(make_result, tmp_path):
    runs = [make_result(scheme="eulerian", extension="ASM", h=1 / 20, hdx=2),
            make_result(scheme="eulerian", extension="U0M", h=1 / 30, hdx=2, integrator="steady"),
            make_result(scheme="eulerian", extension="TAK", h=1 / 20, hdx=2, n_t=4, n_wall=70),
            make_result(scheme="lagrangian", extension="ASM", h=1 / 20, hdx=4, two_d=True)]
    for k, r in enumerate(runs):
        io.write(r, tmp_path / r.params.scheme / f"run{k}.nc")

    ds = io.open_runs(tmp_path)
    assert ds.sizes == {"run": 4}  # scalars only: no union of grids
    names = list(ds.indexes["run"].names)
    assert names[:3] == list(io.ORIGIN) and set(names) >= {f.name for f in dataclasses.fields(RunParams)}
    assert set(ds.coords) - {"run"} == set(names)  # every coordinate is a level of the one index
    assert set(ds.study.values) == {""}  # no manifest above these files: not made by a pipeline
    one = ds.sel(scheme="eulerian", extension="U0M")
    assert one.sizes["run"] == 1
    assert one.integrator.item() == "steady" and one.stop_reason.item() == "converged"
    assert ds.sel(scheme="eulerian", integrator="euler", h=1 / 20).sizes["run"] == 2  # any combination
    np.testing.assert_allclose(sorted(ds.slip.values), sorted(r.slip for r in runs))

    grids = io.profiles(ds)
    assert sorted(grids) == ["eulerian_h1-20_hdx2", "eulerian_h1-30_hdx2", "lagrangian_h1-20_hdx4"]
    same_grid = grids["eulerian_h1-20_hdx2"]  # ASM and TAK at h = 1/20: 3 and 4 snapshots, 50 and 70 samples
    assert same_grid.sizes == {"run": 2, "snapshot": 4, "x2": 40, "sample": 70}
    asm = same_grid.sel(extension="ASM")
    np.testing.assert_array_equal(asm.u.isel(run=0).values[:3], runs[0].u)
    assert np.isnan(asm.u.isel(run=0).values[3]).all()  # padded only to the longest run of its key
    np.testing.assert_array_equal(grids["lagrangian_h1-20_hdx4"].u_std.isel(run=0).values, runs[3].u_std)
    assert same_grid.sel(integrator="euler").sizes["run"] == 2  # the profiles take sel too


def test_open_runs_indexes_the_requested_hdx_with_the_achieved_one_beside(make_result, tmp_path):
    """h/dx = 512/15 = 34.133 asked for gives 1/dx = round(hdx/h) and h/dx = 34.133, 34.15 and 34.125
    at h = 1/15, 1/20, 1/40; the index holds the requested one, so one sel finds all three."""
    for h in (1 / 15, 1 / 20, 1 / 40):
        io.write(make_result(h=h, hdx=512 / 15), tmp_path / f"h{round(1 / h)}.nc")
    ds = io.open_runs(tmp_path)
    assert ds.sel(hdx=512 / 15).sizes["run"] == 3
    assert sorted(np.round(ds.hdx_used.values, 4)) == [34.125, 34.1333, 34.15]
    assert (ds.hdx_requested.values == ds.hdx.values).all()


def _experiment(tmp_path, make_result, rows):
    """A folder as the pipeline makes it: run files and the manifest listing them (`rows`:
    (name, study, case, result))."""
    folder = tmp_path / "results" / "x" / "runs"
    for name, _, _, result in rows:
        io.write(result, folder / name)
    (folder / io.MANIFEST).write_text(io.manifest_text((name, "x", study, case, io.recorded_key(result.params))
                                                       for name, study, case, result in rows))
    return folder


def test_open_runs_names_the_study_and_leaves_out_files_no_config_makes(make_result, tmp_path):
    """Two runs with the same scheme, extension, h and h/dx, one of the grid and one of a report's
    cases: the study tells them apart and sel takes it. A file the manifest does not list (a
    run of an earlier config) is left out with one warning; duplicate keys cannot arise (the
    path is a coordinate of the index)."""
    same = dict(scheme="eulerian", extension="ASM", h=1 / 20, hdx=2)
    folder = _experiment(tmp_path, make_result, [("grid/a.nc", "grid", "", make_result(**same)),
                                                 ("cases/couette/b.nc", "couette", "b", make_result(**same)),
                                                 ("grid/c.nc", "grid", "", make_result(**same, model="column"))])
    io.write(make_result(**same), folder / "grid" / "stale.nc")
    with pytest.warns(io.StaleRunsWarning, match="left out 1 run file"):
        ds = io.open_runs(folder)
    assert ds.sizes["run"] == 3 and not any("stale" in p for p in ds.path.values)
    assert ds.sel(study="grid").sizes["run"] == 2 and ds.sel(study="couette").case.item() == "b"
    assert ds.indexes["run"].is_unique
    with pytest.warns(io.StaleRunsWarning):  # below the manifest's folder too
        assert io.open_runs(folder / "grid").sizes["run"] == 2


@pytest.mark.parametrize("select", ["0-d", "one run", "full key"])
def test_profiles_takes_any_selection(make_result, tmp_path, select):
    for k, h in enumerate((1 / 20, 1 / 30)):
        io.write(make_result(h=h), tmp_path / f"r{k}.nc")
    ds = io.open_runs(tmp_path)
    key = {name: ds[name].values[0] for name in ds.indexes["run"].names}
    picked = {"0-d": ds.isel(run=0), "one run": ds.sel(h=1 / 20), "full key": ds.sel(**key)}[select]
    grids = io.profiles(picked)
    assert list(grids) == ["eulerian_h1-20_hdx2"] and grids["eulerian_h1-20_hdx2"].sizes["run"] == 1


@pytest.mark.parametrize("bad, words", [
    (lambda ds: "results/runs", "got str"),
    (lambda ds: ds.drop_vars("path"), "no 'path' coordinate"),
    (lambda ds: ds.isel(run=[]), "holds no run"),
])
def test_profiles_refuses_bad_input_in_one_line(make_result, tmp_path, bad, words):
    io.write(make_result(), tmp_path / "r.nc")
    ds = io.open_runs(tmp_path)
    with pytest.raises(ValueError, match=words) as info:
        io.profiles(bad(ds.reset_index("run") if "path" in words else ds))
    assert "\n" not in str(info.value)


def test_open_runs_empty_or_corrupt_folder(make_result, tmp_path):
    with pytest.raises(io.RunFileError, match="no run files"):
        io.open_runs(tmp_path)
    with pytest.raises(io.RunFileError, match="no such folder"):
        io.open_runs(tmp_path / "missing")
    io.write(make_result(), tmp_path / "good.nc")
    (tmp_path / "bad.nc").write_bytes(b"\x89HDF\r\n\x1a\n broken")
    with pytest.raises(io.RunFileError, match="bad.nc"):
        io.open_runs(tmp_path)


def test_the_writer_refuses_a_file_of_another_run(make_result, tmp_path):
    """A keyed run path of the pipeline (same_run) never changes its content: a file of other
    parameters is refused before anything is written; the same run (another thread count) and a
    file that is not a run may be replaced."""
    path = io.write(make_result(mu=0.5), tmp_path / "run.nc")
    with pytest.raises(ParameterError, match=r"^out: refusing to replace .*run.nc.*mu 0.5 there, 0.7 here"):
        io.write(make_result(mu=0.7), path, same_run=True)
    assert io.read(path).attrs["mu"] == 0.5 and [p.name for p in tmp_path.iterdir()] == ["run.nc"]
    io.write(make_result(mu=0.5, threads=2), path, same_run=True)
    io.write(make_result(mu=0.7), path)  # a path of one's own: replaced
    (tmp_path / "junk.nc").write_bytes(b"junk")
    io.write(make_result(), tmp_path / "junk.nc", same_run=True)


# -- the verification record (docs/data.md, "The verification record") ---------------------------

@pytest.fixture
def settle(monkeypatch):
    """Files count as settled 20 ms after their last change (not 2 s): settle() waits that long."""
    import time

    monkeypatch.setattr(io, "SETTLE_S", 0.02)
    return lambda: time.sleep(0.03)


@pytest.fixture
def reads(monkeypatch):
    """The paths io._reading opened (every reader's one reading), in order."""
    opened, real = [], io._reading
    monkeypatch.setattr(io, "_reading", lambda path: opened.append(pathlib.Path(path)) or real(path))
    return opened


def _recorded(folder) -> dict:
    return json.loads((folder / io.RECORD).read_text())["files"]


def test_a_second_look_reads_no_file(make_result, tmp_path, settle, reads):
    """open_runs and the pipeline's check of its run files read each settled file once: the second
    look takes every reading from the folders' records, and gives the same Dataset as the first."""
    folder = _experiment(tmp_path, make_result, [("grid/a.nc", "grid", "", make_result(h=1 / 20)),
                                                 ("grid/b.nc", "grid", "", make_result(h=1 / 30)),
                                                 ("cases/c/c.nc", "c", "c", make_result(scheme="lagrangian"))])
    settle()
    first = io.open_runs(folder)
    assert sorted(p.name for p in reads) == ["a.nc", "b.nc", "c.nc"]
    assert sorted(_recorded(folder / "grid")) == ["a.nc", "b.nc"]
    assert list(_recorded(folder / "cases" / "c")) == ["c.nc"]
    reads.clear()
    second = io.open_runs(folder)
    assert reads == []
    xr.testing.assert_identical(first, second)
    for path in folder.rglob("*.nc"):  # the recorded attributes are netCDF4's, types and all
        fresh, recorded = io.checked([path], record=False)[path]["attrs"], io.check(path)
        assert list(fresh) == list(recorded)
        for name, value in fresh.items():
            assert type(recorded[name]) is type(value) and np.array_equal(recorded[name], value), name
    assert reads == [path for path in folder.rglob("*.nc")]  # record=False only


def test_the_pipeline_check_reads_a_run_once(make_result, tmp_path, settle, reads):
    import yaml

    from sphcore import pipeline

    plan = pipeline.load(yaml.safe_load((pathlib.Path(__file__).parent / "config.ci.yaml").read_text()))
    runs = sorted(plan.runs)[:3]
    for run, h in zip(runs, (1 / 20, 1 / 30, 1 / 40)):
        io.write(make_result(h=h), tmp_path / run)
    settle()
    first = pipeline.check_runs(plan, tmp_path, code="x")
    assert len(reads) == 3
    reads.clear()
    assert pipeline.check_runs(plan, tmp_path, code="x") == first and reads == []


def _edit_recorded(path, edit):
    """netCDF4 in append mode on a recorded file (same inode; the checksums not updated)."""
    import netCDF4

    with netCDF4.Dataset(path, "a") as nc:
        edit(nc)


EDITS = {
    "data": lambda nc: nc.variables["lap"].__setitem__((0, 0), 1.5),
    "attribute": lambda nc: nc.setncattr("tol", 0.2),
    "renamed variable": lambda nc: nc.renameVariable("slip_top", "slip_upper"),
}


@pytest.mark.parametrize("edit", sorted(EDITS))
def test_the_record_finds_a_file_changed_after_it(make_result, tmp_path, settle, edit):
    path = io.write(make_result(), tmp_path / "run.nc")
    settle()
    io.check(path)
    assert list(_recorded(tmp_path)) == ["run.nc"]
    _edit_recorded(path, EDITS[edit])
    for read in (io.check, lambda p: io.scalars([p]), lambda p: io.open_runs(p.parent)):
        with pytest.raises(io.RunFileError, match=f"^{path}: "):
            read(path)


def test_the_record_finds_a_same_size_edit_with_its_mtime_restored(make_result, tmp_path, settle):
    """Bytes changed in place, the size, inode and mtime kept (os.utime): the ctime, which no user
    sets, tells."""
    import os

    path = io.write(dataclasses.replace(make_result(), residual=0.0512345), tmp_path / "run.nc")
    settle()
    io.check(path)
    before = os.stat(path)
    data = bytearray(path.read_bytes())
    first = np.array([0.0512345], dtype="<f8").tobytes()
    assert data.count(first) == 1
    data[data.find(first):data.find(first) + 8] = np.array([0.06], dtype="<f8").tobytes()
    with open(path, "r+b") as f:
        f.write(bytes(data))
    os.utime(path, ns=(before.st_atime_ns, before.st_mtime_ns))
    after = os.stat(path)
    assert (after.st_size, after.st_mtime_ns, after.st_ino) == (before.st_size, before.st_mtime_ns, before.st_ino)
    with pytest.raises(io.RunFileError, match=f"^{path}: residual does not match its checksum"):
        io.check(path)


def test_the_record_gives_a_replaced_file_its_own_reading(make_result, tmp_path, settle):
    """Another run file of the same size renamed over a recorded one: the new file is read."""
    path = io.write(dataclasses.replace(make_result(), residual=0.05), tmp_path / "run.nc")
    other = io.write(dataclasses.replace(make_result(), residual=0.07), tmp_path / "other.tmp")
    assert path.stat().st_size == other.stat().st_size
    settle()
    assert io.scalars([path]).residual.item() == 0.05
    other.replace(path)
    assert io.scalars([path]).residual.item() == 0.07


def test_the_record_keeps_no_file_younger_than_the_clock_tick(make_result, tmp_path, reads):
    """A file changed less than SETTLE_S ago is read and verified but not recorded (a second write
    within the file system's timestamp tick would keep its stamp): it is read again next time."""
    path = io.write(make_result(), tmp_path / "run.nc")
    io.check(path)
    io.check(path)
    assert reads == [path, path] and not (tmp_path / io.RECORD).exists()


@pytest.mark.parametrize("spoil", ["garbage", "another reader"])
def test_a_record_of_another_reader_or_garbage_is_ignored(make_result, tmp_path, settle, reads, spoil):
    path = io.write(make_result(), tmp_path / "run.nc")
    settle()
    io.check(path)
    record = tmp_path / io.RECORD
    if spoil == "garbage":
        record.write_text('{"reader": ')
    else:
        record.write_text(record.read_text().replace(io._reader(), "another sphcore"))
    reads.clear()
    assert io.check(path)["tol"] == make_result().params.tol and reads == [path]
    assert list(_recorded(tmp_path)) == ["run.nc"]  # and recorded again
