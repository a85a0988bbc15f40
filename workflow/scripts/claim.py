"""Snakemake script of rule claim: calls pictune.study.jobs.claim."""

from pictune.study import jobs

jobs.claim(snakemake)  # noqa: F821 (snakemake is injected by the script directive)
