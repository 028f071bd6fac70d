# A tiny configuration for tests/test_workflow.py: the whole DAG (every rule,
# every figure and table; 26 runs) in about a minute on 2 cores. Not the paper's
# parameters on purpose (gradp, mu), so that nothing downstream may assume them.
physics:
  scene: poiseuille
  gradp: -4.0
  mu: 1.1
  rho: 1.0
  tol: 0.1
  t_max: 2.0
  kernel: gaussian

continuous:
  extensions: [U0M, ASM, TAK, TAKR]
  h: &h ["1/10", "1/15"]
  hdx: [6]
  integrators: [euler, steady]   # steady: not for TAK, TAKR (singular wall node); skipped

eulerian:
  extensions: [U0M, ASM, TAK, TAKR]
  h: *h
  hdx: [6]
  integrators: [euler]

lagrangian:
  enabled: true
  extensions: [U0M, ASM, TAK]
  h: ["1/10", "1/15"]
  hdx: [2]
  L1: 0.2
  threads: 2

figures:
  fig06: {scheme: continuous, extension: U0M, h: "1/15", hdx: 6}
  fig07: {scheme: continuous, extension: U0M, h: *h, hdx: 6}
  fig08: {scheme: continuous, extension: U0M, h: *h, hdx: 6}
  fig09: {scheme: continuous, extension: U0M, h: *h, hdx: 6}
  fig10: {scheme: continuous, extensions: [U0M, ASM], h: *h, hdx: 6}
  fig11: {scheme: continuous, extension: ASM, h: "1/10", hdx: 6}
  fig12: {scheme: continuous, extension: ASM, h: *h, hdx: 6}
  fig13: {scheme: continuous, extension: ASM, h: *h, hdx: 6}
  fig14: {scheme: continuous, extension: ASM, h: *h, hdx: 6}
  fig15: {scheme: eulerian, extension: U0M, h: "1/15", hdx: 6}
  fig16: {scheme: eulerian, extension: ASM, h: *h, hdx: 6}
  fig17:
    panels:
      - {scheme: eulerian, extensions: [U0M, ASM, TAK], h: *h, hdx: 6}
      - {scheme: lagrangian, extensions: [U0M, ASM, TAK], h: ["1/10", "1/15"], hdx: 2}

tables:
  laplacian_boundary:
    extensions: [U0M, ASM, TAK, TAKR]
    h: ["1/10", "1/20"]
    hdx_continuous: 6
    hdx_eulerian: 12
  first_step_slip:
    extensions: [U0M, ASM, TAK]
    hdx: {continuous: 6, eulerian: 6}
  slip_fits:
    extensions: [U0M, ASM, TAK, TAKR]
    hdx: {continuous: 6, eulerian: 6, lagrangian: 2}
