"""A wall condition of one's own, as a plug-in (docs/extensions.md, "Your own wall condition").

Takeda's imaginary particles (paper eq. 12) with the factor clamped at beta <= 2 instead of
Morris's 1.5 (TAKC): a wall point b seen from fluid point a takes

    u_b = (1 - beta) u_a + beta U_B,    beta = min(2, 1 + d_b/d_a),

the linear continuation through U_B where d_b <= d_a, and at most twice as far beyond the wall
as the fluid point is above it.

Name it in a workflow config (``extensions: {TAKC2: examples/takeda_clamp2.py}``) or on the
command line (``--plugin TAKC2=examples/takeda_clamp2.py``).
"""
from sphcore import Extension

EXTENSION = Extension(name="TAKC2", description="Takeda clamped at beta <= 2 (plug-in example)",
                      takeda=1.0, beta_max=2.0)
