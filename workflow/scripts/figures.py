"""Snakemake script of the figures_<scene> rules: calls pictune.study.jobs.figures."""

from pictune.study import jobs

jobs.figures(snakemake)  # noqa: F821 (snakemake is injected by the script directive)
