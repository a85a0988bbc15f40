"""A sweep batch within its job's time limit, and a rerun with more (``--set-resources``), run
locally. Under a scheduler a batch keeps within its runtime: a point whose planned cost no longer
fits is recorded not_run, and a rerun with a larger runtime solves only those points, the others
coming from the run cache. The code is the same on a laptop; only pictune.study.jobs.batch's test
for a scheduler (SLURM_JOB_ID in the environment) decides that the limits apply, so this test sets
it (tests/cluster/test_slurm.py runs the same story under a real SLURM)."""

import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import yaml

from pictune.study import resources
from pictune.study.plan import plan
from pictune.study.schema import validate

ROOT = Path(__file__).resolve().parents[1]
SNAKEMAKE = Path(sys.executable).parent / "snakemake"

# One batch of two points of the acoustic pulse (its exact solution is the reference: no reference
# job), sigma 0.04 and 64 particles per cell: h = 0.02 plans 0.73 s (3200 particles, 729 steps); h =
# 1/800 plans 60.2 s (51200 particles, 11667 steps: 6.0e8 particle-steps at the bound's 100 ns, + 0.5
# s), more than the one-minute limit can hold, and solves in about 4 s (7 ns a particle-step).
STUDY = {
    "batch_seconds": 1e6,
    "scenes": {
        "lim": {
            "problem": "acoustic",
            "reference": {"method": "exact"},
            "metrics": ["profiles"],
            "snapshot_dt": 0.35,
            "sweep": {"variants": ["pic"], "h": [0.02, 0.00125], "sigma": [0.04], "ppc": [64]},
        }
    },
}


def _solver_hash():
    """The solver's code hash as a job would compute it now (a fresh process: the package caches it)."""
    code = "from pictune.provenance import solver_hash; print(solver_hash())"
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout


def _snakemake(work, *args):
    env = dict(os.environ, SLURM_JOB_ID="pictune-local-test")  # the limits apply (see above)
    env.setdefault("NUMBA_CACHE_DIR", str(ROOT / ".numba_cache"))
    cmd = [str(SNAKEMAKE), "results/lim/metrics.csv", *args, "-s", str(ROOT / "Snakefile"), "-d", str(work),
           "-c1", "--configfile", str(work / "study.yaml")]  # fmt: skip
    return subprocess.run(cmd, capture_output=True, text=True, timeout=900, env=env)


# slow: two Snakemake runs and a solve of 6e8 particle-steps (4 s at the fitted 7 ns). Measured: 39 s
# for the test at a load of 3 on this machine's two cores; 288 s and 518 s at a load of 8 to 14 with
# numba compiling the kernels afresh (the solve alone 82 s and 25.6 s then).
@pytest.mark.slow
def test_a_batch_at_its_time_limit_records_what_it_left_and_a_rerun_with_more_runtime_solves_only_that(tmp_path):
    """With runtime = 1 minute the batch solves the cheap point and records the other, planned at
    60.2 s, as not_run with the reason; the study completes. Rerun with runtime = 5 (a param of the
    batch, so the batch reruns), it takes the cheap point from the run cache (the same file, and the
    job's log says stored) and solves the other. The cache key holds the solver's code hash, so the
    tree must not change between the two runs: the test skips, saying so, if the solver changed
    meanwhile (in a working tree shared with others; never under `make test` on a clean tree)."""
    (tmp_path / "study.yaml").write_text(yaml.safe_dump(STUDY))
    sp = plan(validate(yaml.safe_load((tmp_path / "study.yaml").read_text()), root=ROOT), root=tmp_path)["lim"]
    (batch,) = sp.batches
    cheap, dear = sp.batches[batch]
    assert (cheap.h, dear.h) == (0.02, 0.00125)
    assert resources.point_seconds(sp, cheap) < 1.0 and 60.0 < resources.point_seconds(sp, dear) < 61.0

    solver = _solver_hash()
    out = _snakemake(tmp_path, "--set-resources", "sweep_batch:runtime=1")
    assert out.returncode == 0, out.stderr[-3000:]
    df = pd.read_csv(tmp_path / "results" / "lim" / "metrics.csv").set_index("h")
    assert df.loc[0.02, "status"] == "ok"
    assert df.loc[0.00125, "status"] == "not_run"
    assert "time limit (60 s)" in df.loc[0.00125, "failure_reason"]
    assert "--set-resources sweep_batch:runtime" in df.loc[0.00125, "failure_reason"]
    assert not list((tmp_path / "results" / "lim" / "runs" / batch).glob(f"{dear.id}*"))  # never solved
    solved = tmp_path / df.loc[0.02, "run_file"]
    ino = solved.stat().st_ino

    out = _snakemake(tmp_path, "--set-resources", "sweep_batch:runtime=5")
    assert out.returncode == 0, out.stderr[-3000:]
    df = pd.read_csv(tmp_path / "results" / "lim" / "metrics.csv").set_index("h")
    assert (df["status"] == "ok").all(), df[["status", "failure_reason"]]
    if _solver_hash() != solver:  # an edit of the solver between the runs changed every run's cache key
        pytest.skip("the solver's code changed while this test ran (a shared working tree): cache keys differ")
    assert (tmp_path / df.loc[0.02, "run_file"]).stat().st_ino == ino  # the cached file, not a new run
    log = (tmp_path / "results" / "lim" / "logs" / f"batch-{batch}.log").read_text()
    lines = {pid: line for pid in (cheap.id, dear.id) for line in log.splitlines() if f"{pid}: " in line}
    assert lines[cheap.id].endswith("(stored)") and not lines[dear.id].endswith("(stored)"), log
