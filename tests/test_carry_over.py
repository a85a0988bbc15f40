"""The carry-over table of a multi-D scene (config key ``scenes.<name>.carry_over``,
pictune.study.carry_over): the plan refuses a bad source by name; on metrics tables whose answer is
known by construction the table picks the 1-D tuned sigma, the grid's run there and the grid's own
tuned run, and says where the tuning carries over; and a tiny (r, z) scene and its 1-D source, run
through the batch code, give a table whose numbers are those of their metrics rows."""

import copy

import numpy as np
import pandas as pd
import pytest
from helpers import run_scene

from pictune.study import carry_over
from pictune.study.checks import counterpart_ppc
from pictune.study.errors import ConfigError
from pictune.study.headline import scene_lines
from pictune.study.plan import plan
from pictune.study.schema import validate

SCENE = {
    "problem": "paper",
    "reference": {"method": "lagrangian", "cells": 400},
    "metrics": ["shock_radius", "cavity", "profiles", "noise"],
    "sweep": {"h": [0.1, 0.05], "sigma": [0.1, 0.2, 0.4], "ppc": [4]},
}


def study(md=None, one=None, source="one", grid="rz"):
    """A study of multi-D scene ``md`` (SCENE on ``grid``, carried over from ``source``) and 1-D scene
    ``one`` (SCENE), each with the given keys on top; validated, defaults filled."""
    md = copy.deepcopy(SCENE) | {"grid": grid, "carry_over": {"from": source}} | (md or {})
    one = copy.deepcopy(SCENE) | (one or {})
    return validate({"scenes": {"md": md, "one": one}, "limits": {"max_wall_seconds": 120}})


def refused(cfg, *patterns):
    with pytest.raises(ConfigError) as err:
        plan(cfg)
    for pattern in patterns:
        assert pattern in str(err.value), str(err.value)


# ------------------------------------------------------------------ config checks
def test_the_defaults_are_filled_in():
    assert plan(study())["md"].carry_over == {"from": "one", "ppc": "total", "tolerance": 0.1}


def test_a_source_that_is_not_a_1d_scene_of_the_study_is_refused_naming_the_1d_scenes():
    refused(study(source="nope"), "scenes.md.carry_over.from", "'nope'", "1-D scene", "one")
    refused(study(source="md"), "scenes.md.carry_over.from", "'md'", "one")


def test_a_carry_over_on_a_1d_scene_is_refused():
    cfg = study()
    cfg["scenes"]["one"]["carry_over"] = {"from": "one", "ppc": "total", "tolerance": 0.1}
    refused(cfg, "scenes.one.carry_over", "'rz' or 'xyz'")


def test_a_source_of_another_problem_or_other_overrides_is_refused():
    refused(study(one={"overrides": {"t_end": 0.2}}), "scenes.md.carry_over.from", "same problem and overrides")


def test_a_source_that_misses_a_point_is_refused_naming_the_point():
    one = {"sweep": {**SCENE["sweep"], "sigma": [0.1, 0.2]}}
    refused(study(one=one), "scenes.md.carry_over.from", "'one'", "h 0.05", "ppc 4", "sigma 0.4")


def test_the_per_axis_rule_asks_for_s_particles_in_1d_and_a_bad_rule_is_refused():
    md = {"carry_over": {"from": "one", "ppc": "per_axis"}}
    refused(study(md=md), "h 0.05", "ppc 2")  # the 1-D scene sweeps ppc 4 only; per_axis wants 2
    ok = plan(study(md=md, one={"sweep": {**SCENE["sweep"], "ppc": [2]}}))
    assert ok["md"].carry_over["ppc"] == "per_axis"
    assert counterpart_ppc(27, "xyz", "per_axis") == 3 and counterpart_ppc(9, "rz") == 9
    refused(study(md={"carry_over": {"from": "one", "ppc": "cells"}}), "scenes.md.carry_over.ppc", "'cells'", "total")


# ------------------------------------------------------------------ the table, on tables whose answer is known
def _metrics(p, error, status=None):
    """A metrics table of plan ``p``: every error column of the scene equal to ``error(h, sigma)``
    (so that the combined error, their RMS, is that value too), status ``status(h, sigma)``."""
    rows = []
    for pt in p.points:
        e = error(pt.h, pt.sigma)
        row = {"variant": pt.variant, "h": pt.h, "tau": pt.tau, "sigma": pt.sigma, "ppc": pt.ppc}
        row["status"] = status(pt.h, pt.sigma) if status else "ok"
        row |= {c: e for c in p.table_error_columns}
        rows.append(row)
    return pd.DataFrame(rows)


@pytest.fixture
def known(tmp_path):
    """On h = 0.1 the 1-D sweep is best at sigma 0.2 and so is the grid's (the tuning carries over);
    on h = 0.05 the 1-D sweep is best at sigma 0.4, where the grid's run is unstable (its best is at
    0.1). Over the whole sweep 1-D is best at (0.05, 0.4) and the grid at (0.1, 0.2)."""
    plans = plan(study())
    one = {(0.1, 0.1): 0.05, (0.1, 0.2): 0.03, (0.1, 0.4): 0.04}
    one |= {(0.05, 0.1): 0.03, (0.05, 0.2): 0.02, (0.05, 0.4): 0.01}
    md = {(0.1, 0.1): 0.05, (0.1, 0.2): 0.02, (0.1, 0.4): 0.06}
    md |= {(0.05, 0.1): 0.03, (0.05, 0.2): 0.035, (0.05, 0.4): 9.0}
    unstable = lambda h, s: "unstable" if (h, s) == (0.05, 0.4) else "ok"
    _metrics(plans["one"], lambda h, s: one[h, s]).to_csv(tmp_path / "one.csv", index=False)
    _metrics(plans["md"], lambda h, s: md[h, s], unstable).to_csv(tmp_path / "md.csv", index=False)
    df, columns = carry_over.table(plans["md"], plans["one"], tmp_path / "md.csv", tmp_path / "one.csv")
    return plans, df.set_index(["kind", "h_1d"], drop=False), columns


def test_the_combined_error_is_over_the_columns_both_scenes_measure(known):
    plans, _, columns = known
    assert columns == plans["one"].error_columns  # the grid's anisotropies are not in the 1-D table
    assert "anisotropy_shock_radius" in plans["md"].error_columns


def test_where_both_sweeps_are_best_at_the_same_sigma_the_tuning_carries_over(known):
    _, df, _ = known
    row = df.loc[("pair", 0.1)]
    assert row["sigma_1d"] == 0.2 and row["sigma_tuned"] == 0.2 and row["status_rz_at_1d"] == "ok"
    assert row["error_1d"] == pytest.approx(0.03) and row["error_at_1d"] == pytest.approx(0.02)
    assert row["ratio"] == pytest.approx(1.0) and row["carries_over"]
    assert row["sigma_stable_1d"] == 0.4 and row["sigma_stable_rz"] == 0.4
    assert row["anisotropy_shock_radius_at_1d"] == pytest.approx(0.02)


def test_where_the_grids_run_at_the_1d_sigma_is_unstable_the_tuning_does_not_carry_over(known):
    plans, df, _ = known
    row = df.loc[("pair", 0.05)]
    assert row["sigma_1d"] == 0.4 and row["status_rz_at_1d"] == "unstable" and not row["carries_over"]
    assert np.isnan(row["error_at_1d"])  # an unstable run has no error to compare
    assert row["sigma_tuned"] == 0.1 and row["error_tuned"] == pytest.approx(0.03)
    assert row["sigma_stable_1d"] == 0.4 and row["sigma_stable_rz"] == 0.2
    text = " ".join(carry_over.verdict(df.reset_index(drop=True), plans["md"]))
    assert "at 1 of 2 (h, ppc)" in text and "at 1 the rz run at the 1-D sigma is not stable" in text


def test_the_overall_row_runs_the_1d_tuned_point_on_the_grid_against_the_grids_own(known):
    _, df, _ = known
    row = df.loc[("overall", 0.05)]
    assert (row["h_1d"], row["sigma_1d"], row["error_1d"]) == (0.05, 0.4, pytest.approx(0.01))
    assert row["status_rz_at_1d"] == "unstable" and not row["carries_over"]
    assert (row["h_tuned"], row["sigma_tuned"], row["error_tuned"]) == (0.1, 0.2, pytest.approx(0.02))


def test_a_tolerance_decides_how_close_counts_as_carried_over(tmp_path):
    """The grid's run at the 1-D sigma is 1.15 times its best: carried over at tolerance 0.2, not 0.1."""
    for tol, expected in ((0.1, False), (0.2, True)):
        plans = plan(study(md={"carry_over": {"from": "one", "tolerance": tol}}))
        _metrics(plans["one"], lambda h, s: 0.01 if s == 0.1 else 0.02).to_csv(tmp_path / "one.csv", index=False)
        _metrics(plans["md"], lambda h, s: 0.023 if s == 0.1 else 0.02).to_csv(tmp_path / "md.csv", index=False)
        df, _ = carry_over.table(plans["md"], plans["one"], tmp_path / "md.csv", tmp_path / "one.csv")
        pairs = df[df["kind"] == "pair"]
        assert pairs["ratio"].to_numpy() == pytest.approx([1.15, 1.15])
        assert (pairs["carries_over"] == expected).all()


# ------------------------------------------------------------------ end to end, through the batch code
def test_a_tiny_rz_scene_and_its_1d_source_give_the_numbers_of_their_metrics_rows(tmp_path):
    """h = 0.1, ppc 4, sigma 0.1 and 0.2, to t = 0.15: both scenes run through run_reference,
    run_batch and aggregate; the table's errors are the RMS of each metrics row's shared columns."""
    short = {"overrides": {"t_end": 0.15}, "metric_options": {"shock_from": 0.1}, "snapshot_dt": 0.05}
    short["sweep"] = {"h": [0.1], "sigma": [0.1, 0.2], "ppc": [4]}
    short["metrics"] = ["shock_radius", "cavity", "profiles"]  # its noise columns came out NaN on this 10-cell grid
    plans = plan(study(md=short, one=short))
    tables = {name: run_scene(sp, tmp_path / name, tmp_path / "cache") for name, sp in plans.items()}
    out = tmp_path / "out"
    df = carry_over.write(plans["md"], plans["one"], tmp_path / "md" / "metrics.csv", tmp_path / "one" / "metrics.csv",
                          out / "carry_over.csv", out / "carry_over.md", out / "carry_over.html")  # fmt: skip
    columns = plans["one"].error_columns
    rms = {n: np.sqrt((t[columns] ** 2).mean(axis=1, skipna=False)).to_numpy() for n, t in tables.items()}
    assert np.all(np.isfinite(rms["md"])) and np.all(np.isfinite(rms["one"]))
    row = df[df["kind"] == "pair"].iloc[0]
    i1, imd = int(np.argmin(rms["one"])), int(np.argmin(rms["md"]))
    assert row["sigma_1d"] == tables["one"]["sigma"][i1] and row["error_1d"] == pytest.approx(rms["one"][i1])
    at = tables["md"]["sigma"] == row["sigma_1d"]
    assert row["error_at_1d"] == pytest.approx(rms["md"][at.to_numpy()][0])
    assert row["sigma_tuned"] == tables["md"]["sigma"][imd] and row["error_tuned"] == pytest.approx(rms["md"][imd])
    cavity = tables["md"].loc[at, "anisotropy_cavity_radius"].iloc[0]
    assert row["anisotropy_cavity_radius_at_1d"] == pytest.approx(cavity)
    page = (out / "carry_over.md").read_text()
    assert "does the 1-D tuning of one carry over to the rz grid" in page and "pic: the 1-D sigma" in page
    assert pd.read_csv(out / "carry_over.csv").shape == df.shape
    front = scene_lines(plans["md"], tmp_path / "md" / "metrics.csv", carry_over_csv=out / "carry_over.csv")
    assert any(line.startswith("  Carry-over from one: pic: the 1-D sigma carries over") for line in front), front
