"""Modules imported when first used (docs/design.md#numba).

The modules that register schemes, models and integrators name their jitted loop modules by
:func:`module`, so that importing sphcore imports no numba: a process that runs no simulation
(Snakemake's plan and dry runs, a figure, a table, the quotes) does not pay numba's import.
"""
from __future__ import annotations

import importlib.util
import sys


def module(name: str):
    """The module `name`, executed when one of its attributes is first read (importlib's
    LazyLoader); the module itself if it is imported already."""
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.find_spec(name)
    loader = importlib.util.LazyLoader(spec.loader)
    spec.loader = loader
    found = importlib.util.module_from_spec(spec)
    sys.modules[name] = found
    loader.exec_module(found)
    return found
