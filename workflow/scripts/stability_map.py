"""Snakemake script of rule stability_map: calls pictune.study.jobs.stability_map."""
from pictune.study import jobs

jobs.stability_map(snakemake)  # noqa: F821 (snakemake is injected by the script directive)
