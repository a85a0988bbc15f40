# The default study (`make study`): the paper's explosion and the linear sound pulse, with sweeps
# that cross the stability boundary, agreement in detail at three times on fine grids, plus the
# stiff and extreme cases, Sedov and the stiff explosions with both time-step policies, and the
# paper's explosion on the (r, z) grid. Planned:
# 720 PIC runs (paper 432 = 3 variants x 144, paper_agreement 9, paper_rz 12 = 2 variants x 6,
# paper_rz_1d 12, acoustic 105, stiff 20 + 20 + 24 with a fixed step and 3 x 12 adaptive, sedov 20,
# sedov_adaptive 18, extremes 12) in 33 batch jobs, 13 bisections of the adaptive step's Courant
# number (stiff_a1e4_adaptive, sedov_adaptive and paper_agreement) in 3 bisection jobs, 11
# Lagrangian reference runs, and paper_rz's carry-over table; 86 jobs in all.
# Counted with `.venv/bin/snakemake -n --quiet rules -d /tmp/x` (jobs) and the points of
# pictune.study.plan.plan per scene; recount after changing a sweep. What it found, and how long
# it takes: docs/findings.md.
# Each sweep job is expected to take about 10 s (pictune.study.resources.expected_seconds): the
# cheap scenes run in one job each, the paper scene's finest h in several.
batch_seconds: 10
# Figures as PNG only (what the report shows); config/paper.yaml also writes PDFs for papers.
figure_formats: [png]
# The paper's PIC (always a variant) and one half-FLIP blend, compared on the paper scene; the
# other scenes run the paper's PIC only. config/paper.yaml compares the whole family.
variants:
  blend: {transfer: blend, flip_fraction: 0.5}
  # The most accurate member found (docs/findings.md, "The adiabat carrier"): particles that keep
  # their adiabat, the half blend's velocity and the quadratic kernel.
  entropy_blend: {energy_carrier: entropy, transfer: blend, flip_fraction: 0.5, kernel: quadratic}
  # Particles that keep their adiabat with the paper's top-hat kernel and PIC velocities: what the
  # (r, z) scene runs (the quadratic kernel's (r, z) step is 2.3 to 5.3 times the top-hat's:
  # docs/performance.md).
  entropy: {energy_carrier: entropy}
  # The member that agrees in detail at t = 0.1, 0.2 and 0.35 (docs/findings.md, "Agreement in
  # detail at three times"): the same with an adaptive step and the drift correction.
  entropy_drift: {energy_carrier: entropy, transfer: blend, flip_fraction: 0.5, kernel: quadratic, timestep: adaptive,
    drift_correction: 1.0}
  # The paper's PIC with an adaptive step, tau = sigma h / max(c + |v|) at every step (the sweep's
  # sigma is then that Courant number): what the Sedov blast needs (scene sedov_adaptive).
  adaptive: {timestep: adaptive}
limits:
  max_wall_seconds: 300
scenes:
  paper:
    problem: paper
    reference: {method: lagrangian, cells: 2000}
    metrics: [shock_radius, front_speed, cavity, profiles, noise]
    # The shock forms by steepening of the leading pulse; its radius is compared from t = 0.1 on.
    metric_options: {shock_from: 0.1}
    snapshot_dt: 0.01
    sweep:
      variants: [pic, blend, entropy_blend]
      # From 50 cells to 1600 (the reference has 2000 zones): the maps show convergence as well as
      # the boundary.
      h: [0.02, 0.01, 0.005, 0.0025, 0.00125, 0.000625]
      # Courant numbers on the ambient sound speed c0 = 5/3. The hot spot's sound speed is 3.2 c0,
      # so the CFL limit of the initial state sits at sigma = 0.32.
      sigma: [0.05, 0.1, 0.2, 0.3, 0.4, 0.6]
      ppc: [4, 8, 16, 32]
  # Agreement in detail at t = 0.1, 0.2 and 0.35 on three fine grids (the full study:
  # config/agreement.yaml): every run measured at the end and, up to those times, at t = 0.1 and 0.2;
  # the summary names the cheapest run that agrees at all three whose next finer h agrees too, and
  # the bisected boundary of the Courant number.
  paper_agreement:
    problem: paper
    reference: {method: lagrangian, cells: 4000}
    metrics: [shock_radius, front_speed, cavity, profiles, noise]
    metric_options: {shock_from: 0.1, also_at: [0.1, 0.2]}
    snapshot_dt: 0.01
    boundary: {enabled: true, tolerance: 0.05}
    tuning: {enabled: true, reference_point: {h: 0.000625, ppc: 8}}
    sweep:
      variants: [entropy_drift]
      h: [0.00125, 0.000625, 0.0005]
      sigma: [0.6, 0.8, 1.0]
      ppc: [8]
  # The paper's explosion on the axisymmetric (r, z) grid (docs/methods.md, "PIC on the (r, z) grid and
  # the 3-D octant"; the full multi-D study is config/multid.yaml): the paper's PIC and the adiabat
  # carrier against the same 1-D spherical reference, measured on the angle average and along the
  # axis, the mirror plane and the diagonal, and by the anisotropy of the shock and cavity radii.
  paper_rz:
    problem: paper
    grid: rz
    reference: {method: lagrangian, cells: 2000}
    metrics: [shock_radius, front_speed, cavity, profiles, noise]
    metric_options: {shock_from: 0.1}
    snapshot_dt: 0.01
    # Does the 1-D tuning carry over? The same sweep on the 1-D spherical grid (scene paper_rz_1d)
    # against this one: results/paper_rz/carry_over.csv (pictune.study.carry_over).
    carry_over: {from: paper_rz_1d}
    sweep: &paper_rz_sweep
      variants: [pic, entropy]
      # 25 and 50 cells along each axis, 4 particles a cell (2 along each axis)
      h: [0.04, 0.02]
      sigma: [0.1, 0.2, 0.4]
      ppc: [4]
  # paper_rz's sweep (the same points, by the YAML alias) on the 1-D spherical grid: the source of
  # paper_rz's carry-over table.
  paper_rz_1d:
    problem: paper
    reference: {method: lagrangian, cells: 2000}
    metrics: [shock_radius, front_speed, cavity, profiles, noise]
    metric_options: {shock_from: 0.1}
    snapshot_dt: 0.01
    sweep: *paper_rz_sweep
  acoustic:
    problem: acoustic
    reference: {method: exact}
    metrics: [front_speed, profiles]
    snapshot_dt: 0.01
    sweep:
      variants: [pic]
      h: [0.01, 0.005, 0.0025, 0.00125, 0.000625]
      sigma: [0.1, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2]
      ppc: [4, 8, 16]
  # Stiff cases: the paper's explosion with stronger hot spots. The end times stop each run when
  # the shock is near r = 0.75, before it reflects off the wall. The hot spot's sound speed is
  # 10, 32 and 100 times c0, so the sweeps' Courant numbers (on c0) are small.
  stiff_a1e2: &stiff_a1e2
    problem: stiff
    overrides: {A: 100, t_end: 0.18}
    reference: {method: lagrangian, cells: 2000}
    metrics: [shock_radius, cavity, profiles, noise]
    metric_options: {shock_from: 0.06}
    snapshot_dt: 0.01
    sweep:
      variants: [pic]
      h: [0.01, 0.005]
      sigma: [0.02, 0.05, 0.1, 0.15, 0.2]
      ppc: [4, 8]
  stiff_a1e3: &stiff_a1e3
    problem: stiff
    overrides: {A: 1000, t_end: 0.08}
    reference: {method: lagrangian, cells: 2000}
    metrics: [shock_radius, cavity, profiles, noise]
    metric_options: {shock_from: 0.03}
    snapshot_dt: 0.005
    sweep:
      variants: [pic]
      h: [0.01, 0.005]
      sigma: [0.005, 0.01, 0.02, 0.03, 0.05]
      ppc: [4, 8]
  stiff_a1e4: &stiff_a1e4
    problem: stiff
    overrides: {A: 10000, t_end: 0.03}
    reference: {method: lagrangian, cells: 2000}
    metrics: [shock_radius, cavity, profiles, noise]
    metric_options: {shock_from: 0.01}
    snapshot_dt: 0.002
    sweep:
      variants: [pic]
      h: [0.01, 0.005]
      sigma: [0.001, 0.002, 0.005, 0.01, 0.02, 0.05]
      ppc: [4, 8]
  # The same three explosions with an adaptive step at a fixed Courant number on max(c + |v|) (the
  # sweep's sigma): each step follows the hot spot's sound speed as it cools, where a fixed tau must
  # fit the first step. On the stiffest, the stability boundary is bisected in that Courant number.
  stiff_a1e2_adaptive:
    <<: *stiff_a1e2
    sweep: &stiff_adaptive_sweep
      variants: [adaptive]
      h: [0.01, 0.005]
      sigma: [0.1, 0.3, 0.6]
      ppc: [4, 8]
  stiff_a1e3_adaptive:
    <<: *stiff_a1e3
    sweep: *stiff_adaptive_sweep
  stiff_a1e4_adaptive:
    <<: *stiff_a1e4
    boundary: {enabled: true, tolerance: 0.05}
    sweep: *stiff_adaptive_sweep
  # The strong point blast, judged against the similarity law and the strong-shock density jump.
  # The blast cells' sound speed sets the time step (c ~ 100 to 300), so the sweep gives tau.
  sedov:
    problem: sedov
    reference: {method: exact}
    metrics: [shock_radius, density_jump]
    metric_options: {shock_from: 0.05}
    snapshot_dt: 0.05
    sweep:
      variants: [pic]
      h: [0.01, 0.005]
      tau: [0.000002, 0.000005, 0.00001, 0.00002, 0.00005]
      ppc: [4, 8]
  # The same blast with an adaptive step: a fixed tau cannot follow it (scene sedov above).
  sedov_adaptive:
    problem: sedov
    reference: {method: exact}
    metrics: [shock_radius, density_jump]
    metric_options: {shock_from: 0.05}
    snapshot_dt: 0.05
    boundary: {enabled: true, tolerance: 0.05}
    sweep:
      variants: [adaptive]
      h: [0.02, 0.01, 0.005]
      sigma: [0.1, 0.3, 0.6]
      ppc: [4, 8]
  # Extremes of the discretisation on the paper's problem: 10 and 2000 cells, one particle per
  # cell, time steps from far below to far beyond the CFL limit (sigma 0.32 on c0).
  extremes:
    problem: paper
    reference: {method: lagrangian, cells: 2000}
    metrics: [shock_radius, cavity, profiles, noise]
    metric_options: {shock_from: 0.1}
    snapshot_dt: 0.05
    sweep:
      variants: [pic]
      h: [0.1, 0.0005]
      sigma: [0.01, 0.3, 2.0]
      ppc: [1, 4]
