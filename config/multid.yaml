# The paper's explosion in more than one dimension (issue 23, section 4): on the axisymmetric (r, z)
# grid and in the 3-D Cartesian octant, swept in h, sigma and ppc (the particles per cell in total,
# s^2 or s^3) and judged against the 1-D spherical Lagrangian reference, on the angle-averaged
# profile, along each ray and by the anisotropy of the shock and cavity radii over the rays; and
# the same sweep on the 1-D spherical grid (scene paper_1d), whose tuning each multi-D scene's
# carry-over table runs on its grid (results/<scene>/carry_over.csv, pictune.study.carry_over):
# does the 1-D tuning carry over?
# Planned: 788 PIC runs (paper_rz 240 = 4 variants x 4 h x 5 sigma x 3 ppc, paper_3d 48 = 4 x 2 x 3
# x 2, paper_1d 500 = 4 x 5 x 5 x 5) in 32 batch jobs, 164 bisections of tau_max (48 + 16 + 100
# (variant, h, ppc)) in 40 bisection jobs, 3 Lagrangian reference runs (one per scene) and two
# carry-over tables; 97 jobs in all.
# Counted with `.venv/bin/snakemake -n --quiet rules -d /tmp/x --configfile config/multid.yaml`
# (jobs) and the points of pictune.study.plan.plan per scene; recount after changing a sweep.
# A multi-D particle-step costs 12 (rz) and 18 (xyz) 1-D ones in the plan
# (pictune.study.resources.MULTID_COST_RATIO). The sweep stops at 200 cells along each axis in
# (r, z) (640,000 particles at ppc 16) and 25 in the octant (422,000 at ppc 27), so that the study
# runs on two cores in well under an hour (its time: docs/findings.md, "In more than one
# dimension"); h = 0.025 in the octant (1.7 million particles at ppc 27) takes a minute or more a
# run: add it to the sweeps (and h = 0.0025 to paper_rz's and paper_1d's) on a cluster
# (profiles/slurm).
batch_seconds: 60
figure_formats: [png]
variants:
  # Particles that keep their adiabat (docs/methods.md, "The adiabat carrier"), with the paper's
  # top-hat kernel and PIC velocities.
  entropy: {energy_carrier: entropy}
  # The same with the drift correction (docs/methods.md), which keeps the hot cavity's odd-even
  # mode down on fine grids: at h = 0.0025 on the (r, z) grid it lifts sigma_max from 0.12 to 0.27
  # and keeps the cavity's central values within 0.42% (docs/findings.md, "Does the 1-D tuning
  # carry over?").
  entropy_drift_fixed: {energy_carrier: entropy, drift_correction: 1.0}
  # The member that agrees in detail in 1-D (config/agreement.yaml's entropy_drift: the adiabat
  # carrier, the half blend, the quadratic kernel, the drift correction) with the sweep's fixed step
  # instead of its adaptive one, so that sigma means the same for every variant.
  agreement_fixed: {energy_carrier: entropy, transfer: blend, flip_fraction: 0.5, kernel: quadratic,
    drift_correction: 1.0}
limits:
  max_wall_seconds: 1200
scenes:
  paper_rz:
    problem: paper
    grid: rz
    reference: {method: lagrangian, cells: 2000}
    metrics: [shock_radius, front_speed, cavity, profiles, noise]
    # The shock forms by steepening of the leading pulse; its radius is compared from t = 0.1 on.
    metric_options: {shock_from: 0.1}
    snapshot_dt: 0.01
    boundary: {enabled: true, tolerance: 0.05}
    tuning: {enabled: true, reference_point: {h: 0.01, ppc: 4}}
    carry_over: {from: paper_1d}
    sweep:
      variants: [pic, entropy, entropy_drift_fixed, agreement_fixed]
      # From 25 to 200 cells along each axis (h = 0.005: 640,000 particles at ppc 16, seconds a run
      # since the multi-D step was made faster: docs/performance.md).
      h: [0.04, 0.02, 0.01, 0.005]
      # Courant numbers on c0 = 5/3; the CFL limit of the initial state sits at sigma = 0.32 (the
      # hot spot's sound speed is 3.2 c0), and the 1-D boundary near it: the sweep crosses both.
      sigma: [0.1, 0.2, 0.3, 0.4, 0.6]
      ppc: [4, 9, 16]
  paper_3d:
    problem: paper
    grid: xyz
    reference: {method: lagrangian, cells: 2000}
    metrics: [shock_radius, front_speed, cavity, profiles, noise]
    metric_options: {shock_from: 0.1}
    snapshot_dt: 0.01
    boundary: {enabled: true, tolerance: 0.05}
    tuning: {enabled: true, reference_point: {h: 0.04, ppc: 8}}
    carry_over: {from: paper_1d}
    sweep:
      variants: [pic, entropy, entropy_drift_fixed, agreement_fixed]
      # 20 and 25 cells along each axis.
      h: [0.05, 0.04]
      sigma: [0.1, 0.3, 0.6]
      ppc: [8, 27]
  # Every (variant, h, sigma, ppc) of paper_rz and paper_3d on the 1-D spherical grid, with the same
  # particles per cell in total (carry_over's default ppc rule 'total').
  paper_1d:
    problem: paper
    reference: {method: lagrangian, cells: 2000}
    metrics: [shock_radius, front_speed, cavity, profiles, noise]
    metric_options: {shock_from: 0.1}
    snapshot_dt: 0.01
    boundary: {enabled: true, tolerance: 0.05}
    tuning: {enabled: true, reference_point: {h: 0.01, ppc: 4}}
    sweep:
      variants: [pic, entropy, entropy_drift_fixed, agreement_fixed]
      h: [0.05, 0.04, 0.02, 0.01, 0.005]
      sigma: [0.1, 0.2, 0.3, 0.4, 0.6]
      ppc: [4, 8, 9, 16, 27]
