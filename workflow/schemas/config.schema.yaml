$schema: "https://json-schema.org/draft/2020-12/schema"
description: >
  Configuration of a pictune study. Every key has a description. The required keys (`scenes`; a
  scene's `problem` and `sweep`; a sweep's `h`, `ppc`, and `tau` or `sigma`) must be given and have
  no default. Every other key has its default here, but for those whose default depends on
  something else: a variant's and a sweep's `pic:` solver options (the solver's own,
  pictune.params.PIC, for the options a variant does not name), a scene's `reference` and
  `metrics` (the problem's, as their descriptions say), `carry_over` (none: no carry-over table)
  and `metric_options.front_level` ('own', not filled in, so that a scene without it keeps its
  fingerprint). tests/test_workflow.py checks this. Unknown keys are refused.
  Checks a schema cannot express (h divides the domain, a metric makes sense for its
  scene and reference) are made by pictune.study.plan.plan before any job runs.
type: object
additionalProperties: false
properties:
  batch_seconds:
    description: >
      Expected seconds of one sweep job (sweep_batch): the points of a variant, coarse h first,
      are grouped so that each job is expected to take about this long (the expected cost of a
      run: pictune.study.resources.expected_seconds). One job runs its points in one process, so
      start-up, imports and kernel loading are paid once per job; a point expected to take longer
      gets a job of its own. Bisection jobs (boundary_batch) group a variant's (h, ppc) pairs the
      same way (pictune.study.resources.expected_bisection_seconds). Smaller: more jobs to spread
      over cores or a cluster; larger: less fixed cost.
    type: number
    exclusiveMinimum: 0
    default: 10
  batch_size:
    description: >
      At most this many sweep points per job, and bisections per bisection job, whatever their
      cost (batch_seconds groups them).
    type: integer
    minimum: 1
    default: 200
  figure_formats:
    description: >
      The files each figure is written as: PNG (always: the report shows it) and, when listed,
      PDF (vector, for papers). A format not asked for is not drawn.
    type: array
    items: {type: string, enum: [png, pdf]}
    uniqueItems: true
    contains: {const: png}
    default: [png, pdf]
  limits:
    description: >
      Limits applied to every run (PIC points and references): energy_tol, max_steps,
      max_wall_seconds. Their descriptions, defaults and ranges come from pictune.params.LIMITS
      (filled in by pictune.study.schema when the schema is loaded).
    type: object
    additionalProperties: false
    default: {}
    properties: {}
  variants:
    description: >
      The PIC variants of the study, by name (letters, digits, '_' and '-'): each a set of PIC
      options, any of pictune.params.PIC but the sweep's axes and the limits (the list, their
      descriptions and ranges are filled in from there: pictune.study.variants.VARIANT_OPTIONS).
      'pic', the paper's method with no options, is always a variant. A scene sweeps the variants its sweep.variants names (default: all of them).
    type: object
    default: {}
    propertyNames:
      pattern: "^[A-Za-z0-9_-]+$"
    additionalProperties:
      type: object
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
      front_level:
        description: >
          Whose peak the front detector's front_fraction is taken of: 'own' (each snapshot's own,
          the default, and what every measured table used) or 'reference' (the Lagrangian
          reference's peak at the same time, so that a run whose shock overshoots the reference's
          peak is measured at the reference's level; docs/findings.md, "The front speed at t = 0.1").
          Not filled in when absent (absent is 'own'), so that a scene without it keeps its
          fingerprint.
        type: string
        enum: [own, reference]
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
      also_at:
        description: >
          Earlier snapshot times (each a snapshot of the scene, before its end time) at which the
          quantities of agreement in detail and the noise are measured again, on the same runs up to
          that time against the reference up to that time: the columns <quantity>_err_at_t<t> and
          noisy_at_t<t> of the metrics table (the point written p, e.g. front_speed_err_at_t0p1).
          With tuning, a run agrees in detail only if it agrees at every one of these times too
          (1-D scenes).
        type: array
        items: {type: number, exclusiveMinimum: 0}
        default: []
      noise_threshold:
        description: >
          A stable run is noisy (column noisy) when its velocity_noise or density_noise, the RMS
          grid-scale noise inside the reference's cavity radius in acoustic units (v / c, delta
          rho / rho), exceeds this. The default 0.015 is where grid-scale noise becomes visible in
          plots of the cavity: above every smooth run of the studies (at most 0.013) and below
          every run at the stability boundary (at least 0.029); the measurements are in
          docs/metrics.md.
        type: number
        exclusiveMinimum: 0
        default: 0.015
  scene:
    type: object
    additionalProperties: false
    required: [problem, sweep]
    properties:
      enabled:
        description: A disabled scene adds nothing to the DAG.
        type: boolean
        default: true
      problem:
        description: >
          The problem this study scene is built on: a package scene (pictune scenes lists them).
          The valid names come from the problem registry, pictune.problems.
        type: string
      grid:
        description: >
          The grid every run of this scene (every variant, every bisection probe) is solved on:
          '1d' (the problem's own geometry, spherical or planar), 'rz' (the axisymmetric (r, z)
          grid on [0, L]^2) or 'xyz' (the 3-D Cartesian octant [0, L]^3); pictune.multid. On
          'rz' and 'xyz' each ppc of the sweep must be s^2 (1, 4, 9, 16, ...) or s^3 (1, 8, 27,
          ...), the problem's initial state must be point-wise (not sedov), the variants may set
          only what the multi-D solver extends (pictune.params.MULTID), and paper_figures must be
          false. A run is judged on its angle-averaged radial profile and along each ray
          (pictune.views) against the scene's 1-D reference; its metrics row adds ray_<ray>_<column>
          and anisotropy_<radius> columns. The grid is set here only, not in a variant or a
          sweep's pic. The valid values come from pictune.params.PIC.
        type: string
        default: 1d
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
          cells and scheme options), the problem's exact solution (method exact, where the problem
          registry has one), or a Lagrangian result file (method file). Without this key: the exact
          solution where there is one, else a Lagrangian run. The scheme options' descriptions and
          defaults come from pictune.params.LAGRANGIAN.
        type: object
        additionalProperties: false
        properties:
          method: {description: "'lagrangian' (run it), 'exact' (the exact solution) or 'file' (a Lagrangian result file given by path).", type: string, enum: [lagrangian, exact, file], default: lagrangian}
          path: {description: "With method 'file': a pictune result file inside the project, e.g. from an independent solver converted to pictune's format.", type: string, default: ""}
          cells: {description: Zones of the Lagrangian mesh (the study's default; the solver has none)., type: integer, minimum: 2, default: 2000}
      metrics:
        description: >
          Metrics of this scene (the names are those of pictune.problems.METRICS: shock_radius,
          front_speed, cavity, profiles, density_jump, noise). Without this key: the problem's default
          metrics from the registry. Conservation (mass_err, energy_err) is always measured.
        type: array
        minItems: 1
        items:
          type: string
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
            description: >
              Error columns whose root mean square is the combined error (empty = all of the
              scene's error columns: the metrics' relative errors, including central density,
              temperature and entropy, the L1 errors, and velocity_noise and density_noise, which
              enter as they stand, already relative).
            type: array
            items: {type: string}
            default: []
          budget_metric: {description: Error column the budgets apply to., type: string, default: shock_radius_err}
          budgets:
            description: Error budgets; for each, the cheapest run that meets it.
            type: array
            items: {type: number, exclusiveMinimum: 0}
            default: [0.05, 0.02, 0.01]
          agreement:
            description: >
              "Agreement in detail", the paper's claim made a test: the largest relative error
              allowed for each of shock radius, front speed, cavity radius, central density,
              central temperature and central entropy (those the scene measures), with the run not
              noisy. The summary names, per variant, the cheapest run that meets it.
            type: number
            exclusiveMinimum: 0
            default: 0.01
          reference_point:
            description: The (h, ppc) at which the summary's variants table reports tau_max.
            type: object
            additionalProperties: false
            default: {}
            properties:
              h: {description: Cell size., type: number, exclusiveMinimum: 0, default: 0.005}
              ppc: {description: Particles per cell., type: integer, minimum: 1, default: 8}
      carry_over:
        description: >
          On a multi-D scene (grid 'rz' or 'xyz'): does the 1-D tuning carry over? 'from' names a
          1-D scene of this study with the same problem and overrides that sweeps every (variant,
          h, sigma) of this scene at the counterpart ppc; results/{scene}/carry_over.csv and
          reports/{scene}/carry_over.md compare, per (variant, h, ppc) and over the whole sweep,
          the 1-D tuned run run on this grid against this grid's own tuned run
          (pictune.study.carry_over).
        type: object
        additionalProperties: false
        required: [from]
        properties:
          from: {description: The 1-D scene whose tuning is carried over., type: string}
          ppc:
            description: >
              The counterpart of a multi-D ppc s^D in 1-D: 'total' (the same particles per cell,
              s^D) or 'per_axis' (s, the same particle spacing along each axis).
            type: string
            default: total
          tolerance:
            description: The tuning carries over where the grid's run at the 1-D sigma is stable and its combined error is within this (relative) of the grid's best.
            type: number
            minimum: 0
            default: 0.1
      paper_figures:
        description: Draw the paper's Fig. 1, Fig. 2 and the radius time series (needs a Lagrangian reference and tuning).
        type: boolean
        default: false
      sweep:
        description: The PIC sweep, the product of h, (tau or sigma) and ppc.
        type: object
        additionalProperties: false
        required: [h, ppc]
        properties:
          h:
            description: Cell sizes; each must divide the domain length. Required.
            type: array
            minItems: 1
            items: {type: number, exclusiveMinimum: 0}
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
            description: Particles per cell. Required.
            type: array
            minItems: 1
            items: {type: integer, minimum: 1}
          variants:
            description: The study's variants (top-level key variants) this scene sweeps; empty = all of them.
            type: array
            items: {type: string}
            default: []
          pic:
            description: >
              Other PIC parameters fixed for the whole sweep (e.g. jitter, seed, gradient): the
              options a variant may set, with their descriptions and ranges from pictune.params.PIC.
            type: object
            default: {}
