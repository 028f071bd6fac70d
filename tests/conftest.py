"""Shared test helpers: hand-made RunResults, so io and cli are tested without the runner; the
session's end prints what tests recorded as `summary` (record_property), also under pytest-xdist;
the longest files are collected first, so that `make test`'s two workers start on them."""
from __future__ import annotations

import os

import numpy as np
import pytest

from sphcore import extensions
from sphcore.params import RunParams
from sphcore.result import RunResult


def fake_result(scheme="eulerian", extension="ASM", h=1 / 20, hdx=2.0, n_t=3, n_wall=50,
                two_d=False, **params) -> RunResult:
    """A plausible RunResult on the grid RunParams implies (no simulation)."""
    p = RunParams(scheme=scheme, extension=extension, h=h, hdx=hdx, **params)
    x2 = (np.arange(p.n_cells) + 0.5) * p.dx
    u_exact = -p.gradp / (2 * p.mu) * x2 * (1 - x2)
    t = np.linspace(0.0, 0.5, n_t)
    u = np.stack([u_exact + 0.01 * k for k in range(n_t)])
    lap = np.full_like(u, p.gradp)
    t_wall = np.linspace(0.0, 0.5, n_wall)
    wall = 0.01 * (1 - np.exp(-t_wall))
    return RunResult(
        params=p, x2=x2, t=t, u=u, lap=lap, u_exact=u_exact,
        t_wall=t_wall, u_wall=wall, lap_wall=np.full_like(wall, p.gradp),
        u_wall_top=wall, lap_wall_top=np.full_like(wall, p.gradp),
        slip_bottom=0.012, slip_top=0.010, residual=0.05, steps=123, dt=1e-4,
        dt_bound="c_visc", stop_reason="converged", wall_time_s=0.25, gradp=p.gradp,
        u_std=0.001 * np.ones_like(u) if two_d else None, pairs=4567 if two_d else 0,
        peak_memory_mb=87.5, extra_attrs={"note": "fake", "flag": True},
    )


#: the plug-ins the registry-wide tests run beside the built-ins: the worked example of
#: docs/extensions.md, loaded by its path as tests/config.ci.yaml names it (found from any working
#: directory: `extensions.CHECKOUT`), and one with every term of the affine form (tests/mixed_wall.py),
#: loaded by its module name
PLUGINS = {"TAKC2": "examples/takeda_clamp2.py", "MIXED": "mixed_wall"}


def at_threads(threads: int, f, *args):
    """f(*args) on `threads` numba threads (the count set back after)."""
    import numba

    before = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        return f(*args)
    finally:
        numba.set_num_threads(before)


def every_extension() -> list:
    """The built-in extensions and the test plug-ins (PLUGINS, loaded here): what a test that holds
    for every wall condition of the affine form is parametrized over."""
    extensions.load_plugins(PLUGINS)
    return [*extensions.BUILTIN, *PLUGINS]


@pytest.fixture
def make_result():
    return fake_result


@pytest.fixture(scope="session")
def ci_build(tmp_path_factory):
    """The tiny config's whole pipeline, built once for the session and every xdist worker
    (tests/workflow_build.py)."""
    import workflow_build

    root = tmp_path_factory.getbasetemp()
    return workflow_build.shared_build(root.parent if os.environ.get("PYTEST_XDIST_WORKER") else root)


@pytest.fixture(scope="module")
def built(ci_build, tmp_path_factory):
    """(working folder, cost, output) of that build: a copy of its own for each test module."""
    import workflow_build

    return workflow_build.copy_of_build(ci_build, tmp_path_factory.mktemp("pipeline") / "work")


#: the files that take most of the suite's time (the pipeline end to end, Slurm), longest first;
#: the two pipeline files first, so that both workers start on the build they share (it runs -j2)
FIRST = ("test_workflow.py", "test_workflow_faults.py", "test_slurm.py")


def pytest_collection_modifyitems(items):
    """Longest files first: `--dist loadfile --no-loadscope-reorder` hands each worker whole files in
    collection order (xdist's default reorders them by their number of tests)."""
    items.sort(key=lambda item: FIRST.index(item.path.name) if item.path.name in FIRST else len(FIRST))


def pytest_terminal_summary(terminalreporter):
    """Each test's recorded `summary` line (e.g. how the pipeline ran through Slurm), in the log."""
    for outcome in ("passed", "failed"):
        for report in terminalreporter.stats.get(outcome, []):
            for name, value in getattr(report, "user_properties", ()):
                if name == "summary" and report.when == "call":
                    terminalreporter.write_line(f"{report.nodeid.split('::')[-1]}: {value}")
