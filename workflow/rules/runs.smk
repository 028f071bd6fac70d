# One simulation per (scene, scheme, extension, integrator, h, hdx): one netCDF
# file of the SPEC section 8 data contract, made by the sphcore CLI.


rule simulate:
    """Run one simulation with `python -m sphcore run` (every physics value from config)."""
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
