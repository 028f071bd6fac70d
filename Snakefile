# The pipeline (docs/pipeline.md): every run, figure, table and report a config asks for, all under
# results/{experiment}/ (config.yaml's experiment is the paper's, results/paper/).
#
#   snakemake -j2 all                                  # everything (the default target)
#   snakemake -j2 fig10                                # one figure: results/paper/figures/fig10.pdf, .png
#   snakemake -j2 all --configfile my.yaml             # an experiment of its own: my.yaml names it
#   snakemake --report results/paper/report.html       # figures and tables with their captions
#
# The logic is sphcore.pipeline (unit-tested): it validates the config (JSON schema
# workflow/schemas/config.schema.yaml, then every run through sphcore.RunParams), plans the run
# files, finds the runs not made yet and the jobs that make them, and the products; the rules
# below only hand that plan to Snakemake.
import copy
import os
import sys

import snakemake.common.configfile
from snakemake.exceptions import WorkflowError
from snakemake.utils import min_version
from snakemake_interface_executor_plugins.settings import DeploymentMethod

min_version("9.0")


# every job imports the sphcore of this checkout, the one the source hashes cover
sys.path.insert(0, workflow.basedir)
os.environ.update(PYTHONPATH=os.pathsep.join(p for p in [workflow.basedir, os.getenv("PYTHONPATH")] if p))
from sphcore import pipeline, sources  # noqa: E402
from sphcore.schemes import KINDS  # noqa: E402  (the numba warm-ups, one per kind of model)

# a YAML config file is read by libyaml, not by Snakemake's pure-Python reader (pipeline.config_reader)
snakemake.common.configfile._load_configfile = pipeline.config_reader(snakemake.common.configfile._load_configfile)


# the workflow's own config, wherever the working directory is (--directory); a --configfile
# overrides it key by key (a config complete in itself: add --replace-workflow-config)
configfile: f"{workflow.basedir}/config.yaml"

try:  # a config complete in itself (`standalone: true`) stands without config.yaml
    if pipeline.standalone(workflow.config_settings.overwrite_config):
        config.clear()
        config.update(copy.deepcopy(workflow.config_settings.overwrite_config))
    # the plan as the last look kept it, when nothing it is made from changed (pipeline.plan_key)
    PLAN = pipeline.load(config, workflow.basedir, cache=pipeline.CACHE)
    if workflow.is_main_process:  # (a cluster's job steps read the workflow while the manifest is written)
        pipeline.check_folder(PLAN)  # nothing written through a link
        pipeline.check_manifest(PLAN)
except (pipeline.ConfigError, pipeline.io.RunFileError) as exc:
    raise WorkflowError(str(exc)) from None
HASH = sources.hashes()
ROOT = PLAN.root
# with `--sdm conda` every rule runs in workflow/envs/sphcore.yaml's environment and its shell commands
# call that environment's python; else this Snakemake's own (the .venv of `make venv`)
CONDA = DeploymentMethod.CONDA in workflow.deployment_settings.deployment_method
PYTHON = "python" if CONDA else sys.executable
# the runs to make (missing, damaged, made by other simulation code; a run made already is never
# made again) and their jobs; a job's own Snakemake process on a cluster node checks only its runs
# (a job step that is not told its target jobs checks every run: slower, the same jobs for its own runs)
TARGET_JOBS = None if workflow.is_main_process else getattr(getattr(workflow, "dag_settings", None), "target_jobs", None)
TARGETS = pipeline.runs_of_jobs(PLAN, {spec.rulename for spec in TARGET_JOBS}) if TARGET_JOBS else None
TODO = pipeline.check_runs(PLAN, code=HASH["sim"], paths=TARGETS)
if pipeline.short_of_memory(PLAN, TODO):  # the config error naming the run's key, as a plan afresh finds it
    try:
        PLAN = pipeline.load(config, workflow.basedir)
    except pipeline.ConfigError as exc:
        raise WorkflowError(str(exc)) from None
JOBS = PLAN.jobs(TODO)


report: "workflow/report/workflow.rst"


# after a build, the run files it made are verified once here (those older than io.SETTLE_S go
# into their folders' verification records), not by the next look (docs/pipeline.md, "A look that
# does nothing"); Snakemake calls this only after jobs ran, never in a dry run
onsuccess:
    pipeline.check_runs(PLAN, code=HASH["sim"])


include: "workflow/rules/report.smk"
include: "workflow/rules/runs.smk"
include: "workflow/rules/products.smk"


rule all:
    """Every run file, the manifest of the experiment and every figure, table and report."""
    default_target: True
    localrule: True
    input:
        PLAN.targets(TODO),
    message:
        f"all: {PLAN.counts()} in {ROOT}"
