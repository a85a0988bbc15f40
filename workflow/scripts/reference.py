"""Snakemake script of rule reference: calls pictune.study.jobs.reference."""

from pictune.study import jobs

jobs.reference(snakemake)  # noqa: F821 (snakemake is injected by the script directive)
