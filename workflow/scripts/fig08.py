"""Fig. 08: continuous U0M: mu*Lap u at the wall against time, eq. (10) start values, gradP limit (sphcore.plots.fig08)."""
import sys

from sphcore import analysis, plots

sm = snakemake  # noqa: F821  (injected by Snakemake)
sys.stderr = open(sm.log[0], "w")
runs = analysis.load_runs(sm.input.runs)
with plots.style(sm.input.rc):
    plots.save(plots.fig08(runs, **sm.params.opts), sm.output.pdf, sm.output.png)
