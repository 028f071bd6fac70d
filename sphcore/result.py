"""The in-memory outcome of one run; `sphcore.io` turns it into the netCDF contract."""
from __future__ import annotations

import dataclasses

import numpy as np

@dataclasses.dataclass
class RunResult:
    """Everything a run measured (docs/measurements.md). Arrays are float64.

    x2: fluid node / layer positions; t: snapshot times (first, requested, last);
    u, lap: (len(t), len(x2)) velocity and mu*<Lap u>; u_std: row std (2D) or None;
    t_wall, u_wall, lap_wall (+ _top): wall time series; the scalars of docs/data.md.
    """

    params: object  # RunParams
    x2: np.ndarray
    t: np.ndarray
    u: np.ndarray
    lap: np.ndarray
    u_exact: np.ndarray
    t_wall: np.ndarray
    u_wall: np.ndarray
    lap_wall: np.ndarray
    u_wall_top: np.ndarray
    lap_wall_top: np.ndarray
    slip_bottom: float
    slip_top: float
    residual: float
    steps: int
    dt: float
    dt_bound: str
    stop_reason: str
    wall_time_s: float
    gradp: float  # the scene's gradient actually used (couette: 0)
    u_std: np.ndarray | None = None
    #: the slip by every estimator of `sphcore.slip` that is defined on the run's column ({name:
    #: value}, mean of both walls), in the run's `state`
    slips: dict = dataclasses.field(default_factory=dict)
    state: str = "t_max"  # what the slips and errors describe (`driver.state_of`)
    u_mean: np.ndarray | None = None  # window runs: the layer velocities' mean over the time window
    slip_std: float | None = None  # window runs: std of the wall series' slip over the window
    slip_drift: float | None = None  # window runs: the headline slip of the window's second half minus its first
    v_rms_rel: float | None = None  # wcsph: rms of v over the fluid at stop / the velocity scale
    rho_dev_max: float | None = None  # wcsph: max |rho - rho0|/rho0 over the fluid at stop
    pairs: int = 0
    peak_memory_mb: float = 0.0
    build_time_s: float = 0.0
    extra_attrs: dict = dataclasses.field(default_factory=dict)
    notes: list = dataclasses.field(default_factory=list)  # one-line remarks the CLI prints (t_max < dt, ...)

    def __post_init__(self):
        from .driver import REASONS

        if self.stop_reason not in REASONS:
            raise ValueError(f"stop_reason {self.stop_reason!r} not in {REASONS}")

    @property
    def slip(self) -> float:
        return 0.5 * (self.slip_bottom + self.slip_top)

    @property
    def slip_naive(self) -> float | None:
        return self.slips.get("naive")

    @property
    def profile(self) -> np.ndarray:
        """The layer velocities of the run's state: the window mean, or the final state."""
        return self.u[-1] if self.u_mean is None else self.u_mean

    @property
    def err(self) -> np.ndarray:
        return self.profile - self.u_exact

    @property
    def err_max(self) -> float:
        return float(np.max(np.abs(self.err)))

    @property
    def err_l2(self) -> float:
        """Discrete L2 norm over the fluid: sqrt(mean((u - u*)^2))."""
        return float(np.sqrt(np.mean(self.err ** 2)))
