# The paper's whole battery for a wall condition of one's own (docs/extensions.md, "Your own wall
# condition"): this file overrides config.yaml key by key (lists are replaced, mappings merged), so
# every run, figure, table and report of the paper is made again under results/takc2/, with the
# plug-in TAKC2 (examples/takeda_clamp2.py) beside U0M, ASM and TAK wherever it is named below.
#
#   .venv/bin/snakemake -j2 all --configfile examples/takeda_clamp2.yaml
experiment: takc2
extensions:
  TAKC2: examples/takeda_clamp2.py     # NAME: module name or .py path

# slip against h (and the stationary error, speed against error): every grid, every integrator
continuous:
  extensions: [U0M, ASM, TAK, TAKR, TAKC, ADAMI, TAKC2]
eulerian:
  extensions: [U0M, ASM, TAK, TAKR, TAKC, ADAMI, TAKC2]
lagrangian:
  extensions: [U0M, ASM, TAK, TAKR, TAKC, ADAMI, TAKC2]

figures:
  fig17:                               # slip against h with its fits, eulerian and lagrangian panels
    panels:
      - {scheme: eulerian, extensions: [U0M, ASM, TAK, TAKC, TAKC2], h: ["1/10", "1/15", "1/20", "1/30", "1/40", "1/60"],
         hdx: "512/15"}
      - {scheme: lagrangian, extensions: [U0M, ASM, TAK, TAKC, TAKC2], h: ["1/10", "1/15", "1/20", "1/30", "1/40", "1/60"],
         hdx: 2}

tables:
  laplacian_boundary:                  # its eq. (10)-(12) closed form against both schemes' wall values
    extensions: [U0M, ASM, TAK, TAKR, TAKC2]
  first_step_slip:                     # its eq. (22)-(35) first step
    extensions: [U0M, ASM, TAK, TAKC2]
  slip_fits:
    extensions: [U0M, ASM, TAK, TAKR, TAKC, ADAMI, TAKC2]
  slip_estimators:
    extensions: [U0M, ASM, TAK, TAKR, TAKC, ADAMI, TAKC2]

reports:
  stability:                           # the exact explicit-Euler limit: converges at 0.9 of it, diverges at 1.1
    cases:
      "dt0.9_eulerian_{extension}": {extension: [U0M, ASM, TAK, TAKR, TAKC, ADAMI, TAKC2]}
      "dt1.1_eulerian_{extension}": {extension: [U0M, ASM, TAK, TAKR, TAKC, ADAMI, TAKC2]}
  lagrangian_claims:                   # the sec. VII matrix: its R beside U0M's, ASM's and TAK's
    defaults: {extension: [U0M, ASM, TAK, TAKC2]}
    cases:
      "rows_{extension}_h{h}": {extension: [U0M, ASM, TAK, TAKC, TAKC2]}
  convergence_map:                     # slip and error against h and h/dx (steady solves)
    cases:
      "{extension}_h{h}_hdx{hdx}": {extension: [U0M, ASM, TAK, TAKR, TAKC, ADAMI, TAKC2]}
