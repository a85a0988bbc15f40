# The full study behind the paper's figures (`snakemake --configfile config/paper.yaml -c2`):
# the paper's explosion on a fine sweep around the stability boundary, the same on finer grids with
# and without resampling, the linear pulse, and the Sod tube against its exact solution.
# Planned: 4492 PIC sweep runs (paper 4224 = 16 variants x 264, paper_fine 80 = 4 variants x 20,
# acoustic 128 and sod 60 = 2 variants x 64 and 30) in 52 batch jobs of about 10 s each, two Lagrangian references
# (one run: the second is the same run, linked from the run cache), and a bisection of tau_max for
# each of the 384 + 16 (variant, h, ppc) of the paper scenes (how many runs each takes depends on the
# outcomes) in 56 bisection jobs; 130 jobs in all (`.venv/bin/snakemake --configfile config/paper.yaml
# -n --quiet rules -d /tmp/x`, at commit of this comment). What it found: docs/findings.md and docs/stability.md.
batch_seconds: 10
# The PIC family on the paper scene (the acoustic pulse and Sod run the paper's PIC and the
# half blend): transfer PIC (always a variant, the paper's method), FLIP, APIC and two blends, the
# quadratic B-spline kernel, the internal-energy carrier with PIC and a blend, XPIC(2, 3, 5), and the
# adiabat (entropy) carrier with PIC, two blends and XPIC(2). Options: pictune.params.PIC (pictune run --help).
variants:
  flip: {transfer: flip}
  apic: {transfer: apic}
  quadratic: {kernel: quadratic}
  blend: {transfer: blend, flip_fraction: 0.5}
  blend90: {transfer: blend, flip_fraction: 0.9}
  pic_internal: {energy_carrier: internal}
  blend_internal: {transfer: blend, flip_fraction: 0.5, energy_carrier: internal}
  # conservative split/merge of the particles (scene paper_fine: on fine grids the rarefied cavity
  # runs out of particles)
  resampled: {resampling: split_merge}
  blend90_resampled: {transfer: blend, flip_fraction: 0.9, resampling: split_merge}
  # XPIC(m): the particle's own field filtered by I - (I - P)^m (m = 1 is PIC)
  xpic2: {transfer: xpic, xpic_order: 2}
  xpic3: {transfer: xpic, xpic_order: 3}
  xpic5: {transfer: xpic, xpic_order: 5}
  # The adiabat carrier (docs/methods.md): with the top-hat for contrast (its cavity's odd-even
  # mode grows on fine grids), and with the quadratic kernel under PIC, the 0.9 and 0.5 blends and
  # XPIC(2)
  entropy: {energy_carrier: entropy}
  entropy_quadratic: {energy_carrier: entropy, kernel: quadratic}
  entropy_blend90: {energy_carrier: entropy, transfer: blend, flip_fraction: 0.9, kernel: quadratic}
  entropy_blend: {energy_carrier: entropy, transfer: blend, flip_fraction: 0.5, kernel: quadratic}
  entropy_xpic2: {energy_carrier: entropy, transfer: xpic, xpic_order: 2, kernel: quadratic}
limits:
  max_wall_seconds: 600
scenes:
  paper: &paper
    problem: paper
    reference: {method: lagrangian, cells: 4000}
    metrics: [shock_radius, front_speed, cavity, profiles, noise]
    metric_options: {shock_from: 0.1}
    snapshot_dt: 0.01
    boundary: {enabled: true, tolerance: 0.02}
    tuning:
      enabled: true
      # The four errors of the original tuning plus the central density, temperature and entropy
      # and the two noise columns (docs/metrics.md); the L1 errors of velocity and pressure stay out.
      combine: [shock_radius_err, front_speed_err, cavity_radius_err, central_density_err, central_temperature_err,
        central_entropy_err, l1_density, velocity_noise, density_noise]
      budget_metric: shock_radius_err
      budgets: [0.05, 0.02, 0.01]
    paper_figures: true
    sweep:
      variants: [pic, flip, apic, quadratic, blend, blend90, pic_internal, blend_internal, xpic2, xpic3, xpic5,
        entropy, entropy_quadratic, entropy_blend90, entropy_blend, entropy_xpic2]
      h: [0.02, 0.01, 0.005, 0.004, 0.0025, 0.002]
      sigma: [0.02, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.5, 0.6]
      ppc: [2, 4, 8, 16]
  # The paper's explosion on grids finer than the paper scene's, where the cavity's cells hold one
  # or two particles: does resampling keep them filled, and does that help the hot cavity?
  paper_fine:
    <<: *paper
    paper_figures: false
    sweep:
      variants: [pic, resampled, blend90, blend90_resampled]
      h: [0.00125, 0.000625]
      sigma: [0.02, 0.05, 0.1, 0.2, 0.3]
      ppc: [8, 16]
  acoustic:
    problem: acoustic
    reference: {method: exact}
    metrics: [front_speed, profiles]
    snapshot_dt: 0.01
    sweep:
      variants: [pic, blend]
      h: [0.01, 0.005, 0.0025, 0.002]
      sigma: [0.05, 0.1, 0.2, 0.4, 0.6, 0.8, 1.0, 1.2]
      ppc: [4, 8]
  sod:
    problem: sod
    reference: {method: exact}
    metrics: [shock_radius, profiles]
    metric_options: {shock_from: 0.05}
    snapshot_dt: 0.02
    sweep:
      variants: [pic, blend]
      h: [0.01, 0.005, 0.0025]
      sigma: [0.1, 0.2, 0.4, 0.6, 0.8]
      ppc: [4, 8]
