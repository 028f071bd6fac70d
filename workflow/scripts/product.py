"""One figure, table or report of the pipeline: sphcore.products.make, then its provenance file."""
import sys

from sphcore import pipeline, products

sm = snakemake  # noqa: F821  (injected by Snakemake)
sys.stderr = open(sm.log[0], "w")
pipeline.load_plugins(sm.config)  # the config's own wall conditions, in their registry order
outputs = {k: v for k, v in sm.output.items() if k != "provenance"}
products.make(sm.rule, sm.params.kind, list(sm.input.runs), outputs, sm.params.options, sm.input.rc)
products.write_provenance(sm.output.provenance, sm.rule, list(sm.input.runs), outputs, sm.params.source)
