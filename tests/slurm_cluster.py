"""A real single-node Slurm cluster for the tests: the session fixture `slurm_cluster`.

Use it from a test module with

    from slurm_cluster import slurm_cluster  # noqa: F401  (the fixture)

It runs tests/slurm/cluster.sh in a temporary folder: that installs slurm-wlm and munge
with apt-get if they are missing (root only), starts munged, slurmctld and slurmd on a
private config, links it at /run/slurm/conf and waits for the node to be idle; at the end
of the session it stops them again, and a watchdog of cluster.sh stops them when the
session dies without doing so (SIGKILL). The fixture yields a `SlurmCluster`: a dict of
the variables to export (SLURM_CONF), plus `.dir`, `.environ()` (os.environ with them)
and `.start_seconds`.

All of that changes the machine, so it is opt-in: only with SPHCORE_SLURM_TESTS=1
(`make test-slurm`, `.ci/run`); without it the tests that use the fixture are skipped,
saying how to run them. Asked for, a cluster that cannot be installed or started here (not
root, no apt-get, a system Slurm in the way, ...) fails them with cluster.sh's message.
One Slurm per machine: `make test-slurm` and `.ci/run` hold /tmp/sphcore-slurm.lock (flock).
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parent / "slurm" / "cluster.sh"
START_TIMEOUT_S = 900  # apt-get update + install on a slow mirror, then at most 60 s to idle
EXIT_CANNOT_INSTALL = 3
OPT_IN = "SPHCORE_SLURM_TESTS"
NOT_ASKED = (f"the Slurm test installs slurm-wlm and munge (apt-get) and starts a private single-node Slurm: "
             f"run it with `make test-slurm` or {OPT_IN}=1 (.ci/run sets it)")


class SlurmCluster(dict):
    """The variables cluster.sh exports (SLURM_CONF), with the cluster's folder."""

    def __init__(self, exports: dict, directory: Path, start_seconds: float):
        super().__init__(exports)
        self.dir = directory
        self.start_seconds = start_seconds

    def environ(self, **extra) -> dict:
        return {**os.environ, **self, **extra}

    def run(self, *cmd, **kw) -> subprocess.CompletedProcess:
        """A Slurm command (squeue, scontrol, ...) against this cluster."""
        return subprocess.run(list(cmd), env=self.environ(), capture_output=True, text=True,
                              timeout=kw.pop("timeout", 30), **kw)


def _exports(stdout: str) -> dict:
    out = {}
    for line in stdout.splitlines():
        if line.startswith("export ") and "=" in line:
            key, value = line[len("export "):].split("=", 1)
            out[key.strip()] = value.strip()
    return out


def asked() -> bool:
    """True when the user asked for the Slurm tests (SPHCORE_SLURM_TESTS=1)."""
    return os.environ.get(OPT_IN) == "1"


def _unavailable(message: str):
    """Asked for, a cluster that cannot run here is an error, not a skip."""
    pytest.fail(message, pytrace=False)


def cluster_sh(*args, timeout, owner: int | None = None):
    """tests/slurm/cluster.sh ARGS; the cluster belongs to process `owner` (this one): its watchdog
    stops it when that process is gone, and the next start stops a cluster whose owner is gone."""
    env = {**os.environ, "CLUSTER_OWNER_PID": str(owner or os.getpid())}
    return subprocess.run(["bash", str(SCRIPT), *args], capture_output=True, text=True,
                          timeout=timeout, env=env)


@pytest.fixture(scope="session")
def slurm_cluster(tmp_path_factory):
    if not asked():
        pytest.skip(NOT_ASKED)
    if sys.platform != "linux" or shutil.which("bash") is None:
        _unavailable("no Slurm test cluster: needs Linux and bash")
    directory = tmp_path_factory.mktemp("slurm")
    t0 = time.monotonic()
    try:
        proc = cluster_sh("start", str(directory), timeout=START_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        cluster_sh("stop", str(directory), timeout=120)
        _unavailable(f"no Slurm test cluster: cluster.sh start took more than {START_TIMEOUT_S} s")
    seconds = time.monotonic() - t0
    exports = _exports(proc.stdout)
    if proc.returncode != 0 or "SLURM_CONF" not in exports:
        lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("cluster.sh:")]
        why = lines[-1] if lines else (proc.stderr.strip().splitlines() or ["(no message)"])[-1]
        cluster_sh("stop", str(directory), timeout=120)
        if proc.returncode == EXIT_CANNOT_INSTALL:
            _unavailable(f"Slurm cannot be installed here: {why}")
        _unavailable(f"the Slurm test cluster did not start (exit {proc.returncode}): {why}\n"
                     f"{proc.stderr[-3000:]}")
    cluster = SlurmCluster(exports, directory, seconds)
    try:
        yield cluster
    finally:
        stop = cluster_sh("stop", str(directory), timeout=120)
        if stop.returncode != 0:
            print(f"cluster.sh stop failed ({stop.returncode}): {stop.stderr[-2000:]}",
                  file=sys.stderr)
