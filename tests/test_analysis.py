"""The paper's question: the bisected boundary, tuning and the figures (the von Neumann estimate:
test_stability.py)."""

import numpy as np
import pandas as pd
import pytest

import pictune.run as run_module
from pictune.results import write
from pictune.run import run
from pictune.scenes import get_scene
from pictune.study import analysis, paper_figures
from pictune.study.bisection import find_tau_max
from pictune.study.model import ScenePlan


def test_bisection_brackets_the_boundary():
    """The reported tau_max is stable and 1.02 tau_max is not (paper scene, 20 cells, ppc 4)."""
    scene = get_scene("paper")
    h, ppc = 0.05, 4
    stable = lambda tau: run(scene, "pic", h=h, tau=tau, ppc=ppc).attrs["status"] == "ok"
    lo, hi, probes = find_tau_max(stable, h / scene.max_signal_speed(), 0.02)
    assert hi / lo <= 1.02
    assert stable(lo) and not stable(1.02 * lo)
    assert len(probes) < 20


def test_bisection_reports_no_boundary_when_nothing_is_stable():
    lo, hi, probes = find_tau_max(lambda tau: False, 1.0, 0.02)
    assert np.isnan(lo) and hi == pytest.approx(2.0**-10)


def _plan(**tuning):
    return ScenePlan(
        name="t",
        problem="paper",
        overrides={},
        reference={"method": "lagrangian", "cells": 10},
        metrics=["shock_radius", "front_speed"],
        options={},
        snapshots=(0.0, 0.35),
        limits={},
        tuning={"combine": [], "budget_metric": "shock_radius_err", "budgets": [0.05, 0.01], **tuning},
    )


def _table(tmp_path):
    df = pd.DataFrame(
        {
            "scene": "t",
            "variant": "pic",
            "method": "pic",
            "h": [0.01, 0.01, 0.005, 0.005],
            "tau": [1e-3, 2e-3, 5e-4, 1e-3],
            "sigma": 0.2,
            "ppc": 4,
            "status": ["ok", "ok", "ok", "unstable"],
            "wall_seconds": [1.0, 0.5, 4.0, 0.1],
            "shock_radius_err": [0.03, 0.04, 0.005, np.nan],
            "front_speed_err": [0.02, 0.01, 0.004, np.nan],
            "run_file": ["a", "b", "c", "d"],
        }
    )
    path = tmp_path / "metrics.csv"
    df.to_csv(path, index=False)
    return df, path


def test_tuning_follows_the_metrics_table(tmp_path):
    """The recommendation is computed from metrics.csv: change one value, and it follows."""
    df, path = _table(tmp_path)
    t = analysis.tuning(_plan(), path, tmp_path / "tuning.csv")
    best = t[t["kind"] == "best_for_ppc"].iloc[0]
    assert best["run_file"] == "c"  # smallest RMS of the two errors
    cheapest_5 = t[(t["kind"] == "cheapest_shock_radius_err") & (t["budget"] == 0.05)].iloc[0]
    assert cheapest_5["run_file"] == "b"  # the unstable run is never recommended, though cheapest
    df.loc[0, ["shock_radius_err", "front_speed_err"]] = [0.001, 0.001]
    df.to_csv(path, index=False)
    t2 = analysis.tuning(_plan(), path, tmp_path / "tuning.csv")
    assert t2[t2["kind"] == "best_for_ppc"].iloc[0]["run_file"] == "a"
    assert t2[(t2["kind"] == "cheapest_shock_radius_err") & (t2["budget"] == 0.01)].iloc[0]["run_file"] == "a"


def test_summary_numbers_come_from_the_tables(tmp_path):
    df, path = _table(tmp_path)
    b = pd.DataFrame(
        {
            "scene": "t",
            "variant": "pic",
            "h": [0.01],
            "ppc": [4],
            "tau_max": [2e-3],
            "tau_unstable": [2.04e-3],
            "sigma_max": [0.33],
            "courant_max": [1.1],
            "runs": [7],
            "tau_cfl": [1.9e-3],
            "tau_von_neumann": [1.5e-3],
            "tolerance": [0.02],
            "shock_radius_err": [0.002],
            "front_speed_err": [0.003],
            "wall_seconds": [0.4],
            "run_file": ["e"],
        }
    )
    b.to_csv(tmp_path / "boundary.csv", index=False)
    plan = _plan()
    analysis.tuning(plan, path, tmp_path / "tuning.csv", tmp_path / "boundary.csv")
    c = analysis.claim(plan, path, tmp_path / "boundary.csv", tmp_path / "claim.csv")
    # error at the smallest tau (0.03) over the error at tau_max (0.002)
    assert c.loc[c["metric"] == "shock_radius_err", "improvement"].iloc[0] == pytest.approx(15)
    text = analysis.summary(
        plan,
        path,
        tmp_path / "boundary.csv",
        tmp_path / "tuning.csv",
        tmp_path / "claim.csv",
        tmp_path / "s.md",
        tmp_path / "s.html",
    )
    assert "in 2 of 2 comparisons" in text and "| 0.01 | 4 | 0.002 |" in text
    assert "<table>" in (tmp_path / "s.html").read_text()


def test_paper_figures_read_results_only_and_are_deterministic(tmp_path, monkeypatch):
    """Fig. 1, Fig. 2 and the time series are drawn from stored files with every solver disabled,
    and two renderings give identical PDF bytes."""
    scene = get_scene("paper", snapshots=[0.1, 0.2])
    write(run(scene, "lagrangian", cells=100), tmp_path / "ref.nc")
    write(run(scene, "pic", h=0.02, tau=0.002, ppc=2), tmp_path / "pic.nc")

    def no_solver(*args, **kwargs):
        raise AssertionError("a figure ran a solver")

    monkeypatch.setattr(run_module, "run", no_solver)
    monkeypatch.setitem(run_module.SOLVERS, "pic", no_solver)
    monkeypatch.setitem(run_module.SOLVERS, "lagrangian", no_solver)
    for i in range(2):
        paper_figures.fig1_initial(tmp_path / "ref.nc", scene, tmp_path / f"f1_{i}.png")
        paper_figures.fig2_final(tmp_path / "pic.nc", tmp_path / "ref.nc", scene, tmp_path / f"f2_{i}.png")
        paper_figures.time_series(tmp_path / "pic.nc", tmp_path / "ref.nc", scene, tmp_path / f"ts_{i}.png")
    for name in ("f1", "f2", "ts"):
        assert (tmp_path / f"{name}_0.pdf").read_bytes() == (tmp_path / f"{name}_1.pdf").read_bytes()
        assert (tmp_path / f"{name}_0.png").stat().st_size > 10000
    # metric_options.front_level reaches the time series: the run's front at the reference's level
    # is another curve (this coarse run's peaks are not the reference's)
    level = {"front_level": "reference"}
    paper_figures.time_series(tmp_path / "pic.nc", tmp_path / "ref.nc", scene, tmp_path / "ts_r.png", options=level)
    assert (tmp_path / "ts_r.pdf").read_bytes() != (tmp_path / "ts_0.pdf").read_bytes()


def test_agreement_in_detail_picks_the_cheapest_clean_run_within_tolerance(tmp_path):
    """Per variant: the cheapest run whose every error is within 1% and that is not noisy; a noisy
    or a 1.5%-off run never qualifies however cheap; a variant without such a run names its closest
    run and each criterion it fails, with the value."""
    rows = [
        # variant, tau, seconds, shock err, front err, noisy
        ("pic", 1e-3, 0.1, 0.004, 0.003, True),  # cheapest, within tolerance, but noisy
        ("pic", 2e-3, 0.2, 0.015, 0.002, False),  # clean, one error at 1.5%
        ("pic", 5e-4, 0.9, 0.008, 0.009, False),  # the answer
        ("pic", 4e-4, 2.0, 0.001, 0.001, False),  # better but dearer
        ("flip", 1e-3, 0.1, 0.030, 0.004, False),  # closest of flip: fails the shock radius only
        ("flip", 2e-3, 0.1, 0.050, 0.020, False),
    ]
    df = pd.DataFrame(rows, columns=["variant", "tau", "wall_seconds", "shock_radius_err", "front_speed_err", "noisy"])
    df = df.assign(scene="t", method="pic", h=0.01, sigma=0.2, ppc=4, status="ok", run_file="x")
    path = tmp_path / "metrics.csv"
    df.to_csv(path, index=False)
    plan = _plan()
    plan.variants = {"pic": (), "flip": (("transfer", "flip"),)}
    t = analysis.variants_table(plan, path).set_index("variant")
    assert t.loc["pic", "agreement"] == "h=0.01 tau=0.0005 ppc=4 (unconfirmed: no finer h in the sweep)"
    assert t.loc["pic", "agreement_seconds"] == 0.9 and t.loc["pic", "agreement_runs"] == 2
    assert t.loc["pic", "best"] == "h=0.01 tau=0.0004 ppc=4"  # smallest combined error
    assert t.loc["flip", "agreement"] == "none"
    assert t.loc["flip", "fails"] == "closest h=0.01 tau=0.001 ppc=4: shock_radius_err 0.03"


def test_agreement_in_detail_holds_at_every_time_of_also_at_and_prefers_a_run_the_finer_h_confirms(tmp_path):
    """With metric_options.also_at [0.1], a run agrees only if its errors at t = 0.1 are within the
    tolerance and it is not noisy there either; the answer is the cheapest agreeing run whose next
    finer h (same sigma and ppc) agrees too, and an agreeing run whose finer h fails is passed over
    however cheap; the sigma range is that of the agreeing runs at the chosen (h, ppc)."""
    cols = ["variant", "h", "sigma", "wall_seconds", "shock_radius_err", "front_speed_err",
            "shock_radius_err_at_t0p1", "front_speed_err_at_t0p1", "noisy", "noisy_at_t0p1"]  # fmt: skip
    rows = [
        ("pic", 0.02, 0.5, 0.1, 0.005, 0.005, 0.005, 0.005, False, False),  # agrees; its finer h (0.01, 0.5) fails
        ("pic", 0.01, 0.5, 0.2, 0.005, 0.005, 0.020, 0.005, False, False),  # off at t = 0.1
        ("pic", 0.02, 0.8, 0.3, 0.005, 0.005, 0.005, 0.005, False, False),  # agrees, confirmed by (0.01, 0.8)
        ("pic", 0.01, 0.8, 0.6, 0.004, 0.004, 0.004, 0.004, False, False),  # agrees (finest h: unconfirmed)
        ("pic", 0.02, 0.9, 0.05, 0.005, 0.005, 0.005, 0.005, False, True),  # noisy at t = 0.1 only
        ("pic", 0.02, 1.0, 0.4, 0.009, 0.009, 0.009, 0.009, False, False),  # agrees, confirmed, dearer
        ("pic", 0.01, 1.0, 0.8, 0.009, 0.009, 0.009, 0.009, False, False),
    ]
    df = pd.DataFrame(rows, columns=cols).assign(scene="t", method="pic", ppc=4, status="ok", run_file="x",
                                                 timestep="adaptive")  # fmt: skip
    df["tau"] = df["sigma"] * df["h"] / (5 / 3)  # nominal, as the study writes it for an adaptive step
    path = tmp_path / "metrics.csv"
    df.to_csv(path, index=False)
    plan = _plan()
    plan.options = {**plan.options, "also_at": [0.1]}
    t = analysis.variants_table(plan, path).set_index("variant")
    assert t.loc["pic", "agreement"] == "h=0.02 courant=0.8 ppc=4"
    assert t.loc["pic", "agreement_runs"] == 5 and t.loc["pic", "agreement_sigma"] == "0.5 to 1"
    from pictune.study.headline import agreement_lines

    assert agreement_lines(plan, path) == [
        "  Agreement in detail (each quantity within 1%, not noisy at t = 0.1, 0.35): pic at h=0.02 courant=0.8 "
        "ppc=4 (0.3 s; 5 runs agree, sigma 0.5 to 1 at that h and ppc)."
    ]
    frame = analysis.agreement_frame(plan, df, 0.01)
    assert list(frame["agrees"]) == [True, False, True, True, False, True, True]
    assert list(frame["confirmed"]) == [False, False, True, False, False, True, False]


def test_the_recommended_run_is_the_cheapest_confirmed_agreement_over_every_variant_else_the_smallest_error(
    tmp_path,
):
    """The front page's picture shows one run per scene: over every variant, the cheapest run that
    agrees in detail and whose next finer h agrees too; an unconfirmed agreeing run only when no run
    is confirmed; and the smallest combined error when no run agrees at all."""
    cols = ["variant", "h", "wall_seconds", "shock_radius_err", "front_speed_err", "noisy"]
    rows = [
        ("pic", 0.02, 0.10, 0.005, 0.005, False),  # agrees, but its finer h does not: passed over
        ("pic", 0.01, 0.20, 0.020, 0.005, False),
        ("flip", 0.02, 0.30, 0.008, 0.008, False),  # agrees, confirmed: the answer, though flip's and dearer
        ("flip", 0.01, 0.60, 0.004, 0.004, False),  # agrees (finest h: unconfirmed)
    ]
    df = pd.DataFrame(rows, columns=cols).assign(scene="t", method="pic", tau=1e-3, sigma=0.2, ppc=4, status="ok")
    df["run_file"] = [f"run{i}.nc" for i in range(len(df))]
    plan = _plan()
    plan.variants = {"pic": (), "flip": (("transfer", "flip"),)}
    path = tmp_path / "metrics.csv"
    df.to_csv(path, index=False)
    run, why = analysis.recommended_run(plan, path)
    assert run["run_file"] == "run2.nc"
    assert why == "the cheapest run that agrees in detail, confirmed by the next finer h"
    # without the confirming run, the cheapest agreeing run, said unconfirmed
    df.drop(index=3).to_csv(path, index=False)
    run, why = analysis.recommended_run(plan, path)
    assert run["run_file"] == "run0.nc" and why.endswith("(its next finer h does not confirm it)")
    # no run agrees: the smallest combined error (RMS of the errors), whatever it costs
    df.assign(shock_radius_err=[0.05, 0.03, 0.02, 0.04]).to_csv(path, index=False)
    run, why = analysis.recommended_run(plan, path)
    assert run["run_file"] == "run2.nc" and why == "no run agrees in detail; the smallest combined error"
    df.assign(status="unstable").to_csv(path, index=False)
    with pytest.raises(ValueError, match="no stable run with every error measured"):
        analysis.recommended_run(plan, path)


def test_the_front_page_names_an_adaptive_run_by_its_courant_number_from_the_plan():
    """tuning.csv has no option columns: the front page reads the variant's timestep from the plan."""
    from pictune.study.headline import _run

    plan = _plan()
    plan.variants = {"pic": (), "ad": (("timestep", "adaptive"),)}
    row = pd.Series({"variant": "ad", "h": 0.000625, "sigma": 1.2, "tau": 4.5e-4, "ppc": 4, "wall_seconds": 0.7})
    assert _run(row, [], plan).startswith("ad, h 0.000625, sigma 1.2, ppc 4")
    pic = pd.Series({**row.to_dict(), "variant": "pic"})
    assert _run(pic, [], plan).startswith("pic, h 0.000625, tau 0.00045, ppc 4")
