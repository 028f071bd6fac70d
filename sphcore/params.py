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

import numpy as np

SCENES = ("poiseuille", "poiseuille_startup", "couette", "plug")
DENSITY = ("continuity", "summation")  # wcsph: how the density is found
MIN_CELLS = 8  # 1/dx must be at least this many particle layers / intervals
MAX_CELLS = 10 ** 12  # beyond any memory: refused before the estimate (`estimate`) is even made
MAX_STEPS = 10 ** 15  # more time steps than any run could take (and than int64 step counters hold safely)
#: the RunParams fields that only some models honour (Model.options); elsewhere they keep their default
MODEL_OPTIONS = ("jitter", "seed", "regulariser", "gap", "c_sound_factor", "background_pressure", "density", "cfl")


class ParameterError(ValueError):
    """A bad run parameter; the message names it and fits on one line."""


def _show(value) -> str:
    """repr(value), cut to 40 characters: a 400-digit input still makes one short line."""
    text = repr(value)
    return text if len(text) <= 40 else f"{text[:30]}...{text[-6:]} ({len(text)} characters)"


def parse_number(text, name: str) -> float:
    """Parse a plain decimal ('0.05') or a fraction ('1/20', '512/15').

    Raises ParameterError naming `name` for anything else (including NaN/inf and numbers
    beyond the float range, such as 10**400 or a 400-digit fraction).
    """
    if isinstance(text, (bool, np.bool_)):
        raise ParameterError(f"{name}: expected a number, got {text!r}")
    try:
        if isinstance(text, (int, float, np.integer, np.floating)):
            value = float(text)
        elif isinstance(text, str):
            s = text.strip()
            value = float(Fraction(s)) if "/" in s else float(s)
        else:
            raise ValueError
    except OverflowError:
        raise ParameterError(f"{name}: must be a finite number (within +-1.8e308), got {_show(text)}") from None
    except (ValueError, ZeroDivisionError, TypeError):
        raise ParameterError(f"{name}: expected a number or a fraction like 1/20, got {_show(text)}") from None
    if not math.isfinite(value):
        raise ParameterError(f"{name}: must be finite, got {_show(text)}")
    return value


def parse_integer(value, name: str, minimum: int, allow_none: bool = False) -> int | None:
    """An int (numpy integers too) >= minimum and below 2**63 (a file stores it as int64);
    booleans, floats and text are refused."""
    if value is None and allow_none:
        return None
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ParameterError(f"{name}: must be an integer >= {minimum}, got {_show(value)}")
    if value >= 2 ** 63:
        raise ParameterError(f"{name}: must be below 2**63, got {_show(value)}")
    return int(value)


def parse_times(value, name: str = "snapshot_times") -> tuple:
    """Snapshot times from a number, a comma-separated string ('0.05,1/10') or a sequence of them."""
    if isinstance(value, str):
        items = [item for item in value.split(",") if item.strip()]
    elif isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_)):
        items = [value]
    elif isinstance(value, (list, tuple, np.ndarray)):
        items = list(np.ravel(value)) if isinstance(value, np.ndarray) else list(value)
    else:
        raise ParameterError(f"{name}: expected a time, a comma-separated string or a list of times, "
                             f"got {_show(value)}")
    return tuple(parse_number(t, name) for t in items)


def _name(value, name: str) -> str:
    """A choice (scheme, extension, ...) must be a str: a list or a number gets one line, not a TypeError."""
    if not isinstance(value, str):
        raise ParameterError(f"{name}: expected a name (a string), got {_show(value)}")
    return value


@dataclasses.dataclass(frozen=True)
class RunParams:
    """All inputs of one run (docs/cli.md lists them with their meaning). Defaults are the paper's."""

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
    model: str = "default"
    threads: int = 1
    wall_layers: int | None = None
    snapshot_times: tuple = ()
    jitter: float = 0.0  # particles: initial positions moved by up to jitter*dx in x1 and x2
    seed: int = 0  # particles: the random positions of the jitter
    regulariser: float = 0.0  # particles: Morris's r^2 + regulariser h^2 in the viscous term (his 0.01)
    gap: float = 0.0  # particles: > 0 puts the first particle of the bottom row at gap*dx from the wall
    c_sound_factor: float = 10.0  # wcsph: c0 = c_sound_factor * the scene's velocity scale (Ma = 1/c_sound_factor)
    background_pressure: float = 0.0  # wcsph: p = c0^2 (rho - rho0) + background_pressure
    density: str = "continuity"  # wcsph: continuity (drho/dt) or summation (rho = sum m W)
    cfl: float = 0.25  # wcsph: dt <= cfl h/(c0 + max |u|)

    def __post_init__(self):
        from . import extensions, integrators, kernels, schemes  # late: registries

        def check(cond, msg):
            if not cond:
                raise ParameterError(msg)

        for name in ("scheme", "extension", "scene", "kernel", "model", "integrator", "stability_estimate", "density"):
            _name(getattr(self, name), name)
        for name in ("h", "hdx", "gradp", "mu", "rho", "u_top", "u_plug", "tol", "t_max", "c_visc",
                     "c_force", "dt_factor", "support", "L1", "jitter", "regulariser", "gap", "c_sound_factor",
                     "background_pressure", "cfl"):
            object.__setattr__(self, name, parse_number(getattr(self, name), name))
        for name, minimum, none in (("threads", 1, False), ("wall_layers", 1, True), ("kernel_dim", 1, False),
                                    ("seed", 0, False)):
            object.__setattr__(self, name, parse_integer(getattr(self, name), name, minimum, none))
        check(isinstance(self.stability_bound, (bool, np.bool_)),
              f"stability_bound: must be true or false, got {_show(self.stability_bound)}")
        object.__setattr__(self, "stability_bound", bool(self.stability_bound))
        object.__setattr__(self, "snapshot_times", parse_times(self.snapshot_times))
        check(self.scene in SCENES, f"scene: unknown {self.scene!r} (choose from {', '.join(SCENES)})")
        check(self.scheme in schemes.SCHEMES,
              f"scheme: unknown {self.scheme!r} (choose from {', '.join(schemes.SCHEMES)})")
        check(self.extension in extensions.REGISTRY,
              f"extension: unknown {self.extension!r} (choose from {', '.join(extensions.REGISTRY)})")
        check(self.kernel in kernels.REGISTRY,
              f"kernel: unknown {self.kernel!r} (choose from {', '.join(kernels.REGISTRY)})")
        check(0.0 < self.h < 0.5, f"h: must satisfy 0 < h < 0.5, got {self.h:g}")
        check(self.hdx >= 1.0, f"hdx: must be >= 1, got {self.hdx:g}")
        check(self.hdx / self.h <= MAX_CELLS,
              f"hdx: hdx/h gives 1/dx = {self.hdx / self.h:.3g} cells, beyond any machine's memory "
              f"(at most {MAX_CELLS:.0e}); lower hdx or raise h")
        check(round(self.hdx / self.h) >= MIN_CELLS,
              f"hdx: hdx/h gives 1/dx = {round(self.hdx / self.h)} < {MIN_CELLS} cells; raise hdx or lower h")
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
        check(self.L1 > 0, f"L1: must be > 0, got {self.L1:g}")
        scheme = schemes.get(self.scheme)
        if self.model == "default":
            object.__setattr__(self, "model", scheme.default_model)
        check(self.model in scheme.models,
              f"model: unknown {self.model!r} for scheme {self.scheme} (choose from {', '.join(scheme.models)})")
        if self.integrator == "default":
            object.__setattr__(self, "integrator", scheme.default_integrator)
        allowed = schemes.integrators_for(scheme.model(self.model))
        check(self.integrator in allowed,
              f"integrator: {self.integrator!r} not available for scheme {self.scheme} "
              f"(choose from {', '.join(allowed)})")
        ext = extensions.get(self.extension)
        undefined = schemes.undefined(scheme, ext, integrators.get(self.integrator))
        check(undefined is None, f"integrator: {undefined}")
        check(self.stability_estimate == "gershgorin" or scheme.model(self.model).kind == "column",
              "stability_estimate: spectral is available for the 1D schemes only")
        if scheme.kernel is not None:
            name, dim = scheme.kernel
            check(self.kernel == name, f"kernel: the {self.scheme} loops are written for the {name}, got {self.kernel!r}")
            check(self.kernel_dim == dim,
                  f"kernel_dim: the {self.scheme} scheme is {dim}D and needs kernel_dim = {dim}, got {self.kernel_dim}")
        check(self.h * self.support <= 1.0,
              f"h: the support {self.support:g}h = {self.h * self.support:g} exceeds the channel width")
        check(0.0 <= self.jitter <= 0.5, f"jitter: must lie in [0, 0.5] (a fraction of dx), got {self.jitter:g}")
        check(self.regulariser >= 0.0, f"regulariser: must be >= 0, got {self.regulariser:g}")
        check(0.0 <= self.gap < 1.0, f"gap: must lie in [0, 1) (a fraction of dx), got {self.gap:g}")
        check(self.c_sound_factor > 0.0, f"c_sound_factor: must be > 0, got {self.c_sound_factor:g}")
        check(self.background_pressure >= 0.0,
              f"background_pressure: must be >= 0, got {self.background_pressure:g}")
        check(self.density in DENSITY, f"density: unknown {self.density!r} (choose from {', '.join(DENSITY)})")
        check(self.cfl > 0.0, f"cfl: must be > 0, got {self.cfl:g}")
        model = scheme.model(self.model)
        if "c_sound_factor" in model.options:
            from .schemes.wcsph import velocity_scale
            from .scenes import from_params

            check(velocity_scale(from_params(self)) > 0.0,
                  "c_sound_factor: the scene has no velocity scale (gradp = 0, walls at rest): c0 would be 0")
        defaults = {f.name: f.default for f in dataclasses.fields(self)}
        for name in MODEL_OPTIONS:
            check(getattr(self, name) == defaults[name] or name in model.options,
                  f"{name}: not an option of the {self.scheme} {self.model} model "
                  f"(models that take it: {', '.join(schemes.models_with(name)) or 'none'})")
        check(self.wall_layers is None or not ext.k_mirror or self.wall_layers <= self.n_cells,
              f"wall_layers: {self.wall_layers} ghost layers of {self.extension} mirror beyond the "
              f"{self.n_cells} fluid layers; use at most {self.n_cells}")
        check(all(0 < t <= self.t_max for t in self.snapshot_times), "snapshot_times: each must lie in (0, t_max]")
        object.__setattr__(self, "snapshot_times", tuple(sorted(self.snapshot_times)))
        check(self.scheme != "lagrangian" or self.L1 >= self.dx * (1 - 1e-9),
              f"L1: the strip must hold one particle column, L1 >= dx = {self.dx:g}; got {self.L1:g}")
        self._check_scales()

    def _check_scales(self):
        """Refuse the combinations whose numbers overflow in a run: a velocity scale beyond the
        float range (the divergence bound is 1e6 times it, `driver.growth_bound`), and more than
        MAX_STEPS time steps of the largest dt the viscous and force bounds allow (`timestep`)."""
        scale = abs(self.gradp) / self.mu if self.scene != "couette" else abs(self.u_top)
        scale += abs(self.u_plug) if self.scene == "plug" else 0.0
        if not math.isfinite(1e6 * scale):
            raise ParameterError(f"{self._most_unusual(('gradp', 'mu', 'u_top', 'u_plug'))}: the velocity scale "
                                 f"|gradp|/mu = {scale:.3g} m/s overflows (the run's bounds are 1e6 times it)")
        dt, bound = dt_upper_bound(self)
        steps = self.t_max / dt if dt > 0 else math.inf
        if steps > MAX_STEPS:
            names = ("t_max", "c_visc", "mu", "rho", "h") if bound == "viscous" else ("t_max", "c_force", "gradp",
                                                                                       "rho", "h")
            name = self._most_unusual(names)
            raise ParameterError(f"{name}: {getattr(self, name):.3g} gives t_max/dt = {steps:.3g} time steps "
                                 f"(t_max = {self.t_max:.3g} s, dt <= {dt:.3g} s by the {bound} bound), "
                                 f"more than {MAX_STEPS:.0e}")

    def _most_unusual(self, names) -> str:
        """The one of `names` furthest, in orders of magnitude, from its default (or typical) value:
        the one a message about their combination names first."""
        return most_unusual(self, names)

    # -- derived quantities -------------------------------------------------
    @property
    def n_cells(self) -> int:
        """N = round(hdx/h): 1/dx is an integer (docs/schemes.md)."""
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
        """A copy with `changes`; a new scheme takes its own default model and integrator
        unless they are given too."""
        if changes.get("scheme", self.scheme) != self.scheme:
            changes = {"model": "default", "integrator": "default", **changes}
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


#: typical values of the fields without a default, for `most_unusual`
TYPICAL = {"h": 0.05, "hdx": 20.0}


def most_unusual(p: RunParams, names) -> str:
    """The one of `names` whose value in `p` is furthest, in orders of magnitude, from its default
    (or TYPICAL) value; the first of `names` on a tie."""
    defaults = {f.name: f.default for f in dataclasses.fields(RunParams)} | TYPICAL

    def distance(name):
        value, ref = getattr(p, name), defaults.get(name)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not isinstance(ref, (int, float)):
            return 0.0
        if value == 0 or ref == 0:
            return 0.0
        return abs(math.log10(abs(value) / abs(ref)))

    return max(names, key=distance)


def dt_upper_bound(p: RunParams) -> tuple[float, str]:
    """The largest time step the viscous and force bounds allow (`sphcore.timestep`; the operator
    bound can only lower it), and which bound it is. 0.0 where it underflows."""
    nu = p.mu / p.rho
    viscous = p.c_visc * p.h * p.h / nu if nu > 0 else math.inf
    force = 0.0 if p.scene == "couette" else abs(p.gradp) / p.rho
    force_dt = p.c_force * math.sqrt(p.h / force) if force > 0 else math.inf
    return (viscous, "viscous") if viscous <= force_dt else (force_dt, "force")


# -- what a run costs (docs/cli.md#what-a-run-costs) ------------------------------------------

#: Rough costs on the project's 2-core machine (one thread, the machine shared with other work),
#: measured with benchmarks/calibrate_estimate.py; good to a factor of about 2.
SECONDS_PER = {
    "band": 1.1e-9,  # one band entry of an explicit Euler step of a column (euler_chunk)
    "band_lu": 5.0e-9,  # the banded LU of the implicit and steady solves: per unknown x (half band)^2
    "pair": 1.2e-8,  # one particle pair of one evaluation (particle_loops.evaluate)
    "term": 2.0e-8,  # one lattice term of the row model (rows.lattice_sum)
    "quadrature": 2.0e-5,  # continuous build: one (near-wall row x quadrature point) ... per r^2
    "shepard": 1.6e-6,  # continuous build with a Shepard average (ADAMI): per r^3 (r: support in nodes)
    "shepard_column": 1.4e-8,  # eulerian build with a Shepard average: per (wall point x fluid particle)
}
BASE_MEMORY = 200 * 2 ** 20  # the interpreter with numpy, scipy, numba, netCDF4 loaded
PARTICLE_BYTES = 600  # per particle: positions, velocity, ids, Laplacian, saved state, scratch
WALL_POINT_BYTES = 100
LONG_RUN_S = 60.0  # the CLI says what a run longer than this will cost before it starts


@dataclasses.dataclass(frozen=True)
class Estimate:
    """What a run will cost, before any work: peak memory (bytes), at most `steps` time steps of
    `dt` (the largest dt the viscous and force bounds allow unless the real one is given) and
    `seconds` (building the problem plus stepping, one thread, `SECONDS_PER`); `what` says what
    was counted and `names` which parameters drive the memory, the main one first."""

    memory: float
    steps: int
    seconds: float
    dt: float
    what: str
    names: tuple

    def describe(self) -> str:
        return (f"about {_duration(self.seconds)} and {_size(self.memory)} of memory: at most {self.steps} "
                f"steps of dt <= {self.dt:.3g} s on {self.what}")


def _size(n: float) -> str:
    return f"{n / 2 ** 30:.3g} GiB" if n >= 2 ** 30 else f"{n / 2 ** 20:.0f} MiB"


def _duration(s: float) -> str:
    if s >= 3600:
        return f"{s / 3600:.3g} h"
    return f"{s / 60:.3g} min" if s >= 60 else f"{s:.2g} s"


def estimate(p: RunParams, dt: float | None = None) -> Estimate:
    """The cost of run `p` before any work (see :class:`Estimate`): the schemes' sizes, column
    unknowns x band width, particles x neighbours, rows x lattice terms, and the near-wall rows
    of the 1D builds (a Shepard average, ADAMI, stores one row of the fluid per wall point)."""
    from . import extensions, integrators, schemes

    model = schemes.get(p.scheme).model(p.model)
    ext = extensions.get(p.extension)
    integ = integrators.get(p.integrator)
    if dt is None:
        dt = dt_upper_bound(p)[0]
        if p.model == "wcsph":  # the acoustic bound with max |u| = U, the velocity scale
            from .scenes import from_params
            from .schemes.wcsph import acoustic_dt, velocity_scale

            u_scale = velocity_scale(from_params(p))
            dt = min(dt, acoustic_dt(p, u_scale, u_scale))
    first_step_only = schemes.get(p.scheme).first_step_only(ext)
    if first_step_only:
        steps = 1
    elif not integ.steps_in_time:
        steps = 0
    elif p.integrator == "implicit":
        steps = math.ceil(p.t_max / (0.5 * p.rho / (math.pi ** 2 * p.mu)))
    else:
        steps = math.ceil(min(p.t_max / dt, MAX_STEPS)) if dt > 0 else MAX_STEPS
    N = p.n_cells
    r = p.support * p.hdx_used  # the kernel support in cells
    n_w = p.wall_layers if p.wall_layers is not None else math.ceil(r)
    snaps = 3 * (len(p.snapshot_times) + 2)
    if model.kind == "column":
        continuous = p.scheme == "continuous"
        n = N + 1 if continuous else N
        width = 2 * min(n - 1, math.ceil(r) + (3 if continuous else 1)) + 1
        near = min(n, 2 * math.ceil(r) + 2)
        copies = {"implicit": 5, "steady": 4}.get(p.integrator, 1)
        memory = 8.0 * n * (copies * width + snaps + 8) + 32.0 * n_w * near
        build = 8 * near * n_w * 1e-7
        if ext.k_shepard and continuous:
            memory += 1.25 * 1536.0 * r ** 3
            build += SECONDS_PER["shepard"] * r ** 3
        elif ext.k_shepard:
            memory += 20.0 * r ** 3 + 8.0 * n_w * N
            build += SECONDS_PER["shepard_column"] * near * n_w * N
        elif continuous:
            memory += 6144.0 * r * r
            build += SECONDS_PER["quadrature"] * r * r
        if p.stability_estimate == "spectral":
            memory += 16.0 * n * n if n <= 2500 else 8.0 * 60 * n
            build += 1e-9 * n ** 3 if n <= 2500 else 0.0
        if p.integrator in ("implicit", "steady"):  # one banded LU (LAPACK gbtrf): n (half band)^2
            build += SECONDS_PER["band_lu"] * n * ((width - 1) / 2) ** 2
        per_step = SECONDS_PER["band"] * n * width * (4 if p.integrator == "implicit" else 1)
        what = f"{n} unknowns x {width} band entries"
        names = ("hdx", "h") if math.log10(max(r, 1) / 60) > math.log10(max(0.05 / p.h, 1)) else ("h", "hdx")
        if p.wall_layers is not None and n_w > 2 * r:
            names = ("wall_layers",) + names
    else:
        neighbours = math.pi * r * r
        wall_rows = 2 * n_w
        if p.model == "rows":
            memory = 8.0 * N * (3 * (math.ceil(r) + 1) + 4 * wall_rows + snaps + 16)
            per_step = SECONDS_PER["term"] * 2 * N * neighbours
            what = f"{N} rows x {neighbours:.0f} lattice terms"
            names = ("h", "hdx")
        else:
            m1 = max(1, round(p.L1 / p.dx))
            particles = N * m1
            memory = PARTICLE_BYTES * particles + WALL_POINT_BYTES * wall_rows * m1 + 8.0 * snaps * N
            # wcsph: pressure, both velocity components and continuity, ~2x the viscous model's step
            per_step = SECONDS_PER["pair"] * 2 * particles * neighbours * (2 if p.model == "wcsph" else 1)
            what = f"{particles} particles x {neighbours:.0f} neighbours"
            names = ("L1", "h", "hdx") if p.L1 > 1 else ("h", "L1", "hdx")
        if p.wall_layers is not None and n_w > 2 * r:
            names = ("wall_layers",) + names
        build = 0.0
    if p.wall_layers is not None:
        what += f", {n_w} wall layers"
    return Estimate(BASE_MEMORY + memory, int(steps), build + steps * per_step, dt, what, names)


def check_resources(p: RunParams, available: float | None = None) -> Estimate:
    """The :func:`estimate` of `p`; ParameterError naming the parameters that set it when its memory
    exceeds what this machine has free (`available` bytes; psutil's available memory by default)."""
    est = estimate(p)
    if available is None:
        import psutil

        available = psutil.virtual_memory().available
    if est.memory > available:
        first, *others = est.names
        also = f" (with {', '.join(others)})" if others else ""
        raise ParameterError(f"{first}: the run needs about {_size(est.memory)} of memory ({est.what}){also}, "
                             f"more than the {_size(available)} this machine has available")
    return est
