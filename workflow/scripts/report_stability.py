"""Stability on hard cases: outcome against the expected one (sphcore.reports.stability_table)."""
import sys

from sphcore import analysis, io, reports

sm = snakemake  # noqa: F821  (injected by Snakemake)
sys.stderr = open(sm.log[0], "w")
by_name = {case["name"]: case for case in sm.params.cases}
datasets = [io.read(p) for p in sm.input.runs]
cases = [by_name[p.rsplit("/", 1)[-1].removesuffix(".nc")] for p in sm.input.runs]
table = reports.stability_table(cases, datasets)
bad = table[table["ok"] == 0]
note = ("Every case has its expected outcome." if bad.empty else
        f"NOT as expected: {', '.join(bad['case'])}.")
analysis.write_table(table, sm.output.csv, sm.output.md, "Stability on hard cases", note=note)
