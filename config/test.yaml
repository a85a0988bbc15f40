# A tiny study for the tests: both kinds of reference, a scene without a shock, a stable and an
# unstable corner of the sweep, a scene on the (r, z) grid and its carry-over table. Runs in
# seconds.
batch_size: 4
# The paper's PIC and one blend of PIC and FLIP; paper and acoustic sweep both, the others PIC only.
variants:
  blend: {transfer: blend, flip_fraction: 0.5}
limits:
  max_wall_seconds: 60
scenes:
  paper:
    problem: paper
    reference: {method: lagrangian, cells: 400}
    metrics: [shock_radius, front_speed, cavity, profiles, noise]
    # agreement in detail measured at t = 0.1 and 0.2 as well (the columns *_at_t0p1, *_at_t0p2)
    metric_options: {shock_from: 0.1, also_at: [0.1, 0.2]}
    snapshot_dt: 0.05
    boundary: {enabled: true, tolerance: 0.05}
    tuning: {enabled: true, budgets: [0.1, 0.05]}
    paper_figures: true
    sweep:
      h: [0.02, 0.01]
      sigma: [0.2, 0.6]
      ppc: [4]
  acoustic:
    problem: acoustic
    reference: {method: exact}
    metrics: [front_speed, profiles]
    snapshot_dt: 0.05
    sweep:
      h: [0.01]
      sigma: [0.3, 0.7, 1.2]
      ppc: [4]
  stiff:
    problem: stiff
    overrides: {A: 1000, t_end: 0.08}
    reference: {method: lagrangian, cells: 400}
    metrics: [shock_radius, cavity]
    metric_options: {shock_from: 0.03}
    snapshot_dt: 0.02
    sweep:
      variants: [pic]
      h: [0.02]
      sigma: [0.01, 0.1]
      ppc: [4]
  sedov:
    problem: sedov
    reference: {method: exact}
    metrics: [shock_radius, density_jump]
    metric_options: {shock_from: 0.05}
    snapshot_dt: 0.1
    sweep:
      variants: [pic]
      h: [0.02]
      tau: [0.00002, 0.002]
      ppc: [4]
  extremes:
    problem: paper
    reference: {method: lagrangian, cells: 400}
    metrics: [cavity]
    sweep:
      variants: [pic]
      h: [0.1]
      sigma: [0.01, 2.0]
      ppc: [1]
  # The paper's explosion on a 10 x 10 (r, z) grid to t = 0.15 and the same sweep in 1-D (by the
  # YAML alias): the multi-D path, its figure and the carry-over table through the workflow (and on
  # SLURM: make test-cluster).
  paper_rz:
    problem: paper
    grid: rz
    overrides: {t_end: 0.15}
    reference: {method: lagrangian, cells: 400}
    metrics: [shock_radius, cavity, profiles]
    metric_options: {shock_from: 0.1}
    snapshot_dt: 0.05
    carry_over: {from: paper_rz_1d}
    sweep: &paper_rz_sweep
      variants: [pic]
      h: [0.1]
      sigma: [0.1, 0.2]
      ppc: [4]
  paper_rz_1d:
    problem: paper
    overrides: {t_end: 0.15}
    reference: {method: lagrangian, cells: 400}
    metrics: [shock_radius, cavity, profiles]
    metric_options: {shock_from: 0.1}
    snapshot_dt: 0.05
    sweep: *paper_rz_sweep
