r"""Selecting runs: the run files a product lists, stacked and chosen by coordinates.

As automan's ``filter_cases``: a figure or a table is written against a set of
runs chosen by their coordinates (``select(ds, scheme="eulerian", extension="ASM")``),
not against file names. Runs are stacked along ``run`` as
:func:`sphcore.io.open_runs` does.
"""
from __future__ import annotations

from fractions import Fraction

import numpy as np
import xarray as xr

from . import io, kernels

#: the state a run's final measurement is of (:func:`state`; docs/measurements.md), and what it means
STATES = {
    "steady": "the stationary state of the discrete problem, solved directly (the steady integrator)",
    "window": "a time mean over the run's window (off the lattice: after 5 slowest-mode time constants)",
    "stop_rule": "where the paper's stop rule, eq. (18), ended the run, after more than one step",
    "t_max": "at t_max, eq. (18) not met",
    "first_step": "after one step: a first-step-only run (eq. 13), or eq. (18) met at the first step",
    "diverged": "the last finite state of a diverged run",
}
#: the states that answer the stationary problem: the slip fits and the Pareto fronts use only these
ANSWERS = ("steady", "window", "stop_rule", "t_max")


def _state(file_state, stop_reason: str, integrator: str, steps: int) -> str:
    if file_state not in STATES:  # a file without the variable: the state its integrator and stop imply
        file_state = ("steady" if integrator == "steady" else "first_step" if stop_reason == "first_step_only"
                      else stop_reason if stop_reason in ("diverged", "t_max") else "stop_rule")
    return "first_step" if file_state == "stop_rule" and int(steps) <= 1 else str(file_state)


def state(ds):
    """The state (:data:`STATES`) of each run's final measurement: an array along ``run`` for
    stacked runs (:func:`load_runs`), a string for one run file (:func:`sphcore.io.read`).

    The run file's own ``state`` (docs/measurements.md), except that a run whose stop rule (eq. 18)
    fired at its first step counts as ``first_step``: a start from the exact u* that meets eq. (18)
    at once (TAKR; backward Euler's one long step) answers nothing about the stationary problem.
    A file without a state (written before it was recorded) gets the one its integrator and stop
    reason imply.
    """
    if "run" in ds.dims:
        return np.array([_state(*args) for args in zip(ds["state"].values, ds["stop_reason"].values,
                                                       ds["integrator"].values, ds["steps"].values)], dtype=object)
    return _state(ds.attrs.get("state"), ds.attrs["stop_reason"], ds.attrs["integrator"], int(ds["steps"]))


def load_runs(paths) -> xr.Dataset:
    """The run files `paths` as one Dataset along ``run`` (:func:`sphcore.io.scalars`: the
    scalars, the MultiIndex (scene, scheme, extension, h, hdx) and every parameter), from an
    explicit list so that a product reads exactly the files its rule lists. Raises
    :class:`sphcore.io.RunFileError` on a bad file or an empty list."""
    return io.scalars(paths)


def select(ds: xr.Dataset, **coords) -> xr.Dataset:
    """The runs of `ds` whose coordinates match `coords`, e.g.
    ``select(ds, scheme="continuous", extension=["U0M", "ASM"], h=1/20)``.

    A value may be a list (any of them matches); floats match to a relative
    1e-9 (so h = 1/15 finds the run whatever rounding its hdx went through);
    None is ignored. The result keeps the ``run`` dimension, possibly empty.
    """
    mask = np.ones(ds.sizes["run"], dtype=bool)
    for name, wanted in coords.items():
        if wanted is None:
            continue
        have = np.asarray(ds[name].values)
        options = list(wanted) if isinstance(wanted, (list, tuple, set, np.ndarray)) else [wanted]
        hit = np.zeros_like(mask)
        for value in options:
            if isinstance(value, (int, float, np.number)) and not isinstance(value, bool):
                hit |= np.isclose(have.astype(float), float(value), rtol=1e-9, atol=0.0)
            else:
                hit |= have == value
        mask &= hit
    return ds.isel(run=np.nonzero(mask)[0])


def runs(ds: xr.Dataset):
    """Yield each run of `ds` as its own Dataset (:func:`sphcore.io.read`, on its own grid),
    with the run coordinates of `ds` (stop_reason, integrator, gradp, ...) attached, sorted
    by decreasing h."""
    order = np.argsort(-np.asarray(ds["h"].values, dtype=float), kind="stable")
    for i in order:
        one = io.read(ds["path"].values[i])
        yield one.assign_coords({name: ds[name].values[i] for name in io.RUN_ATTRS})


def moments_of(ds: xr.Dataset) -> kernels.Moments:
    """Kernel moments (eq. 7-9) of the kernel the runs of `ds` used (one kernel for all)."""
    spec = {(str(k), int(d), float(s)) for k, d, s in
            zip(np.atleast_1d(ds["kernel"].values), np.atleast_1d(ds["kernel_dim"].values),
                np.atleast_1d(ds["support"].values))}
    if len(spec) != 1:
        raise ValueError(f"runs use different kernels: {sorted(spec)}")
    name, dim, support = spec.pop()
    return kernels.moments(kernels.make(name, dim, support))


def common(ds: xr.Dataset, name: str) -> float:
    """The one value of coordinate `name` (e.g. gradp, mu) shared by all runs of `ds`."""
    values = np.unique(np.asarray(ds[name].values, dtype=float))
    if len(values) != 1:
        raise ValueError(f"runs disagree on {name}: {values.tolist()}")
    return float(values[0])


def fraction_label(x: float, max_den: int = 1000) -> str:
    """'1/20' for 0.05, '512/15' for 34.1333..., '20' for 20.0 (legends and tables)."""
    f = Fraction(float(x)).limit_denominator(max_den)
    if abs(float(f) - x) > 1e-9 * max(abs(x), 1e-300):
        return f"{x:.6g}"
    return str(f.numerator) if f.denominator == 1 else f"{f.numerator}/{f.denominator}"
