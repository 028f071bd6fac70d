"""Run parameters: one validated, immutable record per run.

Every entry point (CLI, Snakemake scripts, Python API) builds a
:class:`RunParams`; its constructor checks every value and raises
:class:`ParameterError` with a one-line message naming the bad input *before*
any work is done or any file is written.

The record imports no physics (docs/design.md#layers): it checks its own values and
their names against the registries (`sphcore.registry`), and leaves what only a model
knows to the model itself: ``Model.check`` (numbers the model cannot compute, the time
steps) and ``Model.estimate`` (what the run costs, :func:`check_resources`).
"""
from __future__ import annotations

import dataclasses
import decimal
import math
import numbers
from fractions import Fraction

import numpy as np

from . import registry
from .cost import LONG_RUN_S, MAX_RUN_S, SECONDS_PER, Estimate, check_memory, count, duration  # noqa: F401
from .errors import ParameterError

SCENES = ("poiseuille", "poiseuille_startup", "couette", "plug")
#: the wall points' volume, as a ratio to the fluid particle's, that a run accepts
WALL_VOLUMES = (0.01, 100.0)
#: the scenes the pressure gradient drives: their stop rule (eq. 18) needs tol < |gradp|
FORCED_SCENES = ("poiseuille", "poiseuille_startup")
DENSITY = ("continuity", "summation", "summation_fluid")  # wcsph: how the density is found
WALL_DENSITY = ("adami", "fixed")  # wcsph: the wall points' pressure and density
MIN_CELLS = 8  # 1/dx must be at least this many particle layers / intervals
MAX_CELLS = 10 ** 12  # beyond any memory: refused before the estimate (`estimate`) is even made
MAX_STEPS = 10 ** 15  # more time steps than any run could take (and than int64 step counters hold safely)
#: the RunParams fields that only some models honour (Model.options); elsewhere they keep their default
MODEL_OPTIONS = ("jitter", "seed", "regulariser", "gap", "c_sound_factor", "background_pressure", "density", "cfl",
                 "wall_offset", "wall_volume", "laplacian", "wall_density", "wall_repulsion", "start", "L1")
#: the fields mirror ghosts ignore (:attr:`RunParams.ignored`): kept in the run's file, left out of its key
MIRROR_IGNORES = ("wall_offset", "wall_volume")
LAPLACIANS = ("morris", "kernel")  # the viscous operator: Morris's eq. (3), or the kernel's second derivative


def _show(value, width: int = 40) -> str:
    """repr(value), cut to about `width` characters: a 400-digit input still makes one short line."""
    text = repr(value)
    return text if len(text) <= width else f"{text[:width - 10]}...{text[-6:]} ({len(text)} characters)"


def parse_number(text, name: str) -> float:
    """Parse a real number (int, float, numpy scalar, Fraction, Decimal), or a string holding a
    plain decimal ('0.05') or a fraction ('1/20', '512/15').

    Raises ParameterError naming `name` for anything else (including NaN/inf and numbers
    beyond the float range, such as 10**400 or a 400-digit fraction).
    """
    if type(text) is float and math.isfinite(text):  # the common case, without the checks below
        return text
    if isinstance(text, (bool, np.bool_)):
        raise ParameterError(f"{name}: expected a number, got {text!r}")
    try:
        if isinstance(text, (numbers.Real, decimal.Decimal)):  # int, float, numpy, Fraction, Decimal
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
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral) or value < minimum:
        raise ParameterError(f"{name}: must be an integer >= {minimum}, got {_show(value)}")
    if value >= 2 ** 63:
        raise ParameterError(f"{name}: must be below 2**63, got {_show(value)}")
    return int(value)


def parse_times(value, name: str = "snapshot_times") -> tuple:
    """Snapshot times from a number, a comma-separated string ('0.05,1/10') or a sequence of them."""
    if isinstance(value, str):
        items = [item for item in value.split(",") if item.strip()]
    elif isinstance(value, (numbers.Real, decimal.Decimal)) and not isinstance(value, (bool, np.bool_)):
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
    density: str = "continuity"  # wcsph: continuity (drho/dt), summation (rho = sum m W), summation_fluid (no walls)
    wall_density: str = "adami"  # wcsph: the walls' p, rho from the fluid (Adami et al. 2012), or fixed: p_bg, rho0
    cfl: float = 0.25  # wcsph: dt <= cfl h/(c0 + max |u|)
    wall_repulsion: float = 1.0  # wcsph: the wall-normal repulsion's strength K (docs/schemes.md), 0: none
    start: str = "raw"  # particles, wcsph: raw (the jittered positions) or relaxed (docs/schemes.md)
    window_start: float = 0.0  # > 0: slips and errors are time means from t = window_start/(pi^2 nu) to the end
    wall_offset: float = 0.0  # wall rows at depth (k + 1/2 + wall_offset) dx below the wall line (fixed wall points)
    wall_volume: float = 1.0  # the volume (mass) of a wall point over a fluid particle's
    laplacian: str = "morris"  # the viscous operator: morris (eq. 3) or kernel (sum V (u_b - u_a) Lap W)

    def __post_init__(self):
        def check(cond, msg):  # msg: text, or a function formatting it only for a failed check
            if not cond:
                raise ParameterError(msg() if callable(msg) else msg)

        for name in ("scheme", "extension", "scene", "kernel", "model", "integrator", "stability_estimate", "density",
                     "laplacian", "wall_density", "start"):
            _name(getattr(self, name), name)
        for name in ("h", "hdx", "gradp", "mu", "rho", "u_top", "u_plug", "tol", "t_max", "c_visc",
                     "c_force", "dt_factor", "support", "L1", "jitter", "regulariser", "gap", "c_sound_factor",
                     "background_pressure", "cfl", "window_start", "wall_offset", "wall_volume", "wall_repulsion"):
            object.__setattr__(self, name, parse_number(getattr(self, name), name))
        for name, minimum, none in (("threads", 1, False), ("wall_layers", 1, True), ("kernel_dim", 1, False),
                                    ("seed", 0, False)):
            object.__setattr__(self, name, parse_integer(getattr(self, name), name, minimum, none))
        check(isinstance(self.stability_bound, (bool, np.bool_)),
              lambda: f"stability_bound: must be true or false, got {_show(self.stability_bound)}")
        object.__setattr__(self, "stability_bound", bool(self.stability_bound))
        object.__setattr__(self, "snapshot_times", parse_times(self.snapshot_times))
        check(self.scene in SCENES, lambda: f"scene: unknown {self.scene!r} (choose from {', '.join(SCENES)})")
        check(self.scheme in registry.SCHEMES,
              lambda: f"scheme: unknown {self.scheme!r} (choose from {', '.join(registry.SCHEMES)})")
        check(self.extension in registry.EXTENSIONS,
              lambda: f"extension: unknown {self.extension!r} (choose from {', '.join(registry.EXTENSIONS)})")
        check(self.kernel in registry.KERNELS,
              lambda: f"kernel: unknown {self.kernel!r} (choose from {', '.join(registry.KERNELS)})")
        check(0.0 < self.h < 0.5, lambda: f"h: must satisfy 0 < h < 0.5, got {self.h:g}")
        check(self.hdx >= 1.0, lambda: f"hdx: must be >= 1, got {self.hdx:g}")
        check(self.hdx / self.h <= MAX_CELLS,
              lambda: f"hdx: hdx/h gives 1/dx = {self.hdx / self.h:.3g} cells, beyond any machine's memory "
              f"(at most {MAX_CELLS:.0e}); lower hdx or raise h")
        check(round(self.hdx / self.h) >= MIN_CELLS,
              lambda: f"hdx: hdx/h gives 1/dx = {round(self.hdx / self.h)} < {MIN_CELLS} cells; raise hdx or lower h")
        check(self.mu > 0, lambda: f"mu: must be > 0, got {self.mu:g}")
        check(self.rho > 0, lambda: f"rho: must be > 0, got {self.rho:g}")
        check(self.tol > 0, lambda: f"tol: must be > 0, got {self.tol:g}")
        check(self.t_max > 0, lambda: f"t_max: must be > 0, got {self.t_max:g}")
        check(self.c_visc > 0, lambda: f"c_visc: must be > 0, got {self.c_visc:g}")
        check(self.c_force > 0, lambda: f"c_force: must be > 0, got {self.c_force:g}")
        check(self.dt_factor > 0, lambda: f"dt_factor: must be > 0, got {self.dt_factor:g}")
        check(self.support > 1.0, lambda: f"support: must be > 1 (in units of h), got {self.support:g}")
        check(self.kernel_dim in (1, 2, 3), lambda: f"kernel_dim: must be 1, 2 or 3, got {self.kernel_dim!r}")
        check(self.stability_estimate in ("gershgorin", "spectral"),
              lambda: f"stability_estimate: unknown {self.stability_estimate!r} (choose gershgorin or spectral)")
        check(self.L1 > 0, lambda: f"L1: must be > 0, got {self.L1:g}")
        scheme = registry.SCHEMES[self.scheme]
        if self.model == "default":
            object.__setattr__(self, "model", scheme.default_model)
        check(self.model in scheme.models,
              lambda: f"model: unknown {self.model!r} for scheme {self.scheme} "
              f"(choose from {', '.join(scheme.models)})")
        if self.integrator == "default":
            object.__setattr__(self, "integrator", scheme.default_integrator)
        model = scheme.model(self.model)
        allowed = registry.integrators_for(model)
        check(self.integrator in allowed,
              lambda: f"integrator: {self.integrator!r} not available for scheme {self.scheme} "
              f"(choose from {', '.join(allowed)})")
        ext = registry.EXTENSIONS[self.extension]
        undefined = registry.undefined(scheme, ext, registry.INTEGRATORS[self.integrator])
        check(undefined is None, lambda: f"integrator: {undefined}")
        check(self.stability_estimate == "gershgorin" or model.kind == "column",
              "stability_estimate: spectral is available for the 1D schemes only")
        if scheme.kernel is not None:
            name, dim = scheme.kernel
            check(self.kernel == name,
                  lambda: f"kernel: the {self.scheme} loops are written for the {name}, got {self.kernel!r}")
            check(self.kernel_dim == dim,
                  lambda: f"kernel_dim: the {self.scheme} scheme is {dim}D and needs kernel_dim = {dim}, "
                  f"got {self.kernel_dim}")
        check(self.h * self.support <= 1.0,  # naming the one of the two furthest from its usual value
              lambda: f"{most_unusual(self, ('h', 'support'))}: the support {self.support:g}h = "
              f"{self.h * self.support:g} exceeds the channel width")
        check(0.0 <= self.jitter <= 0.5,
              lambda: f"jitter: must lie in [0, 0.5] (a fraction of dx), got {self.jitter:g}")
        check(self.regulariser >= 0.0, lambda: f"regulariser: must be >= 0, got {self.regulariser:g}")
        check(0.0 <= self.gap < 1.0, lambda: f"gap: must lie in [0, 1) (a fraction of dx), got {self.gap:g}")
        check(self.c_sound_factor > 0.0, lambda: f"c_sound_factor: must be > 0, got {self.c_sound_factor:g}")
        check(self.background_pressure >= 0.0,
              lambda: f"background_pressure: must be >= 0, got {self.background_pressure:g}")
        check(self.density in DENSITY, lambda: f"density: unknown {self.density!r} (choose from {', '.join(DENSITY)})")
        check(self.cfl > 0.0, lambda: f"cfl: must be > 0, got {self.cfl:g}")
        check(self.wall_repulsion >= 0.0, lambda: f"wall_repulsion: must be >= 0, got {self.wall_repulsion:g}")
        check(self.start in registry.STARTS,
              lambda: f"start: unknown {self.start!r} (choose from {', '.join(registry.STARTS)})")
        check(self.start == "raw" or self.jitter > 0.0,
              "start: relaxed relaxes a jittered packing; give --jitter > 0 (the lattice is already at rest)")
        check(self.window_start >= 0.0,
              lambda: f"window_start: must be >= 0 (in slowest-mode time constants 1/(pi^2 nu)), "
              f"got {self.window_start:g}")
        check(self.window_start == 0.0 or registry.INTEGRATORS[self.integrator].steps_in_time,
              lambda: f"window_start: the {self.integrator} solve has no time to average over")
        check(self.window_start == 0.0 or not scheme.first_step_only(ext),
              lambda: f"window_start: {self.scheme} {self.extension} takes its first step only (eq. 13)")
        window_open = self.window_start * self.rho / (math.pi ** 2 * self.mu)
        check(window_open < self.t_max, lambda: f"window_start: {self.window_start:g} opens the window at "
              f"t = {window_open:.4g} s, not before t_max = {self.t_max:.4g} s")
        check(-0.5 <= self.wall_offset <= 4.0,
              lambda: f"wall_offset: must lie in [-0.5, 4] (a fraction of dx; -0.5 puts the "
              f"first wall row on the wall line), got {self.wall_offset:g}")
        check(WALL_VOLUMES[0] <= self.wall_volume <= WALL_VOLUMES[1],
              lambda: f"wall_volume: must lie in [{WALL_VOLUMES[0]:g}, {WALL_VOLUMES[1]:g}] (a ratio to the fluid "
              f"particle's volume; beyond it the wall points outweigh or vanish from every sum), got {self.wall_volume:g}")
        check(self.wall_density in WALL_DENSITY,
              lambda: f"wall_density: unknown {self.wall_density!r} (choose from {', '.join(WALL_DENSITY)})")
        check(self.laplacian in LAPLACIANS,
              lambda: f"laplacian: unknown {self.laplacian!r} (choose from {', '.join(LAPLACIANS)})")
        refused = model.refuse(self, ext) if model.refuse else None
        check(refused is None, refused)
        for name in MODEL_OPTIONS:
            check(getattr(self, name) == DEFAULTS[name] or name in model.options,
                  lambda: f"{name}: not an option of the {self.scheme} {self.model} model "
                  f"(models that take it: {', '.join(registry.models_with(name)) or 'none'})")
        check(self.wall_layers is None or not ext.k_mirror or self.wall_layers <= self.n_cells,
              lambda: f"wall_layers: {self.wall_layers} ghost layers of {self.extension} mirror beyond the "
              f"{self.n_cells} fluid layers; use at most {self.n_cells}")
        check(all(0 < t <= self.t_max for t in self.snapshot_times), "snapshot_times: each must lie in (0, t_max]")
        check(not self.snapshot_times or registry.INTEGRATORS[self.integrator].steps_in_time,
              lambda: f"snapshot_times: the {self.integrator} solve has no time to take snapshots in (its one state "
              "is the stationary one)")
        check(not self.snapshot_times or not scheme.first_step_only(ext),
              lambda: f"snapshot_times: {self.scheme} {self.extension} takes its first step only (eq. 13)")
        object.__setattr__(self, "snapshot_times", tuple(sorted(self.snapshot_times)))
        columns = self.L1 / self.dx  # the strip's particle columns, dx apart (periodic in x1)
        check("L1" not in model.options or columns >= 1 - 1e-9,
              lambda: f"L1: the strip must hold one particle column, L1 >= dx = {self.dx:g}; got {self.L1:g}")
        check("L1" not in model.options or abs(columns - round(columns)) <= 1e-9 * columns,
              lambda: f"L1: the periodic strip holds whole columns of particles dx = {self.dx:.6g} apart, and "
              f"{self.L1:g} is {columns:.6g} of them; give a whole number of columns ({math.floor(columns) * self.dx:.6g} "
              f"or {math.ceil(columns) * self.dx:.6g})")
        unreached = None if scheme.singular_wall_node else wall_reach(self, ext)  # nodes on the walls reach them
        check(unreached is None, unreached)
        model.check(self)  # what only the model knows: numbers it cannot compute, the time steps
        check(self.scene not in FORCED_SCENES or self.tol < abs(self.gradp)
              or not registry.INTEGRATORS[self.integrator].steps_in_time,
              lambda: f"tol: {self.tol:g} Pa/m is not below |gradp| = {abs(self.gradp):g} Pa/m, so the stop rule "
              f"(eq. 18) would hold for a fluid at rest; give a tol below it (the paper's 0.1 is 1 % of its 9.8)")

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

    @property
    def ignored(self) -> dict:
        """{field: why it changes none of this run's numbers} of the fields the run takes and leaves
        unused (docs/cli.md): the mirror ghosts of an extension such as ASM are the fluid's mirror
        images, at its depths with its volume (docs/schemes.md), whatever wall_offset and wall_volume
        say; the seed draws nothing without a jitter; u_top moves only couette's top wall and u_plug
        starts only the plug scene (`sphcore.scenes`). A run's key leaves them out."""
        out = {}
        if registry.EXTENSIONS[self.extension].wall_points == "mirror":
            why = f"{self.extension}'s ghosts are the fluid's mirror images, at its depths with its volume"
            out |= dict.fromkeys(MIRROR_IGNORES, why)
        if self.jitter == 0.0:
            out["seed"] = "the seed draws the jitter, and the run has none (jitter 0)"
        if self.scene != "couette":
            out["u_top"] = f"only the couette scene moves the top wall, not {self.scene}"
        if self.scene != "plug":
            out["u_plug"] = f"only the plug scene starts from a plug, not {self.scene}"
        return out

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


def wall_reach(p: RunParams, ext) -> str | None:
    """Why the kernel reaches no wall point of extension `ext` from the first fluid row of run `p`
    (its message, naming wall_offset or support), or None (docs/schemes.md#walls-within-reach).

    The first row lies dx/2 above the wall line and the nearest wall row (1/2 + wall_offset) dx below
    it (mirror ghosts: dx/2), d = (1 + wall_offset) dx from it. The support R h reaches that row when
    it crosses it over at least one spacing, 2 sqrt((R h)^2 - d^2) >= dx: then it holds a wall point
    wherever a fluid particle sits along x1, and the 1D columns (whose weights integrate the kernel
    along the row, docs/kernel.md) weigh more than its rim; a kernel of one dimension reaches the row
    when d < R h. Beyond that the walls act on nothing and the fluid accelerates freely."""
    dx, reach = p.dx, p.support * p.h

    def crossing(offset: float) -> tuple[float, float]:
        d = (1.0 + (0.0 if ext.wall_points == "mirror" else offset)) * dx
        if p.kernel_dim == 1:
            return d, math.inf if d < reach else 0.0
        return d, 2.0 * math.sqrt(max(reach * reach - d * d, 0.0))

    d, chord = crossing(p.wall_offset)
    if chord >= dx * (1 - 1e-9):
        return None
    name = "wall_offset" if p.wall_offset > 0 and crossing(0.0)[1] >= dx else "support"
    where = (f"beyond the support of {p.support:.8g} h" if d >= reach else
             f"and the support of {p.support:.8g} h crosses that row over {chord / dx:.3g} dx, less than one spacing")
    fix = "lower wall_offset" if name == "wall_offset" else "raise support or hdx"
    return (f"{name}: {getattr(p, name):.8g} leaves the walls out of the kernel's reach: the nearest {ext.name} wall "
            f"row lies {d:.4g} m = {d / p.h:.4g} h from the first fluid row (at dx/2 = {dx / 2:.4g} m), {where}; "
            f"the walls would act on nothing ({fix})")


#: {field: its default} of every RunParams field (dataclasses.MISSING for h, hdx, scheme, extension)
DEFAULTS = {f.name: f.default for f in dataclasses.fields(RunParams)}

#: usual values of the fields without a default (h, hdx) or whose default switches a feature off
#: (gap 0: the lattice's own dx/2), for `most_unusual`
TYPICAL = {"h": 0.05, "hdx": 20.0, "gap": 0.5}


def most_unusual(p: RunParams, names) -> str:
    """The one of `names` whose value in `p` is furthest, in orders of magnitude, from its default
    (or TYPICAL) value; the first of `names` on a tie."""
    defaults = DEFAULTS | TYPICAL

    def distance(name):
        value, ref = getattr(p, name), defaults.get(name)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not isinstance(ref, (int, float)):
            return 0.0
        if value == 0 or ref == 0:
            return 0.0
        return abs(math.log10(abs(value) / abs(ref)))

    return max(names, key=distance)


# -- what a run costs (docs/cli.md#what-a-run-costs): the model's estimate against the limits ----

def estimate(p: RunParams, dt: float | None = None, dt_bound: str = "") -> Estimate:
    """What run `p` costs before any work (`sphcore.cost.Estimate`), by its model's own estimate:
    with the real time step `dt` (set by the bound `dt_bound`), or by default the largest the
    bounds known before the build allow."""
    return registry.model_of(p).estimate(p, dt, dt_bound)


def check_steps(p: RunParams, dt: float, bound: str, names) -> None:
    """ParameterError naming the one of `names` (the parameters the bound depends on) that made
    dt small, when t_max/dt exceeds MAX_STEPS."""
    n = p.t_max / dt if dt > 0 else math.inf
    if n > MAX_STEPS:
        name = most_unusual(p, names)
        raise ParameterError(f"{name}: {getattr(p, name):.3g} gives t_max/dt = {n:.3g} time steps (dt = {dt:.3g} s "
                             f"by the {bound} bound), more than {MAX_STEPS:.0e}")


def check_time(p: RunParams, est: Estimate) -> None:
    """ParameterError naming the parameter furthest from its usual value among those that set the
    time step and the size, when `est` takes longer than MAX_RUN_S on one thread."""
    if est.seconds > MAX_RUN_S:
        name = most_unusual(p, est.step_names + est.names)
        raise ParameterError(f"{name}: {getattr(p, name):.3g} makes the run take about {duration(est.seconds)} on one "
                             f"thread ({count(est.steps)} time steps of dt = {est.dt:.3g} s by the {est.dt_bound} "
                             f"bound on {est.what}), more than the {duration(MAX_RUN_S)} a run may take")


def check_resources(p: RunParams, available: float | None = None) -> Estimate:
    """The :func:`estimate` of `p`; ParameterError naming the parameters that set it when its memory
    exceeds what this machine has free (`available` bytes; psutil's available memory by default),
    or when it takes longer than MAX_RUN_S."""
    est = estimate(p)
    if available is None:
        import psutil

        available = psutil.virtual_memory().available
    check_memory(est, available)
    check_time(p, est)
    return est
