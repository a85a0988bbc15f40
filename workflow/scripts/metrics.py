"""Snakemake script of rule metrics: calls pictune.study.jobs.metrics."""

from pictune.study import jobs

jobs.metrics(snakemake)  # noqa: F821 (snakemake is injected by the script directive)
