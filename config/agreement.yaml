# Agreement in detail at t = 0.1, 0.2 and 0.35 (`make study CONFIG=config/agreement.yaml`): the
# paper's explosion with the adiabat carrier (the half blend's velocity, the quadratic kernel, an
# adaptive step), without and with the drift correction (docs/methods.md, "The drift correction"),
# on grids from 500 to 2500 cells, against the 4000-zone Lagrangian reference. Every run is measured
# at t = 0.35 and, up to those times, at t = 0.1 and 0.2 (metric_options.also_at); the summary names,
# per variant, the cheapest run that agrees in detail at all three times and whose next finer h
# agrees too, and the stable Courant numbers (the bisected boundary, sigma_max).
# Planned: 120 PIC sweep runs (2 variants x 6 h x 5 Courant numbers x 2 ppc) in 6 batch jobs,
# one Lagrangian reference, and a bisection of the Courant number for each of the 24 (variant, h,
# ppc) in 8 bisection jobs; 23 jobs in all (`.venv/bin/snakemake --configfile config/agreement.yaml -n
# --quiet rules -d /tmp/x`). What it found: docs/findings.md, "Agreement in detail at three times".
batch_seconds: 10
variants:
  # the most accurate member before the drift correction (docs/findings.md, "The adiabat carrier")
  entropy_adaptive: {energy_carrier: entropy, transfer: blend, flip_fraction: 0.5, kernel: quadratic,
    timestep: adaptive}
  # the same with the drift correction: the particles feel the compact pressure gradient, which keeps
  # the hot cavity's odd-even mode from growing on fine grids
  entropy_drift: {energy_carrier: entropy, transfer: blend, flip_fraction: 0.5, kernel: quadratic,
    timestep: adaptive, drift_correction: 1.0}
limits:
  max_wall_seconds: 600
scenes:
  paper:
    problem: paper
    reference: {method: lagrangian, cells: 4000}
    metrics: [shock_radius, front_speed, cavity, profiles, noise]
    metric_options: {shock_from: 0.1, also_at: [0.1, 0.2]}
    snapshot_dt: 0.01
    boundary: {enabled: true, tolerance: 0.02}
    tuning:
      enabled: true
      combine: [shock_radius_err, front_speed_err, cavity_radius_err, central_density_err, central_temperature_err,
        central_entropy_err, l1_density, velocity_noise, density_noise]
      budget_metric: shock_radius_err
      budgets: [0.05, 0.02, 0.01]
      reference_point: {h: 0.000625, ppc: 8}
    sweep:
      variants: [entropy_adaptive, entropy_drift]
      h: [0.002, 0.00125, 0.001, 0.000625, 0.0005, 0.0004]
      # Courant numbers on max(c + |v|) at every step (the adaptive step)
      sigma: [0.4, 0.6, 0.8, 1.0, 1.2]
      ppc: [4, 8]
