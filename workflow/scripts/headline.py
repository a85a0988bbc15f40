"""Snakemake script of rule headline: calls pictune.study.jobs.headline."""

from pictune.study import jobs

jobs.headline(snakemake)  # noqa: F821 (snakemake is injected by the script directive)
