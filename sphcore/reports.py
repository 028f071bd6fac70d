"""The reports beyond the paper (issue 5): speed against error, and stability on hard cases.

- :func:`speed_vs_error_table`: one row per run (scheme x extension x h x hdx x
  integrator) with the solve's wall time, the Snakemake benchmark's seconds and
  peak memory, the stationary error max|u - u*|, the slip error |slip| (the
  exact answer has none) and the distance to the scheme's own stationary state;
  :func:`pareto_front` marks the runs no other run beats in both time and error.
- :func:`stability_table`: each hard case with its outcome, the expected one,
  steps, dt and the bound that set it, and the case's own measurement.

Both take opened run Datasets (``sphcore.io.read``) so they are testable on
small runs; the pipeline's scripts only glue files to them.
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

from . import kernels, theory

KEY = ("scheme", "extension", "h", "hdx", "integrator")


def _key(ds) -> dict:
    return {"scheme": ds.attrs["scheme"], "extension": ds.attrs["extension"], "h": float(ds.attrs["h"]),
            "hdx": float(ds.attrs["hdx"]), "integrator": ds.attrs["integrator"]}


def read_benchmark(path) -> dict:
    """Seconds and peak memory (max_rss, MB) from a Snakemake `benchmark:` TSV."""
    table = pd.read_csv(path, sep="\t")
    return {"bench_s": float(table["s"].iloc[0]), "max_rss_mb": float(table["max_rss"].iloc[0])}


def speed_vs_error_table(datasets, benchmarks) -> pd.DataFrame:
    """One row per run; `benchmarks` is a list of dicts (read_benchmark) in the same order.

    dist_steady is max|u - u_steady| against the steady-integrator run with the
    same (scheme, extension, h, hdx) when there is one (NaN otherwise, e.g. 2D).
    """
    rows = []
    for ds, bench in zip(datasets, benchmarks):
        rows.append({**_key(ds), "stop_reason": ds.attrs["stop_reason"], "steps": int(ds["steps"]),
                     "wall_time_s": float(ds["wall_time_s"]), **bench,
                     "err_max": float(ds["err_max"]), "slip_err": abs(float(ds["slip"])),
                     "u_final": ds["u"].values[-1]})
    table = pd.DataFrame(rows)
    steady = {tuple(r[k] for k in KEY[:4]): r["u_final"] for _, r in table.iterrows() if r["integrator"] == "steady"}
    table["dist_steady"] = [float(np.max(np.abs(r["u_final"] - steady[k]))) if (k := tuple(r[c] for c in KEY[:4]))
                            in steady and len(steady[k]) == len(r["u_final"]) else math.nan
                            for _, r in table.iterrows()]
    table = table.drop(columns="u_final")
    table["pareto"] = pareto_front(table["wall_time_s"].to_numpy(), table["err_max"].to_numpy()).astype(int)
    return table.sort_values(list(KEY)).reset_index(drop=True)


def pareto_front(cost: np.ndarray, error: np.ndarray) -> np.ndarray:
    """True for the points that no other point beats in both cost and error (<= both, < one)."""
    cost, error = np.asarray(cost, float), np.asarray(error, float)
    keep = np.ones(len(cost), dtype=bool)
    for i in range(len(cost)):
        dominated = (cost <= cost[i]) & (error <= error[i]) & ((cost < cost[i]) | (error < error[i]))
        keep[i] = not dominated.any()
    return keep


def cheapest_for(table: pd.DataFrame, error: float) -> pd.Series | None:
    """The cheapest run whose err_max is at most `error` (None if none reaches it)."""
    ok = table[table["err_max"] <= error]
    return None if ok.empty else ok.loc[ok["wall_time_s"].idxmin()]


def stability_row(case: dict, ds) -> dict:
    """One hard case: its outcome against the expected one, plus what it measures.

    case: {"name", "expect", "measure"} from config; measure is one of
    "none", "wall_laplacian" (plug scene: t = 0 wall value against
    theory.discontinuous_wall_laplacian, continuous wall node) or "row_std"
    (lagrangian: the largest row std of u over the snapshots).
    """
    values = [ds[v].values for v in ds.data_vars if ds[v].dtype.kind == "f"]
    row = {"case": case["name"], **_key(ds), "scene": ds.attrs["scene"], "outcome": ds.attrs["stop_reason"],
           "expected": case["expect"], "steps": int(ds["steps"]), "dt": float(ds["dt"]),
           "dt_bound": ds.attrs["dt_bound"], "dt_factor": float(ds.attrs["dt_factor"]),
           "stability_bound": int(ds.attrs["stability_bound"]),
           "any_nan": int(any(np.isnan(v).any() for v in values)),
           "max_abs_u": float(np.max(np.abs(ds["u"].values))), "measured": math.nan, "theory": math.nan}
    row["ok"] = int(row["outcome"] == row["expected"] and not row["any_nan"])
    measure = case.get("measure", "none")
    if measure == "wall_laplacian":
        m = kernels.moments(kernels.make(ds.attrs["kernel"], int(ds.attrs["kernel_dim"]), float(ds.attrs["support"])))
        jump = float(ds.attrs["u_plug"])
        row["measured"] = float(ds["lap_wall"].values[0]) / float(ds.attrs["mu"])
        row["theory"] = theory.discontinuous_wall_laplacian(ds.attrs["extension"], jump, float(ds.attrs["h"]), m)
    elif measure == "row_std":
        row["measured"] = float(np.max(ds["u_std"].values))
    return row


def stability_table(cases, datasets) -> pd.DataFrame:
    return pd.DataFrame([stability_row(c, ds) for c, ds in zip(cases, datasets)])


def to_markdown(table: pd.DataFrame, header: str = "", floatfmt: str = ".4g") -> str:
    """A GitHub Markdown table (no extra dependency), `header` as an HTML comment line."""
    def cell(v):
        if isinstance(v, float):
            return format(v, floatfmt)
        return str(v)

    lines = [f"<!-- {header} -->"] if header else []
    lines.append("| " + " | ".join(table.columns) + " |")
    lines.append("|" + "---|" * len(table.columns))
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in table.itertuples(index=False)]
    return "\n".join(lines) + "\n"


def plot_speed_vs_error(table: pd.DataFrame, path_stem, commit: str = "unknown"):
    """Work-precision diagram: wall time against max|u - u*|, log-log, one curve per
    scheme x extension x integrator (points along h x hdx), the Pareto front drawn on top."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5.5))
    markers = {"euler": "o", "implicit": "s", "steady": "^", "leapfrog": "D"}
    for (scheme, ext, integ), group in table.groupby(["scheme", "extension", "integrator"]):
        g = group.sort_values("err_max")
        ax.loglog(g["err_max"], g["wall_time_s"], marker=markers.get(integ, "x"), ms=4, lw=0.8, alpha=0.8,
                  label=f"{scheme} {ext} {integ}")
    front = table[table["pareto"] == 1].sort_values("err_max")
    ax.loglog(front["err_max"], front["wall_time_s"], "k-", lw=2.5, alpha=0.35, label="Pareto front")
    ax.set_xlabel(r"stationary error $\max|u-u^*|$ (m/s)")
    ax.set_ylabel("wall time of the solve (s)")
    ax.set_title("Speed against error (each point one h, h/dx)")
    ax.legend(fontsize=6, ncol=2, loc="upper right")
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(f"{path_stem}.png", dpi=130, metadata={"Software": "sphcore", "Description": f"git {commit}"})
    fig.savefig(f"{path_stem}.pdf", metadata={"Creator": "sphcore", "Subject": f"git {commit}"})
    plt.close(fig)
