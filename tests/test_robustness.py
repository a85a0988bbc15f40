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
from snakemake.exceptions import WorkflowError
from snakemake.utils import validate

from pictune import metrics
from pictune.kernels import lagrangian as lk
from pictune.results import read
from pictune.run import run
from pictune.scenes import get_scene
from pictune.study.config import ConfigError, plan

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = ROOT / "workflow" / "schemas" / "config.schema.yaml"
SNAKEMAKE = Path(sys.executable).parent / "snakemake"


@pytest.mark.parametrize("amplitude, t_end", [(1e2, 0.18), (1e3, 0.08), (1e4, 0.03)])
def test_lagrangian_reference_is_robust_on_stiff_explosions(amplitude, t_end):
    """A = 1e2 to 1e4 (central density falls to 0.05 .. 0.02, T to 2e1 .. 1e3 T0): the reference
    finishes, conserves energy to round-off, and its shock radius changes by less than 1% from
    500 to 1000 zones (measured: below 0.2%)."""
    scene = get_scene("stiff", A=amplitude, t_end=t_end, snapshots=[t_end])
    shock = {}
    for n in (500, 1000):
        ds = run(scene, "lagrangian", cells=n)
        assert ds.attrs["status"] == "ok", ds.attrs["failure_reason"]
        e = ds["total_energy"].values
        assert abs(e[-1] / e[0] - 1) < 1e-12
        shock[n] = metrics.time_series(ds, scene)["shock_radius"][-1]
    assert shock[1000] == pytest.approx(shock[500], rel=0.01)


def test_pic_on_the_strongest_explosion_ends_with_a_verdict():
    """A = 1e4 with tau ten times its CFL step: recorded as nonphysical, with a time, never raised."""
    scene = get_scene("stiff", A=1e4, t_end=0.03)
    ds = run(scene, "pic", h=0.01, tau=0.0006, ppc=4)
    assert ds.attrs["status"] == "nonphysical" and 0 < ds.attrs["failure_time"] <= 0.03


@pytest.mark.parametrize("kwargs", [dict(h=0.1, tau=0.0006, ppc=1), dict(h=0.1, tau=0.12, ppc=1),
                                    dict(h=0.0005, tau=0.0002, ppc=1)])
def test_extreme_discretisations_end_with_a_verdict(kwargs):
    """10 cells, 2000 cells, one particle per cell, tau far beyond the CFL limit: each run ends
    with one of the three verdicts, and NaN only after a failure."""
    ds = run("paper", "pic", **kwargs)
    assert ds.attrs["status"] in ("ok", "unstable", "nonphysical")
    if ds.attrs["status"] == "ok":
        assert np.isfinite(ds["density"].values).all()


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
    validate(cfg, str(SCHEMA))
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
    ("snapshot after the end", lambda c: c["scenes"]["paper"].__setitem__("snapshots", [0.1, 0.5]), "scenes.paper.snapshots"),
    ("path outside the project", lambda c: c["scenes"]["paper"].__setitem__("reference", {"method": "file", "path": "../../etc/passwd"}),
     "inside the project"),
    ("missing reference file", lambda c: c["scenes"]["paper"].__setitem__("reference", {"method": "file", "path": "results/none.nc"}),
     "results/none.nc"),
    ("tau and sigma", lambda c: c["scenes"]["paper"]["sweep"].__setitem__("tau", [0.001]), "both 'tau' and 'sigma'"),
    ("batch size", lambda c: c.__setitem__("batch_size", 0), "batch_size"),
    ("exact without solution", lambda c: c["scenes"]["paper"].__setitem__("reference", {"method": "exact"}), "exact solution"),
]


@pytest.mark.parametrize("name, change, needle", BAD, ids=[b[0] for b in BAD])
def test_bad_config_is_refused_naming_key_and_value(name, change, needle):
    cfg = _config()
    change(cfg)
    with pytest.raises((WorkflowError, ConfigError)) as info:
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
    out = subprocess.run([str(SNAKEMAKE), "-s", str(ROOT / "Snakefile"), "-d", str(tmp_path), "-n",
                          "--configfile", str(evil)], capture_output=True, text=True, timeout=300)
    assert out.returncode != 0 and not marker.exists()
    from pictune.study.config import load
    with pytest.raises(yaml.YAMLError):
        load(evil)
    assert not marker.exists()


# ---------------------------------------------------------------- faults
SLOW = {
    "batch_size": 3,
    "scenes": {"paper": {
        "problem": "paper", "reference": {"method": "lagrangian", "cells": 200}, "metrics": ["cavity"],
        # Each point takes about half a second, so the kill lands inside the batch job.
        "sweep": {"h": [0.002], "sigma": [0.02, 0.025, 0.03], "ppc": [8]}}},
}


def _study(workdir, *extra):
    cmd = [str(SNAKEMAKE), "-s", str(ROOT / "Snakefile"), "-d", str(workdir), "-c1", "--configfile",
           str(workdir / "slow.yaml"), "--rerun-incomplete", *extra]
    return cmd


def test_kill_mid_sweep_then_resume(tmp_path):
    """SIGKILL of Snakemake and of its running job after the first point is stored: the next run
    finishes without recomputing that point and leaves no partial file; a run file damaged
    afterwards is detected and recomputed on the next run."""
    (tmp_path / "slow.yaml").write_text(yaml.safe_dump(SLOW))
    runs = tmp_path / "results" / "paper" / "runs"
    proc = subprocess.Popen(_study(tmp_path), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    deadline = time.time() + 240
    while time.time() < deadline and not list(runs.glob("*.nc")):
        time.sleep(0.05)
    assert list(runs.glob("*.nc")), "no point finished before the deadline"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (tmp_path / "results" / "paper" / "metrics.csv").exists()
    done = {p: p.stat().st_mtime_ns for p in runs.glob("*.nc")}
    assert 1 <= len(done) < 3
    subprocess.run([str(SNAKEMAKE), "-s", str(ROOT / "Snakefile"), "-d", str(tmp_path), "--unlock",
                    "--configfile", str(tmp_path / "slow.yaml")], capture_output=True, timeout=120)
    out = subprocess.run(_study(tmp_path), capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    for p, mtime in done.items():
        assert p.stat().st_mtime_ns == mtime, f"{p} was recomputed"
    assert not list(runs.glob(".*.tmp"))
    for p in runs.glob("*.nc"):
        read(p)  # every stored run reads back completely
    import pandas as pd
    before = pd.read_csv(tmp_path / "results" / "paper" / "metrics.csv")
    assert len(before) == 3
    # Damage one stored run: the next run detects it, recomputes it, and the metrics are unchanged.
    victim = sorted(runs.glob("*.nc"))[0]
    with open(victim, "r+b") as fh:
        fh.truncate(victim.stat().st_size // 3)
    out = subprocess.run(_study(tmp_path), capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    assert str(victim.relative_to(tmp_path)) in out.stderr
    read(victim)
    after = pd.read_csv(tmp_path / "results" / "paper" / "metrics.csv")
    cols = ["status", "cavity_radius", "central_density_err"]
    assert before[cols].equals(after[cols])
