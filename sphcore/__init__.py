"""sphcore: SPH no-slip wall extensions on plane Poiseuille flow (SPHERIC 2011 reproduction)."""
__version__ = "0.1.0"

from .params import ParameterError, RunParams  # noqa: E402,F401


def run(params):
    """Run one simulation described by a RunParams; returns a RunResult."""
    from .runner import run as _run

    return _run(params)


def open_runs(folder):
    """All run files under `folder` as one Dataset indexed by (scene, scheme, extension, h, hdx)."""
    from .io import open_runs as _open_runs

    return _open_runs(folder)
