# The tables of SPEC section 7: results/tables/{name}.csv (first line
# `# made by sphcore <version> git <commit>`) and its Markdown twin {name}.md.


rule laplacian_boundary:
    """<Lap u> at the wall for u = U_B + x^p: eq. (10)-(12) vs continuous vs eulerian (no runs)."""
    output:
        csv=report("results/tables/laplacian_boundary.csv", caption="../report/laplacian_boundary.rst",
                   category="Tables"),
        md="results/tables/laplacian_boundary.md",
    log:
        "results/logs/tables/laplacian_boundary.log",
    params:
        opts=lambda wc: laplacian_boundary_options(),
        # the operators are assembled here: any sphcore change reruns the table
        source=ALL_HASH,
    conda:
        "../envs/sphcore.yaml"
    script:
        "../scripts/table_laplacian_boundary.py"


rule first_step_slip:
    """Wall velocity after the first step vs eq. (22), (28), (35)."""
    input:
        runs=table_runs("first_step_slip"),
    output:
        csv=report("results/tables/first_step_slip.csv", caption="../report/first_step_slip.rst",
                   category="Tables"),
        md="results/tables/first_step_slip.md",
    log:
        "results/logs/tables/first_step_slip.log",
    params:
        source=POST_HASH,
    conda:
        "../envs/sphcore.yaml"
    script:
        "../scripts/table_first_step_slip.py"


rule slip_fits:
    """Least squares v = a h^2 + b h per scheme x extension; ASM against eq. (32)."""
    input:
        runs=table_runs("slip_fits"),
    output:
        csv=report("results/tables/slip_fits.csv", caption="../report/slip_fits.rst", category="Tables"),
        md="results/tables/slip_fits.md",
    log:
        "results/logs/tables/slip_fits.log",
    params:
        source=POST_HASH,
    conda:
        "../envs/sphcore.yaml"
    script:
        "../scripts/table_slip_fits.py"
