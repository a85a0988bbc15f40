"""The multi-D PIC solver's speed and memory (issue 23, section 5): ``make bench`` runs
:func:`bench_multid` and writes its figures into results/bench/bench.json; this module alone
writes results/bench/multid.json.

    .venv/bin/python -m benchmarks.multid                 # 8 minutes on 2 cores at a load of 3 to 6
    .venv/bin/python -m benchmarks.multid --skip-large    # without the 640,000- and 1,000,000-particle runs

Six measurements, on the paper scene:

1. the (r, z) step's cost per particle-step against the 1-D spherical step's at the same particle
   count and ppc (n^2 cells of 1-D against n x n cells of 2-D), timed in turn round after round,
   each call from the same warmed-up state (target: at most 2);
2. the parallel speed-up of one (r, z) run with 2 threads against 1: in a subprocess started with
   NUMBA_NUM_THREADS=2 (``make bench`` exports 1 for everything, and numba reads it once, when it
   starts), the same run with threads=1 and threads=2 in turn (target: at least 1.7), its results
   compared (they differ by the order of the deposit's sums only: round-off), and the step alone
   with 1 and 2 threads in turn;
3. the (r, z) run at h = 1/200, ppc 16 (640,000 particles) to t = 0.35 with every core's thread, in
   a subprocess (target: under 60 s, the run's own wall_seconds);
4. the octant run at h = 1/50, ppc 8 (1,000,000 particles) to t = 0.35 likewise: its time, and its
   peak memory above the process after its warm-up against the bytes of its arrays (reported);
5. the (r, z) step's cost exponents in particles (at fixed steps) and in steps (at fixed particles);
6. the (r, z) step with the quadratic kernel against the top-hat's, for the paper's PIC and for the
   agreement member (the adiabat carrier, the half blend and the drift correction), reported.

The runs take the paper's step, tau = 0.2 h / c0 with c0 = 5/3 the ambient sound speed; the step
timings (1, 2, 5) take the 1-D benchmarks' tau = 0.2 h / max(c + |u|) of the initial state.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
ROUNDS = 11

# (n, ppc): the (r, z) grid's n x n cells against 1-D's n^2 cells at the same ppc (the same particles)
COMPARE = [(200, 4), (100, 16)]
# the cost fits: particles (n cells a side, ppc 4) at FIT_STEPS steps; steps at FIT_N
FIT_PARTICLES, FIT_STEPS, FIT_N, FIT_STEP_COUNTS = [50, 100, 200, 400], 10, 100, [5, 20, 80]
PARALLEL = (100, 16)  # (n, ppc) of the run timed with 1 and 2 threads: 160,000 particles
# Rounds of that run with 1 and 2 threads in turn: the run takes 0.3 to 0.6 s, and with 3 rounds its
# speed-up measured 1.61 to 1.84 in three runs of child_parallel in a row on an idle machine
# (25 December); the median of 7 is steadier.
RUN_ROUNDS = 7
LARGE_RZ = (200, 16)  # 640,000 particles
LARGE_XYZ = (50, 8)  # 1,000,000 particles
QUICK = {
    "compare": [(8, 4), (4, 16)],
    "fit_particles": [4, 6, 8],
    "fit_steps": 2,
    "fit_n": 6,
    "fit_step_counts": [2, 4, 8],
    "parallel": (6, 4),
    "large_rz": (10, 4),
    "large_xyz": (6, 8),
    "kernels": (6, 4),
    "t_end": 0.01,
    "rounds": 3,
    "run_rounds": 1,
    "target_particle_steps": 1e3,
}


def arrays_of(args) -> list:
    return [a for a in args if isinstance(a, np.ndarray)]


# The scheme of every timed step: the paper's gradient, PIC (FLIP fraction 0), the total energy
# carried (so no entropy carrier: its flags off, its threshold infinite, no drift correction).
SCHEME = {"paper_gradient": True, "alpha": 0.0, "internal": False, "entropy": False, "threshold": np.inf, "width": 0,
          "drift": 0.0}  # fmt: skip
# The scheme of config/agreement.yaml's entropy_drift (the adiabat carrier, the half blend, the drift
# correction; the detector's defaults, pictune.params): the member that agrees in detail in 1-D.
MEMBER = {"alpha": 0.5, "entropy": True, "threshold": 0.1, "width": 1, "drift": 1.0}
# (n, ppc) of the (r, z) kernels' comparison: the quadratic kernel's step against the top-hat's
KERNELS = (200, 4)


def advance_arguments(k, s, tau, gamma, grid, scheme=None):
    """pictune.kernels.multid.advance's arguments for the State ``s`` as (those before ``nsteps``,
    those after ``e_ref`` and ``energy_tol``), matched by name to its parameters: the state's
    advance_args() first, then the step and :data:`SCHEME`, and any other parameter the State's
    attribute of its name (keys, spare, counts, take, acc, ...), so that a work array the
    kernels gain is passed as the driver passes it (pictune.multid.solve)."""
    import inspect

    names = list(inspect.signature(k.advance.py_func).parameters)
    lead = s.advance_args()
    values = dict(zip(names, lead))
    values.update(SCHEME, tau=tau, gamma=gamma, cyl=grid == "rz")
    values.update(scheme or {})
    missing = [p for p in names if p not in values and p not in ("nsteps", "e_ref", "energy_tol") and not hasattr(s, p)]
    if missing:
        raise RuntimeError(f"pictune.kernels.multid.advance has parameters the bench cannot fill: {missing}")
    args = [values[p] if p in values else getattr(s, p, None) for p in names]
    i = names.index("nsteps")
    assert names[i + 1 : i + 3] == ["e_ref", "energy_tol"], names
    return tuple(args[:i]), tuple(args[i + 3 :])


class Case:
    """A multi-D state ready to step: the arguments of pictune.kernels.multid.advance, its starting
    arrays (copied back before every timed call, untimed) and its thread count."""

    def __init__(self, n, ppc, grid="rz", threads=1, warm=0, kernel="tophat", member=False):
        from pictune import multid
        from pictune.kernels import multid as k
        from pictune.scenes import get_scene

        scene = get_scene("paper")
        h = scene.length / n
        s = multid.initial_state(scene, h, ppc, grid, "entropy" if member else "total", threads, kernel)
        tau = 0.2 * h / scene.max_signal_speed()
        self.k, self.threads, self.particles, self.n, self.ppc = k, threads, int(s.m.size), n, ppc
        self.head, self.work = advance_arguments(k, s, tau, scene.gamma, grid, MEMBER if member else {})
        self.what = f"{grid} at n = {n}, ppc = {ppc}, {threads} thread(s), kernel {kernel}" + (", member" * member)
        if warm:
            self.advance(warm)  # the kernels loaded (or compiled) and the first steps' transient, untimed
        self.start = [a.copy() for a in arrays_of(self.head + self.work)]

    def advance(self, steps):
        import numba

        numba.set_num_threads(self.threads)
        code, done = self.k.advance(*self.head, steps, 1.0, 1e9, *self.work)
        if code != self.k.OK or done != steps:
            raise RuntimeError(f"{self.what} stopped after {done} of {steps} steps (code {code})")

    def timed(self, steps) -> float:
        """Seconds of ``steps`` steps from the starting state (put back first, untimed)."""
        for a, a0 in zip(arrays_of(self.head + self.work), self.start):
            np.copyto(a, a0)
        t0 = time.perf_counter()
        self.advance(steps)
        return time.perf_counter() - t0


def bench_compare(cases=COMPARE, target_particle_steps=3e6, rounds=ROUNDS):
    """ns per particle-step of the (r, z) step against the 1-D spherical step at the same particles
    and ppc. Every case is set up and warmed up (one untimed call of its steps) first; then every
    round times each 2-D and 1-D case in turn, so that a slow spell of the machine slows both sides
    of a ratio alike: a cost is the median over the rounds, a ratio the median of the per-round
    ratios."""
    from benchmarks.__main__ import arrays_of as arrays_1d
    from benchmarks.__main__ import pic_args, pic_case, timed_advance
    from pictune.kernels import pic as k1

    setups = []
    for n, ppc in cases:
        two = Case(n, ppc)
        steps2 = max(2, int(target_particle_steps / two.particles))
        two.advance(steps2)
        two.start = [a.copy() for a in arrays_of(two.head + two.work)]
        scene, s, tau = pic_case(n * n, ppc)
        # about as long a call as the 2-D case's (the 1-D step is some four times cheaper), within
        # the scene's end time with its warm-up
        steps1 = max(2, min(int(4 * target_particle_steps / s.x.size), int(scene.t_end / tau) // 2))
        work, args = s.work(), pic_args(scene, s, tau)
        k1.advance(*args, steps1, 1.0, 1e9, *work)  # warmed up as the 2-D state is
        start = [a.copy() for a in arrays_1d(args)]
        setups.append((n, ppc, two, steps2, s.x.size, steps1, args, work, start))
    t2, t1 = ({c[:2]: [] for c in setups} for _ in range(2))
    for _ in range(rounds):
        for n, ppc, two, steps2, count1, steps1, args, work, start in setups:
            t2[n, ppc].append(two.timed(steps2) / (two.particles * steps2))
            what = f"1-D PIC at ({n * n}, {ppc})"
            t1[n, ppc].append(timed_advance(args, steps1, work, start, what) / (count1 * steps1))
    rows = []
    for n, ppc, two, steps2, count1, steps1, *_ in setups:
        a, b = np.array(t2[n, ppc]), np.array(t1[n, ppc])
        rows.append(
            {
                "n": n,
                "ppc": ppc,
                "particles_2d": two.particles,
                "cells_1d": n * n,
                "particles_1d": int(count1),
                "steps_2d": steps2,
                "steps_1d": steps1,
                "rounds": rounds,
                "ns_per_particle_step_2d": 1e9 * float(np.median(a)),
                "ns_per_particle_step_1d": 1e9 * float(np.median(b)),
                "ns_quartiles_2d": [1e9 * float(q) for q in np.percentile(a, [25, 75])],
                "ratio_2d_vs_1d": float(np.median(a / b)),
            }
        )
    return rows


def bench_kernels(case=KERNELS, target_particle_steps=3e6, rounds=ROUNDS):
    """ns per particle-step of the (r, z) step with the top-hat and the quadratic kernel, for the
    paper's PIC and for the agreement member (:data:`MEMBER`), each timed in turn round after round
    as :func:`bench_compare`; the ratios quadratic / top-hat are medians of the per-round ratios."""
    n, ppc = case
    cases = {(kernel, member): Case(n, ppc, kernel=kernel, member=member)
             for member in (False, True) for kernel in ("tophat", "quadratic")}  # fmt: skip
    steps = {}
    for key, c in cases.items():
        steps[key] = max(2, int(target_particle_steps / c.particles))
        c.advance(steps[key])  # warmed up, and past the first steps' transient
        c.start = [a.copy() for a in arrays_of(c.head + c.work)]
    times = {key: [] for key in cases}
    for _ in range(rounds):
        for key, c in cases.items():
            times[key].append(c.timed(steps[key]) / (c.particles * steps[key]))
    t = {key: np.array(v) for key, v in times.items()}
    out = {"n": n, "ppc": ppc, "particles": cases["tophat", False].particles, "rounds": rounds}
    for member, name in ((False, "pic"), (True, "member")):
        for kernel in ("tophat", "quadratic"):
            out[f"ns_{name}_{kernel}"] = 1e9 * float(np.median(t[kernel, member]))
        out[f"ratio_{name}"] = float(np.median(t["quadratic", member] / t["tophat", member]))
    return out


def exponent(x, y) -> float:
    """Slope of log y against log x (least squares)."""
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


def bench_fit(particles=FIT_PARTICLES, steps=FIT_STEPS, n_steps=FIT_N, step_counts=FIT_STEP_COUNTS, rounds=ROUNDS):
    """The (r, z) step's cost against particles (n x n cells at ppc 4, ``steps`` steps, each case
    from the state after the same untimed steps) and against steps (n_steps x n_steps cells, from
    the state after max(step_counts) untimed steps), timed in rounds of every case in turn; a case's
    cost is its median over the rounds, and the exponents are the fits' slopes (1 when the cost is
    linear)."""
    cases = [(Case(n, 4, warm=steps), steps) for n in particles]
    cases += [(Case(n_steps, 4, warm=max(step_counts)), s) for s in step_counts]
    times = [[c.timed(s) for c, s in cases] for _ in range(rounds)]
    med = np.median(np.array(times), axis=0)
    tp, ts = [float(t) for t in med[: len(particles)]], [float(t) for t in med[len(particles) :]]
    counts = [c.particles for c, _ in cases[: len(particles)]]
    return {
        "ppc": 4,
        "particles": counts,
        "steps": steps,
        "seconds_at_fixed_steps": tp,
        "particles_at_fixed_particles": cases[-1][0].particles,
        "step_counts": list(step_counts),
        "seconds_at_fixed_particles": ts,
        "rounds": rounds,
        "ns_per_particle_step": [1e9 * t / (p * steps) for t, p in zip(tp, counts)],
        "exponent_particles": exponent(counts, tp),
        "exponent_steps": exponent(step_counts, ts),
    }


def paper_scene(t_end):
    """The paper scene to ``t_end`` (its own snapshots up to there) and its paper step's Courant
    factor: tau = 0.2 h / c0, c0 = 5/3 the ambient sound speed."""
    from pictune.scenes import get_scene

    scene = get_scene("paper", t_end=t_end)
    return scene, 0.2 / scene.ambient_sound_speed


def _status_kb(key):
    for line in open("/proc/self/status"):
        if line.startswith(key):
            return int(line.split()[1]) * 1024
    return -1


def warm_up(ppc, grid="rz", threads=2):
    """A tiny run on ``grid``: the kernels loaded from numba's cache (or compiled) before any timing."""
    from pictune.run import run
    from pictune.scenes import get_scene

    run(get_scene("paper", t_end=0.02, snapshots=[0.02]), "pic", grid=grid, h=0.25, tau=0.01, ppc=ppc, threads=threads)


def child_parallel(n, ppc, t_end, step_rounds, run_rounds, target_particle_steps):
    """In a process with NUMBA_NUM_THREADS >= 2: the (r, z) step with 1 and 2 threads in turn
    (:class:`Case`), then the same run with threads=1 and threads=2 in turn, ``run_rounds`` times."""
    import numba

    from pictune.run import run

    one, two = Case(n, ppc, threads=1), Case(n, ppc, threads=2)
    steps = max(2, int(target_particle_steps / one.particles))
    for c in (one, two):
        c.advance(steps)
        c.start = [a.copy() for a in arrays_of(c.head + c.work)]
    s1, s2 = [], []
    for _ in range(step_rounds):
        s1.append(one.timed(steps))
        s2.append(two.timed(steps))
    scene, courant = paper_scene(t_end)
    h = scene.length / n
    params = dict(grid="rz", h=h, tau=courant * h, ppc=ppc)
    warm_up(ppc)
    r1, r2, first = [], [], None
    for _ in range(run_rounds):
        a = run(scene, "pic", **params, threads=1)
        b = run(scene, "pic", **params, threads=2)
        for ds in (a, b):
            if ds.attrs["status"] != "ok":
                raise RuntimeError(f"the rz run at {params}: {ds.attrs['status']}, {ds.attrs['failure_reason']}")
        r1.append(float(a.attrs["wall_seconds"]))
        r2.append(float(b.attrs["wall_seconds"]))
        first = first or (a, b)
    a, b = first
    fields = [v for v in a.data_vars if a[v].dims[:1] == ("time",) and a[v].ndim == 3]
    diff = {v: float(np.nanmax(np.abs(a[v].values - b[v].values)) / np.nanmax(np.abs(a[v].values))) for v in fields}
    return {
        "n": n,
        "ppc": ppc,
        "particles": one.particles,
        "numba_threads": numba.config.NUMBA_NUM_THREADS,
        "threading_layer": numba.threading_layer(),
        "step_steps": steps,
        "step_seconds_1": s1,
        "step_seconds_2": s2,
        "step_speedup": float(np.median(np.array(s1) / np.array(s2))),
        "t_end": t_end,
        "run_steps": int(a.attrs["steps"]),
        "run_seconds_1": r1,
        "run_seconds_2": r2,
        "run_speedup": float(np.median(np.array(r1) / np.array(r2))),
        "same_steps": bool(a.attrs["steps"] == b.attrs["steps"]),
        "relative_difference": diff,
        "max_relative_difference": max(diff.values()),
    }


def child_run(grid, n, ppc, t_end, threads):
    """In a process with NUMBA_NUM_THREADS >= threads: one run to ``t_end`` with ``threads``
    threads after a tiny warm-up run (the kernels loaded), its wall time, and its peak memory above
    the process after the warm-up (VmHWM, reset first) against the bytes of its arrays (counted from
    a state built after the run: particles, grid, work, and the snapshots the run keeps)."""
    from pictune import multid
    from pictune.run import run

    scene, courant = paper_scene(t_end)
    h = scene.length / n
    warm_up(ppc, grid, threads)
    base = _status_kb("VmRSS:")
    with open("/proc/self/clear_refs", "w") as fh:  # reset the peak (VmHWM) to the current size
        fh.write("5")
    t0 = time.perf_counter()
    ds = run(scene, "pic", grid=grid, h=h, tau=courant * h, ppc=ppc, threads=threads)
    seconds = time.perf_counter() - t0
    peak = _status_kb("VmHWM:")
    if ds.attrs["status"] != "ok":
        raise RuntimeError(
            f"the {grid} run at n = {n}, ppc = {ppc}: {ds.attrs['status']}, {ds.attrs['failure_reason']}"
        )
    s = multid.initial_state(scene, h, ppc, grid, "total", threads)
    d, cells, count = s.xs.shape[0], s.rho.size, s.m.size
    held = [getattr(s, f.name) for f in dataclasses.fields(s)]
    held = [a for a in held if isinstance(a, np.ndarray)] + [s.g.vol]
    # the particles' arrays (positions, velocities, mass, energy, their int64 keys and the sort's
    # copy); the grid's (fields, take, acc, and any other the State holds, and the cell volumes)
    particle_bytes = sum(a.nbytes for a in held if a.shape[-1] == count)
    grid_bytes = sum(a.nbytes for a in held if a.shape[-1] != count)
    # the fields the run keeps at every snapshot: density, internal energy, D velocities, pressure, temperature
    snapshot_bytes = (4 + d) * len(scene.snapshots) * cells * 8
    arrays = particle_bytes + grid_bytes + snapshot_bytes
    return {
        "grid": grid,
        "n": n,
        "ppc": ppc,
        "h": h,
        "tau": courant * h,
        "t_end": t_end,
        "threads": threads,
        "particles": int(ds.attrs["particles"]),
        "cells": int(ds.attrs["cells"]),
        "steps": int(ds.attrs["steps"]),
        "wall_seconds": float(ds.attrs["wall_seconds"]),
        "run_call_seconds": seconds,
        "ns_per_particle_step": 1e9 * float(ds.attrs["wall_seconds"]) / (ds.attrs["particles"] * ds.attrs["steps"]),
        "base_rss_bytes": base,
        "peak_rss_bytes": peak,
        "particle_bytes": particle_bytes,
        "grid_bytes": grid_bytes,
        "snapshot_bytes": snapshot_bytes,
        "snapshots": len(scene.snapshots),
        "array_bytes": arrays,
        "peak_memory_ratio": (peak - base) / arrays,
    }


CHILD = (
    "import json, sys; from benchmarks import multid; "
    "print(json.dumps(getattr(multid, sys.argv[1])(**json.loads(sys.argv[2]))))"
)


def in_subprocess(function, numba_threads, **kwargs) -> dict:
    """``function(**kwargs)`` of this module in a fresh process started with NUMBA_NUM_THREADS =
    ``numba_threads`` and OMP_NUM_THREADS likewise (the environment make bench gives every process
    says 1 for both); its JSON result and the process's wall seconds (imports and kernel loading
    included)."""
    threads = str(numba_threads)
    env = {**os.environ, "NUMBA_NUM_THREADS": threads, "OMP_NUM_THREADS": threads, "PYTHONPATH": str(ROOT)}
    t0 = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-c", CHILD, function, json.dumps(kwargs)], cwd=ROOT, env=env, capture_output=True, text=True
    )
    if done.returncode:
        raise RuntimeError(f"benchmarks.multid.{function}({kwargs}) failed:\n{done.stderr[-3000:]}")
    return {**json.loads(done.stdout.strip().splitlines()[-1]), "process_seconds": time.perf_counter() - t0}


def bench_multid(large=True, quick=False, threads=None) -> dict:
    """Every multi-D figure, and the headline keys make bench gives targets to (NaN when skipped);
    the large runs with ``threads`` threads (default: one a core), ``quick`` at tiny sizes (seconds:
    it checks the bench, not the speed)."""
    q = QUICK if quick else {}
    rounds = q.get("rounds", ROUNDS)
    target = q.get("target_particle_steps", 3e6)
    t_end = q.get("t_end", 0.35)
    cores = os.cpu_count() or 1
    load = {"start": os.getloadavg()}  # this machine is shared: the load beside every figure
    print("  multi-D: the (r, z) step against the 1-D step ...", flush=True)
    compare = bench_compare(q.get("compare", COMPARE), target, rounds)
    load["compare"] = os.getloadavg()
    print("  multi-D: cost exponents of the (r, z) step ...", flush=True)
    fit = bench_fit(
        q.get("fit_particles", FIT_PARTICLES),
        q.get("fit_steps", FIT_STEPS),
        q.get("fit_n", FIT_N),
        q.get("fit_step_counts", FIT_STEP_COUNTS),
        rounds,
    )
    load["fit"] = os.getloadavg()
    print("  multi-D: the (r, z) step with the quadratic kernel against the top-hat ...", flush=True)
    kernels = bench_kernels(q.get("kernels", KERNELS), target, rounds)
    load["kernels"] = os.getloadavg()
    print("  multi-D: one (r, z) run with 1 and 2 threads (a subprocess with NUMBA_NUM_THREADS=2) ...", flush=True)
    n, ppc = q.get("parallel", PARALLEL)
    parallel = in_subprocess(
        "child_parallel",
        2,
        n=n,
        ppc=ppc,
        t_end=t_end,
        step_rounds=rounds,
        run_rounds=q.get("run_rounds", RUN_ROUNDS),
        target_particle_steps=target,
    )
    load["parallel"] = os.getloadavg()
    runs = {}
    if large:
        threads = threads or max(1, cores)
        for key, grid, (n, ppc) in (
            ("rz", "rz", q.get("large_rz", LARGE_RZ)),
            ("xyz", "xyz", q.get("large_xyz", LARGE_XYZ)),
        ):
            print(f"  multi-D: the {grid} run at n = {n}, ppc = {ppc} with {threads} threads ...", flush=True)
            runs[key] = in_subprocess("child_run", threads, grid=grid, n=n, ppc=ppc, t_end=t_end, threads=threads)
            load[key] = os.getloadavg()
    nan = float("nan")
    return {
        "compare": compare,
        "fit": fit,
        "kernels": kernels,
        "parallel": parallel,
        "runs": runs,
        "quick": quick,
        # the 1-, 5- and 15-minute load averages (os.getloadavg) at the start and after each part
        "load": load,
        # the headline figures (targets in benchmarks.__main__.TARGETS)
        "multid_step_vs_1d_max": max(r["ratio_2d_vs_1d"] for r in compare),
        "multid_parallel_speedup": parallel["run_speedup"],
        "multid_parallel_step_speedup": parallel["step_speedup"],
        "multid_threads_difference": parallel["max_relative_difference"],
        "multid_rz_large_seconds": runs["rz"]["wall_seconds"] if runs else nan,
        "multid_xyz_large_seconds": runs["xyz"]["wall_seconds"] if runs else nan,
        "multid_xyz_large_peak_memory_ratio": runs["xyz"]["peak_memory_ratio"] if runs else nan,
        "multid_exponent_particles": fit["exponent_particles"],
        "multid_exponent_steps": fit["exponent_steps"],
        "multid_quadratic_vs_tophat": kernels["ratio_pic"],
        "multid_member_quadratic_vs_tophat": kernels["ratio_member"],
    }


HEADLINE = (
    "multid_step_vs_1d_max",
    "multid_parallel_speedup",
    "multid_parallel_step_speedup",
    "multid_threads_difference",
    "multid_rz_large_seconds",
    "multid_xyz_large_seconds",
    "multid_xyz_large_peak_memory_ratio",
    "multid_exponent_particles",
    "multid_exponent_steps",
    "multid_quadratic_vs_tophat",
    "multid_member_quadratic_vs_tophat",
)


def main(argv=None) -> dict:
    from benchmarks.__main__ import _commit, evaluate

    ap = argparse.ArgumentParser(prog="python -m benchmarks.multid", description=__doc__.split("\n\n")[0])
    ap.add_argument("--skip-large", action="store_true", help="without the 640,000- and 1,000,000-particle runs")
    ap.add_argument("--quick", action="store_true", help="tiny sizes (seconds): checks the bench, not the speed")
    ap.add_argument("--out", default=str(ROOT / "results" / "bench" / "multid.json"))
    args = ap.parse_args(argv)
    out = {"commit": _commit(), "date": time.strftime("%Y-%m-%d"), "cores": os.cpu_count()}
    out.update(bench_multid(large=not args.skip_large, quick=args.quick))
    out["targets"] = evaluate({k: out[k] for k in HEADLINE})
    path = Path(args.out)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=1) + "\n")
    for key in HEADLINE:
        t = out["targets"].get(key)
        mark = "" if t is None else f"   target {t['target']}: {'met' if t['met'] else 'MISSED'}"
        print(f"{key:36s} {out[key]:.4g}{mark}")
    print(
        "load averages (1, 5, 15 min): "
        + ", ".join(f"{k} {v[0]:.2f} {v[1]:.2f} {v[2]:.2f}" for k, v in out["load"].items())
    )
    print(f"written: {path}")
    return out


if __name__ == "__main__":
    main()
