"""Snakemake script of rule boundary_pair: calls pictune.study.jobs.boundary_pair."""

from pictune.study import jobs

jobs.boundary_pair(snakemake)  # noqa: F821 (snakemake is injected by the script directive)
