"""What planning a large study costs: the plan, the dry run, and a job's time to its first solve.

    .venv/bin/python -m benchmarks.plan                 # writes results/bench/plan.json
    .venv/bin/python -m benchmarks.plan --quick         # smaller sizes (a minute or two)

The studies are config/paper.yaml's ``paper`` scene alone, widened: its 8 variants times n_h cell
sizes (h = 1/20, 1/25, 1/30, ...: coarse, so that the points are cheap and batches hold many)
times n_sigma Courant numbers in [0.02, 0.6] times 10 ppc (2 to 20). Three figures:

- the plan (:func:`pictune.study.plan.plan` on the validated config, in this process) at several
  sizes, in CPU seconds of this process (a machine shared with other work slows the wall clock,
  not the work), and its cost exponent in points: the slope of log seconds against log points
  (target at most 1.1);
- ``snakemake -n`` of the largest study in a fresh folder: wall seconds (target under 60 s at
  100,000 points) and the CPU seconds it used;
- a sweep batch job's time from its process start to its first solve (the job's own log line,
  pictune.study.jobs), at a small and the largest size: the study's size must not show in it.
  That study is run for one batch target (its reference at 200 cells, so that it is quick), with
  ``batch_size: 5`` so that the job measured solves a few cheap points.
"""

from __future__ import annotations

import argparse
import json
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
PPC = list(range(2, 21, 2))
VARIANTS = (
    8  # the first 8 of the paper scene's (pic, flip, apic, quadratic, blend, blend90, pic_internal, blend_internal)
)
READY = re.compile(r"ready for the first solve after ([0-9.]+) s")


def wide_config(n_h: int, n_sigma: int, **top) -> dict:
    """config/paper.yaml's paper scene alone, widened to 8 variants x n_h x n_sigma x 10 ppc."""
    with open(ROOT / "config" / "paper.yaml") as fh:
        config = yaml.safe_load(fh)
    scene = config["scenes"]["paper"]
    scene["paper_figures"] = False
    scene["sweep"]["variants"] = scene["sweep"]["variants"][:VARIANTS]  # the sizes stay as named when it gains some
    scene["sweep"].update(
        h=[1.0 / cells for cells in range(20, 20 + 5 * n_h, 5)],
        sigma=[round(float(s), 6) for s in np.linspace(0.02, 0.6, n_sigma)],
        ppc=PPC,
    )
    config["scenes"] = {"paper": scene}
    config.update(top)
    return config


def points_of(config: dict) -> int:
    sweep = config["scenes"]["paper"]["sweep"]
    return len(sweep["variants"]) * len(sweep["h"]) * len(sweep["sigma"]) * len(sweep["ppc"])


def _plan_function():
    try:
        from pictune.study.plan import plan
    except ImportError:  # the code before the plan had a module of its own (for the before figures)
        from pictune.study.config import plan
    return plan


def plan_seconds(config: dict, repeats: int = 3) -> float:
    """Median CPU seconds of validating and planning ``config`` in this process."""
    import copy

    from pictune.study.schema import validate

    plan = _plan_function()
    times = []
    for _ in range(repeats):
        c = copy.deepcopy(config)
        t0 = time.process_time()
        plan(validate(c, root=ROOT), root=ROOT)
        times.append(time.process_time() - t0)
    return float(np.median(times))


def _snakemake(config: dict, work: Path, *args: str) -> tuple[float, subprocess.CompletedProcess]:
    path = work / "study.yaml"
    path.write_text(yaml.safe_dump(config))
    cmd = [str(Path(sys.executable).parent / "snakemake"), "-s", str(ROOT / "Snakefile"), "-d", str(work)]
    t0 = time.perf_counter()
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    done = subprocess.run([*cmd, "--configfile", str(path), *args], capture_output=True, text=True)
    seconds = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    done.cpu_seconds = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    if done.returncode:
        raise RuntimeError(f"snakemake {' '.join(args)} failed in {work}:\n{done.stderr[-3000:]}")
    return seconds, done


def dry_run(config: dict) -> dict:
    """``snakemake -n`` of ``config`` in a fresh folder: its seconds and the jobs it lists."""
    work = Path(tempfile.mkdtemp(prefix="pictune-plan-"))
    try:
        seconds, done = _snakemake(config, work, "-n")
        jobs = re.search(r"^total\s+(\d+)", done.stdout, re.M)
        return {
            "points": points_of(config),
            "seconds": seconds,
            "cpu_seconds": done.cpu_seconds,
            "jobs": int(jobs.group(1)) if jobs else None,
        }
    finally:
        shutil.rmtree(work, ignore_errors=True)


def first_solve(config: dict) -> dict:
    """A sweep batch job of ``config`` run alone (with its reference): its process start to its
    first solve, from its log."""
    config = {**config, "batch_size": 5}
    config["scenes"]["paper"]["reference"] = {"method": "lagrangian", "cells": 200}
    work = Path(tempfile.mkdtemp(prefix="pictune-plan-"))
    try:
        _, listed = _snakemake(config, work, "-n")
        target = re.search(r"results/paper/batches/pic-h0\.05-[0-9a-f]+\.csv", listed.stdout).group(0)
        seconds, _ = _snakemake(config, work, "-c1", target)
        log = next((work / "results" / "paper" / "logs").glob("batch-*.log")).read_text()
        return {
            "points": points_of(config),
            "first_solve_seconds": float(READY.findall(log)[0]),
            "run_seconds": seconds,
        }
    finally:
        shutil.rmtree(work, ignore_errors=True)


def exponent(points, seconds) -> float:
    """Slope of log seconds against log points (least squares)."""
    return float(np.polyfit(np.log(points), np.log(seconds), 1)[0])


def bench_plan(sizes, dry_sizes, job_sizes) -> dict:
    plans = []
    for n_h, n_sigma in sizes:
        config = wide_config(n_h, n_sigma)
        plans.append({"points": points_of(config), "seconds": plan_seconds(config)})
        print(f"  plan of {plans[-1]['points']} points: {plans[-1]['seconds']:.3f} s CPU", flush=True)
    dry = []
    for n_h, n_sigma in dry_sizes:
        dry.append(dry_run(wide_config(n_h, n_sigma)))
        d = dry[-1]
        print(
            f"  snakemake -n of {d['points']} points: {d['seconds']:.1f} s "
            f"({d['cpu_seconds']:.1f} s CPU), {d['jobs']} jobs"
        )
    first_solve(wide_config(*job_sizes[0]))  # warms numba's cache for this checkout; not counted
    jobs = []
    for n_h, n_sigma in job_sizes:
        jobs.append(first_solve(wide_config(n_h, n_sigma)))
        print(
            f"  a batch job of a {jobs[-1]['points']}-point study: "
            f"{jobs[-1]['first_solve_seconds']:.2f} s to its first solve"
        )
    return {
        "plan": plans,
        "plan_exponent": exponent([p["points"] for p in plans], [p["seconds"] for p in plans]),
        "dry_run": dry,
        "dry_run_seconds": dry[-1]["seconds"],
        "dry_run_points": dry[-1]["points"],
        "first_solve": jobs,
        "first_solve_ratio": jobs[-1]["first_solve_seconds"] / jobs[0]["first_solve_seconds"],
    }


# (n_h, n_sigma): 8 x n_h x n_sigma x 10 points; the last is 100,000
SIZES = [(5, 10), (10, 20), (16, 32), (25, 50)]
QUICK = [(5, 10), (8, 16), (10, 20)]


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.plan", description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="smaller studies (up to 16,000 points)")
    ap.add_argument("--out", default=str(ROOT / "results" / "bench" / "plan.json"))
    ap.add_argument("--sizes", default=None, help="n_h x n_sigma pairs, e.g. '5x10,10x20' (overrides the default)")
    args = ap.parse_args(argv)
    sizes = QUICK if args.quick else SIZES
    if args.sizes:
        sizes = [tuple(int(v) for v in s.split("x")) for s in args.sizes.split(",")]
    result = bench_plan(sizes, sizes[-1:], [sizes[0], sizes[-1]])
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1) + "\n")
    print(
        f"plan exponent {result['plan_exponent']:.3f}; snakemake -n of {result['dry_run_points']} points "
        f"{result['dry_run_seconds']:.1f} s; first solve {result['first_solve'][0]['first_solve_seconds']:.2f} s "
        f"and {result['first_solve'][-1]['first_solve_seconds']:.2f} s (written to {out})"
    )
    return result


if __name__ == "__main__":
    main()
