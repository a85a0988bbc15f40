"""Snakemake script of rule error_vs_runtime: calls pictune.study.jobs.error_vs_runtime."""
from pictune.study import jobs

jobs.error_vs_runtime(snakemake)  # noqa: F821 (snakemake is injected by the script directive)
