# One rule and one script per figure (showyourwork): results/figures/figNN.pdf
# and .png from exactly the run files the figure needs (config `figures`).
# Editing sphcore/plots.py or analysis.py reruns the figures (param `source`),
# never a simulation.

rule fig06:
    """Fig. 06: continuous U0M h=1/15: mu*Lap u at the first and the last step."""
    input:
        runs=lambda wc: figure_runs("fig06"),
        rc=MATPLOTLIBRC,
    output:
        pdf="results/figures/fig06.pdf",
        png=report("results/figures/fig06.png", caption="../report/fig06.rst", category="Figures"),
    log:
        "results/logs/figures/fig06.log",
    params:
        opts=figure_options("fig06"),
        source=POST_HASH,
    conda:
        "../envs/sphcore.yaml"
    script:
        "../scripts/fig06.py"

rule fig07:
    """Fig. 07: continuous U0M: velocity at the wall against time, several h."""
    input:
        runs=lambda wc: figure_runs("fig07"),
        rc=MATPLOTLIBRC,
    output:
        pdf="results/figures/fig07.pdf",
        png=report("results/figures/fig07.png", caption="../report/fig07.rst", category="Figures"),
    log:
        "results/logs/figures/fig07.log",
    params:
        opts=figure_options("fig07"),
        source=POST_HASH,
    conda:
        "../envs/sphcore.yaml"
    script:
        "../scripts/fig07.py"

rule fig08:
    """Fig. 08: continuous U0M: mu*Lap u at the wall against time, eq. (10) start values, gradP limit."""
    input:
        runs=lambda wc: figure_runs("fig08"),
        rc=MATPLOTLIBRC,
    output:
        pdf="results/figures/fig08.pdf",
        png=report("results/figures/fig08.png", caption="../report/fig08.rst", category="Figures"),
    log:
        "results/logs/figures/fig08.log",
    params:
        opts=figure_options("fig08"),
        source=POST_HASH,
    conda:
        "../envs/sphcore.yaml"
    script:
        "../scripts/fig08.py"

rule fig09:
    """Fig. 09: continuous U0M: |u - u*| at the stationary state, several h."""
    input:
        runs=lambda wc: figure_runs("fig09"),
        rc=MATPLOTLIBRC,
    output:
        pdf="results/figures/fig09.pdf",
        png=report("results/figures/fig09.png", caption="../report/fig09.rst", category="Figures"),
    log:
        "results/logs/figures/fig09.log",
    params:
        opts=figure_options("fig09"),
        source=POST_HASH,
    conda:
        "../envs/sphcore.yaml"
    script:
        "../scripts/fig09.py"

rule fig10:
    """Fig. 10: continuous U0M and ASM: slip against h, fits a h^2 + b h, eq. (32)."""
    input:
        runs=lambda wc: figure_runs("fig10"),
        rc=MATPLOTLIBRC,
    output:
        pdf="results/figures/fig10.pdf",
        png=report("results/figures/fig10.png", caption="../report/fig10.rst", category="Figures"),
    log:
        "results/logs/figures/fig10.log",
    params:
        opts=figure_options("fig10"),
        source=POST_HASH,
    conda:
        "../envs/sphcore.yaml"
    script:
        "../scripts/fig10.py"

rule fig11:
    """Fig. 11: continuous ASM h=1/20: mu*Lap u at the first and the last step."""
    input:
        runs=lambda wc: figure_runs("fig11"),
        rc=MATPLOTLIBRC,
    output:
        pdf="results/figures/fig11.pdf",
        png=report("results/figures/fig11.png", caption="../report/fig11.rst", category="Figures"),
    log:
        "results/logs/figures/fig11.log",
    params:
        opts=figure_options("fig11"),
        source=POST_HASH,
    conda:
        "../envs/sphcore.yaml"
    script:
        "../scripts/fig11.py"

rule fig12:
    """Fig. 12: continuous ASM: |u - u*| at the stationary state, several h."""
    input:
        runs=lambda wc: figure_runs("fig12"),
        rc=MATPLOTLIBRC,
    output:
        pdf="results/figures/fig12.pdf",
        png=report("results/figures/fig12.png", caption="../report/fig12.rst", category="Figures"),
    log:
        "results/logs/figures/fig12.log",
    params:
        opts=figure_options("fig12"),
        source=POST_HASH,
    conda:
        "../envs/sphcore.yaml"
    script:
        "../scripts/fig12.py"

rule fig13:
    """Fig. 13: continuous ASM: velocity at the wall against time, eq. (32) residual slips."""
    input:
        runs=lambda wc: figure_runs("fig13"),
        rc=MATPLOTLIBRC,
    output:
        pdf="results/figures/fig13.pdf",
        png=report("results/figures/fig13.png", caption="../report/fig13.rst", category="Figures"),
    log:
        "results/logs/figures/fig13.log",
    params:
        opts=figure_options("fig13"),
        source=POST_HASH,
    conda:
        "../envs/sphcore.yaml"
    script:
        "../scripts/fig13.py"

rule fig14:
    """Fig. 14: continuous ASM: mu*Lap u at the wall against time, eq. (11) start value, gradP limit."""
    input:
        runs=lambda wc: figure_runs("fig14"),
        rc=MATPLOTLIBRC,
    output:
        pdf="results/figures/fig14.pdf",
        png=report("results/figures/fig14.png", caption="../report/fig14.rst", category="Figures"),
    log:
        "results/logs/figures/fig14.log",
    params:
        opts=figure_options("fig14"),
        source=POST_HASH,
    conda:
        "../envs/sphcore.yaml"
    script:
        "../scripts/fig14.py"

rule fig15:
    """Fig. 15: eulerian U0M h=1/15, h/dx=512/15: mu*Lap u at the first and the last step."""
    input:
        runs=lambda wc: figure_runs("fig15"),
        rc=MATPLOTLIBRC,
    output:
        pdf="results/figures/fig15.pdf",
        png=report("results/figures/fig15.png", caption="../report/fig15.rst", category="Figures"),
    log:
        "results/logs/figures/fig15.log",
    params:
        opts=figure_options("fig15"),
        source=POST_HASH,
    conda:
        "../envs/sphcore.yaml"
    script:
        "../scripts/fig15.py"

rule fig16:
    """Fig. 16: eulerian ASM: |u - u*| at the stationary state, several h."""
    input:
        runs=lambda wc: figure_runs("fig16"),
        rc=MATPLOTLIBRC,
    output:
        pdf="results/figures/fig16.pdf",
        png=report("results/figures/fig16.png", caption="../report/fig16.rst", category="Figures"),
    log:
        "results/logs/figures/fig16.log",
    params:
        opts=figure_options("fig16"),
        source=POST_HASH,
    conda:
        "../envs/sphcore.yaml"
    script:
        "../scripts/fig16.py"

rule fig17:
    """Fig. 17: eulerian (and lagrangian) U0M, ASM, TAK: slip against h with fits."""
    input:
        runs=lambda wc: figure_runs("fig17"),
        rc=MATPLOTLIBRC,
    output:
        pdf="results/figures/fig17.pdf",
        png=report("results/figures/fig17.png", caption="../report/fig17.rst", category="Figures"),
    log:
        "results/logs/figures/fig17.log",
    params:
        opts=figure_options("fig17"),
        source=POST_HASH,
    conda:
        "../envs/sphcore.yaml"
    script:
        "../scripts/fig17.py"
