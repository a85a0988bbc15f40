"""What a bisection is planned to cost (pictune.study.resources) against what the bisection does
(pictune.study.bisection.find_tau_max, run by the bisection job's own code): the probes it makes
after its bracketing are the count the plan uses, the expected number of probes is that of the
studies measured, and the job's request covers the most expensive course a bisection can take,
wall-time caps included."""

import math
import random
from pathlib import Path

import pytest

from pictune.study import boundary, resources
from pictune.study.bisection import MAX_BRACKET_STEPS, bisection_probes, find_tau_max
from pictune.study.plan import plan
from pictune.study.schema import validate

ROOT = Path(__file__).resolve().parents[1]

TOLERANCES = [0.001, 0.005, 0.01, 0.02, 0.03, 0.05, 0.07, 0.1, 0.2, 0.3, 0.5, 0.9, 1.0]
# boundaries (the largest stable step over the first) from below the bracketing's reach to above it,
# at offsets that fall between the bracketing's powers of two
THRESHOLDS = [2.0 ** (k + f) for k in range(-12, 12) for f in (0.013, 0.37, 0.77, 0.991)]


def _bracketing(probes) -> int:
    """Probes of the bracketing: up to the first verdict unlike the first probe's (all of them when
    none differs)."""
    verdicts = [ok for _, ok in probes]
    return next((i + 1 for i, ok in enumerate(verdicts) if ok != verdicts[0]), len(verdicts))


@pytest.mark.parametrize("tolerance", TOLERANCES)
def test_the_bisection_makes_after_its_bracketing_the_probes_the_plan_counts(tolerance):
    """For every boundary, find_tau_max's bracketing takes 2 to 11 probes, and then, where it found
    a bracket, exactly bisection_probes(tolerance) more (what the plan's cost of a bisection counts),
    none where it did not. By hand: 4 at 0.05 (2^(1/16) = 1.044 <= 1.05 < 2^(1/8)), 6 at 0.02."""
    counts = set()
    for threshold in THRESHOLDS:
        lo, hi, probes = find_tau_max(lambda tau, t=threshold: tau < t, 1.0, tolerance)
        bracket = _bracketing(probes)
        assert 2 <= bracket <= MAX_BRACKET_STEPS + 1
        found = math.isfinite(lo) and math.isfinite(hi)
        assert len(probes) - bracket == (bisection_probes(tolerance) if found else 0), threshold
        if found:
            assert hi / lo <= 1 + tolerance
            counts.add(len(probes) - bracket)
    assert counts == {bisection_probes(tolerance)}
    if tolerance == 0.05:
        assert bisection_probes(tolerance) == 4
    if tolerance == 0.02:
        assert bisection_probes(tolerance) == 6


def _paper(tolerance, max_wall_seconds=900.0, variant=None, h=0.00125, ppc=16, adaptive=False):
    cfg = {
        "batch_seconds": 1e6,
        "limits": {"max_wall_seconds": max_wall_seconds},
        "variants": {"adaptive": {"timestep": "adaptive"}},
        "scenes": {
            "paper": {
                "problem": "paper",
                "reference": {"method": "lagrangian", "cells": 400},
                "metrics": ["shock_radius"],
                "boundary": {"enabled": True, "tolerance": tolerance},
                "sweep": {"variants": ["adaptive" if adaptive else "pic"], "h": [h], "sigma": [0.1], "ppc": [ppc]},
            }
        },
    }
    sp = plan(validate(cfg, root=ROOT), root=ROOT)["paper"]
    (q,) = sp.boundary_pairs.values()
    return sp, q


@pytest.mark.parametrize("tolerance, measured", [(0.05, 6.0), (0.02, 8.9)])
def test_a_bisection_is_expected_to_make_the_probes_the_studies_measured(tolerance, measured):
    """The expected cost of a bisection, in runs at its first step, is the number of probes the
    studies measured on average, or at most one more (a batch of bisections planned short would run
    past its batch_seconds; one planned long by more than a run at the first step, which the
    bisection makes once at least, holds too few): 6 in each of the default study's bisections at
    tolerance 0.05, 8.9 over the paper study's 192 at 0.02 (1709 probes: docs/findings.md)."""
    sp, q = _paper(tolerance)
    cmax, length, t_end, _ = sp.speeds
    first = resources.expected_seconds(resources._first_probe(sp, q), cmax, length, t_end, sp.limits)
    probes = round(resources.expected_bisection_seconds(sp, q) / first, 9)  # n runs' cost over one run's
    assert measured <= probes <= measured + 1.0, probes


class _Ran:
    """A run's result as the bisection job reads it: its verdict, and no more."""

    def __init__(self, ok):
        self.attrs = {"status": "ok" if ok else "unstable", "failure_reason": "" if ok else "energy", "wall_seconds": 0}


def _courses(monkeypatch, sp, q, verdicts):
    """The probes (model Points) the bisection job's code makes for the pair ``q``
    (pictune.study.boundary: its bisection of one pair) under each predicate of ``verdicts`` (each
    called with the probe's value, its tau or its Courant number, and the first probe's), its runs'
    verdicts given instead of solved."""
    made = []

    class Recorded(boundary.Point):
        def __init__(self, *args):
            super().__init__(*args)
            made.append(self)

    class Store:
        def __init__(self, stable):
            self.stable, self.first = stable, None

        def get(self, name, scene, method, params):
            value = params["courant"] if "courant" in params else params["tau"]
            self.first = self.first or value
            return _Ran(self.stable(value, self.first)), False

        def path(self, name):
            return Path(f"{name}.nc")  # named in the row (its stamp is not taken here)

    monkeypatch.setattr(boundary, "Point", Recorded)
    monkeypatch.setattr(boundary, "evaluate_point", lambda *a: {})
    monkeypatch.setattr(boundary, "stamp", lambda path: {})
    # the row's linear estimate (20 ms of symbol evaluations a row) is not what is priced here
    monkeypatch.setattr(boundary, "variant_sigma_max", lambda ppc, options: 1.0)
    scene = sp.scene()
    courses = []
    for stable in verdicts:
        made.clear()
        row = boundary._bisect(sp, q, scene, None, Store(stable))
        assert row["runs"] == len(made)
        courses.append(list(made))
    return courses


CASES = {
    # (tolerance, max_wall_seconds, h, ppc, adaptive)
    "fine grid, six of 15 probes at the 900 s cap": (0.05, 900.0, 0.00125, 16, False),
    "every probe at the cap (1 s)": (0.05, 1.0, 0.00125, 16, False),
    "no probe near the cap": (0.02, 1e6, 0.02, 4, False),
    "adaptive step, in its Courant number": (0.02, 900.0, 0.0025, 8, True),
}


@pytest.mark.parametrize("case", list(CASES))
def test_a_bisection_job_asks_for_the_most_expensive_course_a_bisection_can_take(case, monkeypatch):
    """The bisection job's code is run on one pair through every boundary of THRESHOLDS and 200
    random verdicts (stability need not be monotonic in the step), and each course's probes are
    priced at the plan's bound per run (point_seconds, capped at max_wall_seconds). The plan's worst
    case of a bisection is the costliest of these courses (the boundary just above 2^-10 of the first
    step, each probe of the bisection unstable), so it neither misses a course nor pads one: equal
    to 1e-9, the sums' rounding (the job writes each probe's step to 10 digits, which could move a
    probe's ceil(t_end / tau) by one step, 1e-5 of its cost or less, but does in none of these
    cases). The job's request covers it with the margin for a slower node on top. Before the worst
    case was summed probe by probe it was a geometric series below two runs at the smallest step:
    with every probe at a cap of 1 s it planned (2 + 5) x 1.5 + 16 x 0.5 = 18.5 s for the 15
    probes' 22.5 s."""
    tolerance, wall, h, ppc, adaptive = CASES[case]
    sp, q = _paper(tolerance, wall, h=h, ppc=ppc, adaptive=adaptive)
    rng = random.Random(20240607)
    verdicts = [lambda v, first, t=t: v < t * first for t in THRESHOLDS]
    verdicts += [lambda v, first: rng.random() < 0.5 for _ in range(200)]
    costs = [sum(resources.point_seconds(sp, p) for p in course) for course in _courses(monkeypatch, sp, q, verdicts)]
    worst = resources._bisection_seconds(sp, q)
    assert max(costs) <= worst * (1 + 1e-9) and max(costs) == pytest.approx(worst, rel=1e-9)
    (job,) = sp.boundary_batches
    asked = 60.0 * resources.boundary_batch(sp, job)["runtime"]
    assert asked >= resources.MARGIN * max(costs)
    if wall == 1.0:  # every probe at the cap: 11 + 4 probes of 1 s and the run's 0.5 s
        assert worst == pytest.approx(15 * 1.5, rel=1e-12)
