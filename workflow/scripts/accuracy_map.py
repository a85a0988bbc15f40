"""Snakemake script of rule accuracy_map: calls pictune.study.jobs.accuracy_map."""
from pictune.study import jobs

jobs.accuracy_map(snakemake)  # noqa: F821 (snakemake is injected by the script directive)
