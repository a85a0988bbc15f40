"""Snakemake script of rule sweep_batch: calls pictune.study.jobs.batch."""

from pictune.study import jobs

jobs.batch(snakemake)  # noqa: F821 (snakemake is injected by the script directive)
