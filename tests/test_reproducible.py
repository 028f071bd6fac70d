"""Reproducible bits: the same run twice, and at 1 vs 2 numba threads, gives identical data."""
import os
import subprocess
import sys

import numpy as np
import pytest

from sphcore import io

#: measured, so they differ between runs by design
TIMINGS = {"wall_time_s", "peak_memory_mb", "build_time_s"}

CASES = {
    "continuous": ["--scheme", "continuous", "--extension", "U0M", "--h", "1/20", "--hdx", "10"],
    "eulerian": ["--scheme", "eulerian", "--extension", "TAK", "--h", "1/30", "--hdx", "512/15",
                 "--gradp", "-4", "--mu", "1.3"],
    "lagrangian": ["--scheme", "lagrangian", "--extension", "ASM", "--h", "1/30", "--hdx", "2",
                   "--t-max", "0.01"],
    "jittered": ["--scheme", "lagrangian", "--extension", "TAK", "--h", "1/20", "--hdx", "2", "--L1", "0.3",
                 "--jitter", "0.3", "--seed", "7", "--t-max", "0.02"],
    "wcsph": ["--scheme", "lagrangian", "--model", "wcsph", "--extension", "ADAMI", "--h", "1/20", "--hdx", "2",
              "--L1", "0.3", "--jitter", "0.3", "--seed", "3", "--c-sound-factor", "15", "--background-pressure", "1",
              "--t-max", "0.02"],
}


def run_cli(args, out, threads):
    env = dict(os.environ, NUMBA_NUM_THREADS=str(threads))
    proc = subprocess.run([sys.executable, "-m", "sphcore", "run", *args, "--threads", str(threads),
                           "--out", str(out)], capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return io.read(out)


def assert_bitwise_equal(a, b):
    names = sorted(set(a.data_vars) - TIMINGS)
    assert names == sorted(set(b.data_vars) - TIMINGS)
    for name in names:
        x, y = a[name].values, b[name].values
        assert x.dtype == y.dtype and x.shape == y.shape, name
        assert np.array_equal(x, y) and x.tobytes() == y.tobytes(), f"{name} differs"
    for coord in ("x2", "t", "t_wall"):
        assert a[coord].values.tobytes() == b[coord].values.tobytes(), coord


@pytest.mark.slow
@pytest.mark.parametrize("scheme", sorted(CASES))
def test_same_bits_twice_and_at_one_and_two_threads(scheme, tmp_path):
    """From a warm numba cache (as the pipeline runs after its warm-up): a process that compiles
    the loops itself can differ from one that loads them from the cache by an ulp."""
    run_cli(CASES[scheme], tmp_path / "warm.nc", threads=1)
    one = run_cli(CASES[scheme], tmp_path / "one.nc", threads=1)
    again = run_cli(CASES[scheme], tmp_path / "again.nc", threads=1)
    two = run_cli(CASES[scheme], tmp_path / "two.nc", threads=2)
    assert int(two.attrs["threads"]) == 2 and int(one.attrs["threads"]) == 1
    assert_bitwise_equal(one, again)
    assert_bitwise_equal(one, two)
