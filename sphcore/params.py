"""Run parameters: one validated, immutable record per run.

Every entry point (CLI, Snakemake scripts, Python API) builds a
:class:`RunParams`; its constructor checks every value and raises
:class:`ParameterError` with a one-line message naming the bad input *before*
any work is done or any file is written.
"""
from __future__ import annotations

import dataclasses
import math
from fractions import Fraction

SCENES = ("poiseuille", "poiseuille_startup", "couette", "plug")
SCHEMES = ("continuous", "eulerian", "lagrangian")
MIN_CELLS = 8  # 1/dx must be at least this many particle layers / intervals


class ParameterError(ValueError):
    """A bad run parameter; the message names it and fits on one line."""


def parse_number(text, name: str) -> float:
    """Parse a plain decimal ('0.05') or a fraction ('1/20', '512/15').

    Raises ParameterError naming `name` for anything else (including NaN/inf).
    """
    if isinstance(text, bool):
        raise ParameterError(f"{name}: expected a number, got {text!r}")
    if isinstance(text, (int, float)):
        value = float(text)
    else:
        s = str(text).strip()
        try:
            value = float(Fraction(s)) if "/" in s else float(s)
        except (ValueError, ZeroDivisionError):
            raise ParameterError(f"{name}: expected a number or a fraction like 1/20, got {text!r}") from None
    if not math.isfinite(value):
        raise ParameterError(f"{name}: must be finite, got {text!r}")
    return value


@dataclasses.dataclass(frozen=True)
class RunParams:
    """All inputs of one run (SPEC sections 1-5). Defaults are the paper's."""

    scheme: str
    extension: str
    h: float
    hdx: float
    scene: str = "poiseuille"
    gradp: float = -9.8
    mu: float = 0.744
    rho: float = 1.0
    u_top: float = 1.0  # couette only: top-wall velocity
    u_plug: float = 1.0  # plug only: the uniform initial velocity
    tol: float = 0.1
    t_max: float = 2.0
    c_visc: float = 0.125
    c_force: float = 0.25
    dt_factor: float = 0.9  # fraction of the operator's stability limit used
    stability_bound: bool = True  # False: ignore the operator bound (hard-case tests)
    stability_estimate: str = "gershgorin"  # or "spectral": the exact Euler limit (1D only)
    integrator: str = "default"
    kernel: str = "gaussian"
    support: float = 3.0
    kernel_dim: int = 2
    L1: float = 1.0
    model: str = "particles"
    threads: int = 1
    wall_layers: int | None = None
    snapshot_times: tuple = ()

    def __post_init__(self):
        from . import extensions, integrators, kernels  # late: registries

        def check(cond, msg):
            if not cond:
                raise ParameterError(msg)

        for name in ("h", "hdx", "gradp", "mu", "rho", "u_top", "u_plug", "tol", "t_max", "c_visc",
                     "c_force", "dt_factor", "support", "L1"):
            object.__setattr__(self, name, parse_number(getattr(self, name), name))
        check(self.scene in SCENES, f"scene: unknown {self.scene!r} (choose from {', '.join(SCENES)})")
        check(self.scheme in SCHEMES, f"scheme: unknown {self.scheme!r} (choose from {', '.join(SCHEMES)})")
        check(self.extension in extensions.REGISTRY,
              f"extension: unknown {self.extension!r} (choose from {', '.join(extensions.REGISTRY)})")
        check(self.kernel in kernels.REGISTRY,
              f"kernel: unknown {self.kernel!r} (choose from {', '.join(kernels.REGISTRY)})")
        check(0.0 < self.h < 0.5, f"h: must satisfy 0 < h < 0.5, got {self.h:g}")
        check(self.hdx >= 1.0, f"hdx: must be >= 1, got {self.hdx:g}")
        check(round(self.hdx / self.h) >= MIN_CELLS,
              f"hdx: h/hdx gives 1/dx = {round(self.hdx / self.h)} < {MIN_CELLS} cells; raise hdx or lower h")
        check(self.mu > 0, f"mu: must be > 0, got {self.mu:g}")
        check(self.rho > 0, f"rho: must be > 0, got {self.rho:g}")
        check(self.tol > 0, f"tol: must be > 0, got {self.tol:g}")
        check(self.t_max > 0, f"t_max: must be > 0, got {self.t_max:g}")
        check(self.c_visc > 0, f"c_visc: must be > 0, got {self.c_visc:g}")
        check(self.c_force > 0, f"c_force: must be > 0, got {self.c_force:g}")
        check(self.dt_factor > 0, f"dt_factor: must be > 0, got {self.dt_factor:g}")
        check(self.support > 1.0, f"support: must be > 1 (in units of h), got {self.support:g}")
        check(self.kernel_dim in (1, 2, 3), f"kernel_dim: must be 1, 2 or 3, got {self.kernel_dim!r}")
        check(self.stability_estimate in ("gershgorin", "spectral"),
              f"stability_estimate: unknown {self.stability_estimate!r} (choose gershgorin or spectral)")
        check(self.stability_estimate == "gershgorin" or self.scheme != "lagrangian",
              "stability_estimate: spectral is available for the 1D schemes only")
        check(self.L1 > 0, f"L1: must be > 0, got {self.L1:g}")
        check(self.model in ("particles", "rows"), f"model: unknown {self.model!r} (choose particles or rows)")
        check(isinstance(self.threads, int) and self.threads >= 1,
              f"threads: must be an integer >= 1, got {self.threads!r}")
        check(self.wall_layers is None or (isinstance(self.wall_layers, int) and self.wall_layers >= 1),
              f"wall_layers: must be an integer >= 1, got {self.wall_layers!r}")
        if self.integrator == "default":
            object.__setattr__(self, "integrator", integrators.default_for(self.scheme))
        allowed = integrators.available_for(self.scheme)
        check(self.integrator in allowed,
              f"integrator: {self.integrator!r} not available for scheme {self.scheme} "
              f"(choose from {', '.join(allowed)})")
        times = tuple(parse_number(t, "snapshot_times") for t in self.snapshot_times)
        check(all(0 < t <= self.t_max for t in times), "snapshot_times: each must lie in (0, t_max]")
        object.__setattr__(self, "snapshot_times", tuple(sorted(times)))

    # -- derived quantities -------------------------------------------------
    @property
    def n_cells(self) -> int:
        """N = round(hdx/h): 1/dx is an integer (SPEC section 4)."""
        return int(round(self.hdx / self.h))

    @property
    def dx(self) -> float:
        return 1.0 / self.n_cells

    @property
    def hdx_used(self) -> float:
        return self.h / self.dx

    @property
    def nu(self) -> float:
        return self.mu / self.rho

    def replace(self, **changes) -> "RunParams":
        return dataclasses.replace(self, **changes)

    def as_attrs(self) -> dict:
        """Flat dict of every parameter (booleans as 0/1, None as -1) for netCDF attrs."""
        out = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool):
                v = int(v)
            elif v is None:
                v = -1
            elif isinstance(v, tuple):
                v = list(v) if v else ""
            out[f.name] = v
        return out
