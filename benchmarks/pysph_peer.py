r"""PySPH 1.0b2 peer of sphcore's plane Poiseuille benchmarks (run with the PySPH venv's python).

    /tmp/pysphvenv/bin/python benchmarks/pysph_peer.py --scene viscous|wcsph --h 1/60 --hdx 2 \
        --L1 1 --steps 200 --threads 1 [--integrator leapfrog-kdk] --out FILE.json

This script does not import sphcore (PySPH lives in its own venv, built with
``bash /work/shared/tools/setup_pysph.sh /tmp/pysphvenv``). It builds the scene
out of PySPH's own equation classes, steps it with PySPH's compiled integrator
(``Solver.setup`` then ``integrator.step(t, dt)``, the body of ``Solver.solve``
without output), times every step and writes one JSON file.

Scene (both benchmarks)
-----------------------
Walls at y = 0 and y = 1, periodic in x with period P = M1 dx (PySPH
``DomainManager(xmin=0, xmax=P, periodic_in_x=True)``: ghost copies of every
particle within ``n_layers * radius_scale * h`` of x = 0 and x = P, rebuilt
after every integrator stage). N = round(hdx/h), dx = 1/N, M1 = max(1,
round(L1/dx)). Fluid particles at ((i + 1/2) dx, (j + 1/2) dx), i < M1, j < N;
wall (dummy) particles at x = (i + 1/2) dx, y = -(k + 1/2) dx and 1 + (k + 1/2)
dx, k < n_w = ceil(3 h/dx). m = rho0 dx^2 for every particle, h constant.
Initial u = u*(y) = -gradP/(2 mu) y (1 - y), v = 0, rho = rho0; wall u = v = 0
("U0M": the wall particles carry the wall velocity 0 and are used as sources).
f = -gradP/rho0 along x.

Kernel: ``TruncatedGaussian``, a subclass of ``pysph.base.kernels.Gaussian``
(2D only): W = sigma h^-2 exp(-q^2) for q = r/h < qc, 0 otherwise, with
sigma = 1/(pi (1 - e^-9)) (PySPH's Gaussian: 1/pi, and its cut is q < 3) and
qc = 3 (1 - 1e-9); ``radius_scale = qc`` too, so PySPH's neighbour lists
(LinkedListNNPS keeps b if r^2 < (radius_scale h)^2) hold exactly the pairs
q < qc, plus the self pair. Gradient (PySPH's ``Gaussian.gradient``):
DWIJ = grad_a W_ab = W'(r) x_ab / r, W'(r) = -2 q sigma h^-3 exp(-q^2)
(DWIJ = 0 for r <= 1e-12, the self pair), x_ab = XIJ = x_a - x_b,
v_ab = VIJ = v_a - v_b, r = |x_ab|, HIJ = h.

Benchmark A, ``--scene viscous`` (the paper's unidirectional model)
--------------------------------------------------------------------
One group (real particles): ``pysph.sph.basic_equations.BodyForce``
(dest fluid, no sources: zeroes au, av, aw, then au += fx = f) and
``pysph.sph.wc.viscosity.LaminarViscosity`` (dest fluid, sources fluid and
walls, nu = mu/rho0, eta), which PySPH implements as

    a_a += sum_b m_b 4 nu (DWIJ . XIJ) / ((rho_a + rho_b) (r_ab^2 + eta h^2)) v_ab

(``eta*HIJ*HIJ`` with eta = 0.01 means eta_PySPH h^2 = 0.01 h^2, i.e. a
regulariser (0.1 h)^2 in the usual notation). With rho = rho0 everywhere and
this kernel, the x component is

    a_a = f + (4 nu sigma V / h^4) sum_b e^{-q^2} [r^2/(r^2 + 0.01 h^2)] (u_b - u_a),

i.e. sphcore's eq. (3) times r^2/(r^2 + eta h^2) pair by pair. Here v = 0 is
not integrated (``KDKStepV0`` below kicks u and drifts x only; y, v and rho stay
as they are).

Benchmark B, ``--scene wcsph`` (weakly compressible SPH)
--------------------------------------------------------
Groups, in order (real=False: also evaluated on the periodic ghosts, which is
how PySPH keeps their p, rho, V current; the ghost layer is 2 radius_scale h
wide by default, 3 with summation density so that every ghost whose p reaches
a real particle through a wall has full support):

0. (``--density summation`` only) ``basic_equations.SummationDensity``
   (fluid <- fluid, walls): rho_a = sum_b m_b W_ab.
1. ``wc.basic.TaitEOS`` (fluid, gamma = 1, p0 = --p0):
   p_a = p0 + (rho0 c0^2/gamma) ((rho_a/rho0)^gamma - 1) = p0 + c0^2 (rho_a - rho0),
   cs_a = c0; and the particle volumes (``--volume mass``, default:
   ``transport_velocity.VolumeFromMassDensity``, PySPH's V is the *inverse*
   volume, V_a = rho_a/m_a; ``--volume number``: ``VolumeSummation``,
   V_a = sum_b W_ab over fluid and walls, fluid and wall destinations, as in
   PySPH's AdamiHuAdamsScheme).
2. ``wc.transport_velocity.SolidWallPressureBC`` (walls <- fluid), Adami, Hu
   & Adams 2012 eq. (27)-(28) as PySPH implements it:

       p_w = sum_f [p_f + rho_f (g - a_w) . (x_w - x_f)] W_wf / sum_f W_wf   (if sum_f W_wf > 1e-14)
       rho_w = rho0 (p_w/P0 + b)

   with g = (f, 0, 0), a_w = the wall's au, av, aw (kept 0: fixed walls),
   P0 = rho0 c0^2 and b = 1 - p0/P0, which inverts the fluid EOS exactly
   (rho_w = rho0 + (p_w - p0)/c0^2; PySPH's own schemes pass b = 1).
3. (``--volume mass``) ``VolumeFromMassDensity`` on the walls (V_w = rho_w/m).
4. Fluid <- fluid, walls (real particles):
   * ``basic_equations.ContinuityEquation`` (``--continuity basic``, default):
     drho_a/dt = sum_b m_b v_ab . DWIJ, or ``transport_velocity.ContinuityEquation``
     (``--continuity adami``): drho_a/dt = rho_a sum_b (m_b/rho_b) v_ab . DWIJ
     (walls with v = 0 and their BC density); skipped with summation density;
   * ``transport_velocity.MomentumEquationPressureGradient`` (pb = 0, gx = f):
     a_a = -(1/m_a) sum_b (V_a^-2 + V_b^-2) pbar_ab DWIJ + g,
     pbar_ab = (rho_b p_a + rho_a p_b)/(rho_a + rho_b), V the inverse volumes;
     with V = rho/m and equal masses: -sum_b m (1/rho_a^2 + 1/rho_b^2) pbar_ab DWIJ;
   * ``LaminarViscosity`` (as in A, on both components; walls carry rho_w).
   (ContinuityEquation and MomentumEquationPressureGradient zero their rates in
   ``initialize``; g is added in MomentumEquationPressureGradient.post_loop.)

dt = min(0.25 h/(c0 + u_max), 0.125 h^2/nu, 0.25 sqrt(h/|f|)), fixed, with
c0 = --c-sound-factor * u_max, u_max = -gradP/(8 mu) (max |u| at t = 0).

Integrators (``--integrator``)
------------------------------
Both step with this script's two-stage kick-drift-kick stepper: ``KDKStep``
(wcsph) stage1 u += dt/2 au, v += dt/2 av, rho += dt/2 arho, x += dt u,
y += dt v; stage2 u += dt/2 au, v += dt/2 av, rho += dt/2 arho (rho kicked like
the velocity; with summation density arho = 0), and ``KDKStepV0`` (viscous) the
same for u and x alone.

* ``leapfrog-kdk`` (default): PySPH's ``LeapFrogIntegrator`` (one_timestep:
  stage1, update_domain, evaluate, stage2, update_domain), one evaluation per
  step (counted), whose rates the next step's first kick takes too:

      u' = u^n + dt/2 a(x^n, u^{n-1/2});  x^{n+1} = x^n + dt u'  (wrapped);
      u^{n+1} = u' + dt/2 a(x^{n+1}, u'),

  the first step's rates from ``integrator.initial_acceleration``. The cheapest
  correct PySPH step for the viscous scene. For wcsph it advances the acoustic
  pair (v, rho) by explicit Euler on the half-step values (docs/design.md, "Why
  the leap-frog evaluates twice"): correct, but a sound wave grows twice as fast
  per unit time as with the closing evaluation.
* ``kdk``: PySPH's ``EPECIntegrator`` (evaluate, stage1, update_domain,
  evaluate, stage2, update_domain), two evaluations per step:

      u' = u^n + dt/2 a(x^n, u^n);  x^{n+1} = x^n + dt u';  u^{n+1} = u' + dt/2 a(x^{n+1}, u'),

  exactly sphcore's ``leapfrog`` integrator (sphcore evaluates a(x^{n+1},
  u^{n+1}) at the end of a step, PySPH at the start of the next one).

PySPH's own ``LeapFrogStep`` drifts and kicks in another order (drift dt/2,
kick dt, drift dt/2) and its ``VelocityVerletSymplecticWCSPHStep`` kicks its
second half with the rates of the old positions (it evaluates between the
stages, before its drift), so neither is the scheme sphcore steps.

Measured: ms per step (median, min; compile, the initial evaluation and
--warmup steps excluded), process CPU ms per step, and the split into ``nnps.update`` (binning),
``AccelerationEval.compute`` and ``update_domain`` (periodic ghosts), measured by
wrapping the Python integrator's ``compute_accelerations``/``update_domain``
(which is what the compiled integrator calls back); evaluations per step
(counted); pairs per evaluation (neighbour lists re-queried after the run,
distances recomputed: q < qc, self pair excluded), at t = 0 and at the end
(``--no-pair-count``: not counted); the compiler and flags of the generated module
and of the NNPS module, from their debug information (``compiled_modules``);
and at the snapshot steps the layer-binned profile and slip (see
``diagnostics``) and the residual rho0 max |a| (``kdk``: of an evaluation at
the snapshot's state, as sphcore's; ``leapfrog-kdk``: of the step's evaluation,
at x^n, u^{n-1/2}).
"""
from __future__ import annotations

import argparse
import inspect
import json
import math
import os
import platform
import re
import statistics
import sys
import time
from fractions import Fraction


def number(text: str) -> float:
    """A float written as a decimal or a fraction ('1/60')."""
    return float(Fraction(text)) if "/" in text else float(text)


#: Application's --nnps names of PySPH 1.0b2's CPU neighbour searches
NNPS_NAMES = {"ll": "LinkedListNNPS", "box": "BoxSortNNPS", "sh": "SpatialHashNNPS", "esh": "ExtendedSpatialHashNNPS",
              "ci": "CellIndexingNNPS", "sfc": "ZOrderNNPS", "strat_hash": "StratifiedHashNNPS",
              "strat_sfc": "StratifiedSFCNNPS", "tree": "OctreeNNPS", "comp_tree": "CompressedOctreeNNPS"}


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", choices=["viscous", "wcsph"], required=True)
    ap.add_argument("--h", type=number, default=1 / 60, help="smoothing length (1/60 or 0.0166)")
    ap.add_argument("--hdx", type=number, default=2.0, help="h/dx")
    ap.add_argument("--L1", type=number, default=1.0, help="period in x1")
    ap.add_argument("--steps", type=int, default=200, help="timed steps after the warm-up")
    ap.add_argument("--warmup", type=int, default=5, help="untimed steps before the timed ones")
    ap.add_argument("--t-final", type=number, default=None,
                    help="also run on (timed) until t >= T; the last snapshot is there")
    ap.add_argument("--snap-steps", type=str, default="",
                    help="comma-separated step counts (from t = 0) at which to record the profile")
    ap.add_argument("--threads", type=int, default=1,
                    help="OpenMP threads (OMP_NUM_THREADS, PySPH --openmp); 0: generated code without OpenMP "
                         "(PySPH's own compiled modules pinned to 1 thread)")
    ap.add_argument("--gradp", type=number, default=-9.8)
    ap.add_argument("--mu", type=number, default=0.744)
    ap.add_argument("--rho", type=number, default=1.0)
    ap.add_argument("--c-sound-factor", type=number, default=10.0, help="c0 = factor * u_max")
    ap.add_argument("--eta", type=number, default=0.01, help="LaminarViscosity regulariser (eta h^2)")
    ap.add_argument("--p0", type=number, default=0.0, help="background pressure in the EOS (wcsph)")
    ap.add_argument("--density", choices=["continuity", "summation"], default="continuity")
    ap.add_argument("--continuity", choices=["basic", "adami"], default="basic")
    ap.add_argument("--volume", choices=["mass", "number"], default="mass")
    ap.add_argument("--integrator", choices=["leapfrog-kdk", "kdk"], default="leapfrog-kdk",
                    help="this script's kick-drift-kick stepper with LeapFrogIntegrator (one evaluation per step) or "
                         "EPECIntegrator (two, as sphcore's leapfrog; see the module doc)")
    ap.add_argument("--dt", type=number, default=None, help="override the time step")
    ap.add_argument("--n-layers", type=number, default=None,
                    help="periodic ghost layers in units of radius_scale h (default: as deep as the scene needs, "
                         "1 for viscous, 2 for wcsph, 3 with summation density)")
    ap.add_argument("--nnps", choices=sorted(NNPS_NAMES), default="ll",
                    help="PySPH's neighbour search, named as Application's --nnps (default ll: LinkedListNNPS)")
    ap.add_argument("--no-fixed-h", action="store_true",
                    help="let the NNPS recompute h_max at every update (h is constant here: fixed_h=True by default)")
    ap.add_argument("--no-pair-count", action="store_true",
                    help="skip the pair counts from the neighbour lists (a Python loop over the particles, ~1 s)")
    ap.add_argument("--cache-nnps", action="store_true", help="PySPH neighbour caching (default off, as PySPH)")
    ap.add_argument("--omp-schedule", default="dynamic,64", help="as PySPH's Application default")
    ap.add_argument("--check", action="store_true",
                    help="instead of the run: one evaluation on a randomly perturbed state, compared with "
                         "a numpy evaluation of the docstring's formulas (use a coarse h, e.g. 1/10)")
    ap.add_argument("--dump", default=None, help="also write the final real fluid state (x, y, u, v, rho) as .npz")
    ap.add_argument("--out", required=True)
    return ap.parse_args(argv)


ARGS = parse_args() if __name__ == "__main__" else None
if ARGS is not None:  # before the OpenMP runtime is loaded (0: serial code, PySPH's own modules on 1 thread)
    os.environ["OMP_NUM_THREADS"] = str(max(ARGS.threads, 1))

try:
    import numpy as np
    import pysph
except ImportError as exc:  # one line, then out
    sys.exit(f"pysph_peer: PySPH is not importable with {sys.executable} ({exc}); "
             "build it with: bash /work/shared/tools/setup_pysph.sh /tmp/pysphvenv")
try:
    from compyle.config import get_config
    from compyle.ext_module import get_ext_extension, get_platform_dir
    from pysph.base.kernels import Gaussian
    from pysph.base import nnps as pysph_nnps
    from pysph.base.nnps import DomainManager
    from pysph.base.nnps_base import get_number_of_threads, set_number_of_threads
    from pysph.base.utils import get_particle_array
    from pysph.solver.solver import Solver
    from pysph.sph.basic_equations import BodyForce, SummationDensity
    from pysph.sph.basic_equations import ContinuityEquation as BasicContinuity
    from pysph.sph.equation import Group
    from pysph.sph.integrator import EPECIntegrator, LeapFrogIntegrator
    from pysph.sph.integrator_step import IntegratorStep
    from pysph.sph.wc.basic import TaitEOS
    from pysph.sph.wc.transport_velocity import ContinuityEquation as AdamiContinuity
    from pysph.sph.wc.transport_velocity import (MomentumEquationPressureGradient, SolidWallPressureBC,
                                                 VolumeFromMassDensity, VolumeSummation)
    from pysph.sph.wc.viscosity import LaminarViscosity
    from pysph.base.utils import ParticleTAGS
except ImportError as exc:
    sys.exit(f"pysph_peer: PySPH {pysph.__version__} at {pysph.__file__} lacks a class this script uses "
             f"({exc}); it is written for PySPH 1.0b2")

QCUT = 3.0 * (1.0 - 1e-9)


class TruncatedGaussian(Gaussian):
    """PySPH's Gaussian, 2D, renormalised over its truncated support q < 3 (1 - 1e-9).

    sigma = 1/(pi (1 - e^-9)) instead of 1/pi; the cut (and radius_scale) at
    q < 3 (1 - 1e-9) instead of q < 3. ``gradient`` is Gaussian's (calls dwdq).
    """

    def __init__(self, dim=2):
        if dim != 2:
            raise ValueError("TruncatedGaussian is normalised in 2D only")
        Gaussian.__init__(self, dim=2)
        self.qcut = 3.0 * (1.0 - 1e-9)
        self.radius_scale = self.qcut
        self.fac = 1.0 / (math.pi * (1.0 - math.exp(-9.0)))

    def kernel(self, xij=[0., 0, 0], rij=1.0, h=1.0):
        h1 = 1. / h
        q = rij * h1
        val = 0.0
        if q < self.qcut:
            val = exp(-q * q) * self.fac * h1 * h1
        return val

    def dwdq(self, rij=1.0, h=1.0):
        h1 = 1. / h
        q = rij * h1
        val = 0.0
        if q < self.qcut:
            if rij > 1e-12:
                val = -2.0 * q * exp(-q * q)
        return val * self.fac * h1 * h1

    def gradient_h(self, xij=[0., 0., 0.], rij=1.0, h=1.0):
        h1 = 1. / h
        q = rij * h1
        w = 0.0
        dw = 0.0
        if q < self.qcut:
            w = exp(-q * q)
            dw = -2.0 * q * w
        return -self.fac * h1 * h1 * h1 * (dw * q + w * 2.0)


exp = math.exp  # so the kernel also runs as plain Python (PySPH translates it to C)


class KDKStepV0(IntegratorStep):
    """Kick-drift | kick for u and x only (v = 0 is not integrated, y stays fixed).

    With LeapFrogIntegrator: u += dt/2 a (the previous step's rates); x += dt u; a = a(x^{n+1}, u);
    u += dt/2 a.
    """

    def initialize(self):
        pass

    def stage1(self, d_idx, d_x, d_u, d_au, dt):
        d_u[d_idx] += 0.5 * dt * d_au[d_idx]
        d_x[d_idx] += dt * d_u[d_idx]

    def stage2(self, d_idx, d_u, d_au, dt):
        d_u[d_idx] += 0.5 * dt * d_au[d_idx]


class KDKStep(IntegratorStep):
    """Kick-drift | kick for (u, v, rho) and (x, y), rho kicked like the velocity.

    With LeapFrogIntegrator: (u, v, rho) += dt/2 (au, av, arho) (the previous step's rates);
    (x, y) += dt (u, v); (au, av, arho) = a(x^{n+1}, u', v', rho'); (u, v, rho) += dt/2 (au, av, arho).
    """

    def initialize(self):
        pass

    def stage1(self, d_idx, d_x, d_y, d_u, d_v, d_au, d_av, d_rho, d_arho, dt):
        dtb2 = 0.5 * dt
        d_u[d_idx] += dtb2 * d_au[d_idx]
        d_v[d_idx] += dtb2 * d_av[d_idx]
        d_rho[d_idx] += dtb2 * d_arho[d_idx]
        d_x[d_idx] += dt * d_u[d_idx]
        d_y[d_idx] += dt * d_v[d_idx]

    def stage2(self, d_idx, d_u, d_v, d_au, d_av, d_rho, d_arho, dt):
        dtb2 = 0.5 * dt
        d_u[d_idx] += dtb2 * d_au[d_idx]
        d_v[d_idx] += dtb2 * d_av[d_idx]
        d_rho[d_idx] += dtb2 * d_arho[d_idx]


#: --integrator: (PySPH integrator, its stepper per scene, evaluations per step of its one_timestep,
#: checked against the count)
INTEGRATORS = {"leapfrog-kdk": (LeapFrogIntegrator, {"viscous": KDKStepV0, "wcsph": KDKStep}, 1),
               "kdk": (EPECIntegrator, {"viscous": KDKStepV0, "wcsph": KDKStep}, 2)}
#: what get_particle_array gives every array
DEFAULT_PROPS = {"x", "y", "z", "u", "v", "w", "m", "h", "rho", "p", "au", "av", "aw", "gid", "pid", "tag"}
EQUATION_METHODS = ("initialize", "initialize_pair", "loop", "loop_all", "post_loop", "reduce")


def needed_props(groups, step_cls) -> dict:
    """The properties each array needs beyond DEFAULT_PROPS: every d_<name> and s_<name> argument of
    the equations' methods (for their dest, resp. their sources) and of the integrator step's
    methods (for the fluid), which is what PySPH's compiler requires to exist."""
    need = {"fluid": set(), "wall": set()}

    def args(method):
        return list(inspect.signature(method).parameters) if method is not None else []

    for group in groups:
        for eq in group.equations:
            for name in EQUATION_METHODS:
                for arg in args(getattr(eq, name, None)):
                    if arg.startswith("d_") and arg != "d_idx":
                        need[eq.dest].add(arg[2:])
                    elif arg.startswith("s_") and arg != "s_idx":
                        for src in eq.sources or ():
                            need[src].add(arg[2:])
    for name in ("initialize", "stage1", "stage2", "stage3"):
        for arg in args(getattr(step_cls, name, None)):
            if arg.startswith("d_") and arg != "d_idx":
                need["fluid"].add(arg[2:])
    return {k: sorted(v - DEFAULT_PROPS) for k, v in need.items()}


class Scene:
    """The lattice, its constants and the particle arrays."""

    def __init__(self, a):
        self.a = a
        self.h = a.h
        self.N = int(round(a.hdx / a.h))
        self.dx = 1.0 / self.N
        self.M1 = max(1, int(round(a.L1 / self.dx)))
        self.period = self.M1 * self.dx
        self.n_w = int(math.ceil(3.0 * a.h / self.dx))
        self.rho0 = a.rho
        self.nu = a.mu / a.rho
        self.f = -a.gradp / a.rho
        self.u_max = -a.gradp / (8.0 * a.mu)
        self.c0 = a.c_sound_factor * abs(self.u_max)
        self.mass = self.rho0 * self.dx ** 2
        bounds = {"viscous": 0.125 * self.h ** 2 / self.nu,
                  "force": 0.25 * math.sqrt(self.h / abs(self.f)) if self.f != 0 else math.inf}
        if a.scene == "wcsph":
            bounds["cfl"] = 0.25 * self.h / (self.c0 + abs(self.u_max))
        self.dt_bounds = bounds
        self.dt = a.dt if a.dt is not None else min(bounds.values())

    def u_exact(self, y):
        return -self.a.gradp / (2.0 * self.a.mu) * y * (1.0 - y)

    def arrays(self, props: dict):
        """The fluid and wall arrays with the extra properties `props` (per array name)."""
        dx, h = self.dx, self.h
        i, j = np.meshgrid(np.arange(self.M1), np.arange(self.N), indexing="xy")
        xf, yf = ((i + 0.5) * dx).ravel(), ((j + 0.5) * dx).ravel()
        fluid = get_particle_array(name="fluid", x=xf, y=yf, u=self.u_exact(yf), v=0.0 * yf,
                                   m=np.full(xf.size, self.mass), h=np.full(xf.size, h),
                                   rho=np.full(xf.size, self.rho0), additional_props=props["fluid"])
        i, k = np.meshgrid(np.arange(self.M1), np.arange(self.n_w), indexing="xy")
        depth = ((k + 0.5) * dx).ravel()
        xw = np.tile(((i + 0.5) * dx).ravel(), 2)
        yw = np.concatenate([-depth, 1.0 + depth])
        wall = get_particle_array(name="wall", x=xw, y=yw, u=0.0 * xw, v=0.0 * xw,
                                  m=np.full(xw.size, self.mass), h=np.full(xw.size, h),
                                  rho=np.full(xw.size, self.rho0), additional_props=props["wall"])
        for pa in (fluid, wall):
            if "V" in pa.properties:
                pa.V[:] = self.rho0 / self.mass  # inverse volume, recomputed by the wcsph equations
        if "cs" in fluid.properties:
            fluid.cs[:] = self.c0
        return fluid, wall


def equations(sc: Scene):
    """The PySPH equation groups of the scene."""
    a = sc.a
    if a.scene == "viscous":
        return [Group(equations=[
            BodyForce(dest="fluid", sources=None, fx=sc.f),
            LaminarViscosity(dest="fluid", sources=["fluid", "wall"], nu=sc.nu, eta=a.eta)])]
    P0 = sc.rho0 * sc.c0 ** 2
    groups = []
    if a.density == "summation":
        groups.append(Group(equations=[SummationDensity(dest="fluid", sources=["fluid", "wall"])], real=False))
    g1 = [TaitEOS(dest="fluid", sources=None, rho0=sc.rho0, c0=sc.c0, gamma=1.0, p0=a.p0)]
    if a.volume == "mass":
        g1.append(VolumeFromMassDensity(dest="fluid", sources=None))
    else:
        g1 += [VolumeSummation(dest="fluid", sources=["fluid", "wall"]),
               VolumeSummation(dest="wall", sources=["fluid", "wall"])]
    groups.append(Group(equations=g1, real=False))
    groups.append(Group(equations=[SolidWallPressureBC(dest="wall", sources=["fluid"], rho0=sc.rho0, p0=P0,
                                                       b=1.0 - a.p0 / P0, gx=sc.f)], real=False))
    if a.volume == "mass":
        groups.append(Group(equations=[VolumeFromMassDensity(dest="wall", sources=None)], real=False))
    g4 = []
    if a.density == "continuity":
        cls = BasicContinuity if a.continuity == "basic" else AdamiContinuity
        g4.append(cls(dest="fluid", sources=["fluid", "wall"]))
    g4 += [MomentumEquationPressureGradient(dest="fluid", sources=["fluid", "wall"], pb=0.0, gx=sc.f),
           LaminarViscosity(dest="fluid", sources=["fluid", "wall"], nu=sc.nu, eta=a.eta)]
    groups.append(Group(equations=g4))
    return groups


def describe_groups(groups):
    out = []
    for g in groups:
        eqs = []
        for eq in g.equations:
            params = {k: v for k, v in vars(eq).items()
                      if not k.startswith("_") and k not in ("dest", "sources", "name", "var_name")
                      and isinstance(v, (int, float, str, bool))}
            eqs.append({"class": f"{type(eq).__module__}.{type(eq).__name__}", "dest": eq.dest,
                        "sources": eq.sources, "params": params})
        out.append({"real": g.real, "equations": eqs})
    return out


def make_integrator(sc: Scene):
    cls, steppers, n_eval = INTEGRATORS[sc.a.integrator]
    step_cls = steppers[sc.a.scene]
    return cls(fluid=step_cls()), step_cls, n_eval


class Meter:
    """Wraps the Python integrator's callbacks to count and time evaluations and domain updates."""

    def __init__(self, integrator, nnps):
        self.integrator, self.nnps = integrator, nnps
        self.reset()
        integrator.compute_accelerations = self.compute_accelerations
        integrator.update_domain = self.update_domain

    def reset(self):
        self.n_eval = 0
        self.t_nnps = self.t_eval = self.t_domain = 0.0

    def compute_accelerations(self, index=0, update_nnps=True):  # Integrator.compute_accelerations, serial
        t0 = time.perf_counter()
        if update_nnps:
            self.nnps.update()
        t1 = time.perf_counter()
        c = self.integrator.c_integrator
        self.integrator.acceleration_evals[index].compute(c.t, c.dt)
        t2 = time.perf_counter()
        self.n_eval += 1
        self.t_nnps += t1 - t0
        self.t_eval += t2 - t1

    def update_domain(self):
        t0 = time.perf_counter()
        self.nnps.update_domain()
        self.t_domain += time.perf_counter() - t0


def count_pairs(nnps, arrays, h):
    """Pairs per evaluation, from PySPH's neighbour lists with the distances recomputed.

    Returns counts for real fluid destinations (fluid and wall sources, q < qc,
    self excluded), wall destinations (fluid sources, ghosts included: the wall
    BC group runs on them), the raw neighbour-list lengths and the numbers of
    real and ghost particles.
    """
    from cyarray.carray import UIntArray
    nnps.update_domain()
    nnps.update()
    names = [pa.name for pa in arrays]
    cut2 = (QCUT * h) ** 2
    nbrs = UIntArray()
    res = {}
    for dst in arrays:
        for src in arrays:
            if dst.name == "wall" and src.name == "wall":
                continue
            di, si = names.index(dst.name), names.index(src.name)
            nd = dst.get_number_of_particles(real=(dst.name == "fluid"))
            xd, yd = dst.get("x", "y", only_real_particles=False)  # pa.x is the real part only
            xs, ys = src.get("x", "y", only_real_particles=False)
            counted = listed = 0
            for d in range(nd):
                nnps.get_nearest_particles(si, di, d, nbrs)
                idx = nbrs.get_npy_array()
                listed += idx.size
                r2 = (xs[idx] - xd[d]) ** 2 + (ys[idx] - yd[d]) ** 2
                ok = r2 < cut2
                if si == di:
                    ok &= idx != d
                counted += int(np.count_nonzero(ok))
            res[f"{dst.name}<-{src.name}"] = {"pairs": counted, "list_entries": listed, "n_dest": nd}
    for pa in arrays:
        n_all = pa.get_number_of_particles()
        n_real = pa.get_number_of_particles(real=True)
        res[f"n_{pa.name}_real"] = n_real
        res[f"n_{pa.name}_ghost"] = n_all - n_real
    res["pairs_fluid_dest"] = res["fluid<-fluid"]["pairs"] + res["fluid<-wall"]["pairs"]
    return res


def compiler_of(path: str) -> str | None:
    """The compiler and flags that built the shared object `path`, as its debug information records
    them (DW_AT_producer, e.g. "GNU C++17 12.2.0 -mtune=generic -march=x86-64 -g -O3 ..."), or None."""
    try:
        data = open(path, "rb").read()
    except OSError:
        return None
    found = re.search(rb"GNU C[^\0]* -O[^\0]*", data)
    return found.group().decode(errors="replace") if found else None


def compiled_modules(integrator, nnps) -> dict:
    """The generated module of the equations and the integrator (compyle builds it into
    ~/.pysph/source) and PySPH's prebuilt module of the neighbour search: path and compiler flags."""
    generated = type(integrator.acceleration_evals[0].c_acceleration_eval).__module__
    paths = {"generated": os.path.join(os.path.expanduser("~"), ".pysph", "source", get_platform_dir(),
                                       generated + get_ext_extension()),
             "nnps": sys.modules[type(nnps).__module__].__file__}
    return {k: {"path": v, "compiler": compiler_of(v)} for k, v in paths.items()}


def finite(x):
    x = float(x)
    return x if math.isfinite(x) else None


def diagnostics(sc: Scene, fluid):
    """Layer-binned profile and errors of the real fluid particles.

    Bins j = floor(y/dx) (width dx, centres (j + 1/2) dx). slip = linear
    extrapolation to y = 0 (1) of the bin means of u - u*(y) from the two bins
    nearest the wall, 1.5 d_0 - 0.5 d_1 (resp. 1.5 d_{N-1} - 0.5 d_{N-2});
    slip_u is the same extrapolation of the bin means of u itself (sphcore's
    `slip_bottom`, which carries u*'s own extrapolation error 3/8 G dx^2).
    """
    real = fluid.tag == ParticleTAGS.Local
    y, u, v, rho = fluid.y[real], fluid.u[real], fluid.v[real], fluid.rho[real]
    N, dx = sc.N, sc.dx
    outside = int(np.count_nonzero((y < 0) | (y > 1)))
    j = np.clip(np.floor(y / dx).astype(int), 0, N - 1)
    cnt = np.bincount(j, minlength=N).astype(float)
    with np.errstate(invalid="ignore", divide="ignore"):
        u_bin = np.bincount(j, u, N) / cnt
        d_bin = np.bincount(j, u - sc.u_exact(y), N) / cnt
        y_bin = np.bincount(j, y, N) / cnt
    um = abs(sc.u_max)
    out = {
        "n_real": int(real.sum()), "n_outside_channel": outside,
        "slip_bottom": finite(1.5 * d_bin[0] - 0.5 * d_bin[1]),
        "slip_top": finite(1.5 * d_bin[-1] - 0.5 * d_bin[-2]),
        "slip_u_bottom": finite(1.5 * u_bin[0] - 0.5 * u_bin[1]),
        "slip_u_top": finite(1.5 * u_bin[-1] - 0.5 * u_bin[-2]),
        "v_rms_over_umax": finite(np.sqrt(np.mean(v ** 2)) / um),
        "max_abs_v_over_umax": finite(np.max(np.abs(v)) / um),
        "max_rho_err": finite(np.max(np.abs(rho - sc.rho0)) / sc.rho0),
        "max_abs_u_minus_uexact_over_umax": finite(np.max(np.abs(u - sc.u_exact(y))) / um),
        "bin_max_abs_dev_over_umax": finite(np.nanmax(np.abs(d_bin)) / um),
        "profile": {"x2_centre": ((np.arange(N) + 0.5) * dx).tolist(),
                    "count": cnt.astype(int).tolist(),
                    "u_mean": [finite(x) for x in u_bin],
                    "u_minus_uexact_mean": [finite(x) for x in d_bin],
                    "x2_mean": [finite(x) for x in y_bin],
                    "u_exact_centre": sc.u_exact((np.arange(N) + 0.5) * dx).tolist()},
    }
    out["slip_bottom_over_umax"] = finite(out["slip_bottom"] / um) if out["slip_bottom"] is not None else None
    out["slip_top_over_umax"] = finite(out["slip_top"] / um) if out["slip_top"] is not None else None
    return out


def residual(sc, fluid):
    """rho0 max |du/dt| over the real fluid from the latest evaluation (viscous: max |mu Lap u - gradP|)."""
    real = fluid.tag == ParticleTAGS.Local
    return finite(sc.rho0 * np.max(np.hypot(fluid.au[real], fluid.av[real])))


def summary(ms):
    ms = sorted(ms)
    return {"median": statistics.median(ms), "min": ms[0], "mean": statistics.fmean(ms), "max": ms[-1],
            "p90": ms[min(len(ms) - 1, int(0.9 * len(ms)))]} if ms else None


def reference_rates(a, sc, kernel, xf, yf, uf, vf, rhof_state, xw, yw):
    """(au, av, arho or rho, p_w, rho_w) of the docstring's formulas in plain numpy (all pairs, minimum image)."""
    h, P, m, rho0, g = sc.h, sc.period, sc.mass, sc.rho0, sc.f

    def W(r):
        q = r / h
        return np.where(q < QCUT, kernel.fac / h ** 2 * np.exp(-q * q), 0.0)

    def dWdr(r):
        q = r / h
        return np.where((q < QCUT) & (r > 1e-12), -2.0 * q * np.exp(-q * q) * kernel.fac / h ** 3, 0.0)

    def rel(xa, ya, X, Y):
        d1 = xa - X
        return d1 - P * np.round(d1 / P), ya - Y

    n, nw = xf.size, xw.size
    X, Y = np.r_[xf, xw], np.r_[yf, yw]
    U, V = np.r_[uf, 0.0 * xw], np.r_[vf, 0.0 * xw]
    if a.scene == "viscous":
        rhof, rhow = rhof_state, np.full(nw, rho0)
        pf, pw = np.zeros(n), np.zeros(nw)
    else:
        c0, p0 = sc.c0, a.p0
        P0 = rho0 * c0 ** 2
        if a.density == "summation":
            rhof = np.array([m * W(np.hypot(*rel(xf[i], yf[i], X, Y))).sum() for i in range(n)])
        else:
            rhof = rhof_state
        pf = p0 + c0 ** 2 * (rhof - rho0)
        pw = np.zeros(nw)
        for i in range(nw):
            d1, d2 = rel(xw[i], yw[i], xf, yf)
            w = W(np.hypot(d1, d2))
            if w.sum() > 1e-14:
                pw[i] = np.sum((pf + rhof * g * d1) * w) / w.sum()
        rhow = rho0 * (pw / P0 + 1.0 - p0 / P0)
        if a.volume == "mass":
            Vf, Vw = rhof / m, rhow / m
        else:
            Vf = np.array([W(np.hypot(*rel(xf[i], yf[i], X, Y))).sum() for i in range(n)])
            Vw = np.array([W(np.hypot(*rel(xw[i], yw[i], X, Y))).sum() for i in range(nw)])
        VV = np.r_[Vf, Vw]
    R, Pp = np.r_[rhof, rhow], np.r_[pf, pw]
    au, av, ar = np.zeros(n), np.zeros(n), np.zeros(n)
    for i in range(n):
        d1, d2 = rel(xf[i], yf[i], X, Y)
        r = np.hypot(d1, d2)
        dw = dWdr(r)
        rs = np.where(r > 1e-12, r, 1.0)
        g1, g2 = dw * d1 / rs, dw * d2 / rs
        uij, vij = uf[i] - U, vf[i] - V
        vis = m * 4.0 * sc.nu * dw * r / ((rhof[i] + R) * (r * r + a.eta * h * h))
        au[i] = g + np.sum(vis * uij)
        av[i] = np.sum(vis * vij)
        if a.scene == "wcsph":
            pbar = (R * pf[i] + rhof[i] * Pp) / (rhof[i] + R)
            tmp = -pbar / m * (1.0 / Vf[i] ** 2 + 1.0 / VV ** 2)
            au[i] += np.sum(tmp * g1)
            av[i] += np.sum(tmp * g2)
            if a.continuity == "basic":
                ar[i] = np.sum(m * (uij * g1 + vij * g2))
            else:
                ar[i] = rhof[i] * np.sum(m / R * (uij * g1 + vij * g2))
    return au, av, (rhof if a.density == "summation" else ar), pw, rhow


def check(a, sc, fluid, wall, kernel, integrator):
    """One PySPH evaluation on a perturbed state against `reference_rates`; writes the max errors."""
    rng = np.random.default_rng(3)
    n = fluid.get_number_of_particles(real=True)
    fluid.x[:] = (fluid.x + rng.uniform(-0.2, 0.2, n) * sc.dx) % sc.period
    if a.scene == "wcsph":
        fluid.y[:] += rng.uniform(-0.2, 0.2, n) * sc.dx
        fluid.v[:] = rng.normal(0.0, 0.1, n)
        fluid.rho[:] = sc.rho0 * (1.0 + rng.normal(0.0, 0.01, n))
    fluid.u[:] += rng.normal(0.0, 0.1, n)
    state = [fluid.x.copy(), fluid.y.copy(), fluid.u.copy(), fluid.v.copy(), fluid.rho.copy()]
    integrator.update_domain()  # re-create the periodic ghosts of the perturbed state
    integrator.compute_accelerations()
    au, av, third, pw, rhow = reference_rates(a, sc, kernel, *state, wall.x.copy(), wall.y.copy())
    err = {"max_abs_au_err": float(np.max(np.abs(fluid.au - au))), "max_abs_au": float(np.max(np.abs(au))),
           "max_abs_av_err": float(np.max(np.abs(fluid.av - av))), "max_abs_av": float(np.max(np.abs(av)))}
    if a.scene == "wcsph":
        key = "rho" if a.density == "summation" else "arho"
        err[f"max_abs_{key}_err"] = float(np.max(np.abs(getattr(fluid, key) - third)))
        err[f"max_abs_{key}"] = float(np.max(np.abs(third)))
        err["max_abs_wall_p_err"] = float(np.max(np.abs(wall.p - pw)))
        err["max_abs_wall_rho_err"] = float(np.max(np.abs(wall.rho - rhow)))
    out = {"tool": "benchmarks/pysph_peer.py --check", "scene": a.scene, "args": vars(a),
           "pysph_version": pysph.__version__, "n_fluid": n, "errors": err}
    with open(a.out, "w") as fh:
        json.dump(out, fh, indent=1)
    print("check", a.scene, json.dumps(err))


def build(a):
    """Configure OpenMP, build the scene, the equations, NNPS and solver, and compile (timed)."""
    cfg = get_config()
    if a.threads >= 1:
        cfg.use_openmp = True
        cfg.set_omp_schedule(a.omp_schedule)
        set_number_of_threads(a.threads)
    else:
        cfg.use_openmp = False
        set_number_of_threads(1)
    sc = Scene(a)
    kernel = TruncatedGaussian(dim=2)
    groups = equations(sc)
    integrator, step_cls, n_eval_expected = make_integrator(sc)
    props = needed_props(groups, step_cls)
    fluid, wall = sc.arrays(props)
    arrays = [fluid, wall]
    n_layers = a.n_layers if a.n_layers is not None else default_layers(a)
    domain = DomainManager(xmin=0.0, xmax=sc.period, periodic_in_x=True, n_layers=n_layers)
    nnps_cls = getattr(pysph_nnps, NNPS_NAMES[a.nnps])
    options = {"cache": a.cache_nnps} if a.nnps in ("box",) else {"cache": a.cache_nnps, "fixed_h": not a.no_fixed_h}
    nnps = nnps_cls(dim=2, particles=arrays, radius_scale=kernel.radius_scale, domain=domain, **options)
    solver = Solver(dim=2, integrator=integrator, kernel=kernel, dt=sc.dt, tf=1e9, adaptive_timestep=False)
    solver.set_parallel_manager(None)  # serial run; Application sets this before setup
    t0 = time.perf_counter()
    solver.setup(particles=arrays, equations=groups, nnps=nnps, kernel=kernel)
    compile_s = time.perf_counter() - t0
    return cfg, sc, fluid, wall, kernel, groups, integrator, step_cls, n_eval_expected, n_layers, nnps, compile_s, props


def default_layers(a) -> float:
    """Periodic ghost layers (units of radius_scale h) as deep as the scene needs: 1 for the viscous
    scene (its only group reads the sources within one support of each real particle); 2 for
    wcsph, whose real=False groups compute p on the wall ghosts from fluid ghosts a further
    support away; 3 with summation density (the ghosts' density needs full support too)."""
    if a.scene == "viscous":
        return 1.0
    return 3.0 if a.density == "summation" else 2.0


def main(a):
    cfg, sc, fluid, wall, kernel, groups, integrator, step_cls, n_eval_expected, n_layers, nnps, compile_s, props = build(a)
    arrays = [fluid, wall]
    if a.check:
        return check(a, sc, fluid, wall, kernel, integrator)
    pairs0 = None if a.no_pair_count else count_pairs(nnps, arrays, sc.h)
    meter = Meter(integrator, nnps)
    t0 = time.perf_counter()
    integrator.initial_acceleration(0.0, sc.dt)  # Solver.solve does this before its loop
    initial_eval_s = time.perf_counter() - t0
    res0 = residual(sc, fluid)

    snap_steps = sorted({int(s) for s in a.snap_steps.split(",") if s.strip()})
    n_total = a.warmup + a.steps
    if a.t_final is not None:
        n_total = max(n_total, int(math.ceil(a.t_final / sc.dt - 1e-9)))
    snaps, ms, cpu_ms = [], [], []
    t, k = 0.0, 0
    load_before = os.getloadavg()
    wall0 = time.perf_counter()
    while k < n_total:
        if k == a.warmup:
            meter.reset()
            load_before = os.getloadavg()
        c0, s0 = time.process_time(), time.perf_counter()
        integrator.step(t, sc.dt)
        s1, c1 = time.perf_counter(), time.process_time()
        t += sc.dt
        k += 1
        if k > a.warmup:
            ms.append(1e3 * (s1 - s0))
            cpu_ms.append(1e3 * (c1 - c0))
        if k in snap_steps or k == n_total:
            d = diagnostics(sc, fluid)
            if a.integrator == "kdk":  # the next step's first evaluation, done now (same result), not timed
                n_before, e_before = meter.n_eval, (meter.t_nnps, meter.t_eval)
                integrator.compute_accelerations()
                meter.n_eval, (meter.t_nnps, meter.t_eval) = n_before, e_before
            d.update(step=k, t=t, residual_rho0_max_abs_dudt=residual(sc, fluid))
            snaps.append(d)
            if not all(np.isfinite(fluid.u)):
                break
    load_after = os.getloadavg()
    run_s = time.perf_counter() - wall0
    n_timed = len(ms)
    evals = meter.n_eval / n_timed if n_timed else None
    pairs1 = None if a.no_pair_count else count_pairs(nnps, arrays, sc.h)

    out = {
        "tool": "benchmarks/pysph_peer.py", "scene": a.scene, "args": vars(a),
        "pysph_version": pysph.__version__, "numpy_version": np.__version__, "python": sys.version.split()[0],
        "host": {"machine": platform.machine(), "cpus": os.cpu_count()},
        "threads": a.threads, "openmp": bool(cfg.use_openmp), "omp_schedule": a.omp_schedule if a.threads else None,
        "pysph_get_number_of_threads": int(get_number_of_threads()),
        "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS"),
        "n_fluid": int(fluid.get_number_of_particles(real=True)), "n_wall": int(wall.get_number_of_particles(real=True)),
        "N": sc.N, "M1": sc.M1, "dx": sc.dx, "h": sc.h, "n_w": sc.n_w, "period": sc.period,
        "rho0": sc.rho0, "nu": sc.nu, "f": sc.f, "u_max": sc.u_max,
        "c0": sc.c0 if a.scene == "wcsph" else None,
        "dt": sc.dt, "dt_bounds": sc.dt_bounds,
        "kernel": {"class": "TruncatedGaussian(pysph.base.kernels.Gaussian)", "fac_sigma": kernel.fac,
                   "radius_scale": kernel.radius_scale, "qcut": kernel.qcut,
                   "pysph_gaussian_fac": Gaussian(dim=2).fac},
        "equations": describe_groups(groups),
        "integrator": {"class": type(integrator).__name__, "step": step_cls.__name__,
                       "step_module": step_cls.__module__,
                       "evaluations_per_step_expected": n_eval_expected,
                       "evaluations_per_step_counted": evals},
        "nnps": {"class": NNPS_NAMES[a.nnps], "cache": a.cache_nnps, "fixed_h": not a.no_fixed_h,
                 "domain_n_layers": n_layers},
        "extra_props": props,
        "compiled_modules": compiled_modules(integrator, nnps),
        "compile_s": compile_s, "initial_eval_s": initial_eval_s,
        "steps": k, "warmup_steps": a.warmup, "timed_steps": n_timed, "t_end": t, "run_s": run_s,
        "ms_per_step": summary(ms),
        "cpu_ms_per_step": summary(cpu_ms),  # process CPU time (all threads, OpenMP spin included)
        "ms_per_step_split": {
            "nnps_update": 1e3 * meter.t_nnps / n_timed, "acceleration_eval": 1e3 * meter.t_eval / n_timed,
            "update_domain": 1e3 * meter.t_domain / n_timed} if n_timed else None,
        "load_average_before": list(load_before), "load_average_after": list(load_after),
        "pairs_t0": pairs0, "pairs_end": pairs1,
        "pairs_per_evaluation": None if pairs0 is None else pairs0["pairs_fluid_dest"],
        "residual_t0_rho0_max_abs_dudt": res0,
        "snapshots": snaps,
    }
    with open(a.out, "w") as fh:
        json.dump(out, fh, indent=1)
    if a.dump:
        np.savez(a.dump, x=fluid.x, y=fluid.y, u=fluid.u, v=fluid.v, rho=fluid.rho, t=t, steps=k, dt=sc.dt)
    s = out["ms_per_step"]
    print(f"{a.scene} h={sc.h:.6g} n_fluid={out['n_fluid']} n_wall={out['n_wall']} threads={a.threads} "
          f"({out['pysph_get_number_of_threads']}) {a.integrator}: {s['median']:.2f} ms/step median, "
          f"{s['min']:.2f} min over {n_timed} steps (cpu {out['cpu_ms_per_step']['median']:.2f}), {evals} evals/step, pairs/eval={out['pairs_per_evaluation']}, "
          f"load {load_before[0]:.2f}->{load_after[0]:.2f}; compile {compile_s:.1f} s -> {a.out}")


if __name__ == "__main__":
    main(ARGS)
