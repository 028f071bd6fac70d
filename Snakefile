# Pipeline of SPEC section 10: every run the figures and tables need, the
# paper's figures 6-17 and the tables of SPEC section 7.
#
#   snakemake -j2 all                 # everything (the default target)
#   snakemake -j2 fig10               # one figure: results/figures/fig10.pdf and .png
#   snakemake --report results/report.html   # figures + captions in one HTML file
#
# config.yaml holds the physics, the sweep grid per scheme and what each
# figure and table needs; it is validated against
# workflow/schemas/config.schema.yaml before any job runs.
from snakemake.utils import min_version

min_version("9.0")


configfile: "config.yaml"


include: "workflow/rules/common.smk"


validate_config(config)


report: "workflow/report/workflow.rst"


wildcard_constraints:
    scene="poiseuille|poiseuille_startup|couette|plug",
    scheme="continuous|eulerian|lagrangian",
    extension="|".join(sph_extensions.REGISTRY),
    integrator="euler|steady|implicit|leapfrog",
    h=r"[0-9]+(-[0-9]+)?",
    hdx=r"[0-9]+(-[0-9]+)?",


include: "workflow/rules/runs.smk"
include: "workflow/rules/figures.smk"
include: "workflow/rules/tables.smk"
include: "workflow/rules/cases.smk"
include: "workflow/rules/reports.smk"


rule all:
    """Every run of the sweep grids and of the figures and tables, every figure, every table."""
    default_target: True
    localrule: True
    input:
        all_runs(),
        expand("results/figures/{fig}.{ext}", fig=FIGURES, ext=["pdf", "png"]),
        expand("results/tables/{table}.{ext}", table=TABLES, ext=["csv", "md"]),
        expand("results/reports/{name}", name=REPORTS),
