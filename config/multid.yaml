# The paper's explosion in more than one dimension (issue 23, section 4): on the axisymmetric (r, z)
# grid and in the 3-D Cartesian octant, swept in h, sigma and ppc (the particles per cell in total,
# s^2 or s^3) and judged against the 1-D spherical Lagrangian reference, on the angle-averaged
# profile, along each ray and by the anisotropy of the shock and cavity radii over the rays.
# Planned: 78 PIC runs (paper_rz 60 = 4 h x 5 sigma x 3 ppc, paper_3d 18 = 3 x 3 x 2) in 9 batch
# jobs, 18 bisections of tau_max (12 + 6 (h, ppc) pairs) in 8 bisection jobs, and 2 Lagrangian
# reference runs (one per scene); 33 jobs in all.
# Counted with `.venv/bin/snakemake -n --quiet rules -d /tmp/x --configfile config/multid.yaml`
# (jobs) and the points of pictune.study.plan.plan per scene; recount after changing a sweep.
# A multi-D particle-step costs 12 (rz) and 18 (xyz) 1-D ones in the plan
# (pictune.study.resources.MULTID_COST_RATIO): the finest runs (rz h = 0.005 ppc 16, 640,000
# particles; xyz h = 0.025 ppc 27, 1.7 million) take minutes each, within max_wall_seconds. The
# bisection jobs ask for the bound of their worst course (hours; docs/study.md, "What each job asks
# for"), as config/paper.yaml's do.
batch_seconds: 60
figure_formats: [png]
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
    sweep:
      variants: [pic]
      # From 25 to 200 cells along each axis.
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
    sweep:
      variants: [pic]
      # From 20 to 40 cells along each axis (h = 0.025 with ppc 27: 1.7 million particles).
      h: [0.05, 0.04, 0.025]
      sigma: [0.1, 0.3, 0.6]
      ppc: [8, 27]
