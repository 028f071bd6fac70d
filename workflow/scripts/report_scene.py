"""Scene reports: start-up (Morris series), Couette (moving wall), the TAK open question."""
import sys

import pandas as pd

from sphcore import analysis, io, plots, reports

sm = snakemake  # noqa: F821  (injected by Snakemake)
sys.stderr = open(sm.log[0], "w")
group = sm.params.group
datasets = [io.read(p) for p in sm.input.runs]
if group == "startup":
    table = pd.DataFrame([reports.startup_errors(ds) for ds in datasets])
    title, figure = "Start-up against the Morris series (errors / max u*)", reports.plot_startup(datasets, table)
elif group == "couette":
    table = pd.DataFrame([reports.couette_row(ds) for ds in datasets])
    title, figure = "Couette: wall Laplacian at the moving wall and slips", reports.plot_couette(datasets, table)
else:
    table = reports.tak_question_table(datasets)
    title, figure = "The Lagrangian TAK residual (paper sec. VII)", reports.plot_tak_question(table)
analysis.write_table(table, sm.output.csv, sm.output.md, title)
with plots.style(sm.input.rc):
    plots.save(figure, sm.output.pdf, sm.output.png)
