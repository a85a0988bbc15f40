"""Where a study's tables and run files are, relative to the study folder: one pattern per kind,
with Snakemake's wildcards ``{scene}`` and ``{batch}``. The rules declare their outputs with these
patterns, and what reads those files outside a rule (the guard's check of stored runs, the front
page's inputs) fills them in with :func:`of`."""

from __future__ import annotations

REFERENCE = "results/{scene}/reference.nc"
MANIFEST = "results/{scene}/batches/{batch}.csv"  # a sweep batch's rows, naming its run files
RUNS = "results/{scene}/runs/{batch}"
METRICS = "results/{scene}/metrics.csv"
BOUNDARY_MANIFEST = "results/{scene}/boundary/{batch}.csv"  # a bisection job's rows, naming its runs
BOUNDARY_RUNS = "results/{scene}/runs/boundary-{batch}"
BOUNDARY = "results/{scene}/boundary.csv"
TUNING = "results/{scene}/tuning.csv"
CARRY_OVER = "results/{scene}/carry_over.csv"  # a multi-D scene's table against its 1-D source


def of(pattern: str, **wildcards) -> str:
    """``pattern`` with its wildcards filled in."""
    return pattern.format(**wildcards)


def manifests(plan) -> list:
    """Every manifest of a scene's plan: its sweep batches' and its bisection jobs'."""
    return [of(MANIFEST, scene=plan.name, batch=b) for b in plan.batches] + [
        of(BOUNDARY_MANIFEST, scene=plan.name, batch=b) for b in plan.boundary_batches
    ]


__all__ = ["REFERENCE", "MANIFEST", "RUNS", "METRICS", "BOUNDARY_MANIFEST", "BOUNDARY_RUNS", "BOUNDARY", "TUNING"]
__all__ += ["CARRY_OVER"]
__all__ += ["of", "manifests"]
