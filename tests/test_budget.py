"""The error budget (pictune.budget, `pictune budget`): its averaging conserves what it should, each
probe changes the one thing it names, and the command line refuses bad input by name."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pictune.budget import (
    PROBES,
    Budget,
    BudgetError,
    averaged_reference,
    budget,
    probe_params,
    zone_edges,
    zones_to_cells,
)
from pictune.cli import main
from pictune.params import resolve
from pictune.results import read
from pictune.run import run
from pictune.scenes import get_scene
from pictune.study.evaluate import evaluate, lagrangian_reference

TINY = dict(h=0.02, tau=0.004, ppc=4)  # 50 cells, sigma 0.33: a run of a fraction of a second


@pytest.fixture(scope="module")
def scene():
    return get_scene("paper", t_end=0.1, snapshot_dt=0.02)


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("budget-refs")


@pytest.mark.parametrize("name", ["paper", "sod"])
def test_zone_edges_rebuilt_from_the_masses_are_the_runs_own(name):
    """The rebuilt edges' midpoints are the zone centres the run stored, to round-off, at every snapshot
    (the zones have moved: the hot spot has expanded, the tube's gas has been shocked), in spherical
    and in planar geometry."""
    sc = get_scene(name, t_end=0.1, snapshot_dt=0.02)
    ds = run(sc, "lagrangian", cells=200)
    for j in range(ds.sizes["time"]):
        e = zone_edges(ds, j, sc.geometry)
        assert np.max(np.abs(0.5 * (e[1:] + e[:-1]) - ds["position"].values[j])) < 1e-13
    moved = zone_edges(ds, ds.sizes["time"] - 1, sc.geometry)
    assert np.max(np.abs(moved - np.linspace(0, sc.length, 201))) > 1e-3


@pytest.mark.parametrize("geometry, k", [("spherical", 3), ("planar", 1)])
def test_zones_to_cells_keeps_mass_and_heat_and_is_exact_on_two_zones(geometry, k):
    rng = np.random.default_rng(3)
    edges = np.concatenate([[0.0], np.sort(rng.uniform(0, 1, 40)), [1.0]])
    rho, eps = rng.uniform(0.1, 2, 41), rng.uniform(1, 5, 41)
    cells = np.linspace(0, 1, 17)
    r, e = zones_to_cells(edges, rho, eps, cells, geometry)
    vol, cvol = np.diff(edges**k), np.diff(cells**k)
    assert np.isclose((r * cvol).sum(), (rho * vol).sum(), rtol=1e-13)
    assert np.isclose((r * e * cvol).sum(), (rho * eps * vol).sum(), rtol=1e-13)
    # Two zones [0, 0.5], [0.5, 1] of densities 1 and 2 on cells [0, 0.25, 0.75, 1]: the middle cell
    # holds a part of each.
    r2, e2 = zones_to_cells([0, 0.5, 1], np.array([1.0, 2.0]), np.array([3.0, 5.0]), [0, 0.25, 0.75, 1], geometry)
    m1, m2 = 0.5**k - 0.25**k, 2 * (0.75**k - 0.5**k)
    assert r2[0] == pytest.approx(1.0) and r2[2] == pytest.approx(2.0)
    assert r2[1] == pytest.approx((m1 + m2) / (0.75**k - 0.25**k), rel=1e-14)
    assert e2[1] == pytest.approx((3 * m1 + 5 * m2) / (m1 + m2), rel=1e-14)


def test_the_core_average_of_the_reference_on_its_own_zones_is_no_error(scene):
    """At t = 0 the zones are the uniform cells of width 1/cells: averaging onto them changes nothing."""
    ds = run(scene, "lagrangian", cells=200)
    opts = {"shock_from": 0.05}
    mine = averaged_reference(ds, scene, 1 / 200, 0, opts)
    x = ds["position"].values[0]
    from pictune.budget import profile_values

    own = profile_values(x, ds["density"].values[0], ds["temperature"].values[0], scene, opts)
    for key in ("central_density", "central_temperature", "central_entropy"):
        assert mine[key] == pytest.approx(own[key], rel=1e-12)


def test_each_probe_changes_the_one_thing_it_names():
    pic = resolve("pic", dict(TINY))
    (_, v), = probe_params(pic, "velocity_remap")  # fmt: skip
    assert (v["transfer"], v["flip_fraction"]) == ("blend", 0.5)
    b90 = resolve("pic", dict(TINY, transfer="blend", flip_fraction=0.9))
    assert probe_params(b90, "velocity_remap")[0][1]["flip_fraction"] == pytest.approx(0.95)
    (_, e), = probe_params(pic, "energy_remap")  # fmt: skip
    assert e["energy_carrier"] == "entropy" and {k: e[k] for k in pic if k != "energy_carrier"} == {
        k: pic[k] for k in pic if k != "energy_carrier"
    }
    ent = resolve("pic", dict(TINY, energy_carrier="entropy", drift_correction=1.0))
    back = probe_params(ent, "energy_remap")[0][1]
    assert back["energy_carrier"] == "total" and back["shock_threshold"] is None and back["drift_correction"] is None
    resolve("pic", {k: v for k, v in back.items() if v is not None})  # a valid run
    (_, f), = probe_params(pic, "refinement")  # fmt: skip
    assert (f["h"], f["tau"], f["ppc"]) == (0.01, 0.002, 4)
    ada = resolve("pic", dict(h=0.02, ppc=4, timestep="adaptive", courant=0.5))
    assert probe_params(ada, "refinement")[0][1]["courant"] == 0.5
    seeds = probe_params(pic, "noise")
    assert [q["seed"] for _, q in seeds] == [1, 2, 3] and {q["jitter"] for _, q in seeds} == {0.5}
    with pytest.raises(BudgetError, match="transfer = 'xpic'"):
        probe_params(resolve("pic", dict(TINY, transfer="xpic", xpic_order=2)), "velocity_remap")


def test_the_member_row_is_the_runs_own_evaluation_and_the_reference_is_cached(scene, cache):
    opts = {"shock_from": 0.05}
    b = Budget(scene, resolve("pic", dict(TINY)), cells=200, options=opts, cache=cache)
    rows = budget(b, ["member", "core_average", "initial"])
    assert [r["probe"] for r in rows] == ["member", "core_average", "initial"]
    ref_file = b.reference_file(200)
    stamp = ref_file.stat().st_mtime_ns
    ref = lagrangian_reference(read(ref_file), scene, opts)
    own = evaluate(run(scene, "pic", **TINY), scene, ref, ["shock_radius", "front_speed", "cavity", "noise"], opts)
    for key in ("central_density_err", "central_temperature_err", "central_entropy_err", "cavity_radius_err"):
        assert rows[0][key] == pytest.approx(own[key], rel=1e-12)
    # The core average and the initial state have only the detectors of one profile.
    assert np.isnan(rows[1]["shock_radius_err"]) and np.isfinite(rows[1]["central_density_err"])
    budget(b, ["member"])
    assert ref_file.stat().st_mtime_ns == stamp  # read from the cache, not run again


def test_the_command_line_writes_the_rows_and_refuses_bad_input_by_name(scene, cache, tmp_path, capsys):
    out = tmp_path / "b.csv"
    base = ["budget", "--scene", "paper", "--set", "t_end=0.1", "--set", "snapshot_dt=0.02", "--reference-cells",
            "200", "--cache", str(cache), "--h", "0.02", "--tau", "0.004", "--ppc", "4"]  # fmt: skip
    assert main([*base, "--probes", "member,core_average", "--out", str(out)]) == 0
    table = pd.read_csv(out)
    assert list(table["probe"]) == ["member", "core_average"]
    assert "| member |" in capsys.readouterr().out
    for extra, named in (
        (["--probes", "member,nothing"], "--probes"),
        (["--metric-option", "speed=3"], "--metric-option"),
        (["--grid", "rz"], "--grid"),
        (["--kernel", "wide"], "--kernel"),
        (["--transfer", "apic", "--probes", "member,velocity_remap"], "--probes"),
    ):
        assert main([*base, *extra, "--out", str(tmp_path / "bad.csv")]) == 2
        err = capsys.readouterr().err
        assert named in err and "valid" in err, (extra, err)
        assert not (tmp_path / "bad.csv").exists()
    assert set(PROBES) >= {"member", "reference", "noise"}
