# One simulation per (scene, scheme, extension, integrator, h, hdx): one netCDF
# file of the SPEC section 8 data contract, made by the sphcore CLI.


rule numba_warmup:
    """Compile every jitted loop into numba's cache in one process, before the parallel runs:
    two processes compiling the same parallel function at once can leave a broken cache
    (numba #10128). Reruns when the simulation code changes."""
    output:
        "results/runs/numba_warmup.done",
    log:
        "results/logs/numba_warmup.log",
    params:
        source=SIM_HASH,
    conda:
        "../envs/sphcore.yaml"
    script:
        "../scripts/warmup.py"


rule simulate:
    """Run one simulation with `python -m sphcore run` (every physics value from config)."""
    input:
        # the runs wait for the warm-up; it is redone only when the simulation code
        # changes, which reruns every run anyway (not ancient(): Snakemake would then
        # skip the runs' own params check, see tests/test_workflow.py)
        warmup="results/runs/numba_warmup.done",
    output:
        nc="results/runs/{scene}/{scheme}/{extension}/{integrator}/h{h}_hdx{hdx}.nc",
    log:
        "results/logs/runs/{scene}/{scheme}/{extension}/{integrator}/h{h}_hdx{hdx}.log",
    benchmark:
        "results/benchmarks/runs/{scene}/{scheme}/{extension}/{integrator}/h{h}_hdx{hdx}.tsv"
    params:
        args=run_args,
        # reruns the run when the simulation code changes (not plots.py / analysis.py)
        source=SIM_HASH,
    threads: run_threads
    resources:
        mem_mb=lambda wc: 4000 if wc.scheme == "lagrangian" else 1000,
        runtime=lambda wc: 60 if wc.scheme == "lagrangian" else 10,
    conda:
        "../envs/sphcore.yaml"
    script:
        "../scripts/run.py"
