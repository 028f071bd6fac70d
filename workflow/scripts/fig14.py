"""Fig. 14: continuous ASM: mu*Lap u at the wall against time, eq. (11) start value, gradP limit (sphcore.plots.fig14)."""
import sys

from sphcore import analysis, plots

sm = snakemake  # noqa: F821  (injected by Snakemake)
sys.stderr = open(sm.log[0], "w")
runs = analysis.load_runs(sm.input.runs)
with plots.style(sm.input.rc):
    plots.save(plots.fig14(runs, **sm.params.opts), sm.output.pdf, sm.output.png)
