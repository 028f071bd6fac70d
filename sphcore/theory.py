r"""The paper's closed forms, in terms of the moments of the kernel actually used.

All boundary values are for the wall at x_d = 0 with the fluid above it; h is
the smoothing length. Every helper takes the physical parameters and the kernel
by name (``kernel="gaussian"``, with ``support`` in units of h and the dimension
``dim`` it is normalised in: the defaults of a run), or a ``kernels.Moments``
already computed; docs/theory.md lists them with an example each::

    >>> from sphcore import theory
    >>> theory.asm_residual_slip(gradp=-9.8, mu=0.744, h=1/20, kernel="gaussian")   # eq. (32)
    0.008232526881720425

With the
untruncated Gaussian, K_p = (p-1) C_{p-2}/2, which turns the K_p forms
below into the paper's printed C_{p-2} forms; the truncated kernel breaks that
identity by ~1e-4 (`kernels.Moments`), so we keep K_p.

Boundary Laplacian of u = U_B + x^p (sec. III):

- eq. (10) U0M: 2 M1/h (p = 1), 2 h^{p-2} K_p (p >= 2)  [paper: 1 for p=2, h^{p-2}(p-1)C_{p-2}]
- eq. (11) ASM: 0
- eq. (12) TAK: 0 (p = 1), 2 h^{p-2} K_p (p >= 2)
- TAKR: the TAK value divided by Gamma(0) = C0/2 (half the kernel in the fluid)

The ``*_printed`` functions are the paper's formulas as printed, with the
paper's own constants (after eq. 9: M0 = 2, M1 = C1 = 1/sqrt(pi), C0 = 1,
C2 = 1/2, :data:`PAPER`), not the truncated kernel's: e.g. eq. (10) at p = 1,
h = 1/10 is 20/sqrt(pi) = 11.28379, where the kernel truncated at 3h gives
11.28022.
"""
from __future__ import annotations

import numpy as np

from . import extensions, kernels

#: the constants the paper prints after eq. (9), those of the untruncated Gaussian
PAPER = kernels.untruncated_moments()


def moments(kernel="gaussian", support: float = 3.0, dim: int = 2) -> kernels.Moments:
    """The moments M0, M1, C_p, K_p (eq. 7-9) of the kernel a closed form reads: a registered
    kernel's name (its moments by quadrature, for `support` in units of h and dimension `dim`),
    or a `kernels.Moments` as it is."""
    if isinstance(kernel, kernels.Moments):
        return kernel
    if not isinstance(kernel, str) or kernel not in kernels.REGISTRY:
        raise ValueError(f"kernel: expected a kernel name ({', '.join(kernels.REGISTRY)}) or a kernels.Moments, "
                         f"got {kernel!r}")
    return kernels.moments(kernels.make(kernel, dim, support))


def boundary_laplacian(extension: str, p: int, h: float, kernel="gaussian", *, support: float = 3.0,
                       dim: int = 2) -> float:
    """Eq. (10)-(12): <Lap u>(x', 0), the kernel Laplacian at the wall of u = U_B + x_d^p (p = 1, 2,
    3) for the wall condition `extension` (a registered name, plug-ins too), in 1/m^(2-p).

    From the affine form (`sphcore.extensions`) at a node on the wall (d_a -> 0, u_a = U_B): the
    fluid half gives f_p = 2 M1/h (p = 1), 2 h^{p-2} K_p (p >= 2), U0M's value; the mirror term
    takes k_m of it back (ASM's ghost is the odd image), and uncapped Takeda's -(d_b/d_a)(u_a - U_B)
    tends to the linear continuation -d_b for p = 1 (tau f_1 back) and to 0 for p >= 2 (a clamp
    beta_max < inf gives 0 for every p: U0M's value); renormalise divides by Gamma(0) = C0/2:

        <Lap u>(0) = [(1 - k_m) f_p - tau [beta_max = inf, p = 1] f_1] / (C0/2 if renormalised)

    ValueError (no closed form) for a Shepard term, whose value depends on the whole field, or a
    form that does not keep a constant u = U_B (k_U - k_m - k_s + tau != 1)."""
    ext = extensions.get(extension)
    m = moments(kernel, support, dim)
    if p < 1:
        raise ValueError(f"p must be >= 1, got {p}")
    if p > 3:
        raise ValueError("moments are tabulated up to p = 3")
    why = closed_form_missing(ext)
    if why:
        raise ValueError(f"no closed form for extension {extension!r}: {why}")
    fluid = 2.0 * m.M1 / h if p == 1 else 2.0 * h ** (p - 2) * {2: m.K2, 3: m.K3}[p]
    value = (1.0 - ext.k_mirror) * fluid - (ext.takeda * fluid if ext.singular_at_wall and p == 1 else 0.0)
    return value / (m.C0 / 2.0) if ext.renormalise else value


def closed_form_missing(ext) -> str | None:
    """Why eq. (10)-(12)'s closed form (:func:`boundary_laplacian`) does not reach an Extension, or None."""
    if ext.k_shepard:
        return "its Shepard average depends on the whole field"
    if ext.k_wall - ext.k_mirror - ext.k_shepard + ext.takeda != 1.0:
        return "it does not keep a constant velocity u = U_B (k_U - k_m - k_s + tau != 1)"
    return None


def boundary_laplacian_printed(extension: str, p: int, h: float) -> float:
    """Eq. (10)-(12) as printed, with the paper's constants (:data:`PAPER`): U0M 2 M1/h (p = 1),
    1 (p = 2), h^{p-2} (p-1) C_{p-2} (p > 2); ASM 0; TAK 0 (p = 1), h^{p-2} (p-1) C_{p-2} (p > 1)
    (C0 = 1: the printed 1 of U0M's p = 2 is the same form)."""
    if extension not in ("U0M", "ASM", "TAK"):
        raise ValueError(f"the paper prints no boundary Laplacian for {extension!r}")
    if p < 1:
        raise ValueError(f"p must be >= 1, got {p}")
    if p > 3:
        raise ValueError("the printed constants go up to p = 3")
    if extension == "ASM":
        return 0.0
    if p == 1:
        return 2.0 * PAPER["M1"] / h if extension == "U0M" else 0.0
    return h ** (p - 2) * (p - 1) * PAPER[f"C{p - 2}"]


def interior_laplacian_x2(kernel="gaussian", *, support: float = 3.0, dim: int = 2) -> float:
    """<Lap x^2> far from walls: twice the second moment of F, 2 int y_d^2 F = 4 K2 (exact: 2)."""
    return 2.0 * moments(kernel, support, dim).F2


def interior_stationary_factor(kernel="gaussian", *, support: float = 3.0, dim: int = 2) -> float:
    """The truncated kernel's stationary Poiseuille profile far from the walls, over u*: the interior
    balance mu <Lap u> = gradP with <Lap x^2> = 4 K2 instead of 2 gives u = u*/(2 K2). Its
    |1/(2 K2) - 1| u* is the floor of the stationary error that no h removes (docs/kernel.md)."""
    return 2.0 / interior_laplacian_x2(moments(kernel, support, dim))


def discontinuous_wall_laplacian(extension: str, jump: float, h: float, kernel="gaussian", p: int | None = None, *,
                                 support: float = 3.0, dim: int = 2) -> float:
    r"""Wall Laplacian for u = V_B + x^p with V_B - U_B = jump (sec. III.D, eq. (14)).

    From eq. (3): <Lap u>(0) = <Lap x^p>(0) - k jump M0 / h^2, the first term eq. (10)-(12)'s
    (:func:`boundary_laplacian`). The affine form at a node on the wall gives the wall side
    u_b - u_a = -k jump with k = 1 + k_m + k_s + tau (beta_max - 1) (a Shepard average of a
    constant is the constant): k = 1 for U0M (the wall side sits at U_B), 2 for ASM (the mirror
    doubles the jump), 1.5 for TAKC; renormalised, the whole divided by C0/2; uncapped Takeda has
    no value there (eq. 13). p = None means u = V_B (a constant), the case of the stability report.
    The paper prints eq. (14) as h^{p-2} p C_{p-1} + jump M0/h^2; we derive the leading 1/h^2 term
    with the opposite sign (it must oppose the jump) and the regular term with K_p as in eq. (10).
    """
    ext = extensions.get(extension)
    m = moments(kernel, support, dim)
    if ext.singular_at_wall:
        raise ValueError(f"no closed form for extension {extension!r}: uncapped Takeda has no value on the wall "
                         "node once the profile jumps there (eq. 13)")
    k = 1.0 + ext.k_mirror + ext.k_shepard + (ext.takeda * (ext.beta_max - 1.0) if ext.takeda else 0.0)
    regular = 0.0 if p is None else boundary_laplacian(extension, p, h, m)
    jumped = -k * jump * m.M0 / h ** 2
    return regular + (jumped / (m.C0 / 2.0) if ext.renormalise else jumped)


def wall_laplacian_start(extension: str, gradp: float, mu: float, h: float, kernel="gaussian", *,
                         support: float = 3.0, dim: int = 2) -> float:
    """mu <Lap u*> at the wall for u* = A (x - x^2), A = -gradP/(2 mu), from eq. (10)-(12) (Pa/m).

    U0M: -gradP/2 (2 M1/h - 2 K2) -> the paper's -gradP/2 (2 M1/h - 1), the
    start value of Fig. 8; ASM: 0; TAK: gradP K2 (-> gradP/2).
    """
    m = moments(kernel, support, dim)
    A = -gradp / (2.0 * mu)
    return mu * A * (boundary_laplacian(extension, 1, h, m) - boundary_laplacian(extension, 2, h, m))


def first_step_slip(extension: str, gradp: float, mu: float, rho: float, h: float, dt: float, kernel="gaussian", *,
                    support: float = 3.0, dim: int = 2) -> float:
    """Eq. (22), (28), (35): the wall velocity after one explicit Euler step of dt from u*,
    dt/rho (-gradP + mu <Lap u*>(0)) (m/s).

    U0M eq. (22): -dt gradP (M1/h + 1/2); ASM eq. (28): -dt gradP; TAK eq. (35): -dt gradP/2
    (rho = 1, untruncated kernel).
    """
    m = moments(kernel, support, dim)
    return dt / rho * (-gradp + wall_laplacian_start(extension, gradp, mu, h, m))


def first_step_slip_printed(extension: str, gradp: float, rho: float, h: float, dt: float) -> float:
    """Eq. (22), (28), (35) as printed, with the paper's M1 = 1/sqrt(pi) (:data:`PAPER`):
    -dt gradP (M1/h + 1/2), -dt gradP, -dt gradP/2 (divided by rho, which the paper sets to 1)."""
    factors = {"U0M": PAPER["M1"] / h + 0.5, "ASM": 1.0, "TAK": 0.5}
    if extension not in factors:
        raise ValueError(f"the paper prints no first-step slip for {extension!r}")
    return -dt * gradp * factors[extension] / rho


def asm_residual_slip(gradp: float, mu: float, h: float, kernel="gaussian", *, support: float = 3.0,
                      dim: int = 2) -> float:
    """Eq. (32): v = -gradP h^2 / (2 M0 mu), the ASM stationary wall slip (m/s)."""
    return -gradp * h ** 2 / (2.0 * moments(kernel, support, dim).M0 * mu)


def poiseuille(x2, gradp: float, mu: float):
    """Eq. (16): u*(x2) = -gradP/(2 mu) x2 (1 - x2)."""
    x2 = np.asarray(x2, dtype=float)
    return -gradp / (2.0 * mu) * x2 * (1.0 - x2)


def startup_series(x2, t: float, gradp: float, mu: float, rho: float, n_terms: int = 2001):
    """Start-up from rest (Morris, Fox & Zhu 1997), walls at rest:
    u(x2,t) = u* - sum_{n odd} 4 F/(nu pi^3 n^3) sin(n pi x2) exp(-n^2 pi^2 nu t), F = -gradP/rho."""
    x2 = np.asarray(x2, dtype=float)
    nu = mu / rho
    force = -gradp / rho
    n = np.arange(1, n_terms + 1, 2)[:, None]
    terms = (4.0 * force / (nu * np.pi ** 3 * n ** 3) * np.sin(n * np.pi * x2[None, :])
             * np.exp(-(n ** 2) * np.pi ** 2 * nu * t))
    return poiseuille(x2, gradp, mu) - terms.sum(axis=0)


def slip_model(h, a: float, b: float):
    """Eq. (27): v ~ a h^2 + b h."""
    h = np.asarray(h, dtype=float)
    return a * h ** 2 + b * h
