"""How a sweep's points are grouped into batch jobs (pictune.study.config, batch_seconds and
batch_size): every point once, in order, each batch within its budget and no two neighbours that
could have been one, names that survive a change elsewhere in the sweep, and the expected cost of a
run against the measured runs it was fitted to."""

import copy
import math
from pathlib import Path

import pytest

from pictune.study import resources
from pictune.study.config import BISECTIONS_PER_JOB, plan
from pictune.study.schema import validate

ROOT = Path(__file__).resolve().parents[1]


def _config(**top):
    cfg = {
        "variants": {"blend": {"transfer": "blend", "flip_fraction": 0.5}},
        "scenes": {
            "paper": {
                "problem": "paper",
                "reference": {"method": "lagrangian", "cells": 400},
                "metrics": ["shock_radius"],
                "sweep": {
                    "h": [0.02, 0.01, 0.005, 0.0025, 0.00125],
                    "sigma": [0.05, 0.1, 0.2, 0.4],
                    "ppc": [4, 8, 16],
                },
            }
        },
        **top,
    }
    validate(cfg, root=ROOT)
    return cfg


def _expected(sp, point):
    scene = sp.scene()
    return resources.expected_seconds(point, scene.max_signal_speed(), scene.length, scene.t_end, sp.limits)


def _order(p):
    return (p.variant != "pic", p.variant, -p.h, p.ppc, p.tau)


@pytest.mark.parametrize("seconds, size", [(10.0, 200), (2.0, 200), (0.5, 200), (10.0, 7), (1000.0, 200)])
def test_batches_hold_every_point_once_in_order_and_keep_to_their_budget(seconds, size):
    sp = plan(_config(batch_seconds=seconds, batch_size=size))["paper"]
    batches = list(sp.batches.values())
    points = [p for b in batches for p in b]
    assert len(points) == len({p.id for p in points}) == 2 * 5 * 4 * 3  # variants x h x sigma x ppc
    # in order: pic then blend, coarse h first, then ppc, then the step
    assert points == sorted(points, key=_order)
    for i, batch in enumerate(batches):
        assert len({p.variant for p in batch}) == 1  # a batch runs one variant
        assert len(batch) <= size
        cost = sum(_expected(sp, p) for p in batch)
        assert len(batch) == 1 or cost <= seconds
        # greedy: the next batch's first point would not have fitted (a new variant starts anew)
        if i + 1 < len(batches) and batches[i + 1][0].variant == batch[0].variant:
            assert len(batch) == size or cost + _expected(sp, batches[i + 1][0]) > seconds


def test_cheap_points_share_one_job_and_an_expensive_point_has_its_own():
    # the sweep is expected to take 6.6 s a variant: at 2 s a batch, four batches a variant, the
    # first holding every coarse point (h = 0.02 and 0.01: 24 points) and more
    sp = plan(_config(batch_seconds=2.0))["paper"]
    assert len(sp.batches) < 2 * 5  # fewer jobs than one per (variant, h)
    assert max(len(b) for b in sp.batches.values()) >= 24
    # the run with most particles and the smallest step (expected 0.9 s) alone at 0.5 s a batch
    sp = plan(_config(batch_seconds=0.5))["paper"]
    finest = max(sp.points, key=lambda p: _expected(sp, p))
    assert _expected(sp, finest) > 0.5
    assert [b for b in sp.batches.values() if finest in b] == [[finest]]


def test_a_change_at_the_fine_end_keeps_the_coarse_batches_and_their_names():
    base = _config(batch_seconds=3.0)
    changed = copy.deepcopy(base)
    changed["scenes"]["paper"]["sweep"]["h"] = [0.02, 0.01, 0.005, 0.0025, 0.000625]  # the finest h changes
    a, b = plan(base)["paper"].batches, plan(changed)["paper"].batches
    untouched = [k for k, pts in a.items() if all(p.h >= 0.0025 for p in pts)]
    assert untouched  # the coarse batches of both variants
    for k in untouched:
        assert k in b and b[k] == a[k]
    # a batch is named after its variant, its first and last h, and a hash of its points
    assert all(k.startswith(("pic-h", "blend-h")) for k in b)
    assert len(set(a) - set(b)) > 0


def test_batch_size_still_caps_a_batch_of_cheap_points():
    sp = plan(_config(batch_seconds=1e6, batch_size=8))["paper"]
    assert [len(b) for b in sp.batches.values()] == [8] * 7 + [4] + [8] * 7 + [4]


def test_the_expected_cost_of_a_run_follows_the_particle_steps():
    """Twice the particles and steps, four times the cost on a large grid (where a step's fixed
    work is small beside its particles'); an adaptive
    run is expected to take the steps its fastest signal needs to cross the domain twice, not the
    far larger count of the initial state's speed (the bound the scheduler is asked for)."""
    sp = plan(_config())["paper"]
    scene = sp.scene()
    speeds = scene.max_signal_speed(), scene.length, scene.t_end
    p = max(sp.points, key=lambda q: q.ppc / q.h)  # 1/h cells of ppc particles: 12800 at h = 1/800
    base = resources.expected_seconds(p, *speeds, {})
    doubled = resources.expected_seconds(
        type(p)(p.h, p.tau / 2, p.sigma / 2, 2 * p.ppc, p.extra, p.variant), *speeds, {}
    )
    fixed = resources.EXPECTED_SECONDS_PER_RUN
    assert doubled - fixed > 3.0 * (base - fixed)
    adaptive = type(p)(0.01, 0.0, 0.3, 8, (("timestep", "adaptive"),), "adaptive")
    steps = resources.EXPECTED_ADAPTIVE_CROSSINGS * scene.length / (0.3 * 0.01)
    expected = steps * (
        100 * 8 * resources.EXPECTED_NS_PER_PARTICLE_STEP * 1e-9 + resources.EXPECTED_US_PER_STEP * 1e-6
    )
    assert resources.expected_seconds(adaptive, *speeds, {}) == pytest.approx(expected + fixed, rel=0.02)
    # capped by the run's wall-time limit
    assert resources.expected_seconds(p, *speeds, {"max_wall_seconds": 1e-9}) == pytest.approx(fixed, abs=1e-6)


def test_each_batch_is_expected_to_cost_no_more_than_the_scheduler_is_asked_for():
    """The expectation sizes batches; the plan's runtime request (an upper bound, with margins)
    must never be below it, or the limits would refuse what the batching planned."""
    sp = plan(_config(batch_seconds=10.0))["paper"]
    for k, batch in sp.batches.items():
        expected = sum(_expected(sp, p) for p in batch)
        assert 60.0 * resources.batch(sp, k)["runtime"] > expected
        assert all(
            resources.point_seconds(sp, p) > _expected(sp, p) - resources.EXPECTED_SECONDS_PER_RUN for p in batch
        )


# Runs of the paper scene measured in the default study (make study at 98e70a9, this machine;
# results/paper/metrics.csv, variant pic): (h, tau, ppc, steps, wall_seconds of the solver). The
# fit must stay within a factor of two of each, from 150 steps of 320 particles to 18667 of 51200.
MEASURED = [
    (0.000625, 1.875e-05, 32, 18667, 5.527),
    (0.0025, 0.0003, 16, 1167, 0.05745),
    (0.005, 0.0003, 8, 1167, 0.01613),
    (0.02, 0.0024, 4, 146, 0.00093),
]


@pytest.mark.parametrize("h, tau, ppc, steps, wall", MEASURED)
def test_the_expected_solver_time_is_within_a_factor_of_two_of_measured_runs(h, tau, ppc, steps, wall):
    sp = plan(_config())["paper"]
    scene = sp.scene()
    point = type(sp.points[0])(h, tau, scene.ambient_sound_speed * tau / h, ppc, (), "pic")
    assert resources._steps(point, scene.max_signal_speed(), scene.t_end, {}) == pytest.approx(steps, abs=1)
    solver = _expected(sp, point) - resources.EXPECTED_SECONDS_PER_RUN
    assert 0.5 < solver / wall < 2.0, solver / wall


def _bisected(**top):
    cfg = _config(**top)
    cfg["scenes"]["paper"]["boundary"] = {"enabled": True}
    return plan(validate(cfg, root=ROOT))["paper"]


@pytest.mark.parametrize("seconds, size", [(10.0, 200), (1.0, 200), (0.05, 200), (1e6, 4)])
def test_bisection_jobs_hold_every_pair_once_in_order_and_keep_to_their_budget(seconds, size):
    """Bisections are grouped into jobs as sweep points are: a variant's (h, ppc) pairs in the order
    of ScenePlan.boundary_pairs, each job within batch_seconds of expected work (unless alone) and
    batch_size pairs, and at most BISECTIONS_PER_JOB (each asks a scheduler for its worst case),
    and greedy (the next job's first pair would not have fitted)."""
    sp = _bisected(batch_seconds=seconds, batch_size=size)
    size = min(size, BISECTIONS_PER_JOB)
    jobs = list(sp.boundary_batches.values())
    assert [q for job in jobs for q in job] == list(sp.boundary_pairs)  # every pair once, in order
    assert len(sp.boundary_pairs) == 2 * 5 * 3  # variants x h x ppc

    def cost(q):
        return resources.expected_bisection_seconds(sp, sp.boundary_pairs[q])

    for i, job in enumerate(jobs):
        assert len({sp.boundary_pairs[q].variant for q in job}) == 1
        assert len(job) <= size
        assert len(job) == 1 or sum(map(cost, job)) <= seconds
        if i + 1 < len(jobs) and sp.boundary_pairs[jobs[i + 1][0]].variant == sp.boundary_pairs[job[0]].variant:
            assert len(job) == size or sum(map(cost, job)) + cost(jobs[i + 1][0]) > seconds
    if seconds == 0.05:  # below the cheapest bisection's cost: one job each
        assert all(len(job) == 1 for job in jobs)
    if seconds == 10.0:  # the whole scene is cheap: the cap cuts a variant's 15 pairs, 8 and 7
        assert [len(job) for job in jobs] == [8, 7, 8, 7]
        # named after the variant and its ppc range (pairs by variant, ppc, h)
        assert [k.rsplit("-", 1)[0] for k in sp.boundary_batches] == [
            "blend-ppc4-8", "blend-ppc8-16", "pic-ppc4-8", "pic-ppc8-16"
        ]  # fmt: skip


def test_a_bisection_costs_its_probes_and_its_job_asks_for_each_bisection_s_worst_case():
    """The expected cost of a bisection is its expected probes, each a run at the first probe's step
    (the CFL step); the job's runtime request covers every bisection's worst case (the bracketing
    down to 2^-10 of that step), so it is above the sum of the expectations and grows with each
    pair added to a job."""
    sp = _bisected(batch_seconds=1e6)
    scene = sp.scene()
    cmax = scene.max_signal_speed()
    for job, pairs in sp.boundary_batches.items():
        expected = 0.0
        for q in (sp.boundary_pairs[i] for i in pairs):
            point = next(p for p in sp.points if (p.variant, p.h, p.ppc) == (q.variant, q.h, q.ppc))
            first = type(point)(q.h, q.h / cmax, cmax * (q.h / cmax) / q.h, q.ppc, point.extra, q.variant)
            probes = 2 + math.ceil(math.log2(math.log(2.0) / math.log1p(sp.boundary["tolerance"]))) + 1
            one = resources.expected_bisection_seconds(sp, q)
            assert one == pytest.approx(probes * _expected(sp, first))
            expected += one
        asked = 60.0 * resources.boundary_batch(sp, job)["runtime"]
        assert asked > expected
    one_pair = _bisected(batch_seconds=1e-9)
    for job, pairs in sp.boundary_batches.items():
        alone = [j for j, ps in one_pair.boundary_batches.items() if ps[0] in pairs]
        assert len(alone) == len(pairs)
        assert resources.boundary_batch(sp, job)["runtime"] >= max(
            resources.boundary_batch(one_pair, j)["runtime"] for j in alone
        )
