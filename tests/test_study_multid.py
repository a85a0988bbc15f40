"""Multi-D scenes in the study (config key ``scenes.<name>.grid``): the config checks refuse bad
grids, ppc and members by name; a 1-D scene's plan is what it was; the cost model counts the
grid's dimensions; and a tiny (r, z) scene runs through the batch code path (pictune.study.sweep
.run_batch), the metrics table and the cube, with the angle average's, the rays' and the
anisotropies' columns."""

import copy
import math

import numpy as np
import pandas as pd
import pytest
from helpers import run_scene

from pictune.params import MULTID
from pictune.study import resources
from pictune.study.cube import open_cube, write_cube
from pictune.study.errors import ConfigError
from pictune.study.multid_metrics import describe
from pictune.study.plan import plan
from pictune.study.schema import validate

SCENE = {
    "problem": "paper",
    "reference": {"method": "lagrangian", "cells": 400},
    "metrics": ["shock_radius", "cavity", "profiles", "noise"],
    "sweep": {"h": [0.1, 0.05], "sigma": [0.1, 0.2], "ppc": [4]},
}


def config(**scene):
    """A study of one scene ``s``: SCENE with ``scene``'s keys on top (validated, defaults filled)."""
    sc = copy.deepcopy(SCENE) | scene
    return validate({"scenes": {"s": sc}, "limits": {"max_wall_seconds": 120}})


def refused(cfg_or_scene, *patterns):
    """The plan (or the schema) refuses the config; its message matches every pattern."""
    with pytest.raises(ConfigError) as err:
        plan(cfg_or_scene() if callable(cfg_or_scene) else cfg_or_scene)
    for pattern in patterns:
        assert pattern in str(err.value), str(err.value)
    return str(err.value)


# ------------------------------------------------------------------ config checks
def test_an_unknown_grid_is_refused_naming_the_key_the_value_and_the_grids():
    refused(lambda: config(grid="2d"), "scenes.s.grid", "'2d'", "1d", "rz", "xyz")


@pytest.mark.parametrize(("grid", "ppc", "valid"), [("rz", 8, "4, 9, 16"), ("xyz", 9, "8, 27, 64")])
def test_a_ppc_that_is_not_s_to_the_d_is_refused_at_config_load(grid, ppc, valid):
    sweep = {**SCENE["sweep"], "ppc": [4 if grid == "rz" else 8, ppc]}
    refused(lambda: config(grid=grid, sweep=sweep), "scenes.s.sweep.ppc", f"{ppc!r}", grid, valid)


def test_the_grid_is_a_scene_key_not_a_variant_or_sweep_option():
    cfg = config()
    cfg["variants"] = {"rz_pic": {"grid": "rz"}}
    refused(cfg, "variants.rz_pic.grid", "'rz'", "scenes.<scene>.grid")
    sweep = {**SCENE["sweep"], "pic": {"grid": "rz"}}
    refused(lambda: config(sweep=sweep), "scenes.s.sweep.pic.grid", "scenes.<scene>.grid")


def test_threads_is_refused_in_a_variant_and_a_sweep_each_run_of_a_sweep_takes_one_core():
    cfg = config(grid="rz")
    cfg["variants"] = {"fast": {"threads": 2}}
    refused(cfg, "variants.fast.threads", "2", "one core", "pictune run --threads")
    sweep = {**SCENE["sweep"], "pic": {"threads": 2}}
    refused(lambda: config(grid="rz", sweep=sweep), "scenes.s.sweep.pic.threads", "one core")


def test_what_the_multid_solver_does_not_extend_is_refused_naming_the_variant_and_option():
    cfg = config(grid="rz")
    cfg["variants"] = {"nearest": {"kernel": "ngp"}}
    valid = ", ".join(repr(v) for v in MULTID["kernel"])
    refused(cfg, "scenes.s.sweep", "'ngp'", "kernel", f"valid there: {valid}")


def test_a_scene_without_a_point_wise_state_and_paper_figures_are_refused_on_a_multid_grid():
    sedov = {"problem": "sedov", "reference": {"method": "exact"}, "metrics": ["shock_radius"]}
    refused(lambda: config(grid="rz", **sedov), "scenes.s.problem", "rz", "sedov")
    tuning = {"enabled": True}
    refused(lambda: config(grid="xyz", sweep={**SCENE["sweep"], "ppc": [8]}, paper_figures=True, tuning=tuning),
            "scenes.s.paper_figures", "xyz")  # fmt: skip


def test_a_1d_scene_plans_as_before_with_or_without_the_grid_key():
    """grid: 1d adds nothing: the same point ids (the run cache's keys), the same fingerprint, no
    new error columns; the multi-D scene's points differ by their grid."""
    before, explicit, rz = plan(config())["s"], plan(config(grid="1d"))["s"], plan(config(grid="rz"))["s"]
    assert [p.id for p in before.points] == [p.id for p in explicit.points]
    assert before.fingerprint() == explicit.fingerprint() != rz.fingerprint()
    assert before.error_columns == explicit.error_columns == before.table_error_columns
    assert not any(c.startswith(("ray_", "anisotropy_")) for c in before.error_columns)
    assert all(dict(p.extra) == {"grid": "rz"} for p in rz.points)
    assert not {p.id for p in rz.points} & {p.id for p in before.points}


# ------------------------------------------------------------------ cost model
def test_the_cost_model_counts_the_grids_dimensions():
    """Cells (L / h)^D and particles ppc (L / h)^D; the planned particle-steps at the 1-D rate times
    MULTID_COST_RATIO; memory of ppc (L / h)^D particles and (L / h)^D cells a snapshot. Compared
    exactly with the 1-D plan of the same sweep (the limits do not cap these runs)."""
    plans = {g: plan(config(grid=g, sweep={**SCENE["sweep"], "ppc": [8]}))["s"] for g in ("1d", "xyz")}
    plans["rz"] = plan(config(grid="rz"))["s"]
    plans["1d4"] = plan(config())["s"]
    for grid, base, d in (("rz", "1d4", 2), ("xyz", "1d", 3)):
        for p, q in zip(plans[grid].points, plans[base].points):
            n = round(1.0 / p.h)
            assert (p.h, p.tau, p.ppc) == (q.h, q.tau, q.ppc) and p.dims == d
            assert resources.cells(p, 1.0) == n**d and resources.cells(q, 1.0) == n
            # the particle-steps' share: without the run's and its steps' fixed costs (the same on any grid)
            fixed = resources.SECONDS_PER_RUN + math.ceil(0.35 / p.tau) * resources.US_PER_STEP * 1e-6
            solver = resources.point_seconds(plans[grid], p) - fixed
            solver_1d = resources.point_seconds(plans[base], q) - fixed
            assert solver == pytest.approx(n ** (d - 1) * resources.MULTID_COST_RATIO[d] * solver_1d, rel=1e-12)
            snapshots = plans[grid].speeds[3]
            mb = (
                n**d * p.ppc * resources.BYTES_PER_PARTICLE + n**d * snapshots * resources.BYTES_PER_CELL_SNAPSHOT
            ) / 1e6
            assert resources.point_mb(plans[grid], p) == pytest.approx(mb, rel=1e-12)
    assert resources.MULTID_COST_RATIO[1] == 1.0 < resources.MULTID_COST_RATIO[2] < resources.MULTID_COST_RATIO[3]


# ------------------------------------------------------------------ a tiny (r, z) scene through the batch path
@pytest.fixture(scope="module")
def tiny_rz(tmp_path_factory):
    """The paper's explosion on the (r, z) grid at h = 0.1 and 0.05, ppc 4, two sigmas, to t = 0.15
    (the shock near r = 0.45), through run_reference, run_batch, aggregate and write_cube."""
    folder = tmp_path_factory.mktemp("tiny_rz")
    cfg = config(grid="rz", overrides={"t_end": 0.15}, metric_options={"shock_from": 0.1}, snapshot_dt=0.05)
    sp = plan(cfg)["s"]
    df = run_scene(sp, folder, folder / "cache")
    write_cube(sp, folder / "metrics.csv", folder / "metrics.nc")
    return sp, df, open_cube(folder / "metrics.nc")


def test_the_tiny_rz_scene_has_the_angle_average_ray_and_anisotropy_columns_with_finite_values(tiny_rz):
    sp, df, _ = tiny_rz
    assert len(df) == 4 and set(df["grid"]) == {"rz"}
    assert (df["status"] == "ok").all(), df[["h", "sigma", "status", "failure_reason"]]
    assert (df["particles"] == 4 * np.round(1.0 / df["h"]) ** 2).all()  # ppc (L / h)^2
    columns = sp.table_error_columns
    for name in ("shock_radius_err", "cavity_radius_err", "l1_density", "velocity_noise"):
        assert name in columns
    for ray in ("axis", "plane", "diagonal"):
        for name in ("shock_radius_err", "cavity_radius_err", "l1_density"):
            assert f"ray_{ray}_{name}" in columns
    assert {"anisotropy_shock_radius", "anisotropy_cavity_radius"} <= set(columns)
    values = df[[*columns, "shock_radius", "ray_axis_shock_radius", "ray_diagonal_cavity_radius"]]
    finite = np.isfinite(values.to_numpy(float))
    assert finite[df["h"] == 0.05].all(), values.T[~finite.all(0)]
    # At h = 0.1 the reference's cavity (r < 0.16) holds one cell, where the noise metric needs three
    # (pictune.metrics.noise): its columns alone are NaN there, as in a 1-D run at that h.
    noise = np.array([c.endswith(("velocity_noise", "density_noise")) for c in values.columns])
    assert finite[df["h"] == 0.1][:, ~noise].all() and not finite[df["h"] == 0.1][:, noise].any()
    # the anisotropy is the rays' spread of the radius: recomputed from the rows' ray columns
    rays = df[[f"ray_{r}_shock_radius" for r in ("axis", "plane", "diagonal")]].to_numpy()
    spread = (rays.max(1) - rays.min(1)) / rays.mean(1)
    assert np.allclose(df["anisotropy_shock_radius"], spread, rtol=1e-12, atol=0)
    # the shock the angle average sees lies between the rays' (the average of the rays' fields)
    lo, hi = rays.min(1), rays.max(1)
    h = df["h"].to_numpy()
    # within a cell of the rays' range: the detector places a front to a cell at best
    assert ((df["shock_radius"] >= lo - h) & (df["shock_radius"] <= hi + h)).all()


def test_the_cube_holds_the_multid_columns_with_units_and_long_names(tiny_rz):
    sp, df, cube = tiny_rz
    assert cube.attrs["grid"] == "rz" and "grid" not in cube
    for name in sp.table_error_columns:
        assert name in cube, name
        units, long_name = describe(name, "rz")
        assert cube[name].attrs["long_name"] == long_name
        assert cube[name].attrs["units"] == "1"
        table = df.set_index(["variant", "h", "sigma", "ppc"])[name]
        for (variant, h, sigma, ppc), value in table.items():
            stored = float(cube[name].sel(variant=variant, h=h, sigma=sigma, ppc=ppc))
            assert stored == value or (np.isnan(stored) and np.isnan(value)), (name, h, sigma)
    assert "along the diagonal r = z ray" in cube["ray_diagonal_shock_radius_err"].attrs["long_name"]
    assert cube["ray_axis_shock_radius"].attrs["scene_units"] == "length"


def test_a_1d_scenes_cube_has_no_multid_columns(tmp_path):
    """The cube is built from the table's columns: a 1-D scene's table (here a synthetic one with
    the columns run_batch writes) gives no ray or anisotropy variable and no grid attribute."""
    sp = plan(config())["s"]
    rows = [
        {"scene": "s", "variant": "pic", "method": "pic", "h": p.h, "tau": p.tau, "sigma": p.sigma, "ppc": p.ppc,
         "status": "ok", "shock_radius_err": 0.01}
        for p in sp.points
    ]  # fmt: skip
    pd.DataFrame(rows).to_csv(tmp_path / "metrics.csv", index=False)
    write_cube(sp, tmp_path / "metrics.csv", tmp_path / "metrics.nc")
    cube = open_cube(tmp_path / "metrics.nc")
    assert "grid" not in cube.attrs and "grid" not in cube
    assert not [v for v in cube.data_vars if v.startswith(("ray_", "anisotropy_"))]
    assert cube["shock_radius_err"].attrs["long_name"].startswith("largest relative error of the shock radius")


def test_the_figures_job_pictures_each_variant_s_run_nearest_the_boundary(tiny_rz, tmp_path):
    """A multi-D scene's figures job draws, per variant, its stable runs' finest h at the largest
    stable sigma (pictune.study.figures.picture_run) with its rays against the reference; a variant
    without a stable run gets a figure that says so."""
    from pictune.run import run
    from pictune.study import figures

    sp, df, _ = tiny_rz
    row = figures.picture_run(df, "pic")
    ok = df[df["status"] == "ok"]
    assert row["h"] == ok["h"].min() and row["sigma"] == ok[ok["h"] == ok["h"].min()]["sigma"].max()
    assert figures.picture_run(df.assign(status="unstable"), "pic") is None
    csv = tmp_path / "metrics.csv"
    df.to_csv(csv, index=False)
    ref = run(sp.scene(), "lagrangian", cells=200, out=tmp_path / "ref.nc")
    assert ref.attrs["status"] == "ok"
    png = tmp_path / "multid_pic.png"
    figures.multid_runs(csv, sp, tmp_path / "ref.nc", [png], [False], title="s")
    assert png.stat().st_size > 20_000  # a map and its profiles, not an empty page
    df.assign(status="unstable").to_csv(csv, index=False)
    figures.multid_runs(csv, sp, None, [tmp_path / "none.png"], [False])
    assert (tmp_path / "none.png").stat().st_size > 0


def test_the_front_page_picture_draws_a_multid_run_by_its_angle_average(tiny_rz, tmp_path, monkeypatch):
    """The report's front-page picture (pictune.study.answer) of a multi-D scene: the recommended
    run's profiles are its volume-weighted angle average at the reference's snapshot (the profile
    its metrics read), beside the reference's; before, the picture read the run file as a 1-D run
    and the headline job of config/multid.yaml failed (no field 'velocity' on an (r, z) grid)."""
    import numpy as np

    from pictune.results import profile, read
    from pictune.run import run
    from pictune.study import answer
    from pictune.study.analysis import recommended_run
    from pictune.views import angle_average

    sp, df, _ = tiny_rz
    csv = tmp_path / "metrics.csv"
    df.to_csv(csv, index=False)
    run(sp.scene(), "lagrangian", cells=200, out=tmp_path / "ref.nc")
    kept = []
    monkeypatch.setattr(answer, "save", lambda fig, *a, **k: kept.append(fig))
    answer.answer_figure(sp, csv, None, tmp_path / "ref.nc", tmp_path / "answer.png")
    (fig,) = kept
    best, _ = recommended_run(sp, csv, None)
    t = float(read(tmp_path / "ref.nc")["time"].values[-1])
    x, f = profile(angle_average(read(best["run_file"])), t)
    density_axes = fig.axes[1]  # the panels top to bottom: temperature, density, velocity, pressure
    lines = {line.get_label(): line for line in density_axes.get_lines()}
    drawn = lines["the recommended run (star), angle-averaged"]
    assert np.array_equal(drawn.get_xdata(), x) and np.array_equal(drawn.get_ydata(), f["density"], equal_nan=True)
