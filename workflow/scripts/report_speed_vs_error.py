"""Speed against error: one CSV row per grid run, the work-precision diagram (sphcore.reports)."""
import sys

from sphcore import analysis, io, plots, reports

sm = snakemake  # noqa: F821  (injected by Snakemake)
sys.stderr = open(sm.log[0], "w")
table = reports.speed_vs_error_table([io.read(p) for p in sm.input.runs],
                                     [reports.read_benchmark(p) for p in sm.input.benchmarks])
analysis.write_table(table, sm.output.csv, sm.output.csv.replace(".csv", ".md"),
                     "Speed against error, one row per run")
with plots.style(sm.input.rc):
    plots.save(reports.plot_speed_vs_error(table), sm.output.pdf, sm.output.png)
