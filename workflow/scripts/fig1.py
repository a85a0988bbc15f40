"""Snakemake script of rule fig1: calls pictune.study.jobs.fig1."""

from pictune.study import jobs

jobs.fig1(snakemake)  # noqa: F821 (snakemake is injected by the script directive)
