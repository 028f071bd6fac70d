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
  particles of the n_w rows next to each wall, value 2 U_B - u, moved with their
  fluid particles at every sub-step (the paper: "imposed after every predictor and
  corrector").

Time stepping is leap-frog kick-drift-kick (paper ref. [16]); dt is the
minimum of the viscous, force and Gershgorin bounds (`sphcore.timestep`,
stages = 2), the last from the per-particle coefficient sums at t = 0. The
jitted loops are in `particle_loops`. :class:`Neighbours` keeps a Verlet list
(the particles sorted by cell, every target's candidates within the cutoff plus
a skin), rebuilt only when a pair distance may have changed by more than the skin;
after every drift it tabulates the kernel once per pair (each fluid pair once,
docs/schemes.md), and both evaluations of a step are weighted sums over the
tables. Rows are reported as row averages (and row std of u); the slip is the
deviation u - u* of the two nearest row averages extrapolated to the wall
(`sphcore.slip`).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from .. import budget, kernels, lazy, registry, scenes, slip
from ..cost import PARTICLE_BYTES, SECONDS_PER, WALL_POINT_BYTES, Size, count
from ..errors import ParameterError
from ..registry import Model, register_model
from .particle_data import Consts, Fluid, Grid, Layout, Table, Walls

lk = lazy.module("sphcore.schemes.particle_loops")

#: cells are (reach / CELL_SPLIT[0]) x (reach / CELL_SPLIT[1]) or larger, reach = R h + skin;
#: (1, 1): cells >= reach. Columns reach/2 wide (5 virtual columns), rows reach/12 high, so that
#: the runs of cells a particle scans fit the disc (benchmarks/bench_lagrangian.py)
CELL_SPLIT = (2, 12)
#: the Verlet skin in units of h: the candidates lie within R h + SKIN h of the positions at the
#: last rebuild, which is needed when a pair distance may have changed by more than that
#: (benchmarks/bench_particles.py measures the choice)
SKIN = 0.1


@dataclasses.dataclass
class Lattice:
    """The particle system at t = 0 and the constants the jitted loops need.

    fluid: ids = j*M1 + i in lattice order; walls: fixed lattice (sorted by cell,
    wstart its cell index) or ghost buffers; coef = `Extension.as_numba()`; skin: the
    Verlet skin (the grid's reach is the cutoff plus it).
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
    skin: float
    relaxation: dict = dataclasses.field(default_factory=dict)  # start = relaxed: `packing.relax`'s record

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


def make_grid(period: float, y0: float, y1: float, cell_split: tuple, reach: float) -> Grid:
    """Cells at least reach/cell_split[0] x reach/cell_split[1] over [0, period) x [y0, y1]; K1
    columns each side reach every point within `reach`, every periodic image included."""
    nc1 = max(1, int(period / (reach / cell_split[0])))
    nc2 = max(1, int((y1 - y0) / (reach / cell_split[1])))
    w1, w2 = period / nc1, (y1 - y0) / nc2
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


def build(p, kernel, ext, scene, cell_split: tuple = CELL_SPLIT, skin: float = SKIN) -> Lattice:
    """The t = 0 lattice of fluid particles, the wall points and the cell grid.

    cell_split (s1, s2): cells at least reach/s1 wide and reach/s2 high; smaller cells
    scan fewer candidates beyond the cutoff (`benchmarks.bench_lagrangian`). skin: the
    Verlet skin in units of h (`SKIN`).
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
    relaxation = {}
    if registry.STARTS[p.start] is not None:  # a start made from the jitter (`packing`: relaxed)
        x1, x2, relaxation = registry.STARTS[p.start](p, scene)
    fluid = Fluid(x1, x2, scene.u_initial(x2), ids)
    if ghosts:  # placed by build_ghosts at every rebuild of the neighbour list, then moved with the fluid
        n_g = 2 * n_w * m1
        walls = Walls(*(np.zeros(n_g) for _ in range(5)), src=np.zeros(n_g, np.int64))
    else:
        walls = _wall_lattice(m1, n_w, dx, scene)
    cutoff = R * kernels.EDGE * h
    grid = make_grid(m1 * dx, -n_w * dx, 1.0 + n_w * dx, cell_split, cutoff * (1.0 + 1e-9) + skin * h)
    wstart = np.zeros(grid.nc1 * grid.nc2 + 1, np.int64)
    if not ghosts:
        lk.sort_walls(walls, grid, wstart)
    V = dx * dx
    x_min = max(-(R * R + 1.0), lk.EXP_MIN)  # exp arguments are clamped here: beyond the cutoff, masked anyway
    kc = Consts(cut2=cutoff * cutoff, inv_h2=1.0 / h ** 2, C=4.0 * kernel.sigma * V / h ** 4,
                gamma_scale=kernel.sigma * V / h ** 2, x_min=x_min, reg_h2=p.regulariser * h * h)
    layout = Layout(m1, N, n_w, float(scene.u_bottom), float(scene.u_top))
    return Lattice(fluid, walls, wstart, ghosts, layout, grid, kc, ext.as_numba(), dx, skin * h, relaxation)


def _table(targets: int, width: int, separate: bool, counts: int | None = None) -> Table:
    """An empty table for `targets` targets of `width` spans and `counts` pair counts (one per
    target by default; the half table's are per block); its slots grow in `Neighbours.rebuild`."""
    w = np.empty(0)
    return Table(np.zeros(targets + 1, np.int64), np.zeros((targets, *width), np.int64), w,
                 np.empty(0) if separate else w, np.zeros(targets),
                 np.zeros(targets if counts is None else counts, np.int64))


def _with_candidates(table: Table) -> np.ndarray:
    """The targets of a full table that have candidates; the others' sums and counts set to 0."""
    empty = table.offs[1:] == table.offs[:-1]
    table.gsum[empty] = 0.0
    table.cnt[empty] = 0
    return np.flatnonzero(~empty)


class Neighbours:
    """The Verlet list of the particles and its kernel tables (`particle_loops`): ff, the half
    table of the fluid pairs, and fw (fluid <- wall points), both with Morris's factor in wv; ws
    (wall points <- fluid, the kernel alone: ADAMI's Shepard weights, or with `shepard` always).
    With `kernel_alone` (the wcsph model) ff and fw also keep e alone in w beside e m_ab in wv;
    with `kernel_sums` ff.gsum holds Gamma's sums 1 + sum_b e_ab (TAKR's renormalisation by
    default; 0 where not needed). With `lanes` > 1 every span of ff is padded to a multiple of
    `lanes` slots (`particle_loops`, padded spans): the wcsph model's pair loop then runs whole
    vectors. The particles model's loops over ff hold a sum, which LLVM unrolls four vectors
    deep, so padding would only add slots to them; the wall tables' loops gain nothing from it
    (docs/benchmarks.md).

    `refresh` takes any positions: it rebuilds the list (sorting the particles by cell) and
    tabulates; `follow`, after a drift, rebuilds only when a pair distance may have changed by
    more than the skin since the last rebuild, then tabulates. A table grows by a quarter when
    a rebuild needs more slots than it holds. The prange loops are called from here
    (`particle_loops`' CACHE_NOTE)."""

    def __init__(self, lat: Lattice, n_walls: int, shepard: bool | None = None, kernel_alone: bool = False,
                 kernel_sums: bool | None = None, lanes: int = 1):
        self.lat = lat
        self.shepard = bool(lat.coef[2]) if shepard is None else shepard
        self.kernel_sums = bool(lat.coef[5]) if kernel_sums is None else kernel_sums
        self.separate = lat.kc.reg_h2 > 0.0 and (kernel_alone or self.kernel_sums)  # e and e m_ab both kept
        n, cells, K1 = lat.n_particles, lat.grid.nc1 * lat.grid.nc2 + 1, lat.grid.K1
        self.fstart = np.zeros(cells, np.int64)
        self.wstart = lat.wstart.copy()
        self.val = np.zeros(n_walls)
        self.lanes = lanes
        self.ff = _table(n, (K1 + 1, 5), self.separate, counts=lat.grid.nc1)
        self.fw = _table(n, (2 * K1 + 1, 3), self.separate)
        self.ws = _table(n_walls if self.shepard else 0, (2 * K1 + 1, 3), False)
        self.blocks = None
        self.buf = np.empty(0)  # the half table's block buffers (`particle_loops.Blocks`): kernel sums
        self.ubuf = np.empty(0)  # and the fluid sums of u
        self.sums_ready = False  # ubuf holds the sums of the current u (`tabulate`)
        self.fw_targets = self.ws_targets = np.empty(0, np.int64)  # the targets of fw, ws with candidates
        self.x_ref = np.empty((2, n))  # the fluid's positions at the last rebuild
        self.pairs = 0  # fluid pairs (self excluded) and fluid-wall pairs of the current tables
        self.rebuilds = 0

    def refresh(self, fluid: Fluid, walls: Walls, more: np.ndarray | None = None, sums: bool = False,
                fluid_table: bool = True) -> None:
        """Rebuild the list at the current positions and tabulate the kernel (`tabulate`)."""
        self.rebuild(fluid, walls, more)
        self.tabulate(fluid, walls, sums, fluid_table)

    def follow(self, fluid: Fluid, walls: Walls, more: np.ndarray | None = None, sums: bool = False,
               fluid_table: bool = True) -> None:
        """Tabulate the kernel at the drifted positions (`tabulate`), rebuilding the list first if its
        skin is used up."""
        if lk.displacement_bound(fluid.x1, fluid.x2, self.x_ref[0], self.x_ref[1], self.lat.ghosts) > self.lat.skin:
            self.rebuild(fluid, walls, more)
        self.tabulate(fluid, walls, sums, fluid_table)

    def rebuild(self, fluid: Fluid, walls: Walls, more: np.ndarray | None = None) -> None:
        """Wrap x1, sort the fluid (and the rows of `more`) by cell in place, place the ASM ghosts
        and record every target's spans within reach (cutoff + skin)."""
        lat, grid = self.lat, self.lat.grid
        lk.wrap_all(fluid.x1, grid.period)
        lk.sort_fluid(fluid, np.empty((0, fluid.x1.size)) if more is None else more, grid, self.fstart)
        if lat.ghosts:
            lk.build_ghosts(walls, fluid, lat.layout)
            lk.sort_walls(walls, grid, self.wstart)
        self.blocks = lk.make_blocks(self.fstart, grid, self.lanes)
        if self.ubuf.size < self.blocks.end[-1]:
            self.buf, self.ubuf = np.empty(self.blocks.end[-1]), np.empty(self.blocks.end[-1])
        self.ff = self._grown(self.ff, lk.half_spans(self.ff.offs, self.ff.span, fluid.x1, fluid.x2, self.fstart,
                                                     grid, self.blocks, self.lanes))
        self.fw = self._grown(self.fw, lk.spans(self.fw.offs, self.fw.span, fluid.x1, fluid.x2, walls.x1, walls.x2,
                                                self.wstart, grid))
        if self.shepard:
            self.ws = self._grown(self.ws, lk.spans(self.ws.offs, self.ws.span, walls.x1, walls.x2, fluid.x1,
                                                    fluid.x2, self.fstart, grid))
        self.fw_targets, self.ws_targets = _with_candidates(self.fw), _with_candidates(self.ws)
        self.x_ref[0], self.x_ref[1] = fluid.x1, fluid.x2
        self.rebuilds += 1

    @staticmethod
    def _grown(table: Table, size: int) -> Table:
        if size <= table.w.size:
            return table
        w = np.empty(int(1.25 * size) + 64)
        return table._replace(w=w, wv=w if table.wv is table.w else np.empty(w.size))

    def tabulate(self, fluid: Fluid, walls: Walls, sums: bool = False, fluid_table: bool = True) -> None:
        """The kernel tables at the current positions (the ASM ghosts follow their fluid particles).
        With `sums`, also the fluid pairs' sums of the fluid's current u, which the next `laplacian`
        then uses (the table is read while in cache): u must not change in between. Without
        `fluid_table` the half table of the fluid pairs is left to the caller, who fills it block
        by block with `particle_loops.block_table` and then calls `count_pairs` (the wcsph model
        does, with its first evaluation)."""
        lat = self.lat
        if lat.ghosts:
            lk.follow_ghosts(walls.x1, walls.x2, walls.db, walls, fluid)
        ff, fw, ws = self.ff, self.fw, self.ws
        reg_h2 = lat.kc.reg_h2
        lk.kernel_table(fw.w, fw.wv, fw.gsum, fw.cnt, fw.offs, fw.span, self.fw_targets, fluid.x1, fluid.x2,
                        walls.x1, walls.x2, lat.grid, lat.kc, reg_h2, self.separate)
        if self.shepard:
            lk.kernel_table(ws.w, ws.wv, ws.gsum, ws.cnt, ws.offs, ws.span, self.ws_targets, walls.x1, walls.x2,
                            fluid.x1, fluid.x2, lat.grid, lat.kc, 0.0, False)
        if not fluid_table:
            return
        lk.half_kernel_table(ff.w, ff.wv, self.buf, ff.cnt, ff.offs, ff.span, fluid.x1, fluid.x2, lat.grid,
                             self.blocks, lat.kc, reg_h2, self.separate, self.kernel_sums,
                             fluid.u if sums else fluid.u[:0], self.ubuf)
        self.sums_ready = sums
        if self.kernel_sums:
            lk.kernel_sums(ff.gsum, self.buf, self.blocks)
        self.count_pairs()

    def count_pairs(self) -> None:
        """The pairs of the current tables: fluid pairs (self excluded, both orders) and fluid-wall pairs."""
        self.pairs = 2 * int(self.ff.cnt.sum()) + int(self.fw.cnt.sum())

    def laplacian(self, fluid: Fluid, walls: Walls, mu: float, lap: np.ndarray, val: np.ndarray | None = None) -> int:
        """mu <Lap u> of the fluid's u at the tabulated positions into lap; returns the pair count.
        val: the wall values' fixed parts, if given (else the extension's, `particle_loops.wall_values`)."""
        lat = self.lat
        if val is None:
            val = self.val
            lk.wall_values(val, walls, fluid.u, self.ws, lat.coef)
        if not self.sums_ready:
            lk.fluid_sums(self.ubuf, fluid.u, self.ff.wv, self.ff.offs, self.ff.span, self.blocks)
        self.sums_ready = False
        lk.pair_sums(lap, self.ubuf, self.blocks, fluid, self.ff.gsum, walls, val, self.fw, lat.kc, lat.coef, mu)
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
    nb = Neighbours(lat, walls.x1.size, shepard=False, kernel_sums=True)
    nb.refresh(fluid, walls)
    fluid.u[:] = -1.0
    walls.ub[:] = 0.0
    probe = np.full(walls.x1.size, lat.coef[1] + lat.coef[2])
    wall_part = np.empty(lat.n_particles)
    nb.laplacian(fluid, walls, 1.0, wall_part, val=probe)
    renorm = lat.coef[5]
    gam = nb.ff.gsum
    fluid_part = 2.0 * lat.kc.C * (gam - 1.0) / (1.0 + renorm * (lat.kc.gamma_scale * gam - 1.0))
    return float(np.max(wall_part + fluid_part))


class ParticleModel:
    """The particle state of a Lattice and the primitives of `sphcore.integrators.leapfrog`.

    `evaluate` writes mu <Lap u> in the fluid's order. The first evaluation after a drift
    tabulates the kernel at the new positions (:class:`Neighbours`; when the Verlet list is
    rebuilt, which a restore also asks for with `moved`, the fluid is sorted by cell in place
    and x1 wrapped), the next ones reuse the tables, so kicks and drifts always see arrays in
    one order.
    """

    kind = "particles"
    layered = True

    def __init__(self, lat: Lattice, mu: float, gradp: float, scene, fluid: Fluid | None = None):
        self.lat, self.mu, self.gradp, self.scene = lat, mu, gradp, scene
        self.rho = scene.rho
        self.fluid = lat.copy_fluid() if fluid is None else Fluid(*(a.copy() for a in fluid))
        self.wall_points = lat.copy_walls()
        self.neighbours = Neighbours(lat, self.wall_points.x1.size)
        self.moved = True  # positions the Verlet list knows nothing of: rebuild it
        self.drifted = False  # drifted since the last tabulation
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
            self.neighbours.refresh(self.fluid, self.wall_points, sums=True)
        elif self.drifted:
            self.neighbours.follow(self.fluid, self.wall_points, sums=True)
        self.moved = self.drifted = False
        self.pairs += self.neighbours.laplacian(self.fluid, self.wall_points, self.mu, self.lap)

    def kick(self, dt_half: float) -> None:
        """u += dt/2 (mu <Lap u> - gradP)/rho."""
        lk.kick(self.fluid.u, self.lap, self.gradp, dt_half / self.rho)

    def drift(self, dt: float) -> None:
        lk.drift(self.fluid.x1, self.fluid.u, dt)
        self.drifted = True

    def save(self) -> None:
        self._saved = [a.copy() for a in (*self.fluid, self.lap)]

    def restore(self) -> None:
        for a, saved in zip((*self.fluid, self.lap), self._saved):
            a[:] = saved
        self.moved = True

    def bounded(self, bound: float) -> bool:
        return bool(lk.bounded(self.fluid.u, bound))

    def measure(self):
        return lk.measure(self.fluid, self.lap, self.exact, self.lat.n_rows, self.lap, self.lap[:0], self.gradp)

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
                "n_wall_points": self.lat.walls.x1.size, "L1_used": self.lat.m1 * self.lat.dx, **self.lat.relaxation}


def size(p, pair: str = "pair") -> Size:
    """The cost of a particle run (`sphcore.budget`): per evaluation (two per step) every particle of
    the N x M1 lattice with its ~pi r^2 neighbours, r the support in cells, each pair at
    SECONDS_PER[pair] (wcsph's `wcsph_pair`: pressure, both velocity components, continuity); memory
    per particle and per wall point. A relaxed start (`packing`) adds the steps a relaxation
    typically takes (registry.START_STEPS: a share of its most), each of one wcsph evaluation, to
    the build."""
    N = p.n_cells
    r = p.support * p.hdx_used
    neighbours = math.pi * r * r
    m1 = max(1.0, float(np.rint(p.L1 / p.dx)))  # a float: an L1 of 1e300 is refused by its memory, in one line
    particles = N * m1
    memory = (PARTICLE_BYTES * particles + WALL_POINT_BYTES * 2 * budget.wall_layers(p, r) * m1
              + 8.0 * budget.snapshot_rows(p) * N)
    what = f"{count(particles)} particles x {neighbours:.0f} neighbours"
    what, names = budget.with_wall_layers(p, r, what, ("L1", "h", "hdx") if p.L1 > 1 else ("h", "L1", "hdx"))
    build, note = 0.0, ""
    if p.start in registry.START_STEPS:  # registered by the start's module (packing builds on this one)
        steps_at_most, typical_share = registry.START_STEPS[p.start]
        most = steps_at_most(p, scenes.from_params(p))
        relax = math.ceil(typical_share * most)
        build = relax * SECONDS_PER["wcsph_pair"] * particles * neighbours
        note = f"a relaxed start: about {count(relax)} relaxation steps first (at most {count(most)})"
    return Size(memory, build, SECONDS_PER[pair] * 2 * particles * neighbours, what, names, note)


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
                     options=("jitter", "seed", "regulariser", "gap", "start", "L1"), **budget.rules(size, bounds=gap_bound)))
