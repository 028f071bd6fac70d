"""Faults: a run killed mid-way (SIGKILL, SIGTERM, SIGHUP, Ctrl-C) leaves no file at its output
path and no temporary file, a signal exits with one line and status 128 + the signal, a full
disk is one line with the old file kept, a reader of stdout that goes away is no error, and a
broken or unwritable numba cache costs a recompile and one warning line, never a run."""
import errno
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from sphcore import cli, io

ROOT = Path(__file__).resolve().parents[1]


def default_sigint():
    """preexec_fn: SIGINT back to its default in the child, so that Python turns it into
    KeyboardInterrupt even when this test process was started with SIGINT ignored (as a
    background job of a non-interactive shell is)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)

LONG_RUN = ["--scheme", "eulerian", "--extension", "U0M", "--h", "1/60", "--hdx", "20",
            "--tol", "1e-9", "--t-max", "50"]


def wait_for_a_step(proc, deadline_s=120):
    """Read the run's stderr until the progress log's first line: it is stepping (the cost note
    of a long run comes before it)."""
    deadline = time.time() + deadline_s
    while time.time() < deadline:
        line = proc.stderr.readline()
        if line.startswith("eulerian/U0M: step"):
            return
        assert line.startswith("sphcore run: note:"), line
    raise AssertionError("the run never reported a step")


@pytest.mark.slow
def test_sigkill_mid_run_leaves_no_output(tmp_path):
    out = tmp_path / "killed" / "run.nc"
    proc = subprocess.Popen([sys.executable, "-m", "sphcore", "run", *LONG_RUN, "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        # wait until it is stepping: the progress log prints its first line after the first chunk
        wait_for_a_step(proc)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL
    assert not out.exists()
    leftovers = list(out.parent.glob("*")) if out.parent.exists() else []
    assert all(not p.name.endswith(".nc") for p in leftovers), leftovers


@pytest.mark.slow
def test_a_completed_run_replaces_the_file_atomically(tmp_path):
    out = tmp_path / "run.nc"
    args = [sys.executable, "-m", "sphcore", "run", "--scheme", "eulerian", "--extension", "ASM",
            "--h", "1/10", "--hdx", "2", "--out", str(out)]
    subprocess.run(args, check=True, capture_output=True)
    first = io.read(out)
    subprocess.run(args + ["--tol", "0.01"], check=True, capture_output=True)
    second = io.read(out)
    assert float(first.attrs["tol"]) == 0.1 and float(second.attrs["tol"]) == 0.01
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.nc"]


@pytest.mark.slow
@pytest.mark.parametrize("sig, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143), (signal.SIGHUP, 129)])
def test_a_signal_mid_run_exits_with_one_line(sig, status, tmp_path):
    """Ctrl-C (inside numba's loop: no 'SystemError: CPUDispatcher ... returned a result with an
    exception set'), SIGTERM and SIGHUP: status 128 + signal, one line, nothing written."""
    out = tmp_path / "run.nc"
    proc = subprocess.Popen([sys.executable, "-m", "sphcore", "run", *LONG_RUN, "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=default_sigint)
    try:
        wait_for_a_step(proc)
        time.sleep(0.3)  # inside a jitted chunk
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == status, err
    lines = [line for line in err.splitlines() if "step" not in line and "stopped" not in line]
    assert lines == [f"sphcore run: interrupted ({sig.name}); the run being made was not written"], err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_sigterm_mid_batch_keeps_the_finished_runs_and_exits_143(tmp_path):
    done, long_ = tmp_path / "done.nc", tmp_path / "long.nc"
    quick = "--scheme eulerian --extension ASM --h 1/10 --hdx 2"
    proc = subprocess.Popen([sys.executable, "-m", "sphcore", "batch", f"{quick} --out {done}",
                             f"{' '.join(LONG_RUN)} --out {long_}"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.time() + 120
        while not proc.stderr.readline().startswith("eulerian/U0M: step"):
            assert time.time() < deadline and proc.poll() is None
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143 and "Traceback" not in err, err
    assert err.strip().splitlines()[-1] == "sphcore batch: interrupted (SIGTERM); the run being made was not written"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["done.nc"]
    io.read(done)


#: a run whose write stops half-way (the file exists, the data is not all in) until it is signalled
SLOW_WRITE = """
import sys, time
from sphcore import cli, io
real = io._netcdf
def slow(variables, attrs, path):
    real(variables, attrs, path)
    print("writing", file=sys.stderr, flush=True)
    time.sleep(60)
io._netcdf = slow
raise SystemExit(cli.main(sys.argv[1:]))
"""


@pytest.mark.slow
@pytest.mark.parametrize("sig, status", [(signal.SIGTERM, 143), (signal.SIGINT, 130), (signal.SIGHUP, 129)])
def test_a_signal_during_the_write_leaves_no_temporary_file(sig, status, tmp_path):
    out = tmp_path / "run.nc"
    out.write_text("the old file")
    argv = ["run", "--scheme", "eulerian", "--extension", "ASM", "--h", "1/10", "--hdx", "2", "--out", str(out)]
    proc = subprocess.Popen([sys.executable, "-c", SLOW_WRITE, *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, cwd=ROOT, preexec_fn=default_sigint)
    try:
        deadline = time.time() + 120
        while proc.stderr.readline().strip() != "writing":
            assert time.time() < deadline and proc.poll() is None
        assert len(list(tmp_path.glob(".run.nc.*.tmp"))) == 1  # the write is under way
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == status and "Traceback" not in err, err
    assert err.strip().splitlines()[-1] == f"sphcore run: interrupted ({sig.name}); the run being made was not written"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.nc"] and out.read_text() == "the old file"


@pytest.mark.slow
def test_a_write_killed_outright_leaves_a_temporary_file_the_next_write_removes(tmp_path, make_result):
    """SIGKILL during the write runs no handler: its .NAME.HOST-PID.XXXXXXXX.tmp stays, until the
    next write of that file removes it (its writer no longer runs); the temporary file of a writer
    that still runs, or of another host, is left alone."""
    out = tmp_path / "run.nc"
    argv = ["run", "--scheme", "eulerian", "--extension", "ASM", "--h", "1/10", "--hdx", "2", "--out", str(out)]
    proc = subprocess.Popen([sys.executable, "-c", SLOW_WRITE, *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, cwd=ROOT)
    try:
        deadline = time.time() + 120
        while proc.stderr.readline().strip() != "writing":
            assert time.time() < deadline and proc.poll() is None
    finally:
        proc.kill()
        proc.communicate(timeout=60)
    (stale,) = tmp_path.glob(".run.nc.*.tmp")
    assert stale.stat().st_size > 0 and not out.exists()
    host = io.temporary_prefix("run.nc", 255).split(".")[3].split("-")[0]
    live = tmp_path / f".run.nc.{host}-{os.getpid():07d}.abcdefgh.tmp"  # a write of this process, under way
    elsewhere = tmp_path / f".run.nc.{'0' * 8 if host != '0' * 8 else '1' * 8}-{proc.pid:07d}.abcdefgh.tmp"
    live.write_text("x")
    elsewhere.write_text("x")
    io.write(make_result(), out)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([live.name, elsewhere.name, "run.nc"])
    io.read(out)


@pytest.mark.slow
def test_inspect_into_a_closed_pipe_is_quiet(tmp_path, make_result):
    """`python -m sphcore inspect f.nc | head -1`: the reader goes away; no BrokenPipeError."""
    path = io.write(make_result(), tmp_path / "run.nc")
    read, write = os.pipe()
    os.close(read)  # the reader is gone before the first byte
    try:
        proc = subprocess.run([sys.executable, "-m", "sphcore", "inspect", str(path)], stdout=write,
                              stderr=subprocess.PIPE, text=True, timeout=60)
    finally:
        os.close(write)
    assert proc.returncode == 141 and proc.stderr == "", proc.stderr
    head = subprocess.run(f"{sys.executable} -m sphcore inspect {path} | head -1", shell=True, capture_output=True,
                          text=True, timeout=60)
    assert head.stdout.startswith("run ") and head.stderr == "", head.stderr


# -- a full disk --------------------------------------------------------------------------

@pytest.fixture
def tiny_disk(tmp_path):
    """A 64 KiB tmpfs (root only): a real full disk."""
    folder = tmp_path / "tiny"
    folder.mkdir()
    if os.geteuid() != 0 or subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(folder)],
                                           capture_output=True).returncode != 0:
        pytest.skip("needs root to mount a tiny tmpfs")
    yield folder
    subprocess.run(["umount", "-l", str(folder)], capture_output=True)


GOOD_RUN = ["run", "--scheme", "eulerian", "--extension", "ASM", "--h", "1/10", "--hdx", "2"]


def _disk_full_checks(code, err, folder):
    lines = [line for line in err.strip().splitlines() if line.startswith("sphcore")]  # not the progress log
    assert code == 1 and len(lines) == 1, err
    assert "no space left on device; nothing written" in lines[0] and "Traceback" not in err
    assert sorted(p.name for p in folder.iterdir()) == ["run.nc"]  # no temporary file
    assert (folder / "run.nc").read_text() == "old"  # the old file is kept


def test_a_full_disk_is_one_line_and_keeps_the_old_file(tiny_disk, capsys):
    (tiny_disk / "run.nc").write_text("old")
    filler = tiny_disk / "filler"
    with open(filler, "wb") as f:  # take all but a few KiB: the run file (~40 KiB) cannot fit
        try:
            f.write(b"x" * (56 << 10))
        except OSError:
            pass
    code = cli.main([*GOOD_RUN, "--out", str(tiny_disk / "run.nc")])
    filler.unlink()
    _disk_full_checks(code, capsys.readouterr().err, tiny_disk)


@pytest.mark.parametrize("room", ["a few KiB", "none"])
def test_a_full_disk_into_new_folders_says_so_and_leaves_no_folder(tiny_disk, capsys, room):
    """With no block left HDF5 cannot even create the file and says EACCES: still 'no space left';
    the folders made for the file are removed again."""
    filler = tiny_disk / "filler"
    fd = os.open(filler, os.O_WRONLY | os.O_CREAT)
    try:  # unbuffered: the last partial write fails here, not at a close
        os.write(fd, b"x" * (56 << 10))
        while room == "none":
            os.write(fd, b"x" * 512)
    except OSError:
        pass
    finally:
        os.close(fd)
    code = cli.main([*GOOD_RUN, "--out", str(tiny_disk / "a" / "b" / "run.nc")])
    err = capsys.readouterr().err
    lines = [line for line in err.strip().splitlines() if line.startswith("sphcore")]
    assert code == 1 and len(lines) == 1 and "no space left on device; nothing written" in lines[0], err
    assert sorted(p.name for p in tiny_disk.iterdir()) == ["filler"]
    filler.unlink()


@pytest.mark.parametrize("where", ["HDF error", "OSError ENOSPC"])
def test_enospc_from_the_writer_is_one_line(where, tmp_path, monkeypatch, capsys):
    """The same without root: the writer fails as HDF5 and the OS report a full disk."""
    (tmp_path / "run.nc").write_text("old")

    def full(variables, attrs, path):
        Path(path).write_bytes(b"half a file")
        if where == "HDF error":
            monkeypatch.setattr(io, "_disk_full", lambda folder, need=0: True)
            raise RuntimeError("NetCDF: HDF error")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(io, "_netcdf", full)
    code = cli.main([*GOOD_RUN, "--out", str(tmp_path / "run.nc")])
    _disk_full_checks(code, capsys.readouterr().err, tmp_path)


# -- numba's cache --------------------------------------------------------------------------

#: a run that compiles into numba's cache: the steady solve, whose cold run took 6.1-7.3 s on the 2-core
#: machine where the explicit integrator's took 7.8-11.4 (each cache test below compiles cold once or twice)
TINY = ["-m", "sphcore", *GOOD_RUN, "--integrator", "steady"]


def clean_env(**changes) -> dict:
    """This process's environment without the cache folder sphcore chose for it, plus `changes`."""
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "SPHCORE_NUMBA_CACHE_DIR")}
    env.update({k: str(v) for k, v in changes.items()})
    return env


def tiny_run(out, env, cwd=ROOT):
    proc = subprocess.run([sys.executable, *TINY, "--out", str(out)], env=env, cwd=cwd, capture_output=True,
                          text=True, timeout=600)
    warnings = [line for line in proc.stderr.splitlines() if line.startswith("sphcore: warning:")]
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stderr
    assert Path(out).exists()
    return warnings


@pytest.fixture
def read_only(tmp_path):
    """make(folder): that folder becomes read-only for everyone, root included (a read-only tmpfs
    as root, chmod 0555 otherwise), keeping what was copied into it beforehand."""
    mounted = []

    def make(folder, fill=None):
        folder.mkdir(parents=True, exist_ok=True)
        if os.geteuid() == 0:
            if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64m", "tmpfs", str(folder)],
                              capture_output=True).returncode != 0:
                pytest.skip("root, but cannot mount a tmpfs")
            mounted.append(folder)
            if fill:
                fill(folder)
            subprocess.run(["mount", "-o", "remount,ro", str(folder)], check=True)
        else:
            if fill:
                fill(folder)
            for path in [folder, *folder.rglob("*")]:
                if path.is_dir():
                    path.chmod(0o555)
        return folder

    yield make
    for folder in reversed(mounted):
        subprocess.run(["umount", "-l", str(folder)], capture_output=True)
    for path in tmp_path.rglob("*"):
        if path.is_dir() and not path.is_symlink():
            path.chmod(0o755)


@pytest.mark.slow  # a cold numba compile in a subprocess
def test_a_truncated_cache_file_costs_a_recompile_and_one_warning(tmp_path):
    env = clean_env(XDG_CACHE_HOME=tmp_path / "cache")
    assert tiny_run(tmp_path / "a.nc", env) == []  # fills the cache
    damaged = sorted((tmp_path / "cache").rglob("*.nbc"))
    assert damaged
    for path in damaged:
        path.write_bytes(path.read_bytes()[:100])
    warnings = tiny_run(tmp_path / "b.nc", env)
    assert len(warnings) == 1 and "damaged" in warnings[0] and "UnpicklingError" in warnings[0], warnings
    assert tiny_run(tmp_path / "c.nc", env) == []  # the cache is whole again


@pytest.mark.slow  # three subprocesses that import sphcore
def test_a_second_copy_of_the_same_sources_loads_the_first_ones_cache(tmp_path):
    """Another clone of the same commit compiles nothing: the cache is found by the simulation
    code's state and the file's place in the package, not by the clone's path; a copy with
    edited simulation code compiles anew, one with an edited figure does not. (One small jitted
    function stands for all: each is found the same way.)"""
    env = clean_env(XDG_CACHE_HOME=tmp_path / "cache")
    for name in ("one", "two", "edited", "plot_edited"):
        shutil.copytree(ROOT / "sphcore", tmp_path / name / "sphcore", ignore=shutil.ignore_patterns("__pycache__"))
    for edited in ("edited/sphcore/version.py", "plot_edited/sphcore/plots.py"):
        with open(tmp_path / edited, "a") as f:
            f.write("# another source state\n")

    def wrap_in(copy):
        code = "from sphcore.schemes import particle_loops as lk; assert lk.wrap(2.5, 1.0) == 0.5"
        proc = subprocess.run([sys.executable, "-c", code], env={**env, "PYTHONPATH": str(tmp_path / copy)},
                              cwd=tmp_path, capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0 and not proc.stderr, proc.stderr
        return {p: p.stat().st_mtime_ns for p in (tmp_path / "cache").rglob("*.nb[ic]")}

    first = wrap_in("one")
    assert first
    assert wrap_in("two") == first  # loaded: not one entry compiled or written again
    both = wrap_in("edited")
    assert len(both) == 2 * len(first)  # a folder of its own for the edited simulation code
    assert wrap_in("plot_edited") == both  # loaded from the first folder: a figure's code holds no loop
    # a NUMBA_CACHE_DIR of the user's holds every source state: there each copy keeps its own files
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "cache" / "user")
    first = wrap_in("one")
    assert len(wrap_in("two")) == len(first) + 2  # the index and the data file of "two"'s own


@pytest.mark.slow  # a cold numba compile in a subprocess
def test_a_cache_on_a_full_disk_is_one_warning(tiny_disk, tmp_path):
    warnings = tiny_run(tmp_path / "a.nc", clean_env(XDG_CACHE_HOME=tiny_disk))
    assert len(warnings) == 1 and "No space left on device" in warnings[0], warnings


@pytest.mark.slow  # a cold numba compile in a subprocess
def test_an_unwritable_cache_folder_falls_back_to_the_temporary_folder(read_only, tmp_path):
    home = read_only(tmp_path / "home")  # no XDG_CACHE_HOME: ~/.cache, read-only
    (tmp_path / "tmp").mkdir()
    src = tmp_path / "src"  # a writable copy of the sources: numba could fall back to its __pycache__
    shutil.copytree(ROOT / "sphcore", src / "sphcore", ignore=shutil.ignore_patterns("__pycache__"))
    env = clean_env(HOME=home, TMPDIR=tmp_path / "tmp", PYTHONPATH=src)
    env.pop("XDG_CACHE_HOME", None)
    warnings = tiny_run(tmp_path / "a.nc", env, cwd=tmp_path)
    assert len(warnings) == 1 and "not writable" in warnings[0] and str(tmp_path / "tmp") in warnings[0], warnings
    assert list((tmp_path / "tmp").rglob("*.nbi"))  # cached there, keyed by the simulation hash
    assert not list(src.rglob("*.nbi"))  # and never next to the sources
    assert tiny_run(tmp_path / "b.nc", env, cwd=tmp_path) == [warnings[0]]  # loaded: no other warning


@pytest.mark.slow  # a cold numba compile in a subprocess
def test_read_only_sources_and_no_writable_cache_still_run(read_only, tmp_path):
    """numba's 'RuntimeError: cannot cache function ...: no locator available' case: the sources
    read-only (an installed copy), the cache folders too, and a temporary folder that is."""
    src = read_only(tmp_path / "src", fill=lambda folder: shutil.copytree(
        ROOT / "sphcore", folder / "sphcore", ignore=shutil.ignore_patterns("__pycache__")))
    nowhere = read_only(tmp_path / "nowhere")
    (tmp_path / "tmp").mkdir()
    env = clean_env(HOME=nowhere, XDG_CACHE_HOME=nowhere, TMPDIR=tmp_path / "tmp", PYTHONPATH=src,
                    PYTHONDONTWRITEBYTECODE=1)
    warnings = tiny_run(tmp_path / "a.nc", env, cwd=tmp_path)
    assert len(warnings) == 1 and "not writable" in warnings[0], warnings


def test_no_writable_folder_at_all_compiles_uncached(monkeypatch, capsys):
    from sphcore import cache

    monkeypatch.setattr(cache, "_writable", lambda folder: "Read-only file system")
    monkeypatch.setitem(cache._state, "warned", set())
    monkeypatch.setitem(cache._state, "folder", cache._state["folder"])
    monkeypatch.setenv("NUMBA_CACHE_DIR", os.environ["NUMBA_CACHE_DIR"])
    monkeypatch.setenv("SPHCORE_NUMBA_CACHE_DIR", os.environ["SPHCORE_NUMBA_CACHE_DIR"])
    assert cache.isolate("0123456789abcdef") is None
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "compiling without a cache" in err[0]
    import numba

    @numba.njit(cache=True)
    def f(x):
        return x + 1

    f.__module__ = "sphcore.test"  # what the hook looks at is the function's module
    assert f(1) == 2


def test_clean_cache_removes_every_cache_folder(tmp_path):
    env = clean_env(XDG_CACHE_HOME=tmp_path / "cache", TMPDIR=tmp_path)
    for folder in (tmp_path / "cache/sphcore/numba/0123", tmp_path / f"sphcore-numba-{os.getuid()}/0123"):
        folder.mkdir(parents=True)
        (folder / "f.nbi").write_bytes(b"x")
    proc = subprocess.run([sys.executable, "-m", "sphcore", "clean-cache"], env=env, cwd=ROOT, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert not (tmp_path / "cache/sphcore/numba").exists() and not (tmp_path / f"sphcore-numba-{os.getuid()}").exists()
    assert "removed" in proc.stdout


# -- a model whose numbers are not finite: refused, or the last finite state kept ----------------

ROWS = dict(scheme="lagrangian", model="rows", extension="U0M", h=0.25, hdx=2.0, t_max=0.05)


def _poison_rows(monkeypatch, after: int):
    """The row model's evaluations from the `after`-th on give a NaN Laplacian in one row."""
    from sphcore.schemes import rows

    real, calls = rows.RowModel.evaluate, {"n": 0}

    def evaluate(self):
        real(self)
        calls["n"] += 1
        if calls["n"] > after:
            self.lap[1] = np.nan
    monkeypatch.setattr(rows.RowModel, "evaluate", evaluate)
    return calls


def test_a_model_that_cannot_evaluate_its_initial_state_is_refused(monkeypatch, tmp_path, capsys):
    """No state of the run is finite: a ParameterError (the CLI: status 2, one line, no file), never
    a result holding NaN."""
    import sphcore

    _poison_rows(monkeypatch, after=0)
    with pytest.raises(sphcore.ParameterError, match=r"evaluation of the initial state not finite \(mu <Lap u>"):
        sphcore.run(sphcore.RunParams(**ROWS))
    argv = ["run", *[f"--{k.replace('_', '-')}={v}" for k, v in ROWS.items()], "--out", str(tmp_path / "r.nc")]
    code = cli.main(argv)
    err = [line for line in capsys.readouterr().err.splitlines() if line.startswith("sphcore")]
    assert code == 2 and len(err) == 1 and "initial state" in err[0], err
    assert list(tmp_path.iterdir()) == []


def test_a_measurement_that_turns_non_finite_stops_the_run_with_the_last_finite_state(monkeypatch, tmp_path):
    import sphcore

    _poison_rows(monkeypatch, after=12)  # the build, the warm-up's copy and step, then two per step
    result = sphcore.run(sphcore.RunParams(**ROWS))
    assert result.stop_reason == "diverged" and result.steps == 4
    assert np.all(np.isfinite(result.lap)) and np.all(np.isfinite(result.u))
    io.read(io.write(result, tmp_path / "r.nc"))


def test_a_steady_solve_that_is_not_finite_keeps_the_initial_state(monkeypatch):
    import sphcore
    from sphcore.schemes.column_operator import ColumnOperator

    monkeypatch.setattr(ColumnOperator, "solve", lambda self, rhs: np.full_like(rhs, np.nan))
    p = sphcore.RunParams(scheme="eulerian", extension="ASM", h=0.1, hdx=2, integrator="steady")
    result = sphcore.run(p)
    assert result.stop_reason == "diverged" and np.array_equal(result.u[-1], result.u_exact)


def test_a_write_that_fails_after_the_run_is_one_line(monkeypatch, tmp_path, capsys):
    """What check_output_path cannot foresee (the file made immutable during the run): status 1,
    one line, no temporary file, the old file kept."""
    out = tmp_path / "run.nc"
    out.write_text("old")

    def refuse(src, dst):
        raise PermissionError(1, "Operation not permitted")
    monkeypatch.setattr(io.os, "replace", refuse)
    code = cli.main([*GOOD_RUN, "--out", str(out)])
    err = [line for line in capsys.readouterr().err.splitlines() if line.startswith("sphcore")]
    assert code == 1 and err == [f"sphcore run: error: cannot write {out}: Operation not permitted; nothing written"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.nc"] and out.read_text() == "old"


# -- what the run records and says ------------------------------------------------------------

def test_threads_beyond_numbas_are_recorded_as_used_and_said_once(tmp_path, capsys):
    import numba

    most = numba.config.NUMBA_NUM_THREADS
    runs = [f"--scheme eulerian --extension ASM --h 1/10 --hdx 2 --tol {tol} --out {tmp_path}/{tol}.nc"
            for tol in ("0.1", "0.05")]
    assert cli.main(["batch", "--threads", str(most + 62), *runs]) == 0
    notes = [line for line in capsys.readouterr().err.splitlines() if "clipped" in line or "requested" in line]
    assert len(notes) == 1 and f"--threads {most + 62} clipped to {most}" in notes[0], notes
    for tol in ("0.1", "0.05"):
        assert io.read(tmp_path / f"{tol}.nc").attrs["threads"] == most


def test_the_api_records_the_threads_that_ran():
    import numba

    import sphcore

    result = sphcore.run(sphcore.RunParams(scheme="eulerian", extension="ASM", h=0.1, hdx=2, threads=64))
    assert result.params.threads == numba.config.NUMBA_NUM_THREADS
    assert [n for n in result.notes if n.startswith("threads: 64 requested")]


def test_ten_thousand_missed_snapshot_times_make_one_short_note():
    import sphcore

    times = np.linspace(0.5, 2.0, 10000)
    result = sphcore.run(sphcore.RunParams(scheme="eulerian", extension="ASM", h=0.1, hdx=2, snapshot_times=times))
    assert result.stop_reason == "converged"
    notes = [n for n in result.notes if n.startswith("snapshot times")]
    assert len(notes) == 1 and len(notes[0]) < 200 and "(10000 times)" in notes[0], notes


# -- clean-cache ---------------------------------------------------------------------------------

def test_clean_cache_removes_a_file_where_its_folder_belongs_and_says_what_it_could_not(tmp_path):
    env = clean_env(XDG_CACHE_HOME=tmp_path / "cache", TMPDIR=tmp_path)
    (tmp_path / "cache" / "sphcore").mkdir(parents=True)
    (tmp_path / "cache" / "sphcore" / "numba").write_text("not a folder")
    stuck = tmp_path / f"sphcore-numba-{os.getuid()}"
    (stuck / "0123").mkdir(parents=True)
    (stuck / "0123" / "f.nbi").write_bytes(b"x")
    subprocess.run(["chattr", "+i", str(stuck / "0123")], capture_output=True)  # where permitted: cannot go
    try:
        proc = subprocess.run([sys.executable, "-m", "sphcore", "clean-cache"], env=env, cwd=ROOT,
                              capture_output=True, text=True, timeout=120)
        immutable = (stuck / "0123").exists()
    finally:
        subprocess.run(["chattr", "-i", str(stuck / "0123")], capture_output=True)
    assert not (tmp_path / "cache" / "sphcore" / "numba").exists()
    assert f"removed {tmp_path / 'cache' / 'sphcore' / 'numba'}" in proc.stdout.splitlines()
    if immutable:
        assert proc.returncode == 1 and f"removed {stuck}" not in proc.stdout, proc.stdout
        errors = [line for line in proc.stderr.splitlines() if "clean-cache" in line]
        assert len(errors) == 1 and errors[0].startswith(f"sphcore clean-cache: error: cannot remove {stuck}: "), \
            proc.stderr
    else:
        assert proc.returncode == 0 and f"removed {stuck}" in proc.stdout.splitlines(), proc.stdout


# -- the test suite changes nothing outside the repository unless asked ---------------------------

def test_the_slurm_tests_skip_unless_asked_saying_how_to_run_them(tmp_path):
    """`make test` installs and starts no Slurm: without SPHCORE_SLURM_TESTS=1 the Slurm tests skip
    before cluster.sh runs, and say how to run them."""
    env = {k: v for k, v in os.environ.items() if k != "SPHCORE_SLURM_TESTS"}
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-rs", "-p", "no:cacheprovider",
                           str(ROOT / "tests" / "test_slurm.py"), "--basetemp", str(tmp_path / "t")],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:]
    skips = [line for line in proc.stdout.splitlines() if line.startswith("SKIPPED")]
    assert len(skips) == 2 and all("make test-slurm" in line and "SPHCORE_SLURM_TESTS=1" in line for line in skips), \
        proc.stdout[-3000:]
    assert not list((tmp_path / "t").rglob("slurm.conf"))


def test_reading_the_workflow_changes_no_damaged_file(tmp_path, make_result):
    """What the Snakefile does when it is read, also in a dry run (`snakemake -n`): a truncated run
    file is reported as one to make again, and stays as it is (no renaming to .corrupt, nothing
    written); tests/test_workflow_faults.py checks the same through Snakemake."""
    import io as text_io
    import pathlib

    import yaml

    from sphcore import io, pipeline

    plan = pipeline.load(yaml.safe_load((pathlib.Path(__file__).parent / "config.ci.yaml").read_text()))
    run = sorted(plan.runs)[0]
    path = tmp_path / run
    path.parent.mkdir(parents=True)
    io.write(make_result(), path)
    path.write_bytes(path.read_bytes()[:3000])
    before = {p: (p.read_bytes(), p.stat().st_mtime_ns) for p in tmp_path.rglob("*") if p.is_file()}
    stream = text_io.StringIO()
    found = pipeline.check_runs(plan, tmp_path, stream, paths=[run])
    assert found[run].startswith("damaged (") and stream.getvalue().count("\n") == 1
    assert {p: (p.read_bytes(), p.stat().st_mtime_ns) for p in tmp_path.rglob("*") if p.is_file()} == before


@pytest.mark.parametrize("where", ["results/ci/runs", "results"])
def test_the_pipeline_refuses_a_read_only_experiment_folder_before_any_job(where, tmp_path, read_only):
    """A read-only runs/ (or results/, before the experiment's first run) is refused when the
    workflow is read (pipeline.check_folder), in one line naming it: Snakemake crashed with an
    OSError in its first job's preparation. One of the hostile inputs of tests/test_bad_input.py,
    here beside the read_only fixture."""
    import pathlib

    import yaml

    from sphcore import pipeline

    read_only(tmp_path / where)
    plan = pipeline.load(yaml.safe_load((pathlib.Path(__file__).parent / "config.ci.yaml").read_text()))
    with pytest.raises(pipeline.ConfigError) as info:
        pipeline.check_folder(plan, tmp_path)
    message = str(info.value)
    assert message.startswith(f"config error: experiment: {tmp_path / where} is not writable") and "\n" not in message
