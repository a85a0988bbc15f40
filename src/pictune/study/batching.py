"""Work cut into jobs by its expected cost: a scene's sweep points into batches, its bisections into
bisection jobs.

Batches: the points of one variant, in order of h (coarse first), ppc and tau, grouped so that
each batch is expected to take about ``batch_seconds`` (and holds at most ``batch_size`` points):
cheap points share a job, so a job's fixed cost (start-up, imports, kernel loading) is paid once
for many of them, and an expensive point gets a job of its own. A batch is named after its first
and last h and a hash of its points, so an unchanged group keeps its name and its outputs. A sweep
change regroups the batches after the first point it touches; each regrouped batch takes the runs
it already has from the run cache (see :mod:`pictune.study.store`), so only new points are solved.
Bisection jobs are cut the same way from a variant's (h, ppc) pairs.
"""

from __future__ import annotations

from .ids import exact_id, short
from .resources import expected_bisection_seconds, expected_seconds

# Bisections a bisection job holds at most. A job asks a scheduler for each bisection's worst case
# (pictune.study.resources.boundary_batch: the bracketing down to 2^-10 of the CFL step), so its
# request grows with every pair: config/paper.yaml's bisection jobs ask for 2.2 to 10.3 hours, where
# up to 21 pairs a job, as its cost alone would group them, asked for up to 11.3 (resources.boundary_batch
# of each job of its plan, with this cap and without it; `snakemake -n` lists the requests). Eight
# is also what the SLURM profile grouped into one cluster job before bisections were batched.
BISECTIONS_PER_JOB = 8


def cut(items, costs, size, seconds) -> list:
    """``items`` in order, cut into consecutive groups of at most ``size`` items whose ``costs`` add
    up to at most ``seconds``; an item that costs more alone is a group of its own."""
    groups, group, total = [], [], 0.0
    for item, cost in zip(items, costs):
        if group and (len(group) == size or total + cost > seconds):
            groups.append(group)
            group, total = [], 0.0
        group.append(item)
        total += cost
    return groups + ([group] if group else [])


def sweep_batches(variant: str, points, speeds, limits, batch_size, batch_seconds) -> dict:
    """{batch id: points} of one variant's ``points`` (in order), cut by their expected seconds
    (:func:`pictune.study.resources.expected_seconds` on the scene's ``speeds``: initial
    max(c + |v|), domain length, end time)."""
    out = {}
    costs = [expected_seconds(p, *speeds, limits) for p in points]
    for group in cut(points, costs, batch_size, batch_seconds):
        first, last = short(group[0].h), short(group[-1].h)
        name = f"{variant}-h{first}" + (f"-{last}" if last != first else "")
        out[exact_id(name, [p.id for p in group])] = group
    return out


def bisection_batches(plan, batch_size, batch_seconds) -> dict:
    """{job id: pair ids}: the scene's bisections cut into jobs the way its sweep is, the pairs of one
    variant in the order of :attr:`ScenePlan.boundary_pairs`, grouped so that a job is expected to
    take about ``batch_seconds`` (:func:`pictune.study.resources.expected_bisection_seconds`) and
    holds at most ``batch_size`` and :data:`BISECTIONS_PER_JOB` of them. A job is named after its
    variant and its first and last ppc, and a hash of its pairs."""
    pairs = plan.boundary_pairs
    out = {}
    for variant in dict.fromkeys(q.variant for q in pairs.values()):
        ids = [i for i, q in pairs.items() if q.variant == variant]
        costs = [expected_bisection_seconds(plan, pairs[i]) for i in ids]
        for group in cut(ids, costs, min(batch_size, BISECTIONS_PER_JOB), batch_seconds):
            first, last = pairs[group[0]].ppc, pairs[group[-1]].ppc
            name = f"{variant}-ppc{first}" + (f"-{last}" if last != first else "")
            out[exact_id(name, group)] = group
    return out


__all__ = ["BISECTIONS_PER_JOB", "cut", "sweep_batches", "bisection_batches"]
