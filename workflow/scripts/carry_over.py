"""Snakemake script of rule carry_over: calls pictune.study.jobs.carry_over."""

from pictune.study import jobs

jobs.carry_over(snakemake)  # noqa: F821 (snakemake is injected by the script directive)
