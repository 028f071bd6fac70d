"""Table laplacian_boundary: eq. (10)-(12) vs the continuous wall node vs the eulerian wall probe."""
import sys

from sphcore import analysis

sm = snakemake  # noqa: F821  (injected by Snakemake)
sys.stderr = open(sm.log[0], "w")
table = analysis.laplacian_boundary_table(**sm.params.opts)
analysis.write_table(
    table, sm.output.csv, sm.output.md,
    title="Boundary value of <Lap u> for u = U_B + x^p (eq. 10-12): theory, paper, continuous, eulerian",
    md_columns=["extension", "p", "h_label", "theory", "paper", "continuous", "eulerian",
                "continuous_err_h2", "eulerian_err_h2"],
    note="theory: eq. (10)-(12) with the moments of the kernel used (truncated Gaussian); paper: the "
         "printed forms; continuous: the wall node of the assembled operator (h/dq = "
         f"{analysis.fraction_label(sm.params.opts['hdx_continuous'])}); eulerian: the discrete sum probed at "
         f"x = 0 (h/dx = {analysis.fraction_label(sm.params.opts['hdx_eulerian'])}); *_err_h2 = (value - theory) h^2.")
