"""Table slip_fits: v = a h^2 + b h per scheme x extension, ASM's a against eq. (32)."""
import sys

from sphcore import analysis

sm = snakemake  # noqa: F821  (injected by Snakemake)
sys.stderr = open(sm.log[0], "w")
table = analysis.slip_fits_table(analysis.load_runs(sm.input.runs))
analysis.write_table(
    table, sm.output.csv, sm.output.md,
    title="Stationary slip fits v = a h^2 + b h (least squares, no intercept)",
    md_columns=["scheme", "extension", "hdx_label", "a", "b", "r2", "h_range", "n", "a_over_eq32"],
    md_formats={"a": ".5g", "b": ".5g", "r2": ".8f", "a_over_eq32": ".5f"},
    note="Only runs that converged (eq. 18) count; continuous TAK stops after its first step and has no "
         "stationary slip. a_over_eq32 = a / (-gradP/(2 M0 mu)) for ASM (eq. 32).")
