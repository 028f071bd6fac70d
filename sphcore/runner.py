"""One run: RunParams in, RunResult out (the Python API behind the CLI and the pipeline)."""
from __future__ import annotations

import resource

from . import extensions, kernels, scenes, schemes
from .params import ParameterError, RunParams


def check_combination(p: RunParams) -> None:
    """Refuse combinations that have no meaning, before any work."""
    ext = extensions.get(p.extension)
    if p.scheme == "continuous" and ext.singular_at_wall and p.integrator == "steady":
        raise ParameterError(f"integrator: steady is undefined for continuous {p.extension} "
                             "(singular at the wall node, paper sec. III.D)")
    if p.h * p.support > 1.0:
        raise ParameterError(f"h: the support {p.support:g}h = {p.h * p.support:g} exceeds the channel width")


def run(p: RunParams, progress=None):
    """Run p; `progress` (a sphcore.progress.Progress or None) hears about long runs."""
    check_combination(p)
    kernel = kernels.make(p.kernel, p.kernel_dim, p.support)
    result = schemes.solve(p, kernel, extensions.get(p.extension), scenes.from_params(p), progress)
    result.peak_memory_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return result
