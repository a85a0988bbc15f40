"""The workflow's jobs as Snakemake runs them: a failing job's log holds its traceback."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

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
