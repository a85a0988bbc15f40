"""Stiff and extreme cases, verdicts, limits, bad input and faults."""

import copy
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from pictune import metrics
from pictune.kernels import lagrangian as lk
from pictune.results import read
from pictune.run import run
from pictune.scenes import get_scene
from pictune.study.errors import ConfigError
from pictune.study.plan import plan
from pictune.study.schema import validate

ROOT = Path(__file__).resolve().parents[1]
SNAKEMAKE = Path(sys.executable).parent / "snakemake"


@pytest.mark.parametrize("amplitude, t_end", [(1e2, 0.18), (1e3, 0.08), (1e4, 0.03)])
def test_lagrangian_reference_is_robust_on_stiff_explosions(amplitude, t_end):
    """A = 1e2 to 1e4 (central density falls to 0.05 .. 0.02, T to 2e1 .. 1e3 T0): the reference
    finishes, conserves energy to round-off, and its shock radius changes by less than 0.1% from
    500 to 1000 zones. Measured 0.021%, 0.041% and 0.026% for A = 1e2, 1e3, 1e4 at this commit
    (deterministic runs); 0.1% is 2.4 times the largest: a reference that has not converged at 500
    zones (the 1% allowed before, 24 times what it does) fails."""
    scene = get_scene("stiff", A=amplitude, t_end=t_end, snapshots=[t_end])
    shock = {}
    for n in (500, 1000):
        ds = run(scene, "lagrangian", cells=n)
        assert ds.attrs["status"] == "ok", ds.attrs["failure_reason"]
        e = ds["total_energy"].values
        assert abs(e[-1] / e[0] - 1) < 1e-12
        shock[n] = metrics.time_series(ds, scene)["shock_radius"][-1]
    assert shock[1000] == pytest.approx(shock[500], rel=1e-3)  # measured at most 4.1e-4


def test_pic_on_the_strongest_explosion_ends_with_a_verdict():
    """A = 1e4 with tau ten times its CFL step: recorded as nonphysical, with a time, never raised."""
    scene = get_scene("stiff", A=1e4, t_end=0.03)
    ds = run(scene, "pic", h=0.01, tau=0.0006, ppc=4)
    assert ds.attrs["status"] == "nonphysical" and 0 < ds.attrs["failure_time"] <= 0.03


@pytest.mark.parametrize(
    "kwargs, status, reason",
    [
        # 10 cells, one particle each, sigma = 0.01: coarse but stable to the end.
        (dict(h=0.1, tau=0.0006, ppc=1), "ok", ""),
        # tau = 0.12 is sigma = 2, six times the CFL step of the hot spot (max(c + |v|) = 5.3).
        (dict(h=0.1, tau=0.12, ppc=1), "nonphysical", "negative internal energy"),
        # 2000 cells with one particle each: the rarefied centre runs out of particles within steps.
        (dict(h=0.0005, tau=0.0002, ppc=1), "nonphysical", "negative internal energy"),
    ],
)
def test_extreme_discretisations_end_with_the_measured_verdict(kwargs, status, reason):
    """10 cells, 2000 cells, one particle per cell, tau far beyond the CFL limit: each run ends
    with the verdict measured for it (never an exception), finite fields when it is ok, and a
    failure time inside the run when it is not."""
    ds = run("paper", "pic", **kwargs)
    assert ds.attrs["status"] == status and ds.attrs["failure_reason"] == reason
    if status == "ok":
        assert np.isfinite(ds["density"].values).all()
    else:
        assert 0 < ds.attrs["failure_time"] <= 0.35
        assert np.isnan(ds["density"].values[-1]).all()  # snapshots after a failure are NaN


@pytest.mark.parametrize("method, params", [("pic", dict(h=0.02, tau=0.0005, ppc=2)), ("lagrangian", dict(cells=200))])
def test_step_and_wall_limits_stop_a_run(method, params):
    ds = run("paper", method, max_steps=5, **params)
    assert ds.attrs["status"] == "unstable" and "step limit" in ds.attrs["failure_reason"]
    ds = run("paper", method, max_wall_seconds=1e-9, **params)
    assert ds.attrs["status"] == "unstable" and "wall-time limit" in ds.attrs["failure_reason"]


def test_energy_growth_is_unstable():
    """A bound tighter than the scheme's own drift (1e-5 for this run) turns the run unstable."""
    ds = run("paper", "pic", h=0.01, tau=0.001, ppc=4, energy_tol=1e-9)
    assert ds.attrs["status"] == "unstable" and "energy" in ds.attrs["failure_reason"]


def test_a_tangled_mesh_is_named():
    """Nodes that overtake their neighbour in one step: TANGLED with the zone's index."""
    n = 4
    R = np.linspace(0, 1, n + 1)
    u = np.array([0.0, 0.0, 10.0, 0.0, 0.0])  # node 2 jumps over node 3 in dt = 0.1
    m, node_mass = np.ones(n), np.ones(n + 1)
    rho, eps = np.ones(n), np.ones(n)
    area, vol = np.empty(n + 1), np.empty(n)
    lk.geometry(R, False, area, vol)
    work = (np.empty(n + 1), np.empty(n + 1), np.empty(n), np.empty(n), np.empty(n + 1))
    code, zone = lk.step(R, u, m, node_mass, rho, eps, area, vol, *work, 0.1, 5 / 3, False, 1.0, 0.1)
    assert code == lk.TANGLED and zone == 2


# ---------------------------------------------------------------- bad config input
def _config():
    return yaml.safe_load((ROOT / "config" / "test.yaml").read_text())


def _check(cfg):
    cfg = copy.deepcopy(cfg)
    validate(cfg, root=ROOT)
    return plan(cfg, root=ROOT)


BAD = [
    ("wrong type", lambda c: c["scenes"]["paper"]["sweep"].__setitem__("h", ["abc"]), "abc"),
    ("h <= 0", lambda c: c["scenes"]["paper"]["sweep"].__setitem__("h", [0.0]), "0.0"),
    ("tau <= 0", lambda c: c["scenes"]["sedov"]["sweep"].__setitem__("tau", [-1e-5]), "-1e-05"),
    ("ppc < 1", lambda c: c["scenes"]["paper"]["sweep"].__setitem__("ppc", [0]), "ppc"),
    ("unknown scene", lambda c: c["scenes"]["paper"].__setitem__("problem", "vortex"), "vortex"),
    ("unknown metric", lambda c: c["scenes"]["paper"].__setitem__("metrics", ["entropy"]), "entropy"),
    ("unknown method", lambda c: c["scenes"]["paper"].__setitem__("reference", {"method": "euler"}), "euler"),
    ("empty sweep list", lambda c: c["scenes"]["paper"]["sweep"].__setitem__("ppc", []), "ppc"),
    (
        "snapshot after the end",
        lambda c: c["scenes"]["paper"].__setitem__("snapshots", [0.1, 0.5]),
        "scenes.paper.snapshots",
    ),
    (
        "path outside the project",
        lambda c: c["scenes"]["paper"].__setitem__("reference", {"method": "file", "path": "../../etc/passwd"}),
        "inside the project",
    ),
    (
        "missing reference file",
        lambda c: c["scenes"]["paper"].__setitem__("reference", {"method": "file", "path": "results/none.nc"}),
        "results/none.nc",
    ),
    ("tau and sigma", lambda c: c["scenes"]["paper"]["sweep"].__setitem__("tau", [0.001]), "both 'tau' and 'sigma'"),
    ("batch size", lambda c: c.__setitem__("batch_size", 0), "batch_size"),
    ("batch seconds", lambda c: c.__setitem__("batch_seconds", 0), "batch_seconds"),
    ("batch seconds not a number", lambda c: c.__setitem__("batch_seconds", "ten"), "batch_seconds"),
    # a sweep's fixed option that the pic variant cannot take: refused at plan time, not by every job
    (
        "options that do not combine",
        lambda c: c["scenes"]["paper"]["sweep"].__setitem__("pic", {"flip_fraction": 0.3}),
        "variant 'pic'",
    ),
    # the adaptive step's Courant number is the sweep's sigma axis, not a variant's option
    (
        "courant in a variant",
        lambda c: c.__setitem__("variants", {"a": {"timestep": "adaptive", "courant": 0.3}}),
        "variants.a",
    ),
    (
        "unknown resampling",
        lambda c: c.__setitem__("variants", {"r": {"resampling": "bogus"}}),
        "variants.r.resampling': 'bogus' is not one of ['none', 'split_merge']",
    ),
    (
        "resample_every without resampling",
        lambda c: c.__setitem__("variants", {"r": {"resample_every": 5}}),
        "variants.r.resample_every': resample_every = 5 is given with resampling = 'none'",
    ),
    (
        "exact without solution",
        lambda c: c["scenes"]["paper"].__setitem__("reference", {"method": "exact"}),
        "exact solution",
    ),
]


@pytest.mark.parametrize("name, change, needle", BAD, ids=[b[0] for b in BAD])
def test_bad_config_is_refused_naming_key_and_value(name, change, needle):
    cfg = _config()
    change(cfg)
    with pytest.raises(ConfigError) as info:
        _check(cfg)
    assert needle in str(info.value)


def test_the_shipped_configs_pass():
    for name in ("config.yaml", "paper.yaml", "test.yaml"):
        _check(yaml.safe_load((ROOT / "config" / name).read_text()))


def test_config_is_never_evaluated_as_code(tmp_path):
    """A YAML tag that would run code is refused by the loader; nothing runs."""
    evil = tmp_path / "evil.yaml"
    marker = tmp_path / "pwned"
    evil.write_text(f'batch_size: !!python/object/apply:os.system ["touch {marker}"]\nscenes: {{}}\n')
    out = subprocess.run(
        [str(SNAKEMAKE), "-s", str(ROOT / "Snakefile"), "-d", str(tmp_path), "-n", "--configfile", str(evil)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode != 0 and not marker.exists()
    from pictune.study.configfile import load

    with pytest.raises(yaml.YAMLError):
        load(evil)
    assert not marker.exists()


# ---------------------------------------------------------------- faults
SLOW = {
    "batch_size": 3,
    "scenes": {
        "paper": {
            "problem": "paper",
            "reference": {"method": "lagrangian", "cells": 200},
            "metrics": ["cavity"],
            # Each point takes about half a second, so the kill lands inside the batch job.
            "sweep": {"h": [0.002], "sigma": [0.02, 0.025, 0.03], "ppc": [8]},
        }
    },
}


def _study(workdir, *extra):
    """The study as `make study` runs it: through the guard, in the study folder."""
    return [
        sys.executable,
        "-m",
        "pictune.study.guard",
        "-s",
        str(ROOT / "Snakefile"),
        "-c1",
        "--configfile",
        str(workdir / "slow.yaml"),
        "--rerun-incomplete",
        *extra,
    ]


def test_kill_mid_sweep_then_resume(tmp_path):
    """SIGKILL of the study (guard, Snakemake and the running batch job) after the first point is
    stored: the next run removes the stale lock by itself, finishes without solving that point
    again (it comes back from the run cache: same file, same inode) and leaves no partial file; a
    run file damaged afterwards is detected, solved again, and the metrics are unchanged."""
    (tmp_path / "slow.yaml").write_text(yaml.safe_dump(SLOW))
    runs = tmp_path / "results" / "paper" / "runs"
    proc = subprocess.Popen(
        _study(tmp_path), cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    deadline = time.time() + 240
    while time.time() < deadline and not list(runs.rglob("*.nc")):
        time.sleep(0.05)
    assert list(runs.rglob("*.nc")), "no point finished before the deadline"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (tmp_path / "results" / "paper" / "metrics.csv").exists()
    done = {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in runs.rglob("*.nc")}
    assert 1 <= len(done) < 3
    assert any((tmp_path / ".snakemake" / "locks").iterdir())  # the kill left Snakemake's lock
    out = subprocess.run(_study(tmp_path), cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "removing Snakemake's lock" in out.stderr
    after = {p.name: p for p in runs.rglob("*.nc")}
    assert len(after) == 3
    for name, (ino, mtime) in done.items():
        st = after[name].stat()
        assert (st.st_ino, st.st_mtime_ns) == (ino, mtime), f"{name} was solved again"
    assert not list(tmp_path.rglob(".*.tmp"))
    for p in after.values():
        read(p)  # every stored run reads back completely
    import pandas as pd

    before = pd.read_csv(tmp_path / "results" / "paper" / "metrics.csv")
    assert len(before) == 3
    # Damage one stored run: the next study names it, solves it again, and the metrics are unchanged.
    victim = sorted(after.values())[0]
    with open(victim, "r+b") as fh:
        fh.truncate(victim.stat().st_size // 3)
    out = subprocess.run(_study(tmp_path), cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    assert str(victim.relative_to(tmp_path)) in out.stderr
    read(victim)
    again = pd.read_csv(tmp_path / "results" / "paper" / "metrics.csv")
    cols = ["status", "cavity_radius", "central_density_err"]
    assert before[cols].equals(again[cols])


def test_a_second_study_in_the_same_folder_refuses(tmp_path):
    """While a study holds the folder, a second one exits at once with status 75 and a message
    naming the running one, and touches nothing; after the first ends, the folder is free again."""
    (tmp_path / "slow.yaml").write_text(yaml.safe_dump(SLOW))
    first = subprocess.Popen(
        _study(tmp_path), cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    lock = tmp_path / ".snakemake" / "pictune-study.lock"
    deadline = time.time() + 60
    while time.time() < deadline and not (lock.exists() and "pid" in lock.read_text()):
        time.sleep(0.05)
    second = subprocess.run(_study(tmp_path), cwd=tmp_path, capture_output=True, text=True, timeout=60)
    os.killpg(first.pid, signal.SIGKILL)
    first.wait()
    assert second.returncode == 75
    assert "another study is running" in second.stderr and f"pid {first.pid}" in second.stderr
    # The kill released the folder lock (the kernel drops it with the process): a new study may start.
    third = subprocess.run(
        [
            sys.executable,
            "-m",
            "pictune.study.guard",
            "-s",
            str(ROOT / "Snakefile"),
            "-n",
            "--configfile",
            str(tmp_path / "slow.yaml"),
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert third.returncode == 0, third.stderr[-2000:]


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


def test_a_batch_keeps_within_its_time_limit_and_records_what_it_did_not_run(tmp_path):
    """Under a scheduler a batch gets its job's runtime as a time limit: a point whose planned cost
    (an upper bound) does not fit in what is left is recorded as not_run with the reason, the
    others are solved and recorded as usual; rerun with the same limit, the solved point comes from
    the cache and the other is still not run (on the cluster, tests/cluster, a rerun with more
    runtime solves it)."""
    from pictune.study import resources, sweep
    from pictune.study.plan import plan
    from pictune.study.schema import validate

    # sigma 2 fails at once; sigma 0.02 on 1600 cells x 16 ppc is 46667 steps of 25600 particles:
    # 1.19e9 particle-steps at 100 ns and 46667 steps at 50 us, 119.5 + 2.3 + 0.5 s = 122 s planned
    cfg = _one_batch({"h": [0.000625], "sigma": [0.02, 2.0], "ppc": [16]})
    p = plan(validate(cfg, root=ROOT), root=tmp_path)["paper"]
    ((batch, points),) = p.batches.items()
    cost = {pt.sigma: resources.point_seconds(p, pt) for pt in points}
    assert cost[0.02] > 60 > 10 > cost[2.0]  # the planned costs the limit is judged by
    ref = tmp_path / "reference.nc"
    sweep.run_reference(p, ref, cache=tmp_path / "cache")
    for attempt in range(2):
        df = sweep.run_batch(p, batch, tmp_path / f"m{attempt}.csv", tmp_path / f"runs{attempt}", ref,
                             cache=tmp_path / "cache", time_limit=30.0)  # fmt: skip
        rows = df.set_index("sigma")
        assert rows.loc[2.0, "status"] != sweep.NOT_RUN and rows.loc[2.0, "run_file"]
        assert rows.loc[0.02, "status"] == sweep.NOT_RUN
        assert "planned cost (122 s at most) exceeds what is left" in rows.loc[0.02, "failure_reason"]
        assert "the job's time limit (30 s)" in rows.loc[0.02, "failure_reason"]
        assert "--set-resources sweep_batch:runtime" in rows.loc[0.02, "failure_reason"]
    a, b = (next((tmp_path / f"runs{i}").glob("*.nc")) for i in (0, 1))
    assert a.stat().st_ino == b.stat().st_ino  # the second attempt took the solved run from the cache


def test_a_batch_keeps_within_its_memory_limit_and_records_what_it_did_not_run(tmp_path):
    """Under a scheduler a batch gets its job's memory as a limit: a point whose planned arrays
    beside the job's resident base (resources.BASE_MB) would pass it is recorded as not_run with the
    reason, the sparser point is solved; with the plan's own memory both are solved, the sparse
    one from the cache (on the cluster, tests/cluster, the same through --set-resources)."""
    from pictune.study import resources, sweep
    from pictune.study.plan import plan
    from pictune.study.schema import validate

    cfg = _one_batch({"h": [0.0025], "sigma": [2.0], "ppc": [2, 32]})
    p = plan(validate(cfg, root=ROOT), root=tmp_path)["paper"]
    ((batch, points),) = p.batches.items()
    need = {pt.ppc: resources.point_mb(p, pt) for pt in points}
    limit = resources.BASE_MB["solver"] + 1.0  # MB: room for the sparse point only
    assert need[32] > 1.0 > need[2]  # the planned memory the limit is judged by
    ref = tmp_path / "reference.nc"
    sweep.run_reference(p, ref, cache=tmp_path / "cache")
    df = sweep.run_batch(p, batch, tmp_path / "m0.csv", tmp_path / "runs0", ref,
                         cache=tmp_path / "cache", mem_limit_mb=limit)  # fmt: skip
    rows = df.set_index("ppc")
    assert rows.loc[2, "status"] != sweep.NOT_RUN and rows.loc[2, "run_file"]
    assert rows.loc[32, "status"] == sweep.NOT_RUN
    reason = rows.loc[32, "failure_reason"]
    assert f"exceeds the job's memory limit ({limit:.0f} MB)" in reason, reason
    assert "--set-resources sweep_batch:mem_mb" in reason
    df = sweep.run_batch(p, batch, tmp_path / "m1.csv", tmp_path / "runs1", ref, cache=tmp_path / "cache",
                         mem_limit_mb=resources.batch(p, batch)["mem_mb"])  # fmt: skip
    assert (df["status"] != sweep.NOT_RUN).all(), df[["ppc", "status", "failure_reason"]]
    a, b = (next((tmp_path / f"runs{i}").glob("*.nc")) for i in (0, 1))
    assert a.stat().st_ino == b.stat().st_ino  # the sparse run came from the cache
