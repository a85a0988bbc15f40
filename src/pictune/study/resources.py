"""What each job of the workflow asks a scheduler for (``mem_mb``, ``runtime`` in minutes,
``cpus_per_task``), derived from the plan: a batch's planned particle-steps give its runtime, the
largest run's arrays its memory. Locally these only bound what runs at once (``--resources``);
on a cluster they are the job's request (profiles/slurm).

The costs below are upper bounds of measured figures, each with its source; the margins cover a
slower node. A run never outlasts its ``max_wall_seconds`` limit (the solver stops it and records
it as unstable), so a job's runtime is capped by the sum of its runs' limits.
"""

from __future__ import annotations

import math

from .bisection import MAX_BRACKET_STEPS, bisection_probes
from .model import Point, ScenePlan

# Cost of one particle-step of the PIC step: measured 6 to 45 ns over the variants at (20000, 32)
# and (200, 4) (make bench, keys pic and variants); 100 ns bounds them on a slower node.
NS_PER_PARTICLE_STEP = 100.0
# A run's fixed work each step, which outweighs its particles' on small grids: measured 6.4 to 22.7
# us a step (medians of 3 runs; the most, 23.4 us, XPIC(5)): the paper scene on 10 cells of 1
# particle, 35000 steps, every variant of config/paper.yaml, the adaptive step (3130 steps) and the
# compatible gradient, at commit d4f70b6, machine load 5.3 on 2 cores, each by
#   .venv/bin/python -c "from pictune.run import run; ds = run('paper', 'pic', h=0.1, ppc=1,
#   tau=1e-5, **OPTIONS); print(ds.attrs['wall_seconds'] / ds.attrs['steps'])"
# with the variant's OPTIONS; 50 us bounds them on a slower node (the same grid's step on every grid:
# a multi-D step's fixed work is not scaled by MULTID_COST_RATIO).
US_PER_STEP = 50.0
# A multi-D grid's particle-step costs this many 1-D particle-steps (both bounds and expectations are
# scaled by it; a grid's cells are (L / h)^D and its particles ppc (L / h)^D: cells()). Measured as
# the ratio of wall seconds per particle-step (solver time, the run's wall_seconds over particles x
# steps) of the paper scene to t = 0.05 at tau = 1e-4 (500 steps), on the (r, z) grid at h = 0.01,
# ppc 4 (40000 particles) against 1-D at h = 0.001, ppc 40 (40000), and in the octant at h = 0.05,
# ppc 8 (64000) against 1-D at h = 0.001, ppc 64 (64000), the two of a pair run one after the other,
# three rounds after a first that loads the kernels: rz 285, 359, 480 ns against 1-D 24.7, 38.1,
# 46.6 ns (ratios 11.5, 9.4, 10.3); xyz 457, 521, 659 ns against 1-D 54.1, 42.3, 37.7 ns (8.4, 12.3,
# 17.5), at commit a28e28e on 2 cores at a load of 2.8 to 5.1, with NUMBA_NUM_THREADS=1, each by
#   .venv/bin/python -c "from pictune.run import run; from pictune.scenes import get_scene;
#   ds = run(get_scene('paper', t_end=0.05, snapshots=[0, 0.05]), 'pic', grid='rz', h=0.01, ppc=4,
#   tau=1e-4); print(ds.attrs['wall_seconds'] / (ds.attrs['particles'] * ds.attrs['steps']))"
# and the same with h=0.001, ppc=40 (no grid), grid='xyz', h=0.05, ppc=8, and h=0.001, ppc=64.
# Each ratio is the largest of its grid's, rounded up (the load moved the medians by a third).
MULTID_COST_RATIO = {1: 1.0, 2: 12.0, 3: 18.0}
# Cost of one zone-step of the Lagrangian reference: measured 15 ns (2000 zones, 4660 steps, 0.14 s).
NS_PER_ZONE_STEP = 100.0
# Per run: result file, metrics (measured 0.02 to 0.05 s); per job: Python start-up, imports, the
# plan and the numba cache (its measured median is the README's performance table, "fixed cost of
# a batch job", from make bench; a cluster job pays it twice, sbatch then srun: ../shared/CLUSTER.md).
SECONDS_PER_RUN = 0.5
SECONDS_PER_JOB = 60.0
MARGIN = 2.0
# Resident memory of a job before its arrays. The job's script process: measured max_rss 190 to
# 218 MB for solver jobs and figures, 85 MB for table jobs (results/*/benchmarks/*.tsv of the
# default study). On a cluster the job step also holds Snakemake's own process, measured 144 to
# 151 MB (/usr/bin/time -v of snakemake -n on the test and paper studies); SLURM counts both (a
# reference job asking for 321 MB was killed at 337 MB on the test cluster).
BASE_MB = {"solver": 512, "table": 320}  # solver jobs and figures; jobs that only read tables
# Bytes per particle (x, m, u, q, and the work arrays cell, two weights, gradient, push velocity;
# twice with resampling's capacity; on a multi-D grid D positions, D velocities, mass, energy and
# the cell index, at most 9 numbers in 3-D) and per cell and snapshot (density, velocity, energy
# and the derived fields; D velocity components on a multi-D grid, at most 7 fields in 3-D), with
# room for copies.
BYTES_PER_PARTICLE = 2 * 9 * 8
BYTES_PER_CELL_SNAPSHOT = 8 * 8


def _minutes(seconds: float) -> int:
    return max(1, math.ceil(MARGIN * seconds / 60.0))


def _speeds(plan: ScenePlan):
    """(max(c + |v|) of the initial state, domain length, end time, snapshots) of the plan's scene."""
    return plan.speeds


def _steps(point: Point, cmax: float, t_end: float, limits: dict) -> int:
    """Planned steps of a run: an adaptive step's first step is its smallest while the flow cools,
    so t_end max(c + |v|)_0 / (sigma h) bounds its steps."""
    steps = t_end * cmax / (point.sigma * point.h) if point.adaptive else t_end / point.tau
    return min(math.ceil(steps), limits.get("max_steps", 5_000_000))


def cells(point: Point, length: float) -> int:
    """Cells of a run's grid: (L / h)^D on a grid of D dimensions (its particles: ppc times these)."""
    return round(length / point.h) ** point.dims


def point_seconds(plan: ScenePlan, point: Point) -> float:
    """Upper estimate of one run's solver time: planned particle-steps at NS_PER_PARTICLE_STEP
    (times MULTID_COST_RATIO on a multi-D grid) and steps at US_PER_STEP, capped by the run's
    limits (max_steps, max_wall_seconds)."""
    cmax, length, t_end, _ = _speeds(plan)
    ns = NS_PER_PARTICLE_STEP * MULTID_COST_RATIO[point.dims]
    steps = _steps(point, cmax, t_end, plan.limits)
    seconds = steps * (cells(point, length) * point.ppc * ns * 1e-9 + US_PER_STEP * 1e-6)
    return min(seconds, plan.limits.get("max_wall_seconds", 900.0)) + SECONDS_PER_RUN


# What a run is expected to cost on this kind of machine (not a bound): what batches are sized by
# (config key batch_seconds). A least-squares fit over the default study's 372 stable runs
# (make study at 98e70a9, results/*/metrics.csv: wall_seconds against particle-steps and steps):
# 6.7 ns a particle-step and 5.4 us a step (a step's fixed work, which dominates on small grids);
# and a run's result file and metrics, measured 0.04 s (cProfile of a paper batch). An adaptive
# step follows max(c + |v|), which falls as the flow cools: the fastest signal travelled 0.85 to
# 3.5 domain lengths over the default study's 54 adaptive runs (steps x sigma x h / length, median
# 1.2 to 1.7 per scene), where the bound from the initial state is up to 1e4 times too many steps.
EXPECTED_NS_PER_PARTICLE_STEP = 7.0
EXPECTED_US_PER_STEP = 5.0
EXPECTED_SECONDS_PER_RUN = 0.04
EXPECTED_ADAPTIVE_CROSSINGS = 2.0
# Probes of a bisection's bracketing (pictune.study.bisection.find_tau_max), expected: two at least
# (the first step, then its double or half), more where the boundary is further from the CFL step.
# Measured: 2 in each of the default study's 10 bisections (6 probes each at tolerance 0.05, 4 of
# them the bisection's; the docstring of expected_bisection_seconds), 2.9 on average over the paper
# study's 192 (1709 probes at tolerance 0.02, 6 a bisection's: docs/findings.md, commit 7a4224e);
# the larger sample's mean, rounded up.
EXPECTED_BRACKET_PROBES = 3


def expected_seconds(point: Point, cmax: float, length: float, t_end: float, limits: dict) -> float:
    """Expected seconds of one run (solver, result file and metrics) on a scene with initial
    max(c + |v|) ``cmax``, domain ``length`` and end time ``t_end``; capped by max_wall_seconds."""
    steps = _steps(point, cmax, t_end, limits)
    if point.adaptive:
        steps = min(steps, math.ceil(EXPECTED_ADAPTIVE_CROSSINGS * length / (point.sigma * point.h)))
    ns = EXPECTED_NS_PER_PARTICLE_STEP * MULTID_COST_RATIO[point.dims]
    seconds = steps * (cells(point, length) * point.ppc * ns * 1e-9 + EXPECTED_US_PER_STEP * 1e-6)
    return min(seconds, limits.get("max_wall_seconds", 900.0)) + EXPECTED_SECONDS_PER_RUN


def expected_batch_seconds(plan: ScenePlan, batch_id: str) -> float:
    """Expected seconds of a sweep batch's runs (:func:`expected_seconds` of each point)."""
    cmax, length, t_end, _ = _speeds(plan)
    return sum(expected_seconds(p, cmax, length, t_end, plan.limits) for p in plan.batches[batch_id])


def expected_boundary_batch_seconds(plan: ScenePlan, batch_id: str) -> float:
    """Expected seconds of a bisection job (:func:`expected_bisection_seconds` of each pair)."""
    pairs = plan.boundary_pairs
    return sum(expected_bisection_seconds(plan, pairs[i]) for i in plan.boundary_batches[batch_id])


def point_mb(plan: ScenePlan, point: Point) -> float:
    """A run's arrays: its particles and its snapshots' fields, on a grid of (L / h)^D cells."""
    _, length, _, snapshots = _speeds(plan)
    n = cells(point, length)
    return (n * point.ppc * BYTES_PER_PARTICLE + n * snapshots * BYTES_PER_CELL_SNAPSHOT) / 1e6


def batch(plan: ScenePlan, batch_id: str) -> dict:
    """Resources of a sweep batch: its points' time, the largest point's memory."""
    points = plan.batches[batch_id]
    seconds = SECONDS_PER_JOB + sum(point_seconds(plan, p) for p in points)
    mb = BASE_MB["solver"] + MARGIN * max(point_mb(plan, p) for p in points)
    return {"runtime": _minutes(seconds), "mem_mb": math.ceil(mb), "cpus_per_task": 1}


def _bisections(plan: ScenePlan) -> int:
    """Probes of a bisection after its bracketing, at the plan's tolerance
    (:func:`pictune.study.bisection.bisection_probes`)."""
    return bisection_probes(plan.boundary["tolerance"])


def _first_probe(plan: ScenePlan, q, scale: float = 1.0) -> Point:
    """The pair's probe at ``scale`` times the bisection's first step (pictune.study.boundary): the
    CFL step h / max(c + |v|) of the initial state, or Courant number 1 for an adaptive step."""
    extra = plan.extra_of(q.variant)
    adaptive = dict(extra).get("timestep") == "adaptive"
    cmax, _, _, _ = _speeds(plan)
    start = scale * (1.0 if adaptive else q.h / cmax)
    tau, sigma = (start * q.h / cmax, start) if adaptive else (start, cmax * start / q.h)
    return Point(q.h, tau, sigma, q.ppc, extra, q.variant)


def expected_bisection_seconds(plan: ScenePlan, q) -> float:
    """What a bisection of the pair ``q`` is expected to cost (not a bound): what bisection jobs are
    sized by. The bracketing's expected probes (:data:`EXPECTED_BRACKET_PROBES`) and the
    bisection's (:func:`_bisections`), each a run at the first probe's step
    (:func:`expected_seconds`); probes above the boundary stop early and those below cost more.
    Probes counted: 6 in each of the default study's bisections (tolerance 0.05: 3 + 4 expected),
    8.9 on average over the paper study's 192 (1709 runs, docs/findings.md; 0.02: 3 + 6)."""
    cmax, length, t_end, _ = _speeds(plan)
    probes = EXPECTED_BRACKET_PROBES + _bisections(plan)
    return probes * expected_seconds(_first_probe(plan, q), cmax, length, t_end, plan.limits)


def _bisection_seconds(plan: ScenePlan, q) -> float:
    """One bisection in the worst case, each probe at its bound (:func:`point_seconds`, capped by
    the run's max_wall_seconds), summed probe by probe: the bracketing halves the first step ten
    times (:data:`~pictune.study.bisection.MAX_BRACKET_STEPS`), eleven probes, the last of them
    stable; then each of the bisection's probes is unstable, so that its k-th probe, the geometric
    midpoint of a bracket of 2^(2^-(k-1)) whose stable end is the smallest step, is 2^(2^-k) times
    that step. Every other course of the bisection makes no more probes, none at a smaller step
    (tests/test_bisection_cost.py runs the bisection job's code through them). Where the wall-time
    cap binds, every probe may cost as much as the cap: a bisection whose probes all reach it costs
    11 + n of them, which a geometric series below two runs at the smallest step does not bound."""
    smallest = 2.0**-MAX_BRACKET_STEPS
    scales = [2.0**-k for k in range(MAX_BRACKET_STEPS + 1)]
    scales += [smallest * 2.0 ** (2.0**-k) for k in range(1, _bisections(plan) + 1)]
    return sum(point_seconds(plan, _first_probe(plan, q, s)) for s in scales)


def boundary_batch(plan: ScenePlan, batch_id: str) -> dict:
    """Resources of a bisection job: its bisections' worst cases (:func:`_bisection_seconds`) in
    turn, the largest pair's memory."""
    pairs = [plan.boundary_pairs[i] for i in plan.boundary_batches[batch_id]]
    seconds = SECONDS_PER_JOB + sum(_bisection_seconds(plan, q) for q in pairs)
    mb = BASE_MB["solver"] + MARGIN * max(point_mb(plan, _first_probe(plan, q)) for q in pairs)
    return {"runtime": _minutes(seconds), "mem_mb": math.ceil(mb), "cpus_per_task": 1}


def reference(plan: ScenePlan) -> dict:
    """Resources of the Lagrangian reference: zones times steps (CFL on the initial signal speed,
    twice for the shock's viscosity limit)."""
    cmax, length, t_end, snapshots = _speeds(plan)
    zones = int(plan.reference.get("cells", 0) or 0)
    cfl = float(plan.reference.get("cfl", 0.4))
    steps = 2.0 * t_end * cmax * zones / (cfl * length) if zones else 0.0
    seconds = SECONDS_PER_JOB + zones * steps * NS_PER_ZONE_STEP * 1e-9
    mb = BASE_MB["solver"] + MARGIN * zones * snapshots * BYTES_PER_CELL_SNAPSHOT * 2 / 1e6
    return {"runtime": _minutes(seconds), "mem_mb": math.ceil(mb), "cpus_per_task": 1}


def table(plan: ScenePlan | None = None, figures: bool = False) -> dict:
    """Resources of a job that reads tables (and, with ``figures``, draws them; no solver): measured
    on the default study, the paper scene's metrics job (288 rows) 0.7 s and 85 MB, its figures job
    34 s and 192 MB; per row 0.05 s of tables or 0.2 s of figures bounds both."""
    rows = plan.point_count if plan else 0
    seconds = SECONDS_PER_JOB + (0.2 if figures else 0.05) * rows
    mb = BASE_MB["solver" if figures else "table"] + math.ceil(0.05 * rows)
    return {"runtime": _minutes(seconds), "mem_mb": mb, "cpus_per_task": 1}
