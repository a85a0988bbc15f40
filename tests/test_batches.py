"""How a sweep's points are grouped into batch jobs (pictune.study.batching, batch_seconds and
batch_size): every point once, in order, each batch within its budget and no two neighbours that
could have been one, names that survive a change elsewhere in the sweep, and the expected cost of a
run against the measured runs it was fitted to."""

import copy
import math
from pathlib import Path

import pytest

from pictune.study import resources
from pictune.study.batching import BISECTIONS_PER_JOB
from pictune.study.boundary import find_tau_max
from pictune.study.plan import plan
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
    work is small beside its particles')."""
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


def test_the_expected_cost_of_small_runs_worked_by_hand():
    """The expected cost on a scene given by hand (max(c + |v|) = 50, length 1, t_end = 0.1), worked
    out with the fitted figures of pictune.study.resources (7 ns a particle-step, 5 us a step, 0.04 s
    a run, an adaptive step crossing the domain twice): a refit of those figures must change these
    numbers, which is the point (they are the model's, written out, not its code run again).
    h = 0.01 and ppc 100: 100 cells, 1e4 particles, 1e4 x 7 ns + 5 us = 75 us a step."""
    point = type(plan(_config())["paper"].points[0])
    speeds = (50.0, 1.0, 0.1)
    fixed = point(0.01, 1e-4, 0.0, 100, (), "pic")  # 0.1 / 1e-4 = 1000 steps: 75 ms, + 0.04 s
    assert resources.expected_seconds(fixed, *speeds, {}) == pytest.approx(0.115, rel=1e-9)
    # sigma 0.5: the initial state's speed would give 0.1 x 50 / (0.5 x 0.01) = 1000 steps; two
    # crossings of the domain give 2 / (0.5 x 0.01) = 400 steps: 30 ms, + 0.04 s
    adaptive = point(0.01, 0.0, 0.5, 100, (("timestep", "adaptive"),), "adaptive")
    assert resources.expected_seconds(adaptive, *speeds, {}) == pytest.approx(0.070, rel=1e-9)
    # on a scene that cools no faster than its initial state allows (t_end 0.01: 100 steps < 400)
    assert resources.expected_seconds(adaptive, 50.0, 1.0, 0.01, {}) == pytest.approx(0.0475, rel=1e-9)
    # capped by the run's wall-time limit (10 ms of solver), and by its step limit (200 steps: 15 ms)
    assert resources.expected_seconds(fixed, *speeds, {"max_wall_seconds": 0.01}) == pytest.approx(0.05, rel=1e-9)
    assert resources.expected_seconds(fixed, *speeds, {"max_steps": 200}) == pytest.approx(0.055, rel=1e-9)


def test_the_bound_a_batch_asks_for_is_above_the_expected_cost_where_its_margin_is_smallest():
    """The expectation sizes batches, the bound (point_seconds, 100 ns a particle-step and 0.5 s a
    run) is what a job asks for and what a batch refuses points by, so every point's bound must be
    at least its expected cost. Its margin is smallest where a step's fixed work (50 us in the
    bound, 5 us expected) outweighs its particles: few particles, many steps. This sweep spans the
    shipped studies' corners, down to h = 0.1 with one particle per cell (10 particles) and sigma =
    0.01 (config/test.yaml's extremes scene). Measured: the smallest ratio is 11.5, at h = 0.005,
    sigma = 0.01, ppc 1 (200 particles, 35000 steps: 1.32 s against 0.115 s); without the bound's
    per-step term it was 6.4 there, and a point of 10 particles and more than 1.1e5 steps failed.
    No floor takes part (the 60 s a job, the one minute of a request)."""
    cfg = _config()
    cfg["scenes"]["paper"]["sweep"] = {"h": [0.1, 0.05, 0.02, 0.005, 0.000625], "sigma": [0.01, 0.2, 2.0],
                                       "ppc": [1, 4, 64]}  # fmt: skip
    sp = plan(validate(cfg, root=ROOT))["paper"]
    ratios = [resources.point_seconds(sp, p) / _expected(sp, p) for p in sp.points]
    assert len(ratios) == 2 * 5 * 3 * 3 and min(ratios) > 1.0, min(ratios)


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


def _probes(tolerance, threshold):
    """The probes (tau, stable) the bisection itself makes from tau = 1 when every tau below
    ``threshold`` is stable (pictune.study.boundary.find_tau_max, the code that bisects)."""
    return find_tau_max(lambda tau: tau < threshold, 1.0, tolerance)[2]


@pytest.mark.parametrize("tolerance, bisections", [(0.3, 2), (0.05, 4), (0.02, 6)])
def test_the_bisection_makes_the_probes_counted_by_hand(tolerance, bisections):
    """After the bracketing, tau_hi / tau_lo = 2 and each probe takes its square root, so n probes
    leave 2^(1 / 2^n): for 0.3, 2^(1/4) = 1.19 <= 1.3 < 2^(1/2) = 1.41 (2 probes); for 0.05,
    2^(1/16) = 1.044 <= 1.05 < 2^(1/8) (4); for 0.02, 2^(1/64) = 1.011 <= 1.02 < 2^(1/32) = 1.022
    (6). The least bracketing takes two probes (the start and its double, or its half), wherever
    the boundary lies in that octave; the most, eleven (ten halvings, _MAX_BRACKET_STEPS)."""
    for threshold in (1.001, 1.3, 1.999, 0.51, 0.99):
        assert len(_probes(tolerance, threshold)) == 2 + bisections, threshold
    assert len(_probes(tolerance, 1.01 * 2.0**-10)) == 11 + bisections


def test_a_bisection_is_expected_to_cost_its_probes_at_the_cfl_step_worked_by_hand():
    """The expected cost of one bisection of (pic, h = 1/800, ppc 16) at tolerance 0.05 on the paper
    scene, by hand: its first probe is the CFL step h / max(c + |v|), max(c + |v|) = c0 sqrt(1 + A)
    = (5/3) sqrt(10) = 5.2705 at the hot centre, tau = 2.3717e-4, ceil(0.35 / tau) = 1476 steps of
    800 x 16 = 12800 particles: 1476 x (12800 x 7 ns + 5 us) + 0.04 s = 0.17963 s a probe. The
    model counts its probes as 2 + 4 + 1: one more than the bisection makes with the least
    bracketing (6, by find_tau_max above; resources' docstring: 6 measured, 7 expected), so the
    expectation is 7 probes at that cost, between 6 and 7 bisections' worth by the bisection's own
    count."""
    cfg = _config(batch_seconds=1e6)
    cfg["scenes"]["paper"]["boundary"] = {"enabled": True, "tolerance": 0.05}
    cfg["scenes"]["paper"]["sweep"] = {"h": [0.00125], "sigma": [0.1], "ppc": [16]}
    sp = plan(validate(cfg, root=ROOT))["paper"]
    (q,) = [q for q in sp.boundary_pairs.values() if q.variant == "pic"]
    probe = 1476 * (12800 * 7e-9 + 5e-6) + 0.04
    least = len(_probes(0.05, 1.5))
    expected = resources.expected_bisection_seconds(sp, q)
    assert least * probe <= expected + 1e-9 and expected <= (least + 1) * probe + 1e-9
    assert expected == pytest.approx(7 * probe, rel=1e-6)


def test_a_bisection_job_asks_for_the_worst_case_of_the_probes_the_bisection_makes():
    """The runtime a bisection job asks for must cover the worst bisection: the boundary just above
    2^-10 of the CFL step, found after ten halvings. Its probes are those find_tau_max makes; each
    costs at most its particle-steps at 100 ns (NS_PER_PARTICLE_STEP) capped at max_wall_seconds
    (900 s), plus 0.5 s (SECONDS_PER_RUN), summed here probe by probe (the model sums a geometric
    series instead): 6373 s for (pic, h = 1/800, ppc 16), where six of 15 probes reach the cap. The
    request must be at least that and, with the margin of 2 (a slower node), at most 2.5 times it:
    a tenfold error either way fails. Measured: 213 minutes, 2.005 times 6373 s."""
    cfg = _config(batch_seconds=1e6)
    cfg["scenes"]["paper"]["boundary"] = {"enabled": True, "tolerance": 0.05}
    cfg["scenes"]["paper"]["sweep"] = {"h": [0.00125], "sigma": [0.1], "ppc": [16]}
    sp = plan(validate(cfg, root=ROOT))["paper"]
    (job,) = [j for j, pairs in sp.boundary_batches.items() if sp.boundary_pairs[pairs[0]].variant == "pic"]
    start = 0.00125 / (5 / 3 * math.sqrt(10))  # the CFL step, as in the test above
    worst = 0.0
    for scale, _ in _probes(0.05, 1.01 * 2.0**-10):
        particle_steps = 800 * 16 * math.ceil(0.35 / (scale * start))
        worst += min(particle_steps * 100e-9, 900.0) + 0.5
    asked = 60.0 * resources.boundary_batch(sp, job)["runtime"]
    assert worst == pytest.approx(6373, rel=1e-3)
    assert worst <= asked <= 2.5 * worst, (asked, worst)


def test_a_job_of_more_bisections_asks_for_more():
    """A job's request grows with each pair added: never below that of any one of its pairs alone."""
    sp = _bisected(batch_seconds=1e6)
    one_pair = _bisected(batch_seconds=1e-9)
    for job, pairs in sp.boundary_batches.items():
        alone = [j for j, ps in one_pair.boundary_batches.items() if ps[0] in pairs]
        assert len(alone) == len(pairs)
        assert resources.boundary_batch(sp, job)["runtime"] >= max(
            resources.boundary_batch(one_pair, j)["runtime"] for j in alone
        )
