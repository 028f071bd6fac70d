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
    if p.scheme == "lagrangian":
        from .schemes.lagrangian import check_kernel

        check_kernel(kernels.make(p.kernel, p.kernel_dim, p.support))
    if p.h * p.support > 1.0:
        raise ParameterError(f"h: the support {p.support:g}h = {p.h * p.support:g} exceeds the channel width")


def run(p: RunParams, progress=None):
    """Run p; `progress` (a sphcore.progress.Progress or None) hears about long runs."""
    check_combination(p)
    kernel = kernels.make(p.kernel, p.kernel_dim, p.support)
    result = schemes.solve(p, kernel, extensions.get(p.extension), scenes.from_params(p), progress)
    result.peak_memory_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return result


def warm_up_all() -> list[str]:
    """Compile every jitted loop once, in this process, into numba's cache.

    The pipeline runs this before its parallel jobs: two processes compiling the
    same parallel function at once can leave a cache that segfaults on load
    (numba issue #10128). Returns what was compiled.
    """
    done = []
    tiny = dict(extension="ADAMI", h=0.125, hdx=1.0, t_max=1e-3)
    for scheme, model in (("eulerian", "particles"), ("lagrangian", "particles"), ("lagrangian", "rows")):
        run(RunParams(scheme=scheme, model=model, L1=0.25, **tiny))
        done.append(f"{scheme}/{model}")
    return done
