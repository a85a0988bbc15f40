"""Snakemake script of rule tuning: calls pictune.study.jobs.tuning."""

from pictune.study import jobs

jobs.tuning(snakemake)  # noqa: F821 (snakemake is injected by the script directive)
