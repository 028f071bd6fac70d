"""numba for sphcore's jitted loops (docs/design.md#numba).

Every module with a jitted loop imports this module before numba: numba's cache then points at
the folder of this simulation code (`sphcore.cache`) before the first loop is compiled or
loaded. The modules that register schemes, models and integrators reach their loop modules
through `sphcore.lazy`, so importing sphcore imports no numba.
"""
from __future__ import annotations

from . import cache, sources

cache.isolate(sources.hashes()["sim"])
