# Reports beyond the paper (issue 5): results/reports/*, from the grid runs and the
# report cases of workflow/rules/cases.smk.

rule simulate_case:
    """One report case with `python -m sphcore run` (its options from config reports)."""
    input:
        warmup="results/runs/numba_warmup.done",
    output:
        nc="results/runs/cases/{group}/{name}.nc",
    log:
        "results/logs/runs/cases/{group}/{name}.log",
    benchmark:
        "results/benchmarks/runs/cases/{group}/{name}.tsv"
    wildcard_constraints:
        group="stability|startup|couette|tak",
    params:
        args=case_args,
        source=SIM_HASH,
    threads: lambda wc: 2 if CASES[(wc.group, wc.name)]["fields"].get("model") == "particles" else 1
    conda:
        "../envs/sphcore.yaml"
    script:
        "../scripts/run.py"


rule speed_vs_error:
    """Wall time against error for every grid run (scheme x extension x h x hdx x integrator)."""
    input:
        runs=grid_benchmarks()[0],
        benchmarks=grid_benchmarks()[1],
        rc=MATPLOTLIBRC,
    output:
        csv="results/reports/speed_vs_error.csv",
        pdf="results/reports/speed_vs_error.pdf",
        png=report("results/reports/speed_vs_error.png", caption="../report/speed_vs_error.rst",
                   category="Reports"),
    log:
        "results/logs/reports/speed_vs_error.log",
    params:
        source=REPORT_HASH,
    conda:
        "../envs/sphcore.yaml"
    script:
        "../scripts/report_speed_vs_error.py"


rule stability:
    """Hard cases and their outcome against the expected one."""
    input:
        runs=case_paths("stability"),
    output:
        csv="results/reports/stability.csv",
        md=report("results/reports/stability.md", caption="../report/stability.rst", category="Reports"),
    log:
        "results/logs/reports/stability.log",
    params:
        cases=[CASES[k] for k in CASES if k[0] == "stability"],
        source=REPORT_HASH,
    conda:
        "../envs/sphcore.yaml"
    script:
        "../scripts/report_stability.py"


rule startup_report:
    """Start-up from rest against the Morris series: errors per scheme x extension x h."""
    input:
        runs=case_paths("startup"),
        rc=MATPLOTLIBRC,
    output:
        csv="results/reports/startup.csv",
        md="results/reports/startup.md",
        pdf="results/reports/startup.pdf",
        png=report("results/reports/startup.png", caption="../report/startup.rst", category="Reports"),
    log:
        "results/logs/reports/startup.log",
    params:
        group="startup",
        source=REPORT_HASH,
    conda:
        "../envs/sphcore.yaml"
    script:
        "../scripts/report_scene.py"

rule couette_report:
    """Couette (moving top wall): the p = 1 wall Laplacian of eq. (10)-(12) and the slips."""
    input:
        runs=case_paths("couette"),
        rc=MATPLOTLIBRC,
    output:
        csv="results/reports/couette.csv",
        md="results/reports/couette.md",
        pdf="results/reports/couette.pdf",
        png=report("results/reports/couette.png", caption="../report/couette.rst", category="Reports"),
    log:
        "results/logs/reports/couette.log",
    params:
        group="couette",
        source=REPORT_HASH,
    conda:
        "../envs/sphcore.yaml"
    script:
        "../scripts/report_scene.py"

rule tak_question_report:
    """The paper's open question: what sets the Lagrangian TAK residual slip."""
    input:
        runs=case_paths("tak"),
        rc=MATPLOTLIBRC,
    output:
        csv="results/reports/tak_question.csv",
        md="results/reports/tak_question.md",
        pdf="results/reports/tak_question.pdf",
        png=report("results/reports/tak_question.png", caption="../report/tak_question.rst", category="Reports"),
    log:
        "results/logs/reports/tak_question.log",
    params:
        group="tak_question",
        source=REPORT_HASH,
    conda:
        "../envs/sphcore.yaml"
    script:
        "../scripts/report_scene.py"
