"""Fig. 10: continuous U0M and ASM: slip against h, fits a h^2 + b h, eq. (32) (sphcore.plots.fig10)."""
import sys

from sphcore import analysis, plots

sm = snakemake  # noqa: F821  (injected by Snakemake)
sys.stderr = open(sm.log[0], "w")
runs = analysis.load_runs(sm.input.runs)
with plots.style(sm.input.rc):
    plots.save(plots.fig10(runs, **sm.params.opts), sm.output.pdf, sm.output.png)
