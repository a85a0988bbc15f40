$schema: "https://json-schema.org/draft/2020-12/schema"
description: >
  Configuration of a pictune study. Every key has a description and a default; unknown keys are
  refused. Checks a schema cannot express (h divides the domain, a metric makes sense for its
  scene and reference) are made by pictune.study.config.plan before any job runs.
type: object
additionalProperties: false
properties:
  batch_size:
    description: >
      Sweep points per job. One job runs its points in one process, so imports and JIT
      compilation happen once per job; points of one (h, ppc) pair share jobs.
    type: integer
    minimum: 1
    default: 16
  limits:
    description: Limits applied to every run (PIC points and references).
    type: object
    additionalProperties: false
    default: {}
    properties:
      energy_tol:
        description: Relative change of total energy beyond which a run is declared unstable.
        type: number
        exclusiveMinimum: 0
        default: 0.05
      max_steps:
        description: Step limit of one run; exceeding it makes the run 'unstable'.
        type: integer
        minimum: 1
        default: 5000000
      max_wall_seconds:
        description: Wall-time limit of one run in seconds; exceeding it makes the run 'unstable'.
        type: number
        exclusiveMinimum: 0
        default: 900
  metric_options:
    description: Detector settings shared by every scene (a scene's own metric_options override them).
    $ref: "#/$defs/metric_options"
    default: {}
  scenes:
    description: >
      The scenes of the study, by name (letters, digits, '_' and '-': the name becomes a folder
      under results/ and reports/).
    type: object
    minProperties: 1
    default: {}
    propertyNames:
      pattern: "^[A-Za-z0-9_-]+$"
    additionalProperties:
      $ref: "#/$defs/scene"
required: [scenes]

$defs:
  metric_options:
    type: object
    additionalProperties: false
    properties:
      front_fraction:
        description: Front detector level, as a fraction of the peak of r^k |P - P_amb|.
        type: number
        exclusiveMinimum: 0
        exclusiveMaximum: 1
        default: 0.1
      fit_min_radius:
        description: Front-speed fit uses snapshots whose front is beyond this fraction of the domain.
        type: number
        minimum: 0
        maximum: 1
        default: 0.3
      fit_max_radius:
        description: Front-speed fit uses snapshots whose front is within this fraction of the domain.
        type: number
        minimum: 0
        maximum: 1
        default: 0.85
      core_radius:
        description: Radius (fraction of the domain) of the core whose mean gives the central density and temperature.
        type: number
        exclusiveMinimum: 0
        maximum: 1
        default: 0.05
      grid_points:
        description: Points of the common uniform grid on which profile L1 errors are taken.
        type: integer
        minimum: 10
        default: 400
      shock_from:
        description: Shock-radius errors are taken over snapshots from this time on (the shock must have formed).
        type: number
        minimum: 0
        default: 0.0
  scene:
    type: object
    additionalProperties: false
    required: [problem, reference, metrics, sweep]
    properties:
      enabled:
        description: A disabled scene adds nothing to the DAG.
        type: boolean
        default: true
      problem:
        description: The package scene this study scene is built on.
        type: string
        enum: [paper, acoustic, stiff, sod, sedov]
        default: paper
      overrides:
        description: Scene parameters changed from the package defaults (e.g. A, r_h, t_end, gamma).
        type: object
        default: {}
        additionalProperties:
          type: number
      snapshots:
        description: Explicit snapshot times (each in [0, t_end]); t = 0 and t_end are always added. Overrides snapshot_dt.
        type: array
        items: {type: number, minimum: 0}
        default: []
      snapshot_dt:
        description: Interval of the stored snapshots when a metric reads a time series (otherwise only t = 0 and t_end are stored).
        type: number
        exclusiveMinimum: 0
        default: 0.01
      reference:
        description: >
          What the PIC runs are judged against: a Lagrangian run (method lagrangian, with its
          cells and scheme options) or the scene's exact solution (method exact), which exists for
          the acoustic, sod and sedov problems.
        type: object
        additionalProperties: false
        default: {}
        properties:
          method: {description: "'lagrangian' (run it), 'exact' (the exact solution) or 'file' (a Lagrangian result file given by path).", type: string, enum: [lagrangian, exact, file], default: lagrangian}
          path: {description: "With method 'file': a pictune result file inside the project, e.g. from an independent solver converted to pictune's format.", type: string, default: ""}
          cells: {description: Zones of the Lagrangian mesh., type: integer, minimum: 2, default: 2000}
          viscosity: {description: "'vnr' (von Neumann-Richtmyer) or 'none' (the paper's dissipationless scheme).", type: string, enum: [vnr, none], default: vnr}
          c_quad: {description: Quadratic viscosity coefficient., type: number, minimum: 0, default: 1.0}
          c_lin: {description: Linear viscosity coefficient., type: number, minimum: 0, default: 0.1}
          cfl: {description: Courant number of the adaptive step., type: number, exclusiveMinimum: 0, maximum: 1, default: 0.4}
      metrics:
        description: >
          Metrics of this scene: shock_radius, front_speed, cavity, profiles, density_jump.
          Conservation (mass_err, energy_err) is always measured.
        type: array
        minItems: 1
        items:
          type: string
          enum: [shock_radius, front_speed, cavity, profiles, density_jump]
        default: [front_speed]
      metric_options:
        description: Detector settings of this scene, overriding the shared ones.
        $ref: "#/$defs/metric_options"
        default: {}
      boundary:
        description: >
          Locate tau_max, the largest stable tau, by bisection for every (h, ppc) of the sweep
          (results/{scene}/boundary.csv), draw it on the maps and measure error against tau / tau_max.
        type: object
        additionalProperties: false
        default: {}
        properties:
          enabled: {description: Locate the boundary., type: boolean, default: false}
          tolerance: {description: Relative width of the final bracket (tau_unstable / tau_max - 1)., type: number, exclusiveMinimum: 0, maximum: 1, default: 0.02}
      tuning:
        description: Recommend parameters from the metrics (results/{scene}/tuning.csv).
        type: object
        additionalProperties: false
        default: {}
        properties:
          enabled: {description: Build the tuning table., type: boolean, default: false}
          combine:
            description: Error columns whose root mean square is the combined error (empty = all of the scene's).
            type: array
            items: {type: string}
            default: []
          budget_metric: {description: Error column the budgets apply to., type: string, default: shock_radius_err}
          budgets:
            description: Error budgets; for each, the cheapest run that meets it.
            type: array
            items: {type: number, exclusiveMinimum: 0}
            default: [0.05, 0.02, 0.01]
      paper_figures:
        description: Draw the paper's Fig. 1, Fig. 2 and the radius time series (needs a Lagrangian reference and tuning).
        type: boolean
        default: false
      sweep:
        description: The PIC sweep, the product of h, (tau or sigma) and ppc.
        type: object
        additionalProperties: false
        required: [h, ppc]
        default: {}
        properties:
          h:
            description: Cell sizes; each must divide the domain length.
            type: array
            minItems: 1
            items: {type: number, exclusiveMinimum: 0}
            default: [0.01]
          tau:
            description: Time steps (give tau or sigma, not both).
            type: [array, "null"]
            minItems: 1
            items: {type: number, exclusiveMinimum: 0}
            default: null
          sigma:
            description: Courant numbers sigma = c0 tau / h, with c0 the ambient sound speed (give tau or sigma, not both).
            type: [array, "null"]
            minItems: 1
            items: {type: number, exclusiveMinimum: 0}
            default: null
          ppc:
            description: Particles per cell.
            type: array
            minItems: 1
            items: {type: integer, minimum: 1}
            default: [8]
          pic:
            description: Other PIC parameters fixed for the whole sweep (jitter, seed, gradient).
            type: object
            default: {}
