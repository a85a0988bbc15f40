"""The study: the workflow's side of pictune (config and plan, the run store, the jobs, tables,
analysis and figures). The Snakemake rules in workflow/rules call :mod:`pictune.study.jobs`."""
