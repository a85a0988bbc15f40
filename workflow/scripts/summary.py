"""Snakemake script of rule summary: calls pictune.study.jobs.summary."""

from pictune.study import jobs

jobs.summary(snakemake)  # noqa: F821 (snakemake is injected by the script directive)
