"""Snakemake script of rule boundary_batch: calls pictune.study.jobs.boundary_batch."""

from pictune.study import jobs

jobs.boundary_batch(snakemake)  # noqa: F821 (snakemake is injected by the script directive)
