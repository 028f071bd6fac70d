"""sphcore: SPH no-slip wall extensions on plane Poiseuille flow (SPHERIC 2011 reproduction).

The package's facade (docs/design.md#layers): it points numba's cache at a folder of this
source state, fills the registries (every scheme, model and integrator registers itself when
imported) and gives the API: run, RunParams, ParameterError, open_runs, and Extension and load_plugin
(a wall condition of one's own, docs/extensions.md); it registers the plug-ins installed
packages name in the entry-point group ``sphcore.extensions``. No module of sphcore
imports from it.
"""
import hashlib
from pathlib import Path

from .version import __version__  # noqa: F401


def source_hash(exclude: tuple = ()) -> str:
    """SHA-256 (16 hex digits) of the package's Python sources, files in `exclude` left out."""
    root = Path(__file__).parent
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root).as_posix()
        if rel in exclude:
            continue
        digest.update(rel.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _isolate_numba_cache() -> None:
    """numba's cache in a folder named by the source hash, and never a failed run because of
    the cache (`sphcore.cache`)."""
    from . import cache

    cache.isolate(source_hash())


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
