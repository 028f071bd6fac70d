r"""The `wcsph` model of the lagrangian scheme: weakly compressible SPH, both velocity components.

The particles model's lattice, walls, cells and kernel tables (`particles.build`,
`particles.Neighbours`, jitter included), now with both velocity components (u, v), a
density rho per particle and the pressure of a linear equation of state,

.. math::

    p = c_0^2 (\rho - \rho_0) + p_{bg}, \qquad c_0 = f_c\, U, \quad
    U = \frac{|\partial_1 P|}{8\mu} + \max(|U_{bottom}|, |U_{top}|),

U the scene's velocity scale (the exact maximum of the Poiseuille profile plus the
walls' speed), f_c = ``c_sound_factor`` (Mach number 1/f_c), p_bg =
``background_pressure``. The rates (`wcsph_loops`, where the formulas are written
out): the symmetric pressure gradient -m sum_b (1/rho_a^2 + 1/rho_b^2) pbar_ab
grad_a W_ab with pbar_ab = (rho_b p_a + rho_a p_b)/(rho_a + rho_b) (PySPH's
MomentumEquationPressureGradient), Morris's viscous term with the particles model's
operator on u and on v (the extension's wall values, U_B for u and 0 for v; the
regulariser), the body force -gradP/rho0 along x1, and, with ``density =
continuity``, drho_a/dt = m sum_b (v_a - v_b) . grad_a W_ab; with ``density =
summation``, rho_a = m sum_b W_ab over fluid and wall points at every new position
(``summation_fluid``: over the fluid alone, so that a particle near a wall has a
density deficit, as when walls are left out of the density sum). Wall points carry
Adami, Hu & Adams 2012's pressure (PySPH's SolidWallPressureBC), the fluid's kernel
average of p + rho_f g (x1_w - x1_f), and the density of that pressure
(``wall_density = adami``), or the reference state p_w = p_bg, rho_w = rho0
(``fixed``, dummy particles of a fixed density). x1 is periodic.

Time stepping: the `leapfrog` integrator's kick-drift-kick. kick(dt/2) adds dt/2
times the rates of the last evaluation to u, v and (continuity) rho; drift(dt) moves
x1 and x2 with the kicked velocity. So one step is

    (u, v, rho)^{n+1/2} = (u, v, rho)^n + dt/2 R(x^n, u^n, v^n, rho^n)
    x^{n+1} = x^n + dt (u, v)^{n+1/2}
    (u, v, rho)^{n+1} = (u, v, rho)^{n+1/2} + dt/2 R(x^{n+1}, (u, v, rho)^{n+1/2}),

the density kicked like the velocity: what benchmarks/pysph_peer.py's KDKStep with
PySPH's EPECIntegrator does. The two evaluations of a step share the positions, so
the kernel is tabulated once per step, each fluid pair once, over the Verlet list of
`particles.Neighbours`. The rates at (u, v, rho)^{n+1} for the next first kick are
what keeps the sound waves of the continuity equation bounded: with the rates of
(u, v, rho)^{n+1/2} for both kicks (one evaluation per step) the pair (v, rho) is
advanced by explicit Euler, and a sound wave grows twice as fast per unit time
(docs/design.md#integrators). dt = min(viscous, force, operator bounds,
``cfl`` h/(c0 + U)) (`extra_bounds`).

Exact where the next model is: with v = 0 and rho = rho0 the x1 rate is the
particles model's, so on the lattice wcsph is the rows model up to what compressibility
adds, O(Ma^2) (docs/schemes.md). A run records v_rms/U and max |rho - rho0|/rho0 at
stop, the x1 momentum balance (the change against the impulses of the body force, of
the wall pairs' viscous forces, the wall friction, and of their pressure forces), and
stops as diverged, with `diverged_reason`, when a particle crosses a wall line or a
state is not finite, not bounded or of non-positive density.
"""
from __future__ import annotations

import math
import sys

import numpy as np

from .. import budget, lazy, slip
from ..errors import ParameterError
from ..params import most_unusual
from ..registry import Model, register_model
from . import particles
from .particle_data import Fluid

lk = lazy.module("sphcore.schemes.particle_loops")
wk = lazy.module("sphcore.schemes.wcsph_loops")


WALL_FORCE_MARGIN = 0.9  # the fraction of leap-frog's limit the wall repulsion's time step takes
REPULSION_REACH = 0.5  # d0, the wall repulsion's reach from a wall line, in units of dx: the lattice's first layer


def velocity_scale(scene) -> float:
    """U = |gradP|/(8 mu) + max |U_B|: the exact maximum velocity of Poiseuille flow plus the walls' speed."""
    return abs(scene.gradp) / (8.0 * scene.mu) + max(abs(scene.u_bottom), abs(scene.u_top))


def acoustic_dt(p, u_scale: float, u_max: float) -> float:
    """The acoustic CFL bound cfl h/(c0 + max |u|), c0 = c_sound_factor U (docs/schemes.md)."""
    return p.cfl * p.h / (p.c_sound_factor * u_scale + u_max)


def wall_force_bound(p, dx: float, c0: float) -> dict:
    """{"wall_force": 0.9 * 2/omega}: the wall repulsion at the wall line oscillates at omega = sqrt(2 K)
    c0/d0 (d0 = dx/2), and leap-frog is stable for omega dt < 2 ({} without the repulsion)."""
    if not p.wall_repulsion:
        return {}
    return {"wall_force": WALL_FORCE_MARGIN * 2.0 * (REPULSION_REACH * dx) / (math.sqrt(2.0 * p.wall_repulsion) * c0)}


class WCSPHModel:
    """The state (x1, x2, u, v, rho) of a `particles.Lattice` and the leap-frog primitives.

    Arrays are kept in the cell order of the last rebuild of the Verlet list
    (`particles.Neighbours`): the first evaluation after a drift tabulates the kernel at the
    new positions, sorting the arrays by cell when it rebuilds the list (always after a restore).
    """

    kind = "particles"
    layered = True

    def __init__(self, lat: particles.Lattice, p, scene, state=None):
        self.lat, self.p, self.scene = lat, p, scene
        self.rho0 = scene.rho
        self.gradp = scene.gradp
        self.u_scale = velocity_scale(scene)
        self.c0 = p.c_sound_factor * self.u_scale
        self.summation = p.density in ("summation", "summation_fluid")
        self.walls_in_sum = p.density == "summation"
        self.fixed_walls = p.wall_density == "fixed"
        n = lat.n_particles
        if state is None:
            self.fluid = lat.copy_fluid()
            self.more = np.vstack([np.zeros(n), np.full(n, self.rho0)])  # rows: v, rho
            self.momentum0 = None
        else:
            fluid, more, self.momentum0 = state
            self.fluid, self.more = Fluid(*(a.copy() for a in fluid)), more.copy()
        self.wall_points = lat.copy_walls()
        n_walls = self.wall_points.x1.size
        self.neighbours = particles.Neighbours(lat, n_walls, shepard=True, kernel_alone=True,
                                               kernel_sums=self.summation or bool(lat.coef[5]), lanes=lk.LANES)
        self.moved = True  # positions the Verlet list knows nothing of: rebuild it
        self.drifted = False  # drifted since the last tabulation
        V, h = lat.dx ** 2, p.h
        sigma = lat.kc.gamma_scale * h * h / V
        self.wc = wk.Consts(m=self.rho0 * V, G=2.0 * sigma / h ** 4, C=lat.kc.C, mu=p.mu, rho0=self.rho0,
                            g=-self.gradp / self.rho0, c2=self.c0 ** 2, p_bg=p.background_pressure,
                            reg_h2=lat.kc.reg_h2, gamma_scale=lat.kc.gamma_scale, coef=lat.coef,
                            rep_d0=REPULSION_REACH * lat.dx,
                            rep_a=p.wall_repulsion * self.c0 ** 2 / (REPULSION_REACH * lat.dx))
        self.p_fluid = np.empty(n)
        self.rates = np.zeros((3, n))  # du, dv, drho
        self.lap = np.empty(n)
        self.f_wall = np.zeros((2, n))  # x1 forces of the wall pairs on each particle: friction, pressure
        self.pair_buf = np.empty((5, 0))  # the fluid pairs' block buffers (`wcsph_loops.fluid_rates`)
        self.wall_state = np.zeros((4, n_walls))  # p_w, rho_w, and the u and v parts of the wall values
        self.inv, self.inv_w = np.empty((2, n)), np.empty((2, n_walls))  # 1/rho, 1/rho^2 of fluid and walls
        self.impulse = np.zeros(3)  # body force, wall friction, wall pressure
        self.x2 = lat.x2_layers
        self.exact = np.array([-scene.gradp / (2.0 * scene.mu), scene.u_bottom, scene.u_top])
        u_star = scene.u_exact(self.x2)
        self.walls = tuple(slip.wall_functional(self.x2, u_star, side, U_B)
                           for side, U_B in (("bottom", scene.u_bottom), ("top", scene.u_top)))
        self.lap_idx = (0, lat.n_rows - 1)
        self.pairs = 0
        self.diverged_reason = ""
        self._saved = None
        self._gershgorin = None
        self.evaluate()
        if self.momentum0 is None:
            self.momentum0 = self.momentum()

    @property
    def v(self) -> np.ndarray:
        return self.more[0]

    @property
    def rho(self) -> np.ndarray:
        return self.more[1]

    def copy(self) -> "WCSPHModel":
        return WCSPHModel(self.lat, self.p, self.scene, (self.fluid, self.more, self.momentum0))

    def momentum(self) -> float:
        """The fluid's x1 momentum m sum_a u_a."""
        return self.wc.m * float(np.sum(self.fluid.u))

    # -- the leap-frog primitives --------------------------------------------------------
    def evaluate(self) -> None:
        """The rates at the current state. The first evaluation after a drift tabulates the kernel
        (`particles.Neighbours`); with the continuity equation it fills the fluid pairs' half table
        block by block together with their sums (`wcsph_loops.table_and_rates`), summation density
        needs the kernel sums first."""
        nb, wc, grid = self.neighbours, self.wc, self.lat.grid
        fresh = self.moved or self.drifted
        fused = fresh and not self.summation
        if fresh:
            if self.moved:
                nb.refresh(self.fluid, self.wall_points, self.more, fluid_table=not fused)
            else:
                nb.follow(self.fluid, self.wall_points, self.more, fluid_table=not fused)
            self.moved = self.drifted = False
            if self.summation:
                sums = nb.ff.gsum + nb.fw.gsum if self.walls_in_sum else nb.ff.gsum
                self.rho[:] = self.rho0 * wc.gamma_scale * sums
        wk.fluid_state(self.p_fluid, self.inv, self.rho, wc.c2, wc.rho0, wc.p_bg)
        pw, rhow, valu, valv = self.wall_state
        wk.wall_states(pw, rhow, self.inv_w, valu, valv, self.wall_points, self.fluid.x1, self.fluid.u, self.v,
                       self.rho, self.p_fluid, nb.ws, grid, wc, self.fixed_walls)
        if self.pair_buf.shape[1] < nb.buf.size:
            self.pair_buf = np.empty((5, nb.buf.size))
        ff, f = nb.ff, self.fluid
        if fused:
            wk.table_and_rates(self.pair_buf, ff.cnt, f.x1, f.x2, f.u, self.v, self.rho, self.inv, ff.w, ff.wv,
                               ff.offs, ff.span, grid, nb.blocks, self.lat.kc, nb.separate, nb.kernel_sums, nb.buf,
                               wc.c2, wc.rho0, wc.p_bg)
            if nb.kernel_sums:
                lk.kernel_sums(ff.gsum, nb.buf, nb.blocks)
            nb.count_pairs()
        else:
            wk.fluid_rates(self.pair_buf, f.x1, f.x2, f.u, self.v, self.rho, self.inv, ff.w, ff.wv, ff.offs, ff.span,
                           grid, nb.blocks, wc)
        du, dv, drho = self.rates
        fric, press = self.f_wall
        wk.rates(du, dv, drho, self.lap, fric, press, self.pair_buf, nb.blocks, f, self.v, self.rho, self.p_fluid,
                 self.inv, ff.gsum, self.wall_points, valu, valv, pw, rhow, self.inv_w, nb.fw, grid, wc)
        self.pairs += nb.pairs

    def kick(self, dt_half: float) -> None:
        """(u, v) += dt/2 (du/dt, dv/dt) and, with the continuity equation, rho += dt/2 drho/dt; the
        impulses of the body force and the wall pairs' x1 forces of the same evaluation are added up."""
        du, dv, drho = self.rates
        wk.kick(self.fluid.u, self.v, self.rho, du, dv, drho, dt_half, not self.summation, self.f_wall, self.impulse,
                self.lat.n_particles * self.wc.m * self.wc.g)

    def drift(self, dt: float) -> None:
        wk.drift(self.fluid.x1, self.fluid.x2, self.fluid.u, self.v, dt)
        self.drifted = True

    def save(self) -> None:
        self._saved = [a.copy() for a in (*self.fluid, self.more, self.rates, self.lap, self.f_wall, self.impulse)]

    def restore(self) -> None:
        for a, saved in zip((*self.fluid, self.more, self.rates, self.lap, self.f_wall, self.impulse), self._saved):
            a[...] = saved
        self.moved = True

    def bounded(self, bound: float) -> bool:
        """Finite, |u|, |v| <= bound, rho > 0, every particle inside the channel and every layer
        of width dx (`measure`) holding one at least; else the reason is kept in `diverged_reason`."""
        if wk.within(self.fluid.x1, self.fluid.x2, self.fluid.u, self.v, self.rho, bound, self.lat.n_rows):
            return True
        fields = {"x1": self.fluid.x1, "x2": self.fluid.x2, "u": self.fluid.u, "v": self.v, "rho": self.rho}
        for name, a in fields.items():
            if not np.all(np.isfinite(a)):
                self.diverged_reason = f"{name} is not finite"
                return False
        for name in ("u", "v"):
            top = float(np.max(np.abs(fields[name])))
            if top > bound:
                self.diverged_reason = f"max |{name}| = {top:.3g} exceeds the growth bound {bound:.3g}"
                return False
        if np.min(self.rho) <= 0.0:
            self.diverged_reason = f"rho = {np.min(self.rho):.3g} <= 0"
            return False
        x2 = self.fluid.x2
        outside = np.flatnonzero((x2 <= 0.0) | (x2 >= 1.0))
        if outside.size:
            self.diverged_reason = crossing(x2, self.fluid.ids, outside)
            return False
        n_rows = self.lat.n_rows
        empty = np.flatnonzero(np.bincount(np.minimum((x2 * n_rows).astype(np.int64), n_rows - 1),
                                           minlength=n_rows) == 0)
        if empty.size:
            self.diverged_reason = f"layer {empty[0]} of {n_rows} holds no particle: its profile is undefined"
            return False
        return True

    def measure(self):
        """(layer u, layer mean of mu <Lap u>, layer std of u - u*, max_a rho_a |du_a/dt|)."""
        return lk.measure(self.fluid, self.lap, self.exact, self.lat.n_rows, self.rates[0], self.rho, 0.0)

    def layers(self):
        u_layer, lap_layer, u_std, _ = self.measure()
        return u_layer, lap_layer, u_std

    def extra_bounds(self, p, scene) -> dict:
        """The acoustic CFL bound cfl h/(c0 + max |u|), max |u| the larger of U and the initial state's."""
        u_max = max(self.u_scale, float(np.max(np.abs(self.fluid.u))))
        return {"cfl": acoustic_dt(p, self.u_scale, u_max), **wall_force_bound(p, self.lat.dx, self.c0)}

    def stiffness(self, estimate: str) -> float:
        """The viscous operator's Gershgorin bound on the t = 0 lattice (`particles.gershgorin`)."""
        if self._gershgorin is None:
            self._gershgorin = particles.gershgorin(self.lat)
        return self._gershgorin

    # -- what a run records ---------------------------------------------------------------
    def scalars(self) -> dict:
        """v_rms/U and max |rho - rho0|/rho0 of the current state (RunResult fields)."""
        return {"v_rms_rel": float(np.sqrt(np.mean(self.v ** 2)) / self.u_scale),
                "rho_dev_max": float(np.max(np.abs(self.rho - self.rho0)) / self.rho0)}

    def attrs(self) -> dict:
        out = {"gershgorin_radius": self.stiffness("gershgorin"), "n_particles": self.lat.n_particles,
               "n_wall_points": self.lat.walls.x1.size, "L1_used": self.lat.m1 * self.lat.dx,
               "c0": self.c0, "mach": self.u_scale / self.c0, "velocity_scale": self.u_scale,
               "mass": self.wc.m * self.lat.n_particles, "volume": float(np.sum(self.wc.m / self.rho)),
               "momentum_change": self.momentum() - self.momentum0, "impulse_body": float(self.impulse[0]),
               "impulse_wall_friction": float(self.impulse[1]), "impulse_wall_pressure": float(self.impulse[2]),
               **self.lat.relaxation}
        if self.diverged_reason:
            out["diverged_reason"] = self.diverged_reason
        return out


def crossing(x2, ids, outside) -> str:
    """Why a state with particles `outside` the channel (indices into x2, ids) is diverged: the
    first one, the wall line it crossed and by how much (a distance, which reads after rounding
    where x2 = 1.0003 to 6 digits would not), and how many are out."""
    a = outside[0]
    bottom = x2[a] <= 0.0
    depth = float(-x2[a] if bottom else x2[a] - 1.0)
    how = f"crossed the wall line x2 = {0 if bottom else 1} by {depth:.2g} m" if depth > 0 else \
        f"reached the wall line x2 = {0 if bottom else 1}"
    others = f"; {outside.size} particles outside the channel" if outside.size > 1 else ""
    return f"particle {ids[a]} {how}{others}"


def build(p, kernel, ext, scene) -> WCSPHModel:
    return WCSPHModel(particles.build(p, kernel, ext, scene), p, scene)


#: the relative density error the rounding of the background pressure may cause at most
#: (its rounding, eps p_bg, against c0^2 rho0: the pressure of a density change of rho0)
BACKGROUND_ROUNDING = 1e-6


def check(p, scene) -> None:
    """What the equation of state can compute: a velocity scale U > 0; c0^2 = (c_sound_factor U)^2
    a normal float whose pressure forces c0^2/h, GROWTH times over, stay finite (the wall density
    rho0 + (p_w - p_bg)/c0^2 divides by it, `wcsph_loops`); and a background pressure whose
    rounding error eps p_bg is at most BACKGROUND_ROUNDING of c0^2 rho0 (beyond it the wall
    densities, and then the pressure forces, are rounding noise)."""
    u_scale = velocity_scale(scene)
    if u_scale <= 0.0:
        raise ParameterError("c_sound_factor: the scene has no velocity scale (gradp = 0, walls at rest): c0 would be 0")
    c0 = p.c_sound_factor * u_scale
    c2 = c0 * c0
    if not (sys.float_info.min <= c2 and budget.GROWTH * c2 / p.h < sys.float_info.max):
        name = most_unusual(p, ("c_sound_factor", "gradp", "mu", "u_top", "h"))
        raise ParameterError(f"{name}: {getattr(p, name):.3g} gives c0 = {c0:.3g} m/s, c0^2 = {c2:.3g}: the equation "
                             "of state needs c0^2 a normal float whose pressure forces c0^2/h stay finite")
    limit = BACKGROUND_ROUNDING * c2 * scene.rho / sys.float_info.epsilon
    if p.background_pressure > limit:
        raise ParameterError(f"background_pressure: {p.background_pressure:.3g} Pa rounds by more than "
                             f"{BACKGROUND_ROUNDING:g} of c0^2 rho0 = {c2 * scene.rho:.3g} Pa (the pressure of a density "
                             f"change of rho0); at most {limit:.3g} Pa")


def acoustic_bound(p, scene) -> dict:
    """The acoustic and wall-force bounds before the build, with max |u| = U (`extra_bounds` takes the
    initial state's)."""
    u_scale = velocity_scale(scene)
    return {"cfl": acoustic_dt(p, u_scale, u_scale), **wall_force_bound(p, p.dx, p.c_sound_factor * u_scale)}


register_model(Model("lagrangian", "wcsph", "weakly compressible SPH: u, v, rho, pressure (Adami walls), leap-frog",
                     "particles", build,
                     warm_up_case=dict(extension="ADAMI", h=0.25, hdx=2.0, L1=0.25, t_max=1e-3),
                     options=("jitter", "seed", "regulariser", "c_sound_factor", "background_pressure", "density",
                              "wall_density", "cfl", "wall_repulsion", "start", "L1"),
                     **budget.rules(lambda p: particles.size(p, pair="wcsph_pair"), bounds=acoustic_bound,
                                    own_check=check)))
