"""Fig. 07: continuous U0M: velocity at the wall against time, several h (sphcore.plots.fig07)."""
import sys

from sphcore import analysis, plots

sm = snakemake  # noqa: F821  (injected by Snakemake)
sys.stderr = open(sm.log[0], "w")
runs = analysis.load_runs(sm.input.runs)
with plots.style(sm.input.rc):
    plots.save(plots.fig07(runs, **sm.params.opts), sm.output.pdf, sm.output.png)
