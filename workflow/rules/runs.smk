# The run files: one job per group of runs not made yet (sphcore.pipeline.Plan.jobs), one process
# (`python -m sphcore batch`) writing one netCDF file per run, after numba's cache is warm.


rule numba_warmup:
    """Compile every jitted loop of one kind of model (schemes.KINDS) into numba's cache in one
    process, before the parallel jobs: two processes compiling the same function at once can
    corrupt the cache (numba #10128). The column warm-up also compiles the driver's loops, so
    the particle one comes after it and runs beside the column jobs."""
    input:
        lambda w: [] if w.kind == KINDS[0] else f"{ROOT}/runs/.numba_warmup_{KINDS[0]}.done",
    output:
        f"{ROOT}/runs/.numba_warmup_{{kind}}.done",
    log:
        f"{ROOT}/logs/numba_warmup_{{kind}}.log",
    message:
        "numba warm-up ({wildcards.kind} models): compiling into numba's cache, log {log}"
    params:
        python=PYTHON,
        source=HASH["sim"],
    wildcard_constraints:
        kind="|".join(KINDS),
    priority: 3  # before any run job: the particle-kind jobs wait for it
    conda:
        "../envs/sphcore.yaml"
    shell:
        "{params.python:q} -m sphcore warmup --kind {wildcards.kind} > {log:q} 2>&1 && echo {params.source} > {output:q}"


rule remake:
    """A job some of whose run files exist but must be made again (damaged, made by other
    simulation code: pipeline.check_runs) waits for this request, so that Snakemake runs it; the
    request goes once the job is done."""
    output:
        temp(f"{ROOT}/runs/.remake/{{job}}"),
    log:
        f"{ROOT}/logs/remake/{{job}}.log",
    localrule: True
    message:
        "remake {wildcards.job}: some of its run files exist but must be made again"
    conda:
        "../envs/sphcore.yaml"
    shell:
        "touch {output:q} > {log:q} 2>&1"


for job in JOBS.values():

    rule:
        name:
            job.rule
        input:
            job.warm,
            [f"{ROOT}/runs/.remake/{job.name}"] if job.remake else [],
        output:
            job.runs,
        log:
            job.log,
        benchmark:
            job.benchmark
        message:
            job.describe()
        params:
            runs=PLAN.argvs(job.runs),
            python=PYTHON,
            source=HASH["sim"],
        threads: job.threads
        priority: job.priority
        resources:
            mem_mb=job.mem_mb,
            runtime=job.runtime,
        group:
            job.group
        conda:
            "../envs/sphcore.yaml"
        shell:
            # exec: the job's shell becomes the batch process, so that a kill of the job's shell is a kill
            # of the batch: no batch writes on after Snakemake has found its job failed (docs/pipeline.md)
            "export NUMBA_NUM_THREADS={threads}; exec {params.python:q} -m sphcore batch --threads {threads} "
            "{params.runs:q} > {log:q} 2>&1"


rule manifest:
    """Which run files this config makes (sphcore.io.read_manifest): open_runs reads the runs it
    lists and leaves out the files of earlier configs."""
    output:
        PLAN.manifest,
    log:
        f"{ROOT}/logs/manifest.log",
    localrule: True
    message:
        f"manifest of {ROOT}: {len(PLAN.runs)} runs"
    params:
        lines=PLAN.manifest_text().splitlines(),
    conda:
        "../envs/sphcore.yaml"
    shell:
        "printf '%s\\n' {params.lines:q} > {output:q} 2> {log:q}"
