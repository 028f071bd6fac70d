r"""The tables of the theory checks: slip fits, first-step slips, boundary Laplacians, slip estimators.

- :func:`fit_slip`: least squares v = a h^2 + b h (eq. 27, no intercept) with R^2;
- :func:`slip_fits_table`: one fit per scheme x extension x state of the runs;
  for ASM the ratio of the fitted h^2 coefficient to eq. (32)'s -gradP/(2 M0 mu);
- :func:`first_step_slip_table`: the runs' first-step wall velocity against
  eq. (22), (28), (35) as printed and with the truncated kernel's moments;
- :func:`laplacian_boundary_table`: the boundary values of <Lap u> for
  u = U_B + x^p against eq. (10), (11), (12) as printed and with the truncated
  kernel's moments, from the scheme probes (`sphcore.schemes.probes`);
- :func:`slip_estimators_table`: the naive and unbiased slip estimators
  (`sphcore.slip`) side by side.
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd
import xarray as xr

from . import extensions, kernels, slip, theory
from .schemes import probes
from .selection import ANSWERS, common, fraction_label, moments_of, runs, select, state


# -- slip fits (eq. 27, 32) ---------------------------------------------------------

def fit_slip(h, v) -> dict:
    r"""Least squares :math:`v = a h^2 + b h` (eq. 27; no intercept: v -> 0 with h).

    Returns a, b, R^2 = 1 - SS_res/SS_tot (SS_tot about the mean of v; 1 for an
    exact fit, NaN when v is constant), the h range and the number of points.
    Needs at least two distinct h.
    """
    h = np.asarray(h, dtype=float)
    v = np.asarray(v, dtype=float)
    if h.shape != v.shape or h.ndim != 1:
        raise ValueError("h and v must be 1D arrays of the same length")
    if len(np.unique(h)) < 2:
        raise ValueError(f"a h^2 + b h needs at least two distinct h, got {len(np.unique(h))}")
    X = np.stack([h ** 2, h], axis=1)
    (a, b), *_ = np.linalg.lstsq(X, v, rcond=None)
    ss_res = float(np.sum((v - X @ (a, b)) ** 2))
    ss_tot = float(np.sum((v - v.mean()) ** 2))
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0 else math.nan
    return {"a": float(a), "b": float(b), "r2": r2, "h_min": float(h.min()), "h_max": float(h.max()),
            "n": int(len(h))}


def asm_coefficient(gradp: float, mu: float, m) -> float:
    """Eq. (32)'s h^2 coefficient -gradP/(2 M0 mu) (3.293 with the paper's values)."""
    return -gradp / (2.0 * m.M0 * mu)


def slip_fits_table(ds: xr.Dataset, states=ANSWERS) -> pd.DataFrame:
    """One least-squares fit v = a h^2 + b h per (scheme, extension, hdx, state) of `ds`.

    Only runs whose final state (:func:`sphcore.selection.state`) answers the stationary
    problem (`states`: the stop rule of eq. 18, the steady solve) count: continuous TAK runs its
    first step only (sec. III.D), and TAKR, started from u*, meets eq. (18) at its first step,
    so neither has a residual slip to fit. For ASM, ``a_over_eq32`` is the fitted h^2
    coefficient over eq. (32)'s -gradP/(2 M0 mu), gradP and mu read from the runs (they must
    agree).
    """
    rows = []
    m = moments_of(ds)
    run_states = state(ds)
    keys = sorted({(str(s), str(e), float(x), str(st)) for s, e, x, st in
                   zip(ds["scheme"].values, ds["extension"].values, ds["hdx_requested"].values, run_states)
                   if st in states},
                  key=lambda k: (_SCHEME_ORDER.get(k[0], 9), _ext_order(k[1]), k[2], states.index(k[3])))
    for scheme, ext, hdx, st in keys:
        sub = select(ds.isel(run=np.nonzero(run_states == st)[0]), scheme=scheme, extension=ext, hdx_requested=hdx)
        if len(np.unique(sub["h"].values)) < 2:
            continue
        fit = fit_slip(sub["h"].values, sub["slip"].values)
        gradp, mu = common(sub, "gradp"), common(sub, "mu")
        ratio = fit["a"] / asm_coefficient(gradp, mu, m) if ext == "ASM" else math.nan
        rows.append({"scheme": scheme, "extension": ext, "hdx": hdx, "hdx_label": fraction_label(hdx), "state": st,
                     **fit, "h_range": f"{fraction_label(fit['h_min'])} .. {fraction_label(fit['h_max'])}",
                     "a_over_eq32": ratio, "eq32_coefficient": asm_coefficient(gradp, mu, m)
                     if ext == "ASM" else math.nan, "gradp": gradp, "mu": mu})
    return pd.DataFrame(rows, columns=["scheme", "extension", "hdx", "hdx_label", "state", "a", "b", "r2", "h_min",
                                       "h_max", "h_range", "n", "a_over_eq32", "eq32_coefficient", "gradp", "mu"])


_SCHEME_ORDER = {"continuous": 0, "eulerian": 1, "lagrangian": 2}


def _ext_order(name: str) -> int:
    order = list(extensions.PAPER) + [e for e in extensions.REGISTRY if e not in extensions.PAPER]
    return order.index(name) if name in order else len(order)


# -- first-step slip (eq. 22, 28, 35) -------------------------------------------------

def _closed(ext: str) -> bool:
    """Whether eq. (10)-(12) reach `ext` (`theory.closed_form_missing`: not ADAMI's Shepard term, nor
    a plug-in's like it); a table gives NaN where they do not."""
    return theory.closed_form_missing(extensions.get(ext)) is None


#: the extensions whose first-step slip and boundary Laplacian the paper prints
PRINTED = ("U0M", "ASM", "TAK")


def first_step_slip_table(ds: xr.Dataset) -> pd.DataFrame:
    """The wall velocity after one step, u_wall[1], of every run of `ds` against eq. (22), (28),
    (35) as printed (``printed``: :func:`sphcore.theory.first_step_slip_printed`, the paper's
    M1 = 1/sqrt(pi)) and with the moments of the truncated kernel the runs use (``truncated``:
    :func:`sphcore.theory.first_step_slip`), both with the run's dt, gradP, mu and rho.

    ``dv1`` = u_wall[1] - u_wall[0] is the change in the first step (u_wall[0]
    = U_B: the wall estimate of `sphcore.slip` reads u* as the wall velocity);
    ``dv1_over_truncated`` and ``dv1_over_printed`` compare it with each.
    """
    m = moments_of(ds)
    rows = []
    for one in runs(ds):
        ext = str(one["extension"].item())
        h, dt = float(one["h"].item()), float(one["dt"].item())
        gradp, mu, rho = (float(one[k].item()) for k in ("gradp", "mu", "rho"))
        uw = one["u_wall"].values
        if len(uw) < 2:
            continue
        truncated = theory.first_step_slip(ext, gradp, mu, rho, h, dt, m) if _closed(ext) else math.nan
        printed = theory.first_step_slip_printed(ext, gradp, rho, h, dt) if ext in PRINTED else math.nan
        dv1 = float(uw[1] - uw[0])
        rows.append({"scheme": str(one["scheme"].item()), "extension": ext, "h": h,
                     "h_label": fraction_label(h), "hdx": float(one["hdx"].item()),
                     "hdx_label": fraction_label(float(one["hdx_requested"].item())), "dt": dt,
                     "v1": float(uw[1]), "dv1": dv1, "printed": printed, "truncated": truncated,
                     "dv1_over_printed": dv1 / printed if printed else math.nan,
                     "dv1_over_truncated": dv1 / truncated if truncated else math.nan})
    table = pd.DataFrame(rows, columns=["scheme", "extension", "h", "h_label", "hdx", "hdx_label", "dt", "v1", "dv1",
                                        "printed", "truncated", "dv1_over_printed", "dv1_over_truncated"])
    return _ordered(table, ["h"], ascending=False)


# -- boundary Laplacian (eq. 10, 11, 12) --------------------------------------------------

def laplacian_boundary_table(extensions_=("U0M", "ASM", "TAK", "TAKR"), powers=(1, 2, 3),
                             hs=(1 / 20, 1 / 40), hdx_continuous=20.0, hdx_eulerian=512 / 15,
                             kernel="gaussian", kernel_dim=2, support=3.0) -> pd.DataFrame:
    """<Lap u>(x', 0) for u = U_B + x^p: eq. (10)-(12) as printed (``printed``, the paper's
    constants M1 = 1/sqrt(pi), C_p: :func:`sphcore.theory.boundary_laplacian_printed`, U0M, ASM,
    TAK only), in the moments of the truncated kernel used (``truncated``:
    :func:`sphcore.theory.boundary_laplacian`), the continuous scheme's wall node and the
    eulerian scheme's wall probe (`sphcore.schemes.probes`).

    Each comparison is named for what it compares, in units of the 1/h^2 scale of the
    operator so that zero values (ASM, TAK p = 1) are comparable too: ``A_minus_B_h2`` =
    (A - B) h^2.
    """
    k = kernels.make(kernel, kernel_dim, support)
    m = kernels.moments(k)
    rows = []
    for ext in extensions_:
        for p in powers:
            for h in hs:
                truncated = theory.boundary_laplacian(ext, p, h, m) if _closed(ext) else math.nan
                printed = theory.boundary_laplacian_printed(ext, p, h) if ext in PRINTED else math.nan
                cont = probes.continuous_wall_laplacian(ext, p, h, hdx_continuous, kernel, kernel_dim, support)
                eul = probes.eulerian_wall_probe(ext, p, h, hdx_eulerian, kernel, kernel_dim, support)
                rows.append({"extension": ext, "p": p, "h": h, "h_label": fraction_label(h),
                             "printed": printed, "truncated": truncated, "continuous": cont, "eulerian": eul,
                             "truncated_minus_printed_h2": (truncated - printed) * h * h,
                             "continuous_minus_truncated_h2": (cont - truncated) * h * h,
                             "eulerian_minus_truncated_h2": (eul - truncated) * h * h,
                             "hdx_continuous": hdx_continuous, "hdx_eulerian": hdx_eulerian})
    return pd.DataFrame(rows)


# -- slip estimators (docs/measurements.md) -------------------------------------------------------

def slip_estimators_table(ds: xr.Dataset) -> pd.DataFrame:
    """The slip of every run of `ds` at its final state (``state``, :func:`sphcore.selection.state`)
    by every estimator of `sphcore.slip` (the run file's ``slip_<name>``, docs/measurements.md; NaN
    where the file has none), both walls averaged; the continuous scheme reads its wall node.
    ``bias_over_A_dx2`` = (naive - linear)/(A dx^2), A = -gradP/(2 mu): 0.75 for Poiseuille;
    ``quadratic_over_linear`` and ``apparent_bulk_over_linear`` how far the ruler moves the slip."""
    rows = []
    for one in runs(ds):
        values = {name: float(one[f"slip_{name}"]) if f"slip_{name}" in one else math.nan for name in slip.ESTIMATORS}
        gradp, mu, dx = (float(one.attrs[k]) for k in ("gradp", "mu", "dx"))
        scale = -gradp / (2.0 * mu) * dx * dx
        linear = values["linear"]
        rows.append({"scheme": str(one["scheme"].item()), "extension": str(one["extension"].item()),
                     "h": float(one["h"].item()), "h_label": fraction_label(float(one["h"].item())),
                     "hdx": float(one.attrs["hdx_requested"]),
                     "hdx_label": fraction_label(float(one.attrs["hdx_requested"])),
                     "stop_reason": one.attrs["stop_reason"], "state": state(one), "slip": float(one["slip"]),
                     **values,
                     "bias_over_A_dx2": (values["naive"] - linear) / scale if scale else math.nan,
                     "quadratic_over_linear": values["quadratic"] / linear if linear else math.nan,
                     "apparent_bulk_over_linear": values["apparent_bulk"] / linear if linear else math.nan})
    table = pd.DataFrame(rows)
    return _ordered(table, ["hdx"])


def _ordered(table: pd.DataFrame, then, ascending: bool = True) -> pd.DataFrame:
    """Rows by scheme (the paper's order), extension (the paper's first), then the columns `then`."""
    table = table.assign(_s=table["scheme"].map(_SCHEME_ORDER), _e=table["extension"].map(_ext_order))
    return table.sort_values(["_s", "_e", *then], ascending=[True, True] + [ascending] * len(then)).drop(
        columns=["_s", "_e"]).reset_index(drop=True)
