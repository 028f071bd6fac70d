# The report's landing page (`snakemake --report`): the workflow profile passes its
# report_metadata.yaml (profiles/default) as --report-metadata, so that the landing page shows
# the question and the results and the job graph has a page of its own ("Workflow").
# Snakemake 9.27 renders each metadata text with docutils' default writer and then shows the
# parts of that (whole, encoding, ...): render it as HTML, as it does the captions.
import snakemake.report
from docutils.core import publish_parts


def html_parts(source, **options):
    parts = publish_parts(source, **{"writer_name": "html", **options})
    return parts if options else parts["body"]


snakemake.report.publish_parts = html_parts
