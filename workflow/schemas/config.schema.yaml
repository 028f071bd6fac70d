$schema: "https://json-schema.org/draft/2020-12/schema"
description: >
  The pipeline's config.yaml (SPEC section 10). Validated by
  workflow/rules/common.smk before any job runs; optional keys get the
  defaults given here. Ranges that depend on several keys (1/dx = round(hdx/h)
  >= 8 cells, the kernel support 3h inside the channel, ...) are checked
  afterwards run by run with sphcore.RunParams.

$defs:
  positive:
    description: "a number > 0, or a fraction like 1/20"
    anyOf:
      - {type: number, exclusiveMinimum: 0}
      - {type: string, pattern: '^\s*[0-9]+(\.[0-9]*)?([eE][-+]?[0-9]+)?\s*(/\s*[0-9]*[1-9][0-9]*(\.[0-9]*)?\s*)?$'}
  h:
    description: "a smoothing length 0 < h < 0.5 (m), as a number or a fraction like 1/20"
    anyOf:
      - {type: number, exclusiveMinimum: 0, exclusiveMaximum: 0.5}
      - {type: string, pattern: '^\s*[0-9]+(\.[0-9]*)?([eE][-+]?[0-9]+)?\s*(/\s*[0-9]*[1-9][0-9]*(\.[0-9]*)?\s*)?$'}
  h_list:
    type: array
    minItems: 1
    items: {$ref: "#/$defs/h"}
  hdx:
    description: "a ratio h/dx >= 1, as a number or a fraction like 512/15"
    anyOf:
      - {type: number, minimum: 1}
      - {type: string, pattern: '^\s*[0-9]+(\.[0-9]*)?([eE][-+]?[0-9]+)?\s*(/\s*[0-9]*[1-9][0-9]*(\.[0-9]*)?\s*)?$'}
  hdx_list:
    type: array
    minItems: 1
    items: {$ref: "#/$defs/hdx"}
  extension:
    description: "a boundary extension"
    enum: [U0M, ASM, TAK, TAKR, TAKC, ADAMI]
  extension_list:
    type: array
    minItems: 1
    uniqueItems: true
    items: {$ref: "#/$defs/extension"}
  scheme:
    enum: [continuous, eulerian, lagrangian]
  integrator:
    enum: [euler, steady, implicit, leapfrog]
  threads:
    type: integer
    minimum: 1
  grid:
    description: "the sweep grid of one scheme"
    type: object
    additionalProperties: false
    required: [extensions, h, hdx]
    properties:
      enabled: {type: boolean, default: true, description: "false: no runs of this scheme"}
      extensions: {$ref: "#/$defs/extension_list"}
      h: {$ref: "#/$defs/h_list"}
      hdx: {$ref: "#/$defs/hdx_list"}
      integrators:
        type: array
        minItems: 1
        uniqueItems: true
        items: {$ref: "#/$defs/integrator"}
      threads: {$ref: "#/$defs/threads"}
      L1: {$ref: "#/$defs/positive", default: 1.0, description: "strip length along x1 (m), lagrangian"}
      model: {enum: [particles, rows], default: particles, description: "lagrangian solver"}
  one_run_figure:
    type: object
    additionalProperties: false
    required: [scheme, extension, h, hdx]
    properties:
      scheme: {$ref: "#/$defs/scheme"}
      extension: {$ref: "#/$defs/extension"}
      h: {$ref: "#/$defs/h"}
      hdx: {$ref: "#/$defs/hdx"}
      integrator: {$ref: "#/$defs/integrator"}
  h_sweep_figure:
    type: object
    additionalProperties: false
    required: [scheme, extension, h, hdx]
    properties:
      scheme: {$ref: "#/$defs/scheme"}
      extension: {$ref: "#/$defs/extension"}
      h: {$ref: "#/$defs/h_list"}
      hdx: {$ref: "#/$defs/hdx"}
      integrator: {$ref: "#/$defs/integrator"}
      t_max_plot: {$ref: "#/$defs/positive"}
  error_figure:
    type: object
    additionalProperties: false
    required: [scheme, extension, h, hdx]
    properties:
      scheme: {$ref: "#/$defs/scheme"}
      extension: {$ref: "#/$defs/extension"}
      h: {$ref: "#/$defs/h_list"}
      hdx: {$ref: "#/$defs/hdx"}
      integrator: {$ref: "#/$defs/integrator"}
  slip_panel:
    type: object
    additionalProperties: false
    required: [scheme, extensions, h, hdx]
    properties:
      scheme: {$ref: "#/$defs/scheme"}
      extensions: {$ref: "#/$defs/extension_list"}
      h: {$ref: "#/$defs/h_list"}
      hdx: {$ref: "#/$defs/hdx"}
      integrator: {$ref: "#/$defs/integrator"}
      title: {type: string}
  hdx_per_scheme:
    type: object
    additionalProperties: false
    minProperties: 1
    properties:
      continuous: {$ref: "#/$defs/hdx"}
      eulerian: {$ref: "#/$defs/hdx"}
      lagrangian: {$ref: "#/$defs/hdx"}

  scene_report:
    type: object
    required: [runs]
    properties:
      runs:
        type: array
        minItems: 1
        items:
          type: object
          additionalProperties: false
          required: [scheme, extensions, h, hdx]
          properties:
            scheme: {$ref: "#/$defs/scheme"}
            extensions: {$ref: "#/$defs/extension_list"}
            h: {$ref: "#/$defs/h_list"}
            hdx: {$ref: "#/$defs/hdx"}
            options: {type: object}

type: object
additionalProperties: false
required: [physics, continuous, eulerian, lagrangian, figures, tables]
properties:
  physics:
    type: object
    additionalProperties: false
    required: [gradp, mu, rho, tol, t_max, kernel]
    properties:
      scene: {enum: [poiseuille, poiseuille_startup, couette, plug], default: poiseuille}
      gradp: {type: number, description: "pressure gradient (Pa/m)"}
      mu: {type: number, exclusiveMinimum: 0, description: "dynamic viscosity (Pa s)"}
      rho: {type: number, exclusiveMinimum: 0, description: "density (kg/m^3)"}
      tol: {type: number, exclusiveMinimum: 0, description: "eq. (18) stopping tolerance (Pa/m)"}
      t_max: {type: number, exclusiveMinimum: 0, description: "end time (s)"}
      kernel: {enum: [gaussian]}
      support: {type: number, exclusiveMinimum: 1, default: 3.0}
      kernel_dim: {enum: [1, 2, 3], default: 2}
      c_visc: {type: number, exclusiveMinimum: 0, default: 0.125}
      c_force: {type: number, exclusiveMinimum: 0, default: 0.25}
      dt_factor: {type: number, exclusiveMinimum: 0, default: 0.9}
      u_top: {type: number, default: 1.0}
  continuous:
    allOf: [{$ref: "#/$defs/grid"}]
    properties:
      integrators: {default: [euler]}
      threads: {default: 1}
  eulerian:
    allOf: [{$ref: "#/$defs/grid"}]
    properties:
      integrators: {default: [euler]}
      threads: {default: 1}
  lagrangian:
    allOf: [{$ref: "#/$defs/grid"}]
    required: [enabled]
    properties:
      integrators: {default: [leapfrog]}
      threads: {default: 2}
  figures:
    type: object
    additionalProperties: false
    required: [fig06, fig07, fig08, fig09, fig10, fig11, fig12, fig13, fig14, fig15, fig16, fig17]
    properties:
      fig06: {$ref: "#/$defs/one_run_figure"}
      fig07: {$ref: "#/$defs/h_sweep_figure"}
      fig08: {$ref: "#/$defs/h_sweep_figure"}
      fig09: {$ref: "#/$defs/error_figure"}
      fig10:
        allOf: [{$ref: "#/$defs/slip_panel"}]
      fig11: {$ref: "#/$defs/one_run_figure"}
      fig12: {$ref: "#/$defs/error_figure"}
      fig13: {$ref: "#/$defs/h_sweep_figure"}
      fig14: {$ref: "#/$defs/h_sweep_figure"}
      fig15: {$ref: "#/$defs/one_run_figure"}
      fig16: {$ref: "#/$defs/error_figure"}
      fig17:
        type: object
        additionalProperties: false
        required: [panels]
        properties:
          panels:
            type: array
            minItems: 1
            items: {$ref: "#/$defs/slip_panel"}
  tables:
    type: object
    additionalProperties: false
    required: [laplacian_boundary, first_step_slip, slip_fits]
    properties:
      laplacian_boundary:
        type: object
        additionalProperties: false
        required: [extensions, h]
        properties:
          extensions: {$ref: "#/$defs/extension_list"}
          powers:
            type: array
            minItems: 1
            items: {enum: [1, 2, 3]}
            default: [1, 2, 3]
          h: {$ref: "#/$defs/h_list"}
          hdx_continuous: {$ref: "#/$defs/hdx", default: 20}
          hdx_eulerian: {$ref: "#/$defs/hdx", default: "512/15"}
      first_step_slip:
        type: object
        additionalProperties: false
        required: [extensions, hdx]
        properties:
          extensions: {$ref: "#/$defs/extension_list"}
          hdx: {$ref: "#/$defs/hdx_per_scheme"}
      slip_fits:
        type: object
        additionalProperties: false
        required: [extensions, hdx]
        properties:
          extensions: {$ref: "#/$defs/extension_list"}
          hdx: {$ref: "#/$defs/hdx_per_scheme"}
  reports:
    description: "issue 5 reports; each case's options are checked against sphcore.RunParams"
    type: object
    additionalProperties: false
    required: [stability, startup, couette, tak_question]
    properties:
      stability:
        type: object
        additionalProperties: false
        required: [cases, dt_limit]
        properties:
          cases:
            type: object
            additionalProperties:
              type: object
              required: [scheme, extension, h, hdx, expect]
              properties:
                scheme: {$ref: "#/$defs/scheme"}
                extension: {$ref: "#/$defs/extension"}
                h: {$ref: "#/$defs/h"}
                hdx: {$ref: "#/$defs/hdx"}
                expect: {enum: [converged, t_max, diverged, first_step_only]}
                measure: {enum: [none, wall_laplacian, row_std], default: none}
          dt_limit:
            type: object
            required: [scheme, extensions, h, hdx]
            properties:
              scheme: {enum: [continuous, eulerian]}
              extensions: {$ref: "#/$defs/extension_list"}
              h: {$ref: "#/$defs/h"}
              hdx: {$ref: "#/$defs/hdx"}
      startup: {$ref: "#/$defs/scene_report"}
      couette: {$ref: "#/$defs/scene_report"}
      tak_question:
        type: object
        additionalProperties: false
        required: [extensions, h, eulerian_hdx, lagrangian_hdx, particles_h, particles_L1, tol]
        properties:
          extensions: {$ref: "#/$defs/extension_list"}
          h: {$ref: "#/$defs/h_list"}
          eulerian_hdx: {$ref: "#/$defs/hdx_list"}
          lagrangian_hdx: {$ref: "#/$defs/hdx_list"}
          particles_h: {$ref: "#/$defs/h_list"}
          particles_L1: {$ref: "#/$defs/positive"}
          tol: {$ref: "#/$defs/positive"}
