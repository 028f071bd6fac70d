"""Fig. 06: continuous U0M h=1/15: mu*Lap u at the first and the last step (sphcore.plots.fig06)."""
import sys

from sphcore import analysis, plots

sm = snakemake  # noqa: F821  (injected by Snakemake)
sys.stderr = open(sm.log[0], "w")
runs = analysis.load_runs(sm.input.runs)
with plots.style(sm.input.rc):
    plots.save(plots.fig06(runs, **sm.params.opts), sm.output.pdf, sm.output.png)
