"""Run every benchmark, print a table and write results/bench/bench.json.

Every figure is the median over repeated calls (``REPEATS``; 2 ``REPEATS`` + 1 rounds where cases
are timed in turn), measured on this machine in this process
(or in fresh subprocesses where start-up is the subject), beside the core count and the package
versions. What a ratio compares is timed in turn, round after round, and the ratio is the median of
the per-round ratios, so that a slow spell of the machine slows both sides alike. Targets are
ratios measured in the same run (see docs/performance.md).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
REPEATS = 5


def timed(fn) -> float:
    """Seconds one call of ``fn`` takes."""
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def median_time(fn, repeats=REPEATS):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def arrays_of(args) -> list:
    """The arrays among pictune.kernels.pic.advance's arguments: the state a call changes."""
    return [a for a in args if isinstance(a, np.ndarray)]


def timed_advance(args, steps, work, start, what) -> float:
    """Seconds of ``steps`` steps of pictune.kernels.pic.advance from the state ``start`` (a copy of
    ``arrays_of(args)``, put back first, untimed), so that every call times the same steps. A run
    that stops early would time fewer steps, so it stops the bench, naming ``what``."""
    from pictune.kernels import pic as k

    for a, a0 in zip(arrays_of(args), start):
        np.copyto(a, a0)
    t0 = time.perf_counter()
    code, done = k.advance(*args, steps, 1.0, 1e9, *work)
    seconds = time.perf_counter() - t0
    if code != k.OK or done != steps:
        raise RuntimeError(f"{what} stopped after {done} of {steps} steps (code {code})")
    return seconds


def pic_case(cells, ppc, energy_carrier="total"):
    from pictune.pic import initial_state
    from pictune.scenes import get_scene

    scene = get_scene("paper")
    h = scene.length / cells
    state = initial_state(scene, h, ppc, energy_carrier=energy_carrier)
    tau = 0.2 * h / scene.max_signal_speed()
    return scene, state, tau


def pic_args(scene, s, tau, alpha=0.0, internal=False, kernel=0, affine=False):
    """The leading arguments of pictune.kernels.pic.advance for state ``s``: particles, grid, the
    step, and the scheme (the paper's gradient; the transfer's FLIP fraction, the energy carrier,
    the kernel's code of pictune.pic.KERNELS)."""
    return (s.x, s.m, s.up, s.qp, s.cell, s.frac, s.frac2, s.grad, s.push, s.rho, s.v, s.eps, s.area, s.vol, s.h,
            s.length, tau, scene.gamma, s.sph, True, alpha, internal, kernel, affine)  # fmt: skip


def bench_pic(cases, target_particle_steps=2e7, rounds=2 * REPEATS + 1):
    """Particle-steps per second of the full step against the streaming bound and plain numpy.

    Every case is set up first; then ``rounds`` rounds each time every case in turn (PIC, the
    streaming kernel, numpy), so that a case's samples are spread over the whole measurement
    (about half a minute) rather than taken within a few seconds: a slow spell of the machine then
    moves a few samples of every case, not every sample of one (two fresh-clone runs on this machine
    timed the (20000, 32) step at 10.9 and 6.9 ns when all five of its rounds were back to back,
    6.3 ns minutes later in the same run)."""
    from benchmarks.kernels import streaming_bound
    from pictune.kernels import numpy_step
    from pictune.kernels import pic as k

    setups = []
    for cells, ppc in cases:
        scene, s, tau = pic_case(cells, ppc)
        npart = s.x.size
        # at most the scene's end time: a run that goes on past it (the shock reflected, the hot
        # spot re-compressed) ends unstable on the coarse grids, and would time fewer steps
        steps = max(2, min(int(target_particle_steps / npart), int(scene.t_end / tau)))
        work = s.work()
        args = pic_args(scene, s, tau)
        start = [a.copy() for a in arrays_of(args)]  # every PIC call from t = 0
        k.advance(*args, 1, 1.0, 1e9, *work)  # compile / load outside the timing
        xs = s.x.copy()
        streaming_bound(xs, s.m, 1, 0.0)
        np_steps = max(1, steps // 20)
        state = (s.x.copy(), s.rho.copy(), s.v.copy(), s.eps.copy())

        def numpy_run(s=s, state=state, np_steps=np_steps, tau=tau, gamma=scene.gamma):
            x, rho, v, eps = state
            for _ in range(np_steps):
                x, rho, v, eps = numpy_step.step(x, s.m, rho, v, eps, s.area, s.vol, s.h, s.length, tau, gamma, s.sph)

        setups.append((cells, ppc, npart, steps, args, work, start, xs, s.m, np_steps, numpy_run))

    # PIC, the streaming kernel and numpy in turn: each figure is a median over the rounds and each
    # ratio the median of the per-round ratios, so that a slow spell slows both sides of a ratio alike
    t_pic, t_stream, t_numpy = ({c[:2]: [] for c in setups} for _ in range(3))
    for _ in range(rounds):
        for cells, ppc, npart, steps, args, work, start, xs, m, np_steps, numpy_run in setups:
            key = (cells, ppc)
            t_pic[key].append(timed_advance(args, steps, work, start, f"PIC at {key}") / (npart * steps))
            t_stream[key].append(timed(lambda: streaming_bound(xs, m, steps, 0.0)) / (npart * steps))
            t_numpy[key].append(timed(numpy_run) / (npart * np_steps))
    rows = []
    for cells, ppc, npart, steps, *_ in setups:
        key = (cells, ppc)
        tp, ts, tn = np.array(t_pic[key]), np.array(t_stream[key]), np.array(t_numpy[key])
        pic_rate = 1.0 / float(np.median(tp))
        rows.append(
            {
                "cells": cells,
                "ppc": ppc,
                "particles": npart,
                "steps": steps,
                "rounds": rounds,
                "pic_particle_steps_per_second": pic_rate,
                "pic_ns_per_particle_step": 1e9 / pic_rate,
                # the spread of the rounds: how much the machine moved while this case was timed
                "pic_ns_quartiles": [float(q) * 1e9 for q in np.percentile(tp, [25, 75])],
                "streaming_particle_steps_per_second": 1.0 / float(np.median(ts)),
                "numpy_particle_steps_per_second": 1.0 / float(np.median(tn)),
                "pic_vs_streaming_ratio": float(np.median(tp / ts)),
                "pic_vs_numpy_speedup": float(np.median(tn / tp)),
            }
        )
    return rows


def bench_lagrangian(sizes, target_zone_steps=2e7):
    from pictune.kernels import lagrangian as k
    from pictune.scenes import get_scene

    rows = []
    scene = get_scene("paper")
    for n in sizes:
        R = np.linspace(0.0, 1.0, n + 1)
        init = scene.initial_state(R)
        area, vol = np.empty(n + 1), np.empty(n)
        k.geometry(R, True, area, vol)
        m = init.density * vol
        node_mass = np.concatenate(([0.5 * m[0]], 0.5 * (m[1:] + m[:-1]), [0.5 * m[-1]]))
        u, rho, eps = np.zeros(n + 1), init.density.copy(), init.specific_internal_energy.copy()
        work = (np.empty(n + 1), np.empty(n + 1), np.empty(n), np.empty(n), np.empty(n + 1))
        steps = max(10, int(target_zone_steps / n))
        call = lambda st: k.advance_to(
            0.0, 1e9, R, u, m, node_mass, rho, eps, area, vol, *work, scene.gamma, True, 1.0, 0.1, 0.4, st, 1.0, 1e9
        )
        call(1)
        t = median_time(lambda: call(steps))
        rows.append({"zones": n, "steps": steps, "lagrangian_zone_steps_per_second": n * steps / t})
    return rows


def bench_scaling(variants=None, rounds=2 * REPEATS + 1):
    """Cost against particle count at fixed steps, and against steps at fixed particles, for every
    variant: the fitted exponents (1 when the cost is linear). Every variant's seven cases are set
    up first (each from the state after the same untimed steps); then ``rounds`` rounds each time
    every case of every variant in turn, so that a case's samples are spread over the whole
    measurement and a slow spell of the machine moves a few samples of every case
    rather than every sample of one variant. A case's cost is its median over the rounds. (With the
    rounds of one variant back to back, two runs timed APIC's, blend's or blend-internal's cases
    in cache about 1.8 times slower than the other variants' while their largest case was not, and
    fitted them exponents of 0.98 to 1.04.) Every case is held at once with a copy of its starting
    state: about 2 GB by count. A run that stops early would time fewer steps, so it stops the bench."""
    from pictune.kernels import pic as k

    def case(cells, ppc, steps, flags, warm):
        """A case timed from the state after ``warm`` untimed steps (the same for every case of
        one fit: the first steps from the initial state cost more than later ones)."""
        scene, s, tau = pic_case(cells, ppc)
        work = s.work()
        args = pic_args(scene, s, tau, *flags)
        k.advance(*args, warm, 1.0, 1e9, *work)
        return args, steps, work, [a.copy() for a in arrays_of(args)], f"{flags} at {(cells, ppc)}"

    particles = [(2500, 8), (10000, 8), (40000, 8), (160000, 8)]
    steps = [10, 40, 160]
    nparts = [c * p for c, p in particles]
    variants = variants or VARIANTS
    cases = {
        name: [case(c, p, 20, flags, 20) for c, p in particles] + [case(5000, 8, n, flags, max(steps)) for n in steps]
        for name, flags in variants.items()
    }
    times = {name: [] for name in variants}
    for _ in range(rounds):
        for name, cs in cases.items():
            times[name].append([timed_advance(*c) for c in cs])
    del cases
    out = {"particles": nparts, "steps": steps, "rounds": rounds, "variants": {}}
    for name in variants:
        med = np.median(np.array(times[name]), axis=0)
        tp, ts = list(med[: len(particles)]), list(med[len(particles) :])
        out["variants"][name] = {
            "seconds_at_20_steps": tp,
            "seconds_at_40000_particles": ts,
            "exponent_particles": float(np.polyfit(np.log(nparts), np.log(tp), 1)[0]),
            "exponent_steps": float(np.polyfit(np.log(steps), np.log(ts), 1)[0]),
        }
    exps = [e for r in out["variants"].values() for e in (r["exponent_particles"], r["exponent_steps"])]
    out["scaling_exponent_min"], out["scaling_exponent_max"] = min(exps), max(exps)
    out["scaling_exponent_particles"] = out["variants"]["pic"]["exponent_particles"]
    out["scaling_exponent_steps"] = out["variants"]["pic"]["exponent_steps"]
    return out


STARTUP = (
    "import time; t = time.perf_counter(); from pictune.run import run; run('paper', 'pic', h=0.1, tau=0.01, ppc=1)"
)


def bench_startup(repeats=3):
    """Wall time of a fresh process that imports the package and runs the smallest case, with
    numba's cache cold (an empty cache folder) and warm (the same folder, second use)."""

    def once(cache):
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", STARTUP], env=env, check=True, capture_output=True)
        return time.perf_counter() - t0

    cold, warm = [], []
    for _ in range(repeats):
        cache = tempfile.mkdtemp(prefix="pictune-numba-")
        try:
            cold.append(once(cache))
            warm.append(once(cache))
        finally:
            shutil.rmtree(cache, ignore_errors=True)
    return {
        "cold_start_seconds": float(np.median(cold)),
        "warm_start_seconds": float(np.median(warm)),
        "cold_runs": cold,
        "warm_runs": warm,
    }


MEMORY = """
import json
from pictune.run import run, warm_up
from pictune.scenes import get_scene

def status(key):
    for line in open("/proc/self/status"):
        if line.startswith(key):
            return int(line.split()[1]) * 1024

warm_up()
base = status("VmRSS:")
with open("/proc/self/clear_refs", "w") as fh:  # reset the peak (VmHWM) to the current size
    fh.write("5")
scene = get_scene("paper", t_end=2e-5, snapshots=[2e-5])
ds = run(scene, "pic", h=1e-4, tau=1e-5, ppc=100, transfer="flip")  # a FLIP run: particles carry u and q
peak = status("VmHWM:")
n, npart = ds.sizes["r"], ds.attrs["particles"]
# particle x, m, u, q and five work arrays (cell, two kernel fractions, gradient, push velocity);
# grid state, geometry, seven work arrays
arrays = 9 * 8 * npart + 13 * 8 * n
print(json.dumps({"particles": npart, "cells": n, "import_rss_bytes": base, "peak_rss_bytes": peak,
                  "array_bytes": arrays, "peak_memory_ratio": (peak - base) / arrays}))
"""


def bench_memory():
    out = subprocess.run([sys.executable, "-c", MEMORY], check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


# the fixed-cost lines of the jobs' logs (pictune.study.jobs)
READY = re.compile(r"ready for the first solve after ([0-9.]+) s")
WROTE = re.compile(r"wrote (\d+) figures \(([A-Za-z ]+)\) in ([0-9.]+) s")


def solver_seconds(results: Path) -> tuple[float, int]:
    """The seconds a study's solvers spent, and the runs they made: the ``wall_seconds`` of every
    run file under ``results`` (sweep points, bisection probes, references), each file once. The
    run store keeps every solved run in its cache and hard-links it into each job folder that uses
    it (pictune.study.store), so a run served again is the same file and was solved once. Files
    without the attribute (the metrics tables) are not runs."""
    import netCDF4

    seen, total, runs = set(), 0.0, 0
    for f in sorted(results.rglob("*.nc")):
        st = f.stat()
        if (st.st_dev, st.st_ino) in seen:
            continue
        seen.add((st.st_dev, st.st_ino))
        with netCDF4.Dataset(f) as ds:
            if "wall_seconds" in ds.ncattrs():
                total += float(ds.getncattr("wall_seconds"))
                runs += 1
    return total, runs


def warm_study_kernels(config) -> None:
    """Load every kernel the study ``config`` runs into numba's cache: the reference's, and PIC's on
    each scene's grid for each of its variants (:func:`pictune.run.warm_up`)."""
    from pictune.run import warm_up
    from pictune.study.configfile import load
    from pictune.study.plan import plan
    from pictune.study.schema import validate

    with tempfile.TemporaryDirectory(prefix="pictune-plan-") as folder:
        plans = plan(validate(load(config), root=ROOT), root=folder)
    warm_up(("lagrangian",))
    for p in plans.values():
        warm_up(("pic",), p.grid, [p.extra_of(v) for v in p.variants])


def bench_study(cores=2, config=ROOT / "config" / "config.yaml"):
    """The default study in a fresh folder (numba cache shared and warm): wall time, the sum of
    solver times (:func:`solver_seconds`), the share of the cores' time outside the solvers,
    1 - solver / (wall x cores), and core utilisation, sum of job times / (wall x cores), with
    job times from Snakemake's benchmark files. The kernels of every scene's grid and variants are
    loaded (compiled, in a fresh clone) into the cache first, untimed: the study measures what its
    jobs cost with a warm cache, and the cold cache is measured apart (:func:`bench_startup`);
    before, a fresh clone's study compiled the multi-D kernels in one of its batches (35 to 39 s)."""
    import pandas as pd

    warm_study_kernels(config)
    work = Path(tempfile.mkdtemp(prefix="pictune-study-"))
    failed = False
    try:
        t0 = time.perf_counter()
        done = subprocess.run(
            [
                str(Path(sys.executable).parent / "snakemake"),
                "-s",
                str(ROOT / "Snakefile"),
                "-d",
                str(work),
                "--configfile",
                str(config),
                "-c",
                str(cores),
                "--quiet",
                "all",
            ],
            capture_output=True,
            text=True,
        )
        if done.returncode:  # the study's own error, not a bare exit status; its folder is kept
            failed = True
            raise RuntimeError(f"the study {config} failed (its folder, logs and all: {work}):\n{done.stderr[-3000:]}")
        wall = time.perf_counter() - t0
        solver, runs = solver_seconds(work / "results")
        jobs = 0.0
        njobs = 0
        for f in (work / "results").glob("*/benchmarks/*.tsv"):
            jobs += float(pd.read_csv(f, sep="\t")["s"].iloc[0])
            njobs += 1
        # fixed costs, from the jobs' own logs (pictune.study.jobs): a batch job's process start to
        # its first solve, and one figure (in the study's figure_formats) of a scene's figure job
        logs = work / "results"
        ready = [float(m) for f in logs.glob("*/logs/batch-*.log") for m in READY.findall(f.read_text())]
        wrote = [m for f in logs.glob("*/logs/figures.log") for m in WROTE.findall(f.read_text())]
        per_figure = [float(t) / int(n) for n, _, t in wrote]
        return {
            "batch_fixed_seconds": float(np.median(ready)) if ready else float("nan"),
            "batch_fixed_seconds_max": max(ready, default=float("nan")),
            "figure_seconds": float(np.median(per_figure)) if per_figure else float("nan"),
            "figure_formats": wrote[0][1] if wrote else "",
            "batch_jobs": len(ready),
            "figures": len(per_figure),
            "study_wall_seconds": wall,
            "study_solver_seconds": solver,
            "study_runs": runs,
            "study_job_seconds": jobs,
            "study_jobs": njobs,
            "cores": cores,
            "study_outside_solver_fraction": 1.0 - solver / (wall * cores),
            "study_outside_core_seconds": wall * cores - solver,
            "core_utilisation": jobs / (wall * cores),
        }
    finally:
        if not failed:
            shutil.rmtree(work, ignore_errors=True)


# The PIC family (pictune.params.PIC: transfer, flip_fraction, energy_carrier, kernel), as kernel flags:
# (FLIP fraction, internal energy carried, kernel code, affine velocity).
VARIANTS = {
    "pic": (0.0, False, 0, False),
    "blend": (0.5, False, 0, False),
    "flip": (1.0, False, 0, False),
    "apic": (0.0, False, 0, True),
    "pic_internal": (0.0, True, 0, False),
    "blend_internal": (0.5, True, 0, False),
    "pic_ngp": (0.0, False, 1, False),
    "pic_quadratic": (0.0, False, 2, False),
}


# The paper's PIC with each kernel (by its code, VARIANTS' third flag), against which a variant's
# cost beyond its kernel's is read.
KERNEL_PIC = {0: "pic", 1: "pic_ngp", 2: "pic_quadratic"}


# The members of issue 21, timed beside the variants (flags as VARIANTS', then the energy carrier and
# XPIC's order; pictune.kernels.entropy, pictune.kernels.xpic). Target: each within 1.3 times PIC.
MEMBERS = {
    "pic_entropy": ((0.0, False, 0, False), "entropy", 1),
    "entropy_quadratic": ((0.0, False, 2, False), "entropy", 1),
    "entropy_blend_quadratic": ((0.5, False, 2, False), "entropy", 1),
    # the same with the drift correction (drift_correction 1): cell arrays only, no particle bytes more
    "entropy_blend_drift": ((0.5, False, 2, False), "entropy", 1, 1.0),
    "xpic2": ((0.0, False, 0, False), "total", 2),
    "xpic3": ((0.0, False, 0, False), "total", 3),
}


def member_bytes(flags, carrier, order) -> int:
    """:func:`step_bytes` of a member of :data:`MEMBERS`: the entropy carrier reads and writes each
    particle's A (its fused block writes the velocity, and a blend reads it too); each of XPIC's
    m - 1 sweeps reads the mass and the kernel weights once more."""
    alpha, internal, kernel, affine = flags
    n = step_bytes(alpha, internal, kernel, affine)
    if carrier == "entropy":
        n += 2 * 8 + (2 * 8 if alpha > 0 else 8) - (4 * 8 if alpha > 0 else 0)
    weights = 2 * 8 + (8 if kernel == 2 else 0)
    return n + (order - 1) * (8 + weights)


def step_bytes(alpha, internal, kernel, affine) -> int:
    """Bytes a step must move per particle, whatever the implementation: its position read and
    written, its mass read, its kernel weights read and written (left cell and fraction; the
    second fraction of the quadratic kernel, code 2: NGP runs the two-cell loops with one), and for
    FLIP-like transfers (alpha > 0) and APIC the carried velocity and energy read and written. The
    grid is a few cells' worth and stays in cache."""
    weights = 2 * 8 + 2 * 8 + (2 * 8 if kernel == 2 else 0)
    carried = 4 * 8 if (alpha > 0 or affine) else 0
    return 2 * 8 + 8 + weights + carried


def streaming_bandwidth(particles, steps):
    """Bytes per second of the streaming kernel on arrays of ``particles`` (reads x and m, writes x)."""
    from benchmarks.kernels import streaming_bound

    x, m = np.random.default_rng(0).random(particles), np.full(particles, 1e-3)
    streaming_bound(x, m, 1, 0.0)
    t = median_time(lambda: streaming_bound(x, m, steps, 0.0))
    return 3 * 8 * particles * steps / t


# The variants' second case: the first's 640,000 particles at 4 a cell (the agreement member runs at 4
# and 8, config/agreement.yaml)
FEW_PPC_CASE = (160000, 4)


def bench_variants(cells=20000, ppc=32, target_particle_steps=2e7, rounds=2 * REPEATS + 1):
    """Cost per particle-step of every variant's step, its ratio to the paper's PIC step, and its
    ratio to the bound of moving the bytes it must move (step_bytes) at the bandwidth that the
    streaming kernel measures on arrays of that size. The variants run in turn, ``rounds`` times
    (one call each a round), so that a slow spell of the machine slows every variant of its round
    alike: a variant's cost is its median over the rounds, its ratio to PIC the median of its
    per-round ratios (one run measured this machine's spells at up to 25%)."""
    from pictune.kernels import pic as k

    cases = {}
    bandwidth = None
    every = {**{name: (flags, "total", 1) for name, flags in VARIANTS.items()}, **MEMBERS}
    for name, (flags, carrier, order, *drift) in every.items():
        scene, s, tau = pic_case(cells, ppc, carrier)
        steps = max(2, int(target_particle_steps / s.x.size))
        if bandwidth is None:
            bandwidth = streaming_bandwidth(s.x.size, steps)
        work = s.work(carrier == "entropy", 0.1 if carrier == "entropy" else np.inf, 1, order, *drift)
        args = pic_args(scene, s, tau, *flags)
        k.advance(*args, steps, 1.0, 1e9, *work)  # compile / load, and the first steps' transient, untimed
        cases[name] = (args, work, steps, s.x.size, [a.copy() for a in arrays_of(args)])
    times = {name: [] for name in every}
    for _ in range(rounds):
        for name, (args, work, steps, count, start) in cases.items():
            # every round from the same state (NGP, with no stable step, blows up a few hundred
            # steps in)
            seconds = timed_advance(args, steps, work, start, f"variant {name!r}")
            times[name].append(1e9 * seconds / (steps * count))
    out = {}
    pic = np.array(times["pic"])
    for name, (flags, carrier, order, *_) in every.items():
        ns = np.array(times[name])
        size = member_bytes(flags, carrier, order)
        bound = 1e9 * size / bandwidth
        out[name] = {
            "ns_per_particle_step": float(np.median(ns)),
            "bytes": size,
            "bound_ns": bound,
            "vs_bound": float(np.median(ns)) / bound,
            "vs_pic": float(np.median(ns / pic)),
            # against the paper's PIC with the same kernel: what the transfer and carrier cost beyond
            # the kernel's own (the quadratic kernel alone is about 1.3 times the top-hat's)
            "vs_pic_same_kernel": float(np.median(ns / np.array(times[KERNEL_PIC[flags[2]]]))),
        }
    return {
        "cells": cells,
        "ppc": ppc,
        "rounds": rounds,
        "bandwidth_bytes_per_second": bandwidth,
        "variants": out,
        "max_variant_vs_pic": max(out[name]["vs_pic"] for name in VARIANTS),
        "max_member_vs_pic": max(out[name]["vs_pic"] for name in MEMBERS),
        "max_member_vs_pic_same_kernel": max(out[name]["vs_pic_same_kernel"] for name in MEMBERS),
    }


# The default study's core time outside the solvers in run o (make bench from a fresh clone of
# 5f70045, 15 December: 128 s wall on 2 cores, 80.6 s solving, 59 jobs: 2 x 128 - 80.6 = 175.4 s, a
# share of 0.685), which issue 22 asks to halve. Against the core time, not the share: the share
# rises when the solvers run faster (a fast hour of the machine, or a faster kernel) with the same
# overhead (24 December: 117.9 s wall, 130.2 s solving, share 0.448; run t: 148 s, 190 s, 0.357;
# outside the solvers 105.6 and 106 s both).
RUN_O_OUTSIDE_SOLVER_CORE_SECONDS = 2 * 128.0 - 80.6

# Targets (docs/performance.md): ratios and costs measured side by side in one run.
TARGETS = {
    "pic_ns_per_particle_step": ("<=", 6.0),
    "pic_vs_numpy_speedup": (">=", 20.0),
    "pic_vs_numpy_speedup_min": (">=", 10.0),
    "max_variant_vs_pic": ("<=", 1.5),
    "max_member_vs_pic": ("<=", 1.3),
    "scaling_exponent_min": ("within", (0.9, 1.1)),
    "scaling_exponent_max": ("within", (0.9, 1.1)),
    "warm_start_seconds": ("<", 2.0),
    "study_outside_solver_fraction": ("<=", 0.15),
    # issue 22: halve the core time outside the solvers of run o (make bench at 5f70045: 175.4 s)
    "study_outside_core_seconds_vs_run_o": ("<=", 0.5),
    "core_utilisation": (">=", 0.85),
    "peak_memory_ratio": ("<", 4.0),
    # planning (benchmarks.plan): a 100,000-point study's dry run, the plan's growth with the points,
    # and a job's fixed cost at the smallest and the largest size (the study's size must not show)
    "plan_dry_run_seconds": ("<", 60.0),
    "plan_exponent": ("<=", 1.1),
    "plan_first_solve_ratio": ("<=", 1.2),
    # the multi-D solver (benchmarks.multid; issue 23, section 5): the (r, z) step per particle-step
    # against the 1-D step's at the same particles and ppc, one run's speed-up on 2 threads and its
    # results against one thread's (round-off), the 640,000-particle (r, z) run to t = 0.35 (s)
    "multid_step_vs_1d_max": ("<=", 2.0),
    "multid_parallel_speedup": (">=", 1.7),
    "multid_threads_difference": ("<", 1e-10),
    "multid_rz_large_seconds": ("<", 60.0),
}


def verdict(key, value):
    kind, target = TARGETS[key]
    if kind == "within":
        return target[0] <= value <= target[1], f"in [{target[0]}, {target[1]}]"
    ok = {"<=": value <= target, ">=": value >= target, "<": value < target}[kind]
    return ok, f"{kind} {target}"


def evaluate(out: dict) -> dict:
    """Every target of :data:`TARGETS` whose figure ``out`` holds, finite (a skipped part's figures
    are NaN or absent): its value, the target and whether it was met."""
    figures = {key: out.get(key, float("nan")) for key in TARGETS}
    return {
        key: {"value": value, "target": verdict(key, value)[1], "met": bool(verdict(key, value)[0])}
        for key, value in figures.items()
        if np.isfinite(value)
    }


def _commit() -> str:
    """The checkout's commit, with '+changes' when its tracked files differ from it."""
    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True, check=True)
        dirty = subprocess.run(["git", "diff", "--quiet", "HEAD"], cwd=ROOT, capture_output=True).returncode != 0
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return sha.stdout.strip() + ("+changes" if dirty else "")


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=str(ROOT / "results" / "bench" / "bench.json"))
    ap.add_argument("--skip-study", action="store_true", help="do not run the default study (saves ~2 min)")
    ap.add_argument("--skip-plan", action="store_true", help="do not time the planning of large studies (saves ~5 min)")
    ap.add_argument(
        "--skip-multid",
        action="store_true",
        help="do not run the multi-D benchmarks (benchmarks.multid; saves 4 to 8 min)",
    )
    ap.add_argument(
        "--skip-multid-large",
        action="store_true",
        help="without the multi-D 640,000- and 1,000,000-particle runs (saves 2 to 4 min)",
    )
    ap.add_argument("--readme", default=str(ROOT / "README.md"), help="README whose table is rewritten ('' for none)")
    args = ap.parse_args(argv)
    import numba
    import xarray

    import pictune

    out = {
        "machine": {
            "cores": os.cpu_count(),
            "python": platform.python_version(),
            "platform": platform.platform(),
            "numba_threads": numba.config.NUMBA_NUM_THREADS,
        },
        "versions": {
            "pictune": pictune.__version__,
            "numpy": np.__version__,
            "numba": numba.__version__,
            "xarray": xarray.__version__,
        },
        "repeats": REPEATS,
        "commit": _commit(),
        "date": time.strftime("%Y-%m-%d"),
    }
    print("PIC step throughput ...", flush=True)
    pic = bench_pic([(200, 4), (200, 32), (2000, 4), (2000, 32), (20000, 4), (20000, 32)])
    print("PIC variants ...", flush=True)
    variants = bench_variants()
    # the same particles at 4 a cell, where the per-cell work (the adiabat carrier's pow and shock
    # detector, runs of four particles) weighs eight times as much: reported, no target
    variants_few = bench_variants(*FEW_PPC_CASE)
    print("Lagrangian step throughput ...", flush=True)
    lag = bench_lagrangian([1000, 10000, 100000])
    print("scaling ...", flush=True)
    scaling = bench_scaling()
    print("start-up ...", flush=True)
    startup = bench_startup()
    print("memory ...", flush=True)
    memory = bench_memory()
    study = {} if args.skip_study else (print("the default study ...", flush=True) or bench_study())
    planning = {}
    if not args.skip_plan:
        from benchmarks.plan import SIZES, bench_plan

        print("planning large studies ...", flush=True)
        planning = bench_plan(SIZES, SIZES[-1:], [SIZES[0], SIZES[-1]])
    multi = {}
    if not args.skip_multid:
        from benchmarks.multid import HEADLINE, bench_multid

        print("multi-D PIC ...", flush=True)
        multi = bench_multid(large=not args.skip_multid_large)
        out.update({key: multi[key] for key in HEADLINE})
    largest = pic[-1]
    out.update(
        {
            "pic_ns_per_particle_step": largest["pic_ns_per_particle_step"],
            "pic_vs_bandwidth_bound": variants["variants"]["pic"]["vs_bound"],
            "pic_vs_streaming_ratio": largest["pic_vs_streaming_ratio"],
            "pic_vs_numpy_speedup": largest["pic_vs_numpy_speedup"],
            "pic_vs_numpy_speedup_min": min(r["pic_vs_numpy_speedup"] for r in pic),
            "scaling_exponent_particles": scaling["scaling_exponent_particles"],
            "scaling_exponent_min": scaling["scaling_exponent_min"],
            "scaling_exponent_max": scaling["scaling_exponent_max"],
            "batch_fixed_seconds": study.get("batch_fixed_seconds", float("nan")),
            "figure_seconds": study.get("figure_seconds", float("nan")),
            "warm_start_seconds": startup["warm_start_seconds"],
            "cold_start_seconds": startup["cold_start_seconds"],
            "study_outside_solver_fraction": study.get("study_outside_solver_fraction", float("nan")),
            "study_outside_core_seconds": study.get("study_outside_core_seconds", float("nan")),
            "study_outside_core_seconds_vs_run_o": study.get("study_outside_core_seconds", float("nan"))
            / RUN_O_OUTSIDE_SOLVER_CORE_SECONDS,
            "core_utilisation": study.get("core_utilisation", float("nan")),
            "plan_dry_run_seconds": planning.get("dry_run_seconds", float("nan")),
            "plan_exponent": planning.get("plan_exponent", float("nan")),
            "plan_first_solve_ratio": planning.get("first_solve_ratio", float("nan")),
            "peak_memory_ratio": memory["peak_memory_ratio"],
            "pic_particle_steps_per_second": largest["pic_particle_steps_per_second"],
            "max_variant_vs_pic": variants["max_variant_vs_pic"],
            "max_member_vs_pic": variants["max_member_vs_pic"],
            "max_member_vs_pic_same_kernel": variants["max_member_vs_pic_same_kernel"],
            "variants": variants,
            "variants_few_ppc": variants_few,
            "max_member_vs_pic_few_ppc": variants_few["max_member_vs_pic"],
            "lagrangian_zone_steps_per_second": lag[-1]["lagrangian_zone_steps_per_second"],
            "pic": pic,
            "lagrangian": lag,
            "scaling": scaling,
            "startup": startup,
            "memory": memory,
            "study": study,
            "planning": planning,
            "multid": multi,
        }
    )
    out["targets"] = evaluate(out)
    path = Path(args.out)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=2))
    print(
        f"\n{'cells':>6} {'ppc':>4} {'PIC p-steps/s':>14} {'stream':>11} {'numpy':>11} "
        f"{'PIC/stream':>10} {'vs numpy':>9}"
    )
    for r in pic:
        print(
            f"{r['cells']:>6} {r['ppc']:>4} {r['pic_particle_steps_per_second']:>14.3g} "
            f"{r['streaming_particle_steps_per_second']:>11.3g} {r['numpy_particle_steps_per_second']:>11.3g} "
            f"{r['pic_vs_streaming_ratio']:>10.2f} {r['pic_vs_numpy_speedup']:>9.1f}"
        )
    print(f"\n{'zones':>7} {'zone-steps/s':>13}")
    for r in lag:
        print(f"{r['zones']:>7} {r['lagrangian_zone_steps_per_second']:>13.3g}")
    print()
    for key in [k for k in out if isinstance(out[k], float)]:
        t = out["targets"].get(key)
        mark = "" if t is None else f"   target {t['target']}: {'met' if t['met'] else 'MISSED'}"
        print(f"{key:34s} {out[key]:.4g}{mark}")
    print(f"\nwritten: {path}")
    if args.readme:
        from benchmarks.readme import update

        update(Path(args.readme), out)
        print(f"table rewritten: {args.readme}")


if __name__ == "__main__":
    main()
