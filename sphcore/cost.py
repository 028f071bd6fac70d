"""What a run costs, in the words every layer shares (docs/cli.md#what-a-run-costs): the
:class:`Estimate` a model gives before any work, the machine's constants it is made of, and
the limits a run must stay within (memory, time).

A leaf of the vocabulary (docs/design.md#layers): the models compute their sizes
(`sphcore.schemes`), `sphcore.budget` turns them into an Estimate, the record's
`check_resources` and the driver hold it against the limits.
"""
from __future__ import annotations

import dataclasses

from .errors import ParameterError

#: Costs on the project's 2-core machine, one thread, measured with benchmarks/calibrate_estimate.py
#: (results/reports/bench_estimate.md: every scheme x model x integrator at one to three sizes). The
#: CPU time of a run lies within 0.58 to 1.14 of the estimate (tests/test_cli.py holds today's
#: constants to the recorded runs within [0.5, 2]); so does its wall time on a machine with a core
#: free, while a loaded one stretches the wall time by up to its load (docs/cli.md#what-a-run-costs).
SECONDS_PER = {
    "band": 0.9e-9,  # one band entry of an explicit Euler step of a column (euler_chunk)
    "band_lu": 3.4e-9,  # the banded LU of the implicit and steady solves: per unknown x (half band)^2
    "pair": 4.0e-9,  # one particle pair of one evaluation (particle_loops.evaluate)
    "wcsph_pair": 1.0e-8,  # one pair of one wcsph evaluation (wcsph_loops: pressure, u, v and continuity)
    "term": 5.0e-9,  # one lattice term of the row model (rows_loops.lattice_sum)
    "mean_sum": 2.3e-7,  # one (row x lattice term) of the rows' stationary operator (rows.mean_sums, numpy)
    "quadrature": 2.0e-5,  # continuous build: one (near-wall row x quadrature point) ... per r^2
    "shepard": 0.6e-6,  # continuous build with a Shepard average (ADAMI): per r^3 (r: support in nodes)
    "shepard_column": 0.8e-8,  # eulerian build with a Shepard average: per (wall point x fluid particle)
}
#: the start of a process before its first run: the imports and numba's cache load (a process
#: after the sources changed compiles instead, about a minute: `python -m sphcore warmup`)
START_S = 2.0
BASE_MEMORY = 200 * 2 ** 20  # the interpreter with numpy, scipy, numba, netCDF4 loaded
PARTICLE_BYTES = 600  # per particle: positions, velocity, ids, Laplacian, saved state, scratch
WALL_POINT_BYTES = 100
LONG_RUN_S = 60.0  # the CLI says what a run longer than this will cost before it starts
#: the longest a run may be estimated to take (one thread): beyond it a run is refused, naming
#: the parameter that made it so long (a factor-2 estimate of 30 days is no run anyone meant)
MAX_RUN_S = 30 * 86400.0


@dataclasses.dataclass(frozen=True)
class Size:
    """A model's share of an estimate: peak memory beyond the interpreter's (bytes), the seconds
    of building the problem and of one time step (one thread, `SECONDS_PER`), what was counted,
    and the parameters that drive the size, the main one first."""

    memory: float
    build_s: float
    step_s: float
    what: str
    names: tuple
    note: str = ""  # what the build costs beyond the problem (a relaxed start), for the plan


@dataclasses.dataclass(frozen=True)
class Estimate:
    """What a run will cost, before any work: peak memory (bytes), at most `steps` time steps of
    `dt` (set by the bound `dt_bound`, which depends on the parameters `step_names`; `bounds`:
    every bound considered, by name) and `seconds` (building the problem, `build_s` of them, plus
    stepping, one thread); `what` says what was counted, `names` which parameters drive the
    memory, the main one first, `note` what the build does beyond the problem, and `built`
    whether dt is that of the built problem."""

    memory: float
    steps: int
    seconds: float
    dt: float
    what: str
    names: tuple
    dt_bound: str = ""
    step_names: tuple = ()
    build_s: float = 0.0
    bounds: dict = dataclasses.field(default_factory=dict)
    note: str = ""
    built: bool = False  # dt is the built problem's (`driver.planned`), not the bounds' before the build

    def describe(self) -> str:
        return (f"about {duration(self.seconds)} and {size(self.memory)} of memory: at most {count(self.steps)} "
                f"steps of dt <= {self.dt:.3g} s on {self.what}")


def size(n: float) -> str:
    """Bytes as MiB or GiB, three digits."""
    return f"{n / 2 ** 30:.3g} GiB" if n >= 2 ** 30 else f"{n / 2 ** 20:.0f} MiB"


def duration(s: float) -> str:
    """Seconds as s, min, h, days or years, three digits."""
    for unit, seconds in (("years", 365.25 * 86400), ("days", 86400), ("h", 3600), ("min", 60)):
        if s >= seconds:
            return f"{s / seconds:.3g} {unit}"
    return f"{s:.2g} s"


def count(n: float) -> str:
    """A count in at most 15 characters: 11904000, or 1.23e+300 from 1e15 on."""
    return f"{int(n)}" if n < 1e15 else f"{n:.3g}"


def check_memory(est: Estimate, available: float) -> None:
    """ParameterError naming the parameters that drive the memory of `est` when it exceeds
    `available` bytes."""
    if est.memory > available:
        first, *others = est.names
        also = f" (with {', '.join(others)})" if others else ""
        raise ParameterError(f"{first}: the run needs about {size(est.memory)} of memory ({est.what}){also}, "
                             f"more than the {size(available)} this machine has available")

