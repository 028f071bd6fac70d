"""The problem the column integrators advance: a column operator and the state on it.

Both 1D schemes (continuous, eulerian) assemble <Lap u> = A u + c once
(`column_operator`); the euler, implicit and steady integrators
(`sphcore.integrators`) advance rho du/dt = mu (A u + c) - gradP on it.
"""
from __future__ import annotations

import math

import numpy as np

from .. import budget, registry
from ..cost import SECONDS_PER, Size


class ColumnProblem:
    """State u on the column operator `op`, with mu <Lap u> in `lap`; what the driver measures."""

    kind = "column"
    pairs = 0

    def __init__(self, op, u0: np.ndarray):
        self.op = op
        self.x2 = op.x2
        self.u = np.array(u0, dtype=float)
        self.lap = np.zeros_like(self.u)
        self.walls = (op.wall_bottom, op.wall_top)
        self.lap_idx = (op.lap_bottom, op.lap_top)
        self.layered = not op.wall_nodes  # layers beside the walls: the naive estimator exists
        self._stiffness = {}

    def copy(self) -> "ColumnProblem":
        return ColumnProblem(self.op, self.u)

    def stiffness(self, estimate: str) -> float:
        """Gershgorin radius of A, or the exact explicit-Euler stiffness (`ColumnOperator`)."""
        if estimate not in self._stiffness:
            self._stiffness[estimate] = (self.op.gershgorin_radius() if estimate == "gershgorin"
                                         else self.op.euler_stiffness())
        return self._stiffness[estimate]

    def layers(self):
        """(u, mu <Lap u>, row std or None) of the final state: every node is a layer."""
        return self.u, self.lap, None

    def scalars(self) -> dict:
        """RunResult scalars of the model's own: none."""
        return {}

    def attrs(self) -> dict:
        out = {"gershgorin_radius": self.stiffness("gershgorin"), "half_bandwidth": self.op.half_bandwidth}
        out["stiffness"] = self._stiffness.get("spectral", out["gershgorin_radius"])
        return out


def build_with(assemble):
    """A Model.build from an operator assembler (p, kernel, ext, scene) -> ColumnOperator."""

    def build(p, kernel, ext, scene):
        op = assemble(p, kernel, ext, scene)
        return ColumnProblem(op, scene.u_initial(op.x2))
    return build


def size(p, nodes_on_walls: bool) -> Size:
    """The cost of a column run (`sphcore.budget`): n unknowns (N + 1 with nodes on the walls, the
    continuous scheme) x the band of the operator; the build integrates or sums the near-wall
    rows (with a Shepard average, ADAMI, one row of the fluid per wall point); the implicit and
    steady integrators keep copies of the band for the LU, an implicit step is ~4 band products."""
    ext = registry.EXTENSIONS[p.extension]
    N = p.n_cells
    r = p.support * p.hdx_used  # the kernel support in cells
    n_w = budget.wall_layers(p, r)
    n = N + 1 if nodes_on_walls else N
    width = 2 * min(n - 1, math.ceil(r) + (3 if nodes_on_walls else 1)) + 1
    near = min(n, 2 * math.ceil(r) + 2)
    copies = {"implicit": 5, "steady": 4}.get(p.integrator, 1)
    memory = 8.0 * n * (copies * width + budget.snapshot_rows(p) + 8) + 32.0 * n_w * near
    build = 8 * near * n_w * 1e-7
    if ext.k_shepard and nodes_on_walls:
        memory += 1.25 * 1536.0 * r ** 3
        build += SECONDS_PER["shepard"] * r ** 3
    elif ext.k_shepard:
        memory += 20.0 * r ** 3 + 8.0 * n_w * N
        build += SECONDS_PER["shepard_column"] * near * n_w * N
    elif nodes_on_walls:
        memory += 6144.0 * r * r
        build += SECONDS_PER["quadrature"] * r * r
    if p.stability_estimate == "spectral":
        memory += 16.0 * n * n if n <= 2500 else 8.0 * 60 * n
        build += 1e-9 * n ** 3 if n <= 2500 else 0.0
    if p.integrator in ("implicit", "steady"):  # one banded LU (LAPACK gbtrf): n (half band)^2
        build += SECONDS_PER["band_lu"] * n * ((width - 1) / 2) ** 2
    step = SECONDS_PER["band"] * n * width * (4 if p.integrator == "implicit" else 1)
    names = ("hdx", "h") if math.log10(max(r, 1) / 60) > math.log10(max(0.05 / p.h, 1)) else ("h", "hdx")
    what, names = budget.with_wall_layers(p, r, f"{n} unknowns x {width} band entries", names)
    return Size(memory, build, step, what, names)
