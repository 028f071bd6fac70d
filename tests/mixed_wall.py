"""A test plug-in with every term of the affine form at once (docs/extensions.md): dummy, mirror,
Shepard and clamped Takeda parts, re-normalised. Not a wall condition anyone should use: the
registry-wide tests run it beside the built-ins so that each term's combination is checked, and it
is loaded by module name (tests/ is on sys.path), not by path."""
from sphcore import Extension

EXTENSION = Extension(name="MIXED", description="every term of the affine form at once (a test plug-in)",
                      k_wall=1.2, k_mirror=0.4, k_shepard=0.3, takeda=0.5, beta_max=3.0, renormalise=True)
