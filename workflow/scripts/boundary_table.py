"""Snakemake script of rule boundary_table: calls pictune.study.jobs.boundary_table."""

from pictune.study import jobs

jobs.boundary_table(snakemake)  # noqa: F821 (snakemake is injected by the script directive)
