"""Fig. 17: eulerian (and lagrangian) U0M, ASM, TAK: slip against h with fits (sphcore.plots.fig17)."""
import sys

from sphcore import analysis, plots

sm = snakemake  # noqa: F821  (injected by Snakemake)
sys.stderr = open(sm.log[0], "w")
runs = analysis.load_runs(sm.input.runs)
with plots.style(sm.input.rc):
    plots.save(plots.fig17(runs, **sm.params.opts), sm.output.pdf, sm.output.png)
