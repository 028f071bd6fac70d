"""sphcore: SPH no-slip wall extensions on plane Poiseuille flow (SPHERIC 2011 reproduction).

The package's facade (docs/design.md#layers): it fills the registries (every scheme, model and
integrator registers itself when imported; their jitted loops, and numba, are imported when a run
first needs them: docs/design.md#numba) and gives the API: run, RunParams, ParameterError,
open_runs, and Extension and load_plugin (a wall condition of one's own, docs/extensions.md); it
registers the plug-ins installed packages name in the entry-point group ``sphcore.extensions``.
No module of sphcore imports from it.
"""
from .version import __version__  # noqa: F401
from . import extensions, schemes  # noqa: F401  (the registries: schemes, models, integrators, extensions, kernels)
from .errors import ParameterError  # noqa: F401
from .extensions import Extension, load_plugin  # noqa: F401  (a wall condition of one's own)
from .params import RunParams  # noqa: F401

extensions.load_plugins(extensions.entry_point_plugins())


def run(params, progress=None):
    """Run one simulation described by a RunParams; returns a RunResult."""
    from .driver import run as _run

    return _run(params, progress)


def open_runs(folder):
    """All run files under `folder` as one Dataset along ``run``, indexed by every coordinate: the
    experiment, study and case, every run parameter and the outcome (`sphcore.io.open_runs`)."""
    from .io import open_runs as _open_runs

    return _open_runs(folder)
