"""Snakemake script of rule fig2: calls pictune.study.jobs.fig2."""

from pictune.study import jobs

jobs.fig2(snakemake)  # noqa: F821 (snakemake is injected by the script directive)
