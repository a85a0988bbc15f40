"""The workflow's jobs as Snakemake runs them: a failing job's log holds its traceback."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]

# A reference run that stops after two steps: its job fails (the reference must reach the end time).
FAILING = {
    "limits": {"max_steps": 2},
    "scenes": {
        "x": {
            "problem": "paper",
            "reference": {"method": "lagrangian", "cells": 50},
            "metrics": ["cavity"],
            "sweep": {"h": [0.1], "sigma": [0.2], "ppc": [2]},
        }
    },
}


def test_a_failed_jobs_log_holds_its_traceback(tmp_path):
    """Snakemake points at a failed job's log: the log must hold the error and where it was raised
    (written by the job itself, not only to stderr)."""
    (tmp_path / "study.yaml").write_text(yaml.safe_dump(FAILING))
    snakemake = str(Path(sys.executable).parent / "snakemake")
    out = subprocess.run(
        [snakemake, "-s", str(ROOT / "Snakefile"), "-d", str(tmp_path), "--configfile", str(tmp_path / "study.yaml"),
         "-c1", "results/x/reference.nc"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert out.returncode != 0
    log = (tmp_path / "results" / "x" / "logs" / "reference.log").read_text()
    assert "the job failed" in log and "Traceback (most recent call last)" in log, log[-2000:]
    assert "RuntimeError: the reference run of scene 'x' failed" in log
    assert 'pictune/study/sweep.py", line' in log  # where it was raised
    # the job looked its plan up in the file the workflow wrote, rather than planning again
    assert "plan read from " in log and ".snakemake/pictune-plan/" in log


def _signatures() -> dict:
    """{kernel: compiled signatures} of every numba kernel of pictune.kernels."""
    import importlib
    import pkgutil

    from numba.core.registry import CPUDispatcher

    import pictune.kernels

    out = {}
    for info in pkgutil.iter_modules(pictune.kernels.__path__):
        mod = importlib.import_module(f"pictune.kernels.{info.name}")
        for name, obj in vars(mod).items():
            if isinstance(obj, CPUDispatcher):
                out[f"{info.name}.{name}"] = len(obj.signatures)
    return out


@pytest.mark.parametrize(
    "variant",
    [
        (("energy_carrier", "entropy"), ("flip_fraction", 0.5), ("kernel", "quadratic"), ("transfer", "blend")),
        (("drift_correction", 1.0), ("energy_carrier", "entropy"), ("flip_fraction", 0.5), ("kernel", "quadratic"),
         ("timestep", "adaptive"), ("transfer", "blend")),
        (("transfer", "xpic"), ("xpic_order", 3)),
    ],
)  # fmt: skip
def test_a_batch_s_warm_up_loads_every_kernel_its_variants_run(variant):
    """pictune.run.warm_up with a batch's variants (pictune.study.jobs.batch) leaves nothing for the
    runs to compile: a run of the variant afterwards adds no signature to any kernel, so its wall
    time (the study's solver time, its wall-clock limit) holds no compiling. In a fresh process
    (numba's dispatchers are per process)."""
    import json

    code = f"""
import json, sys
sys.path.insert(0, {str(Path(__file__).parent)!r})
from test_jobs import _signatures
from pictune.run import run, warm_up
from pictune.scenes import get_scene
variant = {variant!r}
warm_up(("pic",), "1d", [variant])
before = _signatures()
options = dict(variant)
step = {{"courant": 0.3}} if options.get("timestep") == "adaptive" else {{"tau": 1e-3}}
run(get_scene("paper", t_end=0.01, snapshots=[0.01]), "pic", h=0.02, ppc=4, **step, **options)
after = _signatures()
print(json.dumps({{k: (before.get(k, 0), v) for k, v in after.items() if v != before.get(k, 0)}}))
"""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    grown = json.loads(done.stdout.strip().splitlines()[-1])
    assert grown == {}, f"compiled by the run after the warm-up: {grown}"


def test_a_job_runs_with_the_garbage_collectors_larger_threshold(monkeypatch):
    """A job function runs with pictune.study.jobs.GC_THRESHOLD (its reason is next to it), in its
    own process as in a fork of the job server."""
    import gc

    from pictune.study import jobs, jobserver

    seen = []
    monkeypatch.setattr(jobserver, "delegate", lambda *args: None)  # not served: run here
    before = gc.get_threshold()
    try:
        jobs._job(lambda smk: seen.append(gc.get_threshold()))(None)
    finally:
        gc.set_threshold(*before)
    assert seen == [jobs.GC_THRESHOLD] and jobs.GC_THRESHOLD[0] > before[0]
