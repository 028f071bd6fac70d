"""The `lagrangian` scheme (paper sec. VII): 2D SPH in a periodic strip, advanced by leap-frog.

Its models, each exact where the next one is (docs/schemes.md#the-lagrangian-models):
``rows`` (`rows.py`: a lattice whose rows slide rigidly), ``particles``
(`particles.py`: any positions, v = 0), ``wcsph`` (`wcsph.py`: weakly compressible,
u, v, rho).
"""
from ..registry import Scheme, register

register(Scheme("lagrangian", "2D particles in a periodic strip, leap-frog (paper sec. VII)",
                default_model="particles", default_integrator="leapfrog", kernel=("gaussian", 2)))
