"""Fig. 15: eulerian U0M h=1/15, h/dx=512/15: mu*Lap u at the first and the last step (sphcore.plots.fig15)."""
import sys

from sphcore import analysis, plots

sm = snakemake  # noqa: F821  (injected by Snakemake)
sys.stderr = open(sm.log[0], "w")
runs = analysis.load_runs(sm.input.runs)
with plots.style(sm.input.rc):
    plots.save(plots.fig15(runs, **sm.params.opts), sm.output.pdf, sm.output.png)
