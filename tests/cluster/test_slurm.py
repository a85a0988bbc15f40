"""The study on a real SLURM cluster, through Snakemake's SLURM executor plugin and the workflow
profile profiles/slurm: config/test.yaml gives the same results as a local run; a job that fails
fails the study with its reason; a study killed mid-run resumes without solving finished points
again; a batch keeps within its job's time and memory limits (the points that would not fit are
recorded not_run, and a rerun with more solves them); a job killed by the scheduler for its
memory anyway fails the study with SLURM's reason, and a rerun with more memory finishes it; a
cluster killed with a job running starts again idle with no jobs.

Needs a running SLURM and PICTUNE_TEST_CLUSTER=1 (``make test-cluster`` starts one on this machine
and sets it: tests/cluster/run.sh); skipped otherwise, so ``make test`` collects and skips these.
"""

import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
SNAKEMAKE = Path(sys.executable).parent / "snakemake"
PROFILE = ROOT / "profiles" / "slurm"
# The site settings of the profile, overridden for a one-node test cluster without slurmdbd
# (../shared/CLUSTER.md): squeue for the status (MinJobAge = 600 s in tests/cluster/slurm.sh),
# fast polling, at most as many jobs as the node has cores, and job groups of two batches (the
# profile's eight would ask for eight CPUs, more than this node has).
TEST_CLUSTER = [
    "--slurm-status-command", "squeue",
    "--group-components", "sweeps=2", "bisections=2",
    "--slurm-init-seconds-before-status-checks", "2",
    "--seconds-between-status-checks", "2",
    "--jobs", "2",
    "--latency-wait", "5",
]  # fmt: skip


def _cluster_up() -> bool:
    """Opted in by tests/cluster/run.sh (never by a plain pytest on a machine that happens to have a
    SLURM), and the cluster answers."""
    if os.environ.get("PICTUNE_TEST_CLUSTER") != "1" or not shutil.which("sinfo"):
        return False
    out = subprocess.run(["sinfo", "-h", "-o", "%T"], capture_output=True, text=True)
    return out.returncode == 0 and any(state in out.stdout for state in ("idle", "mix", "alloc"))


pytestmark = pytest.mark.skipif(not _cluster_up(), reason="no SLURM cluster (make test-cluster starts one)")


def _env():
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}:{env['PATH']}"  # jobs inherit it (sbatch --export=ALL)
    env.setdefault("NUMBA_CACHE_DIR", str(ROOT / ".numba_cache"))
    return env


# The batch tests ask for the metrics table only: what they check is there, and the study's other
# jobs (its figures and front page, each a SLURM job of its own started one after the other) add
# minutes but no kind of job that the test study (local_and_cluster) does not submit already.
METRICS = "results/paper/metrics.csv"


def _snakemake(work, config, *extra, cluster=True, timeout=900, target=None, **popen):
    # the target first: the options after it take lists (--set-resources, --group-components)
    cmd = [str(SNAKEMAKE), "-s", str(ROOT / "Snakefile"), "-d", str(work), *([target] if target else [])]
    cmd += ["--workflow-profile", str(PROFILE), *TEST_CLUSTER] if cluster else ["-c2"]
    cmd += [*extra, "--configfile", str(config)]
    # timeout -k: a Snakemake waiting for lost cluster jobs ignores a plain SIGTERM (CLUSTER.md)
    return subprocess.run(
        ["timeout", "-k", "30", str(timeout), *cmd], capture_output=True, text=True, env=_env(), **popen
    )


def _tables(work):
    out = {}
    for f in sorted((work / "results").glob("*/metrics.csv")):
        df = pd.read_csv(f).sort_values(["variant", "h", "tau", "ppc"]).reset_index(drop=True)
        out[f.parent.name] = df
    return out


@pytest.fixture(scope="module")
def local_and_cluster(tmp_path_factory):
    """config/test.yaml run locally and on the cluster, each in a fresh folder (timed), with the
    scenes that reach every kind of job a study submits: paper (a Lagrangian reference, sweep and
    bisection groups, the boundary, claim, tuning, summary, the paper's figures, the front page),
    acoustic (an exact reference) and paper_rz (the multi-D solver). Left out, because they add
    jobs but no kind of job (tests/test_workflow.py runs every scene through the workflow): the
    stiff, sedov and extremes scenes (11 jobs) and the 1-D twin of the (r, z) scene with its
    carry-over table (5 jobs). Measured: the 39 jobs with the twin took 609 s on SLURM, two at a
    time, against 104 s locally; the 34 without it 409 s (at 61eb493)."""
    cfg = yaml.safe_load((ROOT / "config" / "test.yaml").read_text())
    for scene in ("paper_rz_1d", "stiff", "sedov", "extremes"):
        del cfg["scenes"][scene]
    del cfg["scenes"]["paper_rz"]["carry_over"]
    config = tmp_path_factory.mktemp("config") / "test.yaml"
    config.write_text(yaml.safe_dump(cfg))
    local, cluster = tmp_path_factory.mktemp("local"), tmp_path_factory.mktemp("cluster")
    t0 = time.perf_counter()
    a = _snakemake(local, config, cluster=False)
    t1 = time.perf_counter()
    b = _snakemake(cluster, config, timeout=1800)  # a hang guard: 609 s measured, twice that on a slow day
    t2 = time.perf_counter()
    assert a.returncode == 0, a.stderr[-3000:]
    assert b.returncode == 0, b.stderr[-3000:]
    print(f"\ntest study: local {t1 - t0:.1f} s, on SLURM {t2 - t1:.1f} s")
    return local, cluster, b


def test_the_test_study_on_slurm_matches_the_local_run(local_and_cluster):
    local, cluster, out = local_and_cluster
    assert "slurm" in (out.stdout + out.stderr).lower()  # the jobs went through the executor
    a, b = _tables(local), _tables(cluster)
    assert a.keys() == b.keys() == {"paper", "acoustic", "paper_rz"}  # the tiny (r, z) scene among them
    skip = {"wall_seconds", "run_mtime_ns", "run_bytes"}  # timing and file stamps differ by nature
    for scene in a:
        x, y = a[scene], b[scene]
        assert list(x.columns) == list(y.columns) and len(x) == len(y), scene
        assert (x["status"] == y["status"]).all(), scene
        for col in x.columns:
            if col in skip:
                continue
            if pd.api.types.is_float_dtype(x[col]) or pd.api.types.is_integer_dtype(x[col]):
                np.testing.assert_allclose(x[col], y[col], rtol=1e-12, atol=0, equal_nan=True, err_msg=f"{scene}.{col}")
            else:
                assert x[col].fillna("").astype(str).equals(y[col].fillna("").astype(str)), (scene, col)
    for f in ("results/paper/boundary.csv", "results/paper/tuning.csv"):
        x, y = pd.read_csv(local / f), pd.read_csv(cluster / f)
        if "kind" in x:  # the tuning's cheapest runs are chosen by wall time: only the best runs are exact
            x, y = (d[d["kind"] == "best_for_ppc"].reset_index(drop=True) for d in (x, y))
        cols = [
            c
            for c in x.columns
            if c not in skip and (pd.api.types.is_float_dtype(x[c]) or pd.api.types.is_integer_dtype(x[c]))
        ]
        np.testing.assert_allclose(x[cols], y[cols], rtol=1e-12, equal_nan=True, err_msg=f)
    for f in ("reports/headline.rst", "reports/paper/fig2_t035.png", "results/paper/metrics.nc",
              "reports/paper_rz/multid_pic.png"):  # fmt: skip
        assert (cluster / f).is_file(), f


def test_the_jobs_asked_slurm_for_what_the_plan_derives(local_and_cluster):
    """The reference job of the paper scene was submitted with the time limit and memory that
    pictune.study.resources derives from the plan (read back from slurmctld, which keeps finished
    jobs for MinJobAge = 600 s); the sweep batches ran as job groups (the profile's groups)."""
    from pictune.study import resources
    from pictune.study.configfile import load
    from pictune.study.plan import plan
    from pictune.study.schema import validate

    _, cluster, out = local_and_cluster
    text = out.stdout + out.stderr
    submitted = dict(re.findall(r"submitted with SLURM jobid (\d+) \(log: ([^)]*)\)", text))
    assert submitted, text[-2000:]
    assert any("group_sweeps_sweep_batch" in log for log in submitted.values())  # batches grouped
    (ref_id,) = [i for i, log in submitted.items() if "rule_reference/paper/" in log]
    job = subprocess.run(["scontrol", "show", "job", "-o", ref_id], capture_output=True, text=True).stdout
    p = plan(validate(load(ROOT / "config" / "test.yaml"), root=ROOT), root=cluster)["paper"]
    want = resources.reference(p)
    assert f"TimeLimit=00:{want['runtime']:02d}:00" in job, job
    assert re.search(rf"MinMemory(Node|CPU)={want['mem_mb']}M", job), job
    assert "NumCPUs=1" in job or f"CPUs/Task={want['cpus_per_task']}" in job, job


def _failing_config(tmp_path):
    cfg = yaml.safe_load((ROOT / "config" / "test.yaml").read_text())
    cfg["scenes"] = {"paper": cfg["scenes"]["paper"]}
    cfg["limits"] = {"max_steps": 20}  # the reference cannot reach the end time in 20 steps
    path = tmp_path / "failing.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path


def test_a_job_that_fails_on_the_cluster_fails_the_study_with_its_reason(tmp_path):
    out = _snakemake(tmp_path, _failing_config(tmp_path))
    assert out.returncode != 0
    text = out.stdout + out.stderr
    assert "Error in rule reference" in text
    logs = "".join(p.read_text() for p in (tmp_path / ".snakemake" / "slurm_logs").rglob("*.log"))
    logs += "".join(p.read_text() for p in (tmp_path / "results").rglob("reference.log"))
    assert "the reference run of scene 'paper' failed: step limit" in logs
    assert not (tmp_path / "results" / "paper" / "metrics.csv").exists()


SLOW = {
    "batch_size": 1,
    "scenes": {
        "paper": {
            "problem": "paper",
            "reference": {"method": "lagrangian", "cells": 200},
            "metrics": ["shock_radius", "cavity"],
            "metric_options": {"shock_from": 0.1},
            "snapshot_dt": 0.05,
            # four points of about a second each, one per batch job
            "sweep": {"h": [0.0025], "sigma": [0.05, 0.06, 0.07, 0.08], "ppc": [8]},
        }
    },
}


def test_a_study_killed_mid_run_on_the_cluster_resumes_without_solving_finished_points(tmp_path):
    """SIGKILL of Snakemake after the first point is solved, and scancel of its jobs (the job-side
    Snakemake then removes its incomplete outputs); the run cache keeps every finished run, so the
    rerun links them (same inode, same mtime) instead of solving them again."""
    config = tmp_path / "slow.yaml"
    config.write_text(yaml.safe_dump(SLOW))
    cache = tmp_path / "results" / ".run-cache"
    cmd = [str(SNAKEMAKE), "-s", str(ROOT / "Snakefile"), "-d", str(tmp_path), METRICS, "--workflow-profile",
           str(PROFILE), *TEST_CLUSTER, "--configfile", str(config)]  # fmt: skip
    proc = subprocess.Popen(
        cmd, env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    deadline = time.time() + 300
    # the cache holds the reference and then each point as it is solved
    while time.time() < deadline and len(list(cache.glob("*.nc"))) < 2:
        time.sleep(0.2)
    assert len(list(cache.glob("*.nc"))) >= 2, "no point finished before the deadline"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    subprocess.run(["scancel", "--user", os.environ.get("USER", "root")], check=False)  # the jobs it left
    time.sleep(3)
    done = {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in cache.glob("*.nc")}
    assert not (tmp_path / "results" / "paper" / "metrics.csv").exists()
    out = _snakemake(tmp_path, config, "--unlock")
    assert out.returncode == 0, out.stderr[-2000:]
    out = _snakemake(tmp_path, config, target=METRICS)
    assert out.returncode == 0, out.stderr[-3000:]
    for name, (ino, mtime) in done.items():
        st = (cache / name).stat()
        assert (st.st_ino, st.st_mtime_ns) == (ino, mtime), f"{name} was solved again"
    assert len(done) < 5  # the kill came before the last point (reference + 4 points)
    assert len(list((tmp_path / "results" / "paper" / "runs").rglob("*.nc"))) == 4
    assert len(pd.read_csv(tmp_path / "results" / "paper" / "metrics.csv")) == 4


def test_a_job_killed_by_the_scheduler_fails_with_slurms_reason_and_reruns_with_more_memory(tmp_path):
    """A batch given 1 MB (--set-resources) exceeds it at once and SLURM kills it (OverMemoryKill in
    tests/cluster/slurm.sh): the study fails naming the job and its SLURM log, which gives SLURM's
    reason; run again with the plan's resources it finishes, and the batch's run is in the table."""
    cfg = dict(SLOW, scenes={"paper": dict(SLOW["scenes"]["paper"], sweep={"h": [0.01], "sigma": [0.1], "ppc": [4]})})
    config = tmp_path / "one.yaml"
    config.write_text(yaml.safe_dump(cfg))
    out = _snakemake(tmp_path, config, "--set-resources", "sweep_batch:mem_mb=1", target=METRICS)
    assert out.returncode != 0
    text = out.stdout + out.stderr
    # the batch ran in a job group (the profile's groups): the error names the group and its SLURM log
    assert re.search(r"Error in (rule sweep_batch|group sweeps)", text), text[-3000:]
    assert re.search(r"slurm_logs/(rule|group_sweeps)_sweep_batch", text), text[-3000:]
    # SLURM's reason is in the job's log (without slurmdbd the status query only says FAILED)
    logs = "".join(p.read_text() for p in (tmp_path / ".snakemake" / "slurm_logs").rglob("*.log"))
    assert "exceeded memory limit" in logs, logs[-2000:]
    out = _snakemake(tmp_path, config, target=METRICS)
    assert out.returncode == 0, out.stderr[-3000:]
    df = pd.read_csv(tmp_path / "results" / "paper" / "metrics.csv")
    assert len(df) == 1 and df["status"].iloc[0] == "ok"


def _one_batch(sweep):
    """A study of one paper scene whose sweep is one batch (a coarse reference, the shock radius)."""
    return {
        "batch_size": 2,
        "scenes": {
            "paper": {
                "problem": "paper",
                "reference": {"method": "lagrangian", "cells": 100},
                "metrics": ["shock_radius"],
                "snapshot_dt": 0.05,
                "sweep": sweep,
            }
        },
    }


def test_a_batch_at_its_time_limit_records_what_it_left_and_a_rerun_with_more_runtime_finishes(tmp_path):
    """A batch asked to fit in 1 minute (--set-resources) solves the point that fits and records the
    other (1.2e9 particle-steps and 46667 steps, 122 s at most by the plan) as not_run with the reason: the study
    completes. Run again with the plan's runtime, the batch reruns (its runtime is a param), takes
    the solved point from the cache and solves the other."""
    cfg = _one_batch({"h": [0.000625], "sigma": [0.02, 2.0], "ppc": [16]})
    config = tmp_path / "limit.yaml"
    config.write_text(yaml.safe_dump(cfg))
    out = _snakemake(tmp_path, config, "--set-resources", "sweep_batch:runtime=1", target=METRICS)
    assert out.returncode == 0, out.stderr[-3000:]
    df = pd.read_csv(tmp_path / "results" / "paper" / "metrics.csv").set_index("sigma")
    assert df.loc[0.02, "status"] == "not_run" and "time limit (60 s)" in df.loc[0.02, "failure_reason"]
    assert df.loc[2.0, "status"] != "not_run"
    solved = tmp_path / df.loc[2.0, "run_file"]
    ino = solved.stat().st_ino
    out = _snakemake(tmp_path, config, target=METRICS)
    assert out.returncode == 0, out.stderr[-3000:]
    df = pd.read_csv(tmp_path / "results" / "paper" / "metrics.csv").set_index("sigma")
    assert (df["status"] != "not_run").all(), df["status"]
    assert (tmp_path / df.loc[2.0, "run_file"]).stat().st_ino == ino  # from the cache, not solved again


def test_a_batch_at_its_memory_limit_records_what_it_left_and_a_rerun_with_more_memory_finishes(tmp_path):
    """A batch given 1 MB beyond the resident base the plan allows for (--set-resources; the job's
    processes use less than the base, so SLURM does not kill it) solves the sparse point and records
    the dense one, whose arrays would not fit, as not_run with the reason: the study completes. Run
    again with the plan's memory, the batch reruns (its memory is a param), takes the sparse point
    from the cache and solves the other."""
    from pictune.study.resources import BASE_MB

    # planned arrays: 0.3 MB at ppc 2, 2.0 MB at ppc 32 (tests/test_robustness.py)
    cfg = _one_batch({"h": [0.0025], "sigma": [2.0], "ppc": [2, 32]})
    config = tmp_path / "memory.yaml"
    config.write_text(yaml.safe_dump(cfg))
    limit = BASE_MB["solver"] + 1
    out = _snakemake(tmp_path, config, "--set-resources", f"sweep_batch:mem_mb={limit}", target=METRICS)
    assert out.returncode == 0, out.stderr[-3000:]
    df = pd.read_csv(tmp_path / "results" / "paper" / "metrics.csv").set_index("ppc")
    assert df.loc[32, "status"] == "not_run", df
    assert f"memory limit ({limit} MB)" in df.loc[32, "failure_reason"]
    assert df.loc[2, "status"] != "not_run"
    ino = (tmp_path / df.loc[2, "run_file"]).stat().st_ino
    out = _snakemake(tmp_path, config, target=METRICS)
    assert out.returncode == 0, out.stderr[-3000:]
    df = pd.read_csv(tmp_path / "results" / "paper" / "metrics.csv").set_index("ppc")
    assert (df["status"] != "not_run").all(), df["status"]
    assert (tmp_path / df.loc[2, "run_file"]).stat().st_ino == ino  # from the cache, not solved again


def _slurm(*args, check=True):
    out = subprocess.run(["bash", str(ROOT / "tests" / "cluster" / "slurm.sh"), *args], capture_output=True,
                         text=True, env=_env())  # fmt: skip
    if check:
        assert out.returncode == 0, out.stdout + out.stderr
    return out


def _queue():
    return subprocess.run(["squeue", "-h", "-o", "%i %T"], capture_output=True, text=True).stdout.split()


def test_a_cluster_killed_with_a_job_running_starts_again_with_no_jobs():
    """Last in this file: it kills the cluster. A run killed before its stop (the machine stopped,
    SIGKILL) left its jobs in the saved state, and the next start recovered them as running: the node
    stayed allocated and never became idle, and make test-cluster failed at its start (CI, 25
    December). Killed here with a job running, daemons, job step and job alike, the cluster starts
    again idle with an empty queue; a second start while it runs is refused (exit 5) and leaves it
    running."""
    job = subprocess.run(["sbatch", "--parsable", "--wrap", "sleep 600", "-o", "/dev/null"], capture_output=True,
                         text=True, check=True).stdout.strip()  # fmt: skip
    for _ in range(100):
        if f"{job} RUNNING".split() == _queue()[:2]:
            break
        time.sleep(0.2)
    else:
        pytest.fail(f"job {job} did not start: {_queue()}")
    directory = Path(os.environ.get("PICTUNE_SLURM_DIR", "/tmp/pictune-slurm"))
    pids = [int((directory / f"{name}.pid").read_text()) for name in ("slurmctld", "slurmd")]
    for pid in pids:
        os.kill(pid, signal.SIGKILL)
    subprocess.run(["pkill", "-9", "-f", "slurmstepd|sleep 600"], check=False)
    for _ in range(50):  # gone, or a zombie (slurm.sh counts those as stopped)
        if all(not Path(f"/proc/{pid}").exists() or "Z" in Path(f"/proc/{pid}/stat").read_text().split()[2]
               for pid in pids):  # fmt: skip
            break
        time.sleep(0.1)
    assert (directory / "state" / "job_state").exists()  # the killed run's jobs, as a restart finds them
    out = _slurm("start")
    assert "idle" in out.stdout, out.stdout + out.stderr
    assert _queue() == []
    again = _slurm("start", check=False)
    assert again.returncode == 5 and "already running" in again.stderr, again.stdout + again.stderr
    assert "idle" in subprocess.run(["sinfo", "-h", "-o", "%T"], capture_output=True, text=True).stdout
