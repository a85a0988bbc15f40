# The default study (`make study`): the paper's explosion and the linear sound pulse, with sweeps
# that cross the stability boundary. About 90 PIC runs; a few minutes on 2 cores.
batch_size: 8
limits:
  energy_tol: 0.05
  max_steps: 5000000
  max_wall_seconds: 300
metric_options:
  front_fraction: 0.1
  core_radius: 0.05
  grid_points: 400
scenes:
  paper:
    problem: paper
    reference: {method: lagrangian, cells: 2000}
    metrics: [shock_radius, front_speed, cavity, profiles]
    # The shock forms by steepening of the leading pulse; its radius is compared from t = 0.1 on.
    metric_options: {shock_from: 0.1}
    snapshot_dt: 0.01
    sweep:
      h: [0.02, 0.01, 0.005, 0.0025]
      # Courant numbers on the ambient sound speed c0 = 5/3. The hot spot's sound speed is 3.2 c0,
      # so the CFL limit of the initial state sits at sigma = 0.32.
      sigma: [0.05, 0.1, 0.2, 0.3, 0.4, 0.6]
      ppc: [4, 8]
  acoustic:
    problem: acoustic
    reference: {method: exact}
    metrics: [front_speed, profiles]
    snapshot_dt: 0.01
    sweep:
      h: [0.01, 0.005, 0.0025]
      sigma: [0.1, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2]
      ppc: [4, 8]
