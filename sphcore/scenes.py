"""Scenes: wall velocities, driving gradient, initial and exact fields (SPEC section 1).

=====================  ==================  ===========================================
scene                  walls (U_B)         initial condition / exact steady state
=====================  ==================  ===========================================
poiseuille             0, 0                u0 = u* = -gradP/(2 mu) x2 (1 - x2)  (eq. 16)
poiseuille_startup     0, 0                u0 = 0; exact series of Morris et al. 1997
couette                0, U_top            gradP = 0; u0 = u* = U_top x2
=====================  ==================  ===========================================
"""
from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class Scene:
    name: str
    gradp: float
    mu: float
    rho: float
    u_bottom: float
    u_top: float
    start_from_rest: bool

    @property
    def nu(self):
        return self.mu / self.rho

    def u_exact(self, x2):
        """Exact steady profile: Poiseuille parabola plus the Couette line."""
        x2 = np.asarray(x2, dtype=float)
        return -self.gradp / (2.0 * self.mu) * x2 * (1.0 - x2) + self.u_bottom + (self.u_top - self.u_bottom) * x2

    def u_initial(self, x2):
        x2 = np.asarray(x2, dtype=float)
        return np.zeros_like(x2) if self.start_from_rest else self.u_exact(x2)

    def u_transient(self, x2, t, n_terms: int = 2001):
        """Start-up from rest (Morris, Fox & Zhu 1997):
        u(x2,t) = u* - sum_{n odd} 4 F/(nu pi^3 n^3) sin(n pi x2) exp(-n^2 pi^2 nu t),
        F = -gradP/rho. Valid for the walls at rest (poiseuille_startup)."""
        if self.u_bottom or self.u_top:
            raise ValueError("the start-up series assumes both walls at rest")
        x2 = np.asarray(x2, dtype=float)
        force = -self.gradp / self.rho
        n = np.arange(1, n_terms + 1, 2)[:, None]
        series = (4.0 * force / (self.nu * np.pi ** 3 * n ** 3) * np.sin(n * np.pi * x2[None, :])
                  * np.exp(-(n ** 2) * np.pi ** 2 * self.nu * t))
        return self.u_exact(x2) - series.sum(axis=0)


def from_params(p) -> Scene:
    """The Scene of a RunParams."""
    if p.scene == "couette":
        return Scene("couette", 0.0, p.mu, p.rho, 0.0, p.u_top, False)
    return Scene(p.scene, p.gradp, p.mu, p.rho, 0.0, 0.0, p.scene == "poiseuille_startup")
