"""The reports beyond the paper, one module each (docs/reports.md).

- `speed`: wall time against error for every grid run, with the Pareto front;
- `stability`: each hard case with its outcome against the expected one;
- `scenes`: start-up from rest against the Morris series, and Couette flow;
- `tak`: the paper's open question, what sets the Lagrangian TAK slip;
- `claims`: the paper's sec. VII pattern (lagrangian against eulerian slip), candidate by candidate;
- `convergence`: slip and error over the (h, h/dx) plane, with fitted orders;
- `singular`: the continuous TAK next to the wall (eq. 13's 1/d_a law).

Each takes opened run Datasets (`sphcore.io.read`) or the runs' scalars along
``run`` (`sphcore.selection.load_runs`: the claims, and the speed report, which
reads the final profiles of only the runs it compares with a steady solve), so
it is testable on small runs; a report's ``make(paths, outputs, options)``
writes its files for the pipeline (`sphcore.products`).
"""
from __future__ import annotations

KEY = ("scheme", "extension", "h", "hdx", "integrator")


def key(ds) -> dict:
    return {"scheme": ds.attrs["scheme"], "extension": ds.attrs["extension"], "h": float(ds.attrs["h"]),
            "hdx": float(ds.attrs["hdx"]), "integrator": ds.attrs["integrator"]}
