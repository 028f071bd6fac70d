$schema: "https://json-schema.org/draft/2020-12/schema"
description: >
  The pipeline's config.yaml (docs/pipeline.md). sphcore.pipeline validates it
  before any job runs, fills in the defaults given here, and then builds every
  run through sphcore.RunParams, which checks what depends on several keys
  (1/dx = round(hdx/h) >= 8 cells, the kernel support inside the channel, ...).
  The choices of scheme, extension, integrator, model and scene (the empty
  enums below) are filled in from sphcore's registries.

$defs:
  number_text:
    type: string
    pattern: '^\s*-?[0-9]+(\.[0-9]*)?([eE][-+]?[0-9]+)?\s*(/\s*[0-9]*[1-9][0-9]*(\.[0-9]*)?\s*)?$'
  real:
    description: "a number, or a fraction like -49/5"
    anyOf:
      - {type: number}
      - {$ref: "#/$defs/number_text"}
  support:
    description: "a kernel support > 1 (in units of h), as a number or a fraction like 7/2"
    anyOf:
      - {type: number, exclusiveMinimum: 1}
      - {$ref: "#/$defs/number_text"}
  positive:
    description: "a number > 0, or a fraction like 1/20"
    anyOf:
      - {type: number, exclusiveMinimum: 0}
      - {$ref: "#/$defs/number_text"}
  h:
    description: "a smoothing length 0 < h < 0.5 (m), as a number or a fraction like 1/20"
    anyOf:
      - {type: number, exclusiveMinimum: 0, exclusiveMaximum: 0.5}
      - {$ref: "#/$defs/number_text"}
  h_list:
    type: array
    minItems: 1
    items: {$ref: "#/$defs/h"}
  hdx:
    description: "a ratio h/dx >= 1, as a number or a fraction like 512/15"
    anyOf:
      - {type: number, minimum: 1}
      - {$ref: "#/$defs/number_text"}
  hdx_list:
    type: array
    minItems: 1
    items: {$ref: "#/$defs/hdx"}
  extension: {description: "a boundary extension", enum: []}
  extension_list:
    type: array
    minItems: 1
    uniqueItems: true
    items: {$ref: "#/$defs/extension"}
  scheme: {enum: []}
  integrator: {enum: []}
  model: {enum: []}
  scene: {enum: []}
  threads: {type: integer, minimum: 1}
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
      threads: {$ref: "#/$defs/threads", default: 1}
      L1: {$ref: "#/$defs/positive", description: "strip length along x1 (m), lagrangian"}
      model: {$ref: "#/$defs/model", description: "lagrangian model"}
  figure:
    description: "the runs a figure draws (a sweep: list values are every combination) and its plot options"
    type: object
    additionalProperties: false
    required: [scheme, h, hdx]
    properties:
      scheme: {$ref: "#/$defs/scheme"}
      extension: {$ref: "#/$defs/extension"}
      extensions: {$ref: "#/$defs/extension_list"}
      h:
        anyOf: [{$ref: "#/$defs/h"}, {$ref: "#/$defs/h_list"}]
      hdx: {$ref: "#/$defs/hdx"}
      integrator: {$ref: "#/$defs/integrator"}
      integrators:
        type: array
        minItems: 1
        items: {$ref: "#/$defs/integrator"}
      t_max_plot: {$ref: "#/$defs/positive", description: "the paper's time range of a wall-series figure (s)"}
      zoom:
        description: "the paper's axis of a wall-Laplacian panel (Pa/m): [low, high]"
        type: array
        minItems: 2
        maxItems: 2
        items: {type: number}
      title: {type: string}
  hdx_per_scheme:
    type: object
    additionalProperties: false
    minProperties: 1
    properties:
      continuous: {anyOf: [{$ref: "#/$defs/hdx"}, {$ref: "#/$defs/hdx_list"}]}
      eulerian: {anyOf: [{$ref: "#/$defs/hdx"}, {$ref: "#/$defs/hdx_list"}]}
      lagrangian: {anyOf: [{$ref: "#/$defs/hdx"}, {$ref: "#/$defs/hdx_list"}]}
  grid_table:
    type: object
    additionalProperties: false
    required: [extensions, hdx]
    properties:
      extensions: {$ref: "#/$defs/extension_list"}
      hdx: {$ref: "#/$defs/hdx_per_scheme"}
      h: {$ref: "#/$defs/h_list", description: "the h to use (default: the grid's)"}
  case:
    description: "a sweep of run options (a list stands for each of its values), with the case's metadata"
    type: object
    properties:
      expect: {enum: [converged, t_max, diverged, first_step_only],
               description: "the outcome the case must have: converged, t_max, diverged or first_step_only"}
      measure: {enum: [none, wall_laplacian, row_std], default: none}
      label: {type: string, description: "what the case stands for in its report"}
      t_max_modes: {$ref: "#/$defs/positive",
                    description: "the run's end in slowest-mode time constants 1/(pi^2 nu), instead of t_max (s)"}
      stability_bound: {type: boolean, description: "false: leave the operator bound out (true or false, not text)"}
      kernel_dim: {type: integer, enum: [1, 2, 3]}
  report:
    description: >
      report cases: {name pattern: a sweep of run options}, run files
      results/{experiment}/runs/cases/{report}/{name}_{key}.nc; a name holds letters, digits,
      '_', '-' and '.' and {field} placeholders of the run options the case sets
    type: object
    additionalProperties: false
    required: [cases]
    properties:
      defaults:
        type: object
        description: "run options of every case of the report"
        properties:
          stability_bound: {type: boolean}
      options: {type: object, description: "options of the report's table and figure"}
      on_demand: {type: boolean, default: false, description: "true: not made by `snakemake all`, by its own rule only"}
      cases:
        type: object
        minProperties: 1
        additionalProperties: {$ref: "#/$defs/case"}
  case_list:
    description: "a report that is a list of independent cases, each with the outcome it expects"
    allOf:
      - {$ref: "#/$defs/report"}
      - properties:
          cases:
            additionalProperties:
              required: [expect]
              properties:
                expect: {description: "the outcome the case must have: converged, t_max, diverged or first_step_only"}
  figure_entry:
    anyOf:
      - {$ref: "#/$defs/figure"}
      - type: object
        additionalProperties: false
        required: [panels]
        properties:
          panels: {type: array, minItems: 1, items: {$ref: "#/$defs/figure"}}

type: object
additionalProperties: false
required: [experiment, physics, continuous, eulerian, lagrangian, figures, tables]
properties:
  standalone:
    type: boolean
    default: false
    description: >-
      true: the config is complete in itself, and config.yaml is not merged under it (what
      --replace-workflow-config does; a cluster's job steps are not given that flag, so a config
      run that way says it here)
  extensions:
    type: object
    default: {}
    description: >-
      wall conditions of one's own (plug-ins, docs/extensions.md): NAME: the module defining
      EXTENSION = sphcore.Extension(name=NAME, ...), a dotted module name on sys.path or a .py
      path (relative to the working directory, else to the workflow's folder); every sweep,
      figure, table and report may then name NAME
    propertyNames: {pattern: '^[A-Za-z_][A-Za-z0-9_]*$'}
    additionalProperties: {type: string, minLength: 1}
  experiment:
    type: string
    pattern: '^[A-Za-z0-9][A-Za-z0-9_.-]*$'
    description: >-
      a name of letters, digits, '_', '-' and '.', starting with a letter or a digit: every run
      and product of the config goes to results/NAME
  physics:
    type: object
    additionalProperties: false
    required: [gradp, mu, rho, tol, t_max, kernel]
    properties:
      scene: {$ref: "#/$defs/scene", default: poiseuille}
      gradp: {$ref: "#/$defs/real", description: "pressure gradient (Pa/m)"}
      mu: {$ref: "#/$defs/positive", description: "dynamic viscosity (Pa s)"}
      rho: {$ref: "#/$defs/positive", description: "density (kg/m^3)"}
      tol: {$ref: "#/$defs/positive", description: "eq. (18) stopping tolerance (Pa/m)"}
      t_max: {$ref: "#/$defs/positive", description: "end time (s)"}
      kernel: {enum: [gaussian]}
      support: {$ref: "#/$defs/support", default: 3.0}
      kernel_dim: {type: integer, enum: [1, 2, 3], default: 2}
      c_visc: {$ref: "#/$defs/positive", default: 0.125}
      c_force: {$ref: "#/$defs/positive", default: 0.25}
      dt_factor: {$ref: "#/$defs/positive", default: 0.9}
      u_top: {$ref: "#/$defs/real", default: 1.0}
  continuous: {$ref: "#/$defs/grid"}
  eulerian: {$ref: "#/$defs/grid"}
  lagrangian: {$ref: "#/$defs/grid"}
  figures:               # the paper's figures that sphcore.plots.FIGURES draws
    type: object
    additionalProperties: false
    properties:
      fig06: {$ref: "#/$defs/figure_entry"}
      fig07: {$ref: "#/$defs/figure_entry"}
      fig08: {$ref: "#/$defs/figure_entry"}
      fig09: {$ref: "#/$defs/figure_entry"}
      fig10: {$ref: "#/$defs/figure_entry"}
      fig11: {$ref: "#/$defs/figure_entry"}
      fig12: {$ref: "#/$defs/figure_entry"}
      fig13: {$ref: "#/$defs/figure_entry"}
      fig14: {$ref: "#/$defs/figure_entry"}
      fig15: {$ref: "#/$defs/figure_entry"}
      fig16: {$ref: "#/$defs/figure_entry"}
      fig17: {$ref: "#/$defs/figure_entry"}
  tables:
    type: object
    additionalProperties: false
    required: [laplacian_boundary, first_step_slip, slip_fits, slip_estimators]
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
      first_step_slip: {$ref: "#/$defs/grid_table"}
      slip_fits: {$ref: "#/$defs/grid_table"}
      slip_estimators: {$ref: "#/$defs/grid_table"}
  reports:               # the reports of sphcore.products (speed_vs_error is always made, from the grids)
    type: object
    additionalProperties: false
    properties:
      stability: {$ref: "#/$defs/case_list"}
      startup: {$ref: "#/$defs/report"}
      couette: {$ref: "#/$defs/report"}
      tak_question: {$ref: "#/$defs/report"}
      lagrangian_claims: {$ref: "#/$defs/report"}
      lagrangian_claims_full: {$ref: "#/$defs/report"}
      matched_distance: {$ref: "#/$defs/report"}
      convergence_map: {$ref: "#/$defs/report"}
      continuous_tak: {$ref: "#/$defs/report"}
