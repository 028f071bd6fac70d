r"""The `particles` model of the lagrangian scheme (paper sec. VII): 2D SPH particles sliding in a periodic strip.

Fluid particles start on the square lattice x = ((i + 1/2) dx, (j + 1/2) dx),
i < M1 = max(1, round(L1/dx)), j < N = round(hdx/h), dx = 1/N, volume V = dx^2,
periodic in x1 with period M1 dx. Only the unidirectional hypothesis is used
v = 0, so every particle keeps its x2 and slides, x1 += dt u.
The Laplacian is eq. (3) with the 2D kernel,

.. math::

    \langle\Delta u\rangle_a = \frac{2}{h^2}\sum_b V\,F(q_{ab})\,h^{-2}\,(u_b - u_a),
    \qquad F(q) = 2\sigma_2 e^{-q^2}\ (\text{eq. } 2),\quad q_{ab} < R(1 - 10^{-9}),

over fluid particles (all periodic images, so a strip narrower than the kernel
is exact) and wall points b whose value is the extension's affine form
(`sphcore.extensions`):

- 'lattice' extensions (U0M, TAK, TAKR, TAKC, ADAMI): fixed wall lattices at
  x2 = -(k + 1/2) dx and 1 + (k + 1/2) dx, k < n_w (default ceil(R h/dx): the
  support is filled), in the x1 columns of the initial fluid lattice. TAK
  takes d_a from the fluid particle and d_b from the wall point, per pair;
  ADAMI's Shepard average is sum V W u / sum V W over the fluid; TAKR divides
  by Gamma_a = sum_{b fluid} V W_ab.
- 'mirror' (ASM): ghosts (x1, -x2) and (x1, 2 - x2) of the current fluid
  particles of the n_w rows next to each wall, value 2 U_B - u, rebuilt at
  every sub-step (the paper: "imposed after every predictor and corrector").

Time stepping is leap-frog kick-drift-kick (paper ref. [16]); dt is the
minimum of the viscous, force and Gershgorin bounds (`sphcore.timestep`,
stages = 2), the last from the per-particle coefficient sums at t = 0. The
jitted loops are in `particle_loops`. The kernel values of a set of positions
are tabulated once (:class:`Neighbours`, after every drift): the two
evaluations of a step see the same positions, and the second one is a
weighted sum over the tables. Rows are reported as row averages
(and row std of u); the slip is the deviation u - u* of the two nearest row
averages extrapolated to the wall (`sphcore.slip`).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from .. import budget, kernels, registry, slip
from ..cost import PARTICLE_BYTES, SECONDS_PER, WALL_POINT_BYTES, Size, count
from ..errors import ParameterError
from ..registry import Model, register_model
from . import particle_loops as lk
from .particle_loops import Consts, Fluid, Grid, Layout, Table, Walls

#: cells are (R h / CELL_SPLIT[0]) x (R h / CELL_SPLIT[1]) or larger; (1, 1): cells >= R h.
#: Columns R h/2 wide (5 virtual columns), rows R h/12 high, so that the runs of cells a
#: particle scans fit the disc: 151 candidates per particle for 107 fluid neighbours at
#: h/dx = 2, against 174 with (2, 3) and 283 with (1, 1); (3, 12) scans 139 in 7 shorter
#: runs and is slower (benchmarks/bench_lagrangian.py)
CELL_SPLIT = (2, 12)


@dataclasses.dataclass
class Lattice:
    """The particle system at t = 0 and the constants the jitted loops need.

    fluid: ids = j*M1 + i in lattice order; walls: fixed lattice (sorted by cell,
    wstart its cell index) or ghost buffers; coef = `Extension.as_numba()`.
    """

    fluid: Fluid
    walls: Walls
    wstart: np.ndarray
    ghosts: bool
    layout: Layout
    grid: Grid
    kc: Consts
    coef: np.ndarray
    dx: float

    @property
    def m1(self) -> int:
        return self.layout.m1

    @property
    def n_rows(self) -> int:
        return self.layout.n_rows

    @property
    def n_particles(self) -> int:
        return self.m1 * self.n_rows

    @property
    def x2_layers(self) -> np.ndarray:
        """Centres of the layers of width dx the particles are binned in (the rows on the lattice)."""
        return (np.arange(self.n_rows) + 0.5) * self.dx

    def copy_fluid(self) -> Fluid:
        return Fluid(*(a.copy() for a in self.fluid))

    def copy_walls(self) -> Walls:
        return Walls(*(a.copy() for a in self.walls))


def make_grid(period: float, y0: float, y1: float, cell1: float, cell2: float, cutoff: float) -> Grid:
    """Cells at least cell1 x cell2 over [0, period) x [y0, y1]; K1 columns each side
    reach every point within the cutoff, every periodic image included."""
    nc1 = max(1, int(period / cell1))
    nc2 = max(1, int((y1 - y0) / cell2))
    w1, w2 = period / nc1, (y1 - y0) / nc2
    reach = cutoff * (1.0 + 1e-9)
    K1 = int(math.ceil(reach / w1))
    virtual = np.arange(-K1, nc1 + K1)
    return Grid(nc1, nc2, K1, w1, w2, y0, period, virtual % nc1, (virtual // nc1) * period, reach)


def _wall_lattice(m1: int, n_w: int, dx: float, scene) -> Walls:
    """Fixed wall points below 0 and above 1, in the fluid's initial x1 columns."""
    i, k = np.meshgrid(np.arange(m1), np.arange(n_w), indexing="xy")
    x1 = np.tile(((i + 0.5) * dx).ravel(), 2)
    depth = ((k + 0.5) * dx).ravel()
    n = depth.size
    return Walls(x1=x1, x2=np.concatenate([-depth, 1.0 + depth]),
                 ub=np.concatenate([np.full(n, scene.u_bottom), np.full(n, scene.u_top)]),
                 db=np.tile(depth, 2), yw=np.concatenate([np.zeros(n), np.ones(n)]),
                 src=np.full(2 * n, -1, np.int64))


def build(p, kernel, ext, scene, cell_split: tuple = CELL_SPLIT) -> Lattice:
    """The t = 0 lattice of fluid particles, the wall points and the cell grid.

    cell_split (s1, s2): cells at least R h/s1 wide and R h/s2 high; smaller cells
    scan fewer candidates beyond the cutoff (`benchmarks.bench_lagrangian`).
    """
    N = p.n_cells
    dx = 1.0 / N
    h, R = p.h, kernel.support
    m1 = max(1, int(round(p.L1 / dx)))
    n_w = p.wall_layers if p.wall_layers is not None else int(math.ceil(R * h / dx))
    ghosts = ext.wall_points == "mirror"
    ids = np.arange(N * m1, dtype=np.int64)
    x1, x2 = (ids % m1 + 0.5) * dx, (ids // m1 + 0.5) * dx
    if p.jitter:  # uniform in (-jitter dx, jitter dx) on each axis: jitter <= 1/2 keeps every particle inside
        shift = np.random.default_rng(p.seed).uniform(-p.jitter * dx, p.jitter * dx, (2, ids.size))
        x1, x2 = np.mod(x1 + shift[0], m1 * dx), x2 + shift[1]
        empty = np.setdiff1d(np.arange(N), np.minimum((x2 * N).astype(np.int64), N - 1))
        if empty.size:
            raise ParameterError(f"jitter: {p.jitter:g} leaves layer {empty[0]} without particles; "
                                 f"widen the strip (L1 = {p.L1:g})")
    if p.gap:  # the first particle of the bottom row close to the wall: d_a -> 0, where TAK's 1 + d_b/d_a grows
        x2[0] = p.gap * dx
    fluid = Fluid(x1, x2, scene.u_initial(x2), ids)
    if ghosts:  # filled by build_ghosts at every evaluation
        n_g = 2 * n_w * m1
        walls = Walls(*(np.zeros(n_g) for _ in range(5)), src=np.zeros(n_g, np.int64))
    else:
        walls = _wall_lattice(m1, n_w, dx, scene)
    cutoff = R * kernels.EDGE * h
    grid = make_grid(m1 * dx, -n_w * dx, 1.0 + n_w * dx, R * h / cell_split[0], R * h / cell_split[1], cutoff)
    wstart = np.zeros(grid.nc1 * grid.nc2 + 1, np.int64)
    if not ghosts:
        lk.sort_walls(walls, grid, wstart)
    V = dx * dx
    x_min = max(-(R * R + 1.0), lk.EXP_MIN)  # exp arguments are clamped here: beyond the cutoff, masked anyway
    kc = Consts(cut2=cutoff * cutoff, inv_h2=1.0 / h ** 2, C=4.0 * kernel.sigma * V / h ** 4,
                gamma_scale=kernel.sigma * V / h ** 2, x_min=x_min, reg_h2=p.regulariser * h * h)
    layout = Layout(m1, N, n_w, float(scene.u_bottom), float(scene.u_top))
    return Lattice(fluid, walls, wstart, ghosts, layout, grid, kc, ext.as_numba(), dx)


class Neighbours:
    """The kernel tables of one set of positions and the scratch of the evaluations: ff (fluid
    <- fluid) and fw (fluid <- wall points) with Morris's factor (e alone if not `viscous`), ws
    (wall points <- fluid, the kernel alone: ADAMI's Shepard weights, or with `shepard` always).
    A table grows by a quarter when the positions need more candidate slots than it holds.
    The prange loops are called from here (`particle_loops`' CACHE_NOTE)."""

    def __init__(self, lat: Lattice, n_walls: int, shepard: bool | None = None, viscous: bool = True):
        self.lat = lat
        self.shepard = bool(lat.coef[2]) if shepard is None else shepard
        self.reg_h2 = lat.kc.reg_h2 if viscous else 0.0  # ff and fw hold e m_ab, or e alone (viscous False)
        n, cells = lat.n_particles, lat.grid.nc1 * lat.grid.nc2 + 1
        self.fstart = np.zeros(cells, np.int64)
        self.wstart = lat.wstart.copy()
        self.val = np.zeros(n_walls)
        n_ws = n_walls if self.shepard else 0
        width = 2 * lat.grid.K1 + 1
        self.ff, self.fw, self.ws = (Table(np.zeros(m + 1, np.int64), np.zeros((m, width, 3), np.int64), np.empty(0),
                                           np.zeros(m), np.zeros(m, np.int64)) for m in (n, n, n_ws))
        self.pairs = 0  # fluid pairs (self excluded) and fluid-wall pairs of the current tables

    def refresh(self, fluid: Fluid, walls: Walls, more: np.ndarray | None = None) -> None:
        """Sort the fluid (and the rows of `more`) by cell in place, rebuild the ASM ghosts,
        tabulate the kernel."""
        lat = self.lat
        lk.sort_fluid(fluid, np.empty((0, fluid.x1.size)) if more is None else more, lat.grid, self.fstart)
        if lat.ghosts:
            lk.build_ghosts(walls, fluid, lat.layout)
            lk.sort_walls(walls, lat.grid, self.wstart)
        parts = [(self.ff, fluid, fluid, self.fstart, self.reg_h2), (self.fw, fluid, walls, self.wstart, self.reg_h2)]
        if self.shepard:
            parts.append((self.ws, walls, fluid, self.fstart, 0.0))
        tables = []
        for table, targets, sources, start, reg_h2 in parts:
            size = lk.spans(table.offs, table.span, targets.x1, targets.x2, start, lat.grid)
            if size > table.w.size:
                table = table._replace(w=np.empty(int(1.25 * size) + 64))
            lk.kernel_table(table.w, table.gsum, table.cnt, table.offs, table.span, targets.x1, targets.x2,
                            sources.x1, sources.x2, lat.grid, lat.kc, reg_h2)
            tables.append(table)
        self.ff, self.fw = tables[:2]
        if self.shepard:
            self.ws = tables[2]
        self.pairs = int(self.ff.cnt.sum()) - fluid.x1.size + int(self.fw.cnt.sum())

    def laplacian(self, fluid: Fluid, walls: Walls, mu: float, lap: np.ndarray) -> int:
        """mu <Lap u> of the fluid's u at the tabulated positions into lap; returns the pair count."""
        lat = self.lat
        lk.wall_values(self.val, walls, fluid.u, self.ws, lat.coef)
        lk.pair_sums(lap, fluid, self.ff, walls, self.val, self.fw, lat.kc, lat.coef, mu)
        return self.pairs


def laplacian(lat: Lattice, x1: np.ndarray, u: np.ndarray, mu: float) -> tuple[np.ndarray, int]:
    """mu <Lap u>_a of the particle state (x1, u) given in lattice order (id = j*M1 + i).

    x2 is the lattice's (v = 0). Returns the values in the same order and the
    number of pairs evaluated.
    """
    ids = np.arange(lat.n_particles, dtype=np.int64)
    fluid = Fluid(np.mod(np.asarray(x1, dtype=float), lat.grid.period), (ids // lat.m1 + 0.5) * lat.dx,
                  np.array(u, dtype=float), ids)
    walls = lat.copy_walls()
    nb = Neighbours(lat, walls.x1.size)
    nb.refresh(fluid, walls)
    lap = np.empty(lat.n_particles)
    pairs = nb.laplacian(fluid, walls, mu, lap)
    out = np.empty_like(lap)
    out[fluid.ids] = lap
    return out, pairs


def gershgorin(lat: Lattice) -> float:
    r"""max_a (sum_b |coef_ab| + |diag_a|) of the Laplacian on the t = 0 lattice (docs/measurements.md).

    Per fluid pair the coefficients are +-C e_ab (sum 2 C e_ab); per wall pair
    C e_ab (1 + tau(beta_ab - 1) + k_m + k_s) (self, mirror and Shepard parts;
    beta >= 1), all over the TAKR denominator. The wall part is exactly what
    the pair kernel returns for the probe state u = -1, U_B = 0, val_b = k_m + k_s,
    so the same loop, with the same pairs, gives the bound.
    """
    fluid, walls = lat.copy_fluid(), lat.copy_walls()
    nb = Neighbours(lat, walls.x1.size, shepard=False)
    nb.refresh(fluid, walls)
    fluid.u[:] = -1.0
    walls.ub[:] = 0.0
    probe = np.full(walls.x1.size, lat.coef[1] + lat.coef[2])
    wall_part = np.empty(lat.n_particles)
    lk.pair_sums(wall_part, fluid, nb.ff, walls, probe, nb.fw, lat.kc, lat.coef, 1.0)
    renorm = lat.coef[5]
    gam = nb.ff.gsum
    fluid_part = 2.0 * lat.kc.C * (gam - 1.0) / (1.0 + renorm * (lat.kc.gamma_scale * gam - 1.0))
    return float(np.max(wall_part + fluid_part))


class ParticleModel:
    """The particle state of a Lattice and the primitives of `sphcore.integrators.leapfrog`.

    `evaluate` writes mu <Lap u> in the fluid's cell order; the first evaluation after
    a drift (or a restore) sorts the fluid by cell (in place) and tabulates the kernel
    at the new positions (:class:`Neighbours`), the next ones reuse the tables, so
    kicks and drifts always see arrays in one order.
    """

    kind = "particles"
    layered = True

    def __init__(self, lat: Lattice, mu: float, gradp: float, scene, fluid: Fluid | None = None):
        self.lat, self.mu, self.gradp, self.scene = lat, mu, gradp, scene
        self.rho = scene.rho
        self.fluid = lat.copy_fluid() if fluid is None else Fluid(*(a.copy() for a in fluid))
        self.wall_points = lat.copy_walls()
        self.neighbours = Neighbours(lat, self.wall_points.x1.size)
        self.moved = True  # the tables are of other positions
        self.x2 = lat.x2_layers
        u_star = scene.u_exact(self.x2)
        self.exact = np.array([-scene.gradp / (2.0 * scene.mu), scene.u_bottom, scene.u_top])
        self.walls = tuple(slip.wall_functional(self.x2, u_star, side, U_B)
                           for side, U_B in (("bottom", scene.u_bottom), ("top", scene.u_top)))
        self.lap_idx = (0, lat.n_rows - 1)
        self.lap = np.empty(lat.n_particles)
        self.pairs = 0
        self.evaluate()
        self._saved = None
        self._gershgorin = None

    def copy(self) -> "ParticleModel":
        return ParticleModel(self.lat, self.mu, self.gradp, self.scene, self.fluid)

    def evaluate(self) -> None:
        if self.moved:
            self.neighbours.refresh(self.fluid, self.wall_points)
            self.moved = False
        self.pairs += self.neighbours.laplacian(self.fluid, self.wall_points, self.mu, self.lap)

    def kick(self, dt_half: float) -> None:
        """u += dt/2 (mu <Lap u> - gradP)/rho."""
        self.fluid.u[:] += dt_half / self.rho * (self.lap - self.gradp)

    def drift(self, dt: float) -> None:
        lk.drift(self.fluid.x1, self.fluid.u, dt, self.lat.grid.period)
        self.moved = True

    def save(self) -> None:
        self._saved = [a.copy() for a in (*self.fluid, self.lap)]

    def restore(self) -> None:
        for a, saved in zip((*self.fluid, self.lap), self._saved):
            a[:] = saved
        self.moved = True

    def bounded(self, bound: float) -> bool:
        u = self.fluid.u
        return bool(np.all(np.isfinite(u)) and np.max(np.abs(u)) <= bound)

    def measure(self):
        return lk.measure(self.fluid, self.lap, self.exact, self.lat.n_rows, self.gradp)

    def layers(self):
        u_mean, lap_mean, u_std, _ = self.measure()
        return u_mean, lap_mean, u_std

    def extra_bounds(self, p, scene) -> dict:
        """No time-step bound beyond the viscous, force and operator ones (v = 0: no sound)."""
        return {}

    def stiffness(self, estimate: str) -> float:
        """The Gershgorin bound of the t = 0 lattice (the only estimate in 2D)."""
        if self._gershgorin is None:
            self._gershgorin = gershgorin(self.lat)
        return self._gershgorin

    def scalars(self) -> dict:
        """RunResult scalars of the model's own: none."""
        return {}

    def attrs(self) -> dict:
        return {"gershgorin_radius": self.stiffness("gershgorin"), "n_particles": self.lat.n_particles,
                "n_wall_points": self.lat.walls.x1.size, "L1_used": self.lat.m1 * self.lat.dx}


def size(p, pair_work: float = 1.0) -> Size:
    """The cost of a particle run (`sphcore.budget`): per evaluation (two per step) every particle of
    the N x M1 lattice with its ~pi r^2 neighbours, r the support in cells, times `pair_work` (the
    work of a pair against the viscous one); memory per particle and per wall point."""
    N = p.n_cells
    r = p.support * p.hdx_used
    neighbours = math.pi * r * r
    m1 = max(1.0, float(np.rint(p.L1 / p.dx)))  # a float: an L1 of 1e300 is refused by its memory, in one line
    particles = N * m1
    memory = (PARTICLE_BYTES * particles + WALL_POINT_BYTES * 2 * budget.wall_layers(p, r) * m1
              + 8.0 * budget.snapshot_rows(p) * N)
    what = f"{count(particles)} particles x {neighbours:.0f} neighbours"
    what, names = budget.with_wall_layers(p, r, what, ("L1", "h", "hdx") if p.L1 > 1 else ("h", "L1", "hdx"))
    return Size(memory, 0.0, SECONDS_PER["pair"] * 2 * particles * neighbours * pair_work, what, names)


def gap_bound(p, scene) -> dict:
    r"""The operator bound before the build when the first particle sits at gap dx from a wall of a
    Takeda extension: its pairs with the bottom wall lattice alone give a Gershgorin row sum
    (`gershgorin`) G >= C sum_w e_aw (1 + tau (beta_aw - 1)), beta = 1 + d_b/(gap dx) (the
    extension's clamp applied), so dt_operator <= dt_factor 4/(nu G) (two half kicks). None
    without a gap, for the other extensions or without the operator bound."""
    ext = registry.EXTENSIONS[p.extension]
    if not p.gap or not ext.takeda or not p.stability_bound:
        return {}
    kernel = kernels.make(p.kernel, p.kernel_dim, p.support)
    dx, h = p.dx, p.h
    cutoff = kernel.support * kernels.EDGE * h
    reach = math.ceil(cutoff / dx)
    depth = (np.arange(budget.wall_layers(p, kernel.support * h / dx)) + 0.5) * dx  # d_b of the wall rows
    r2 = (np.arange(-reach, reach + 1)[:, None] * dx) ** 2 + (depth + p.gap * dx)[None, :] ** 2
    e = np.where(r2 < cutoff * cutoff, np.exp(-r2 / h ** 2), 0.0)
    beta = ext.beta(p.gap * dx, depth)
    G = 4.0 * kernel.sigma * dx * dx / h ** 4 * float(np.sum(e * (1.0 + ext.takeda * (beta - 1.0))))
    return {"operator": p.dt_factor * 4.0 / (scene.nu * G)}


register_model(Model("lagrangian", "particles", "2D particles sliding with v = 0 (cell lists, pair sums)",
                     "particles", lambda p, kernel, ext, scene: ParticleModel(build(p, kernel, ext, scene), p.mu,
                                                                              scene.gradp, scene),
                     warm_up_case=dict(extension="ADAMI", h=0.25, hdx=2.0, L1=0.25, t_max=1e-3),
                     options=("jitter", "seed", "regulariser", "gap"), **budget.rules(size, bounds=gap_bound)))
