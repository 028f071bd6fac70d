# A tiny configuration for tests/test_workflow.py: the whole DAG (every rule,
# every figure and table; 26 runs) in about a minute on 2 cores. Not the paper's
# parameters on purpose (gradp, mu), so that nothing downstream may assume them.
experiment: ci          # results/ci/
standalone: true        # complete in itself: config.yaml is not merged under it, on a cluster node too
extensions:             # a wall condition of one's own (docs/extensions.md), run beside the paper's
  TAKC2: examples/takeda_clamp2.py

physics:
  scene: poiseuille
  gradp: -4.0
  mu: 1.1
  rho: 1.0
  tol: 0.1
  t_max: 2.0
  kernel: gaussian

continuous:
  extensions: [U0M, ASM, TAK, TAKR, TAKC2]
  h: &h ["1/10", "1/15"]
  hdx: [6]
  integrators: [euler, steady]   # steady: not for TAK, TAKR (singular wall node); skipped

eulerian:
  extensions: [U0M, ASM, TAK, TAKR, TAKC2]
  h: *h
  hdx: [6]
  integrators: [euler]

lagrangian:
  enabled: true
  extensions: [U0M, ASM, TAK, TAKC2]
  h: ["1/10", "1/15"]
  hdx: [2]
  L1: 0.2
  model: rows

figures:
  fig06: {scheme: continuous, extension: U0M, h: "1/15", hdx: 6}
  fig07: {scheme: continuous, extension: U0M, h: *h, hdx: 6}
  fig08: {scheme: continuous, extension: U0M, h: *h, hdx: 6, zoom: [-50, 30]}
  fig09: {scheme: continuous, extension: U0M, h: *h, hdx: 6, integrators: [euler, steady]}
  fig10: {scheme: continuous, extensions: [U0M, ASM], h: *h, hdx: 6}
  fig11: {scheme: continuous, extension: ASM, h: "1/10", hdx: 6}
  fig12: {scheme: continuous, extension: ASM, h: *h, hdx: 6, integrators: [euler, steady]}
  fig13: {scheme: continuous, extension: ASM, h: *h, hdx: 6}
  fig14: {scheme: continuous, extension: ASM, h: *h, hdx: 6}
  fig15:
    panels:
      - {scheme: eulerian, extension: U0M, h: "1/15", hdx: 6}
      - {scheme: continuous, extension: U0M, h: "1/15", hdx: 6}
  fig16: {scheme: eulerian, extension: ASM, h: *h, hdx: 6, integrators: [euler, steady]}
  fig17:
    panels:
      - {scheme: eulerian, extensions: [U0M, ASM, TAK, TAKC2], h: *h, hdx: 6}
      - {scheme: lagrangian, extensions: [U0M, ASM, TAK, TAKC2], h: ["1/10", "1/15"], hdx: 2}

tables:
  laplacian_boundary:
    extensions: [U0M, ASM, TAK, TAKR, TAKC2]
    h: ["1/10", "1/20"]
    hdx_continuous: 6
    hdx_eulerian: 12
  first_step_slip:
    extensions: [U0M, ASM, TAK, TAKC2]
    hdx: {continuous: 6, eulerian: 6}
  slip_fits:
    extensions: [U0M, ASM, TAK, TAKR, TAKC2]
    hdx: {continuous: 6, eulerian: 6, lagrangian: 2}
  slip_estimators:
    extensions: [U0M, ASM, TAK]
    h: ["1/10"]
    hdx: {continuous: 6, eulerian: 6, lagrangian: 2}

reports:              # one case of each kind, tiny
  stability:
    cases:
      tak_no_bound: {scheme: eulerian, extension: TAK, h: "1/10", hdx: 12, stability_bound: false, t_max: 0.2,
                     expect: diverged}
      plug: {scheme: continuous, extension: U0M, h: "1/10", hdx: 6, scene: plug, u_plug: 0.5, expect: converged,
             measure: wall_laplacian}
      long_lagrangian: {scheme: lagrangian, extension: ASM, h: "1/10", hdx: 2, model: particles, L1: 0.2,
                        tol: 1.0e-9, t_max: 0.05, expect: t_max, measure: row_std}
      particles_jitter0.5: {scheme: lagrangian, extension: ASM, h: "1/10", hdx: 2, model: particles, L1: 0.3,
                            jitter: 0.5, seed: 1, tol: 1.0e-12, t_max: 0.05, expect: t_max}
      tak_near_wall: {scheme: lagrangian, extension: TAK, h: "1/10", hdx: 2, model: particles, L1: 0.2, gap: 1.0e-2,
                      expect: converged}
      wcsph_jitter0.5: {scheme: lagrangian, extension: ASM, h: "1/10", hdx: 2, model: wcsph, L1: 0.3, jitter: 0.5,
                        seed: 1, tol: 1.0e-12, t_max: 0.3, expect: t_max}
      wcsph_dt4x: {scheme: lagrangian, extension: ASM, h: "1/10", hdx: 2, model: wcsph, L1: 0.3, jitter: 0.1, seed: 1,
                   c_sound_factor: 200, cfl: 1.0, wall_repulsion: 0.0, tol: 1.0e-12, t_max: 0.3, expect: diverged}
      "dt0.9_eulerian_{extension}": {scheme: eulerian, extension: [ASM, TAK], h: "1/10", hdx: 6,
                                     scene: poiseuille_startup, dt_factor: 0.9, stability_estimate: spectral,
                                     c_visc: 1.0e3, c_force: 1.0e3, expect: converged}
      "dt1.1_eulerian_{extension}": {scheme: eulerian, extension: [ASM, TAK], h: "1/10", hdx: 6,
                                     scene: poiseuille_startup, dt_factor: 1.1, stability_estimate: spectral,
                                     c_visc: 1.0e3, c_force: 1.0e3, expect: diverged}
  startup:
    defaults: {scene: poiseuille_startup, snapshot_times: [0.05, 0.1]}
    cases:
      "eulerian_{extension}_h{h}": {scheme: eulerian, extension: [ASM], h: ["1/10", "1/15"], hdx: 6}
  couette:
    defaults: {scene: couette, u_top: 0.7}
    cases:
      "continuous_{extension}_h{h}": {scheme: continuous, extension: [U0M, ASM], h: ["1/10"], hdx: 6}
  tak_question:
    cases:
      "eulerian_{extension}_h{h}_hdx{hdx}": {scheme: eulerian, integrator: steady, extension: TAK, h: "1/10",
                                             hdx: [2, 6]}
      "rows_{extension}_h{h}_hdx{hdx}": {scheme: lagrangian, model: rows, extension: TAK, h: "1/10", hdx: 2,
                                         tol: 1.0e-3}
      "particles_{extension}_h{h}_hdx{hdx}": {scheme: lagrangian, model: particles, extension: TAK, h: "1/10",
                                              hdx: 2, L1: 0.2, tol: 1.0e-3}
  lagrangian_claims:   # steady and window candidates; the window from 5 to 6.5 slowest-mode times (0.46 to 0.60 s here)
    defaults: {extension: [U0M, ASM, TAK, TAKC2], h: ["1/10", "1/15"], hdx: 2}
    cases:
      "eulerian_{extension}_h{h}": {label: eulerian, scheme: eulerian, integrator: steady, hdx: "512/15"}
      "eulerianw_{extension}_h{h}": {label: eulerian_window, scheme: eulerian, hdx: "512/15", window_start: 5,
                                     t_max_modes: 6.5, tol: 1.0e-12}
      "rows_{extension}_h{h}": {label: lattice, scheme: lagrangian, model: rows, integrator: steady,
                                extension: [U0M, ASM, TAK, TAKC, TAKC2]}
      "offset{wall_offset}_{extension}_h{h}": {label: wall_offset, scheme: lagrangian, model: rows, integrator: steady,
                                               wall_offset: [-0.5, 0.25]}
      "rowsw_{extension}_h{h}": {label: lattice_window, scheme: lagrangian, model: rows, window_start: 5, t_max_modes: 6.5,
                                 tol: 1.0e-12}
      "jitter0.1_{extension}_h{h}_s{seed}": {label: jitter_0.1, scheme: lagrangian, model: particles, L1: 0.3,
                                             jitter: 0.1, seed: [0, 1], window_start: 5, t_max_modes: 6.5, tol: 1.0e-12}
      "wcsph_{extension}_h{h}": {label: wcsph, scheme: lagrangian, model: wcsph, L1: 0.1, window_start: 5,
                                 t_max_modes: 6.5, tol: 1.0e-12}
      "wcsph_relaxed0.1_{extension}_h{h}_s{seed}": {label: wcsph_relaxed_0.1, scheme: lagrangian, model: wcsph,
                                                    L1: 0.3, jitter: 0.1, start: relaxed, seed: [0, 1],
                                                    window_start: 5, t_max_modes: 6.5, tol: 1.0e-12, h: "1/10"}
  matched_distance:
    defaults: {extension: [U0M, ASM, TAK], h: ["1/10"], integrator: steady}
    cases:
      "eulerian_{extension}_h{h}": {scheme: eulerian, hdx: "512/15", label: eulerian}
      "rows_{extension}_h{h}": {scheme: lagrangian, model: rows, hdx: 2, label: lattice}
  convergence_map:
    cases:
      "{extension}_h{h}_hdx{hdx}": {scheme: eulerian, integrator: steady, extension: [ASM, TAK], h: ["1/10", "1/15"],
                                    hdx: [2, 8]}
  continuous_tak:
    cases:
      "{extension}_h{h}": {scheme: continuous, extension: [TAK, TAKR], h: "1/10", hdx: 6}

