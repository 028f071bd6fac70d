"""sphcore: SPH no-slip wall extensions on plane Poiseuille flow (SPHERIC 2011 reproduction).

The package's facade (docs/design.md#layers): it points numba's cache at a folder of this
simulation code, fills the registries (every scheme, model and integrator registers itself when
imported) and gives the API: run, RunParams, ParameterError, open_runs, and Extension and load_plugin
(a wall condition of one's own, docs/extensions.md); it registers the plug-ins installed
packages name in the entry-point group ``sphcore.extensions``. No module of sphcore
imports from it.
"""
from .version import __version__  # noqa: F401


def _isolate_numba_cache() -> None:
    """numba's cache in a folder named by the simulation code's hash (`sphcore.sources`: every
    jitted loop is simulation code, so an edit of a figure, a report or the quotes compiles
    nothing again), and never a failed run because of the cache (`sphcore.cache`)."""
    from . import cache, sources

    cache.isolate(sources.hashes()["sim"])


_isolate_numba_cache()

from . import extensions, schemes  # noqa: E402,F401  (the registries: schemes, models, integrators, extensions, kernels)
from .errors import ParameterError  # noqa: E402,F401
from .extensions import Extension, load_plugin  # noqa: E402,F401  (a wall condition of one's own)
from .params import RunParams  # noqa: E402,F401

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
