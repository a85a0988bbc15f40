# Snakemake workflow profile for a SLURM cluster, through snakemake-executor-plugin-slurm (pinned in
# requirements.lock; installed by `make install`). From the project folder, on a login node:
#
#   .venv/bin/snakemake --workflow-profile profiles/slurm                            # the default study
#   .venv/bin/snakemake --workflow-profile profiles/slurm --configfile config/paper.yaml
#
# Every rule asks for mem_mb, runtime (minutes) and cpus_per_task derived from the plan
# (pictune.study.resources: a batch's planned particle-steps, the largest run's arrays); README,
# "On a SLURM cluster", says what each asks for. Tested against a real single-node SLURM by
# `make test-cluster` (tests/cluster/).
executor: slurm
# Jobs in the queue at once (each batch, bisection, reference or figure job is one SLURM job).
jobs: 100
# Where the study's folder is on a shared file system, outputs may show up late on the login node.
latency-wait: 60
rerun-incomplete: true
printshellcmds: false
# A batch keeps within its runtime and memory (points that would not fit are recorded as not_run;
# rerun with --set-resources sweep_batch:runtime=120 or sweep_batch:mem_mb=4000 to solve them, the
# rest comes from the run cache). A job killed for its memory all the same fails the study with
# SLURM's reason; rerun with more.
retries: 0
default-resources:
  # --- change for your site ---------------------------------------------------------------
  # slurm_partition: "compute"
  # slurm_account: "myproject"         # only where the site has accounting (slurmdbd)
  # ------------------------------------------------------------------------------------------
  # every rule sets its own mem_mb, runtime and cpus_per_task; these are never used
  mem_mb: 1000
  runtime: 30
  cpus_per_task: 1
# SLURM job status: 'sacct' where the site runs slurmdbd (most do), else 'squeue', which needs
# finished jobs kept visible (MinJobAge of at least 600 s in slurm.conf).
slurm-status-command: sacct
# First status check after submission, then every seconds-between-status-checks.
slurm-init-seconds-before-status-checks: 40
seconds-between-status-checks: 30
# Keep the SLURM logs of jobs that succeeded too (in .snakemake/slurm_logs/).
slurm-keep-successful-logs: true
# Cluster jobs worth their scheduling cost: up to 8 sweep batches of a study run in one SLURM job
# (Snakemake's job groups; locally each stays its own job). A bisection job already holds up to 8
# bisections (pictune.study.batching.BISECTIONS_PER_JOB), each asking for its worst case, so it is a
# cluster job of its own; raise `bisections` to bundle them too.
groups:
  sweep_batch: sweeps
  boundary_batch: bisections
group-components:
  sweeps: 8
  bisections: 1
