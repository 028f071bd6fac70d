"""Fig. 12: continuous ASM: |u - u*| at the stationary state, several h (sphcore.plots.fig12)."""
import sys

from sphcore import analysis, plots

sm = snakemake  # noqa: F821  (injected by Snakemake)
sys.stderr = open(sm.log[0], "w")
runs = analysis.load_runs(sm.input.runs)
with plots.style(sm.input.rc):
    plots.save(plots.fig12(runs, **sm.params.opts), sm.output.pdf, sm.output.png)
