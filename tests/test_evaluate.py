"""A run's metrics row (pictune.study.evaluate) on real solver runs: the cavity's entropy and
grid-scale noise against a Lagrangian reference, a failed run, the linear pulse's L1 errors taken
relative to the pulse, and the registry's refusal of metrics an exact reference cannot provide.

Every number quoted below was measured with the code of this commit (paper scene, t_end = 0.35,
400-zone Lagrangian reference; the commands are those of the tests themselves)."""

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pictune import metrics
from pictune.problems import PROBLEMS
from pictune.results import profile
from pictune.run import run
from pictune.scenes import get_scene
from pictune.study import analysis
from pictune.study.errors import ConfigError
from pictune.study.evaluate import evaluate, lagrangian_reference, reference_values
from pictune.study.plan import plan
from pictune.study.schema import validate

ROOT = Path(__file__).resolve().parents[1]
C0 = 5 / 3  # ambient sound speed of the hot-spot scenes
THRESHOLD = metrics.DEFAULTS["noise_threshold"]


@pytest.fixture(scope="module")
def paper():
    """The paper scene with only the snapshots the end-time metrics need, and its 400-zone
    Lagrangian reference (0.3 s)."""
    scene = get_scene("paper", snapshots=[0.0, 0.35])
    ds = run(scene, "lagrangian", cells=400)
    return scene, ds, lagrangian_reference(ds, scene, {})


def test_the_reference_keeps_the_cores_entropy_and_has_no_noise(paper):
    """The flow in the core is adiabatic, so the Lagrangian reference keeps each parcel's
    P / rho^gamma: its central entropy at t_end equals that of the same parcels at t = 0 (their
    initial entropies, carried to their t_end positions and densities) to 8.5e-5 at 400 zones
    (1.3e-5 at 2000); 2e-4 bounds it. Its own noise in the cavity: velocity 4e-7, density 1.8e-4
    (7e-6 at 2000 zones), far below the threshold 0.015."""
    scene, ds, ref = paper
    g = scene.gamma
    x0, f0 = profile(ds, 0.0)
    x1, f1 = profile(ds, 0.35)
    s0 = f0["temperature"] * f0["density"] ** (1 - g)  # per zone: the Lagrangian labels are the same
    same_parcels = metrics.central_entropy(x1, f1["density"], s0 * f1["density"] ** (g - 1), scene.geometry, g)
    assert ref["central_entropy"] == pytest.approx(same_parcels, rel=2e-4)
    # Not the t = 0 value of the detector: the core then held other (less hot) gas. 14.61 -> 15.78.
    assert metrics.central_entropy(x0, f0["density"], f0["temperature"], scene.geometry, g) < 0.95 * same_parcels
    assert ref["velocity_noise"] < 1e-5 and ref["density_noise"] < 1e-3


@pytest.mark.parametrize(
    "h, tau, ppc, noisy",
    [
        # sigma = 0.2, far below the boundary: measured velocity 1e-4, density 1.7e-3 (9x below 0.015)
        (0.005, 0.2 * 0.005 / C0, 8, False),
        # the paper study's tuned point for ppc 4 (tau / tau_max = 1.00): velocity 0.029, density 0.146
        (0.0025, 0.00045, 4, True),
    ],
)
def test_a_pic_run_row_has_the_cavitys_entropy_and_noise(paper, h, tau, ppc, noisy):
    scene, _, ref = paper
    ds = run(scene, "pic", h=h, tau=tau, ppc=ppc)
    assert ds.attrs["status"] == "ok"
    row = evaluate(ds, scene, ref, ["cavity", "noise"], {})
    for key in ("central_entropy", "central_entropy_err", "velocity_noise", "density_noise"):
        assert np.isfinite(row[key]), key
    # The error is relative to the reference, whichever side the run is on: against references at
    # 1, 2 and 1/4 times the run's own value it must be 0, |1 - 2| / 2 = 0.5 and |1 - 1/4| / (1/4) = 3
    # (worked by hand), and a reference without the value gives NaN, not 0.
    value = row["central_entropy"]
    for scale, want in ((1.0, 0.0), (2.0, 0.5), (0.25, 3.0)):
        moved = evaluate(ds, scene, {**ref, "central_entropy": scale * value}, ["cavity"], {})
        assert moved["central_entropy"] == value and moved["central_entropy_err"] == pytest.approx(want, rel=1e-12)
    assert math.isnan(evaluate(ds, scene, {**ref, "central_entropy": math.nan}, ["cavity"], {})["central_entropy_err"])
    # PIC's transfer mixes the hot core with colder gas: the central entropy falls below the
    # reference's (measured 10.6 and 14.5 against 15.8; in 358 of 359 stable runs of the studies).
    assert row["central_entropy"] < ref["central_entropy"]
    assert row["noisy"] is noisy
    worst = max(row["velocity_noise"], row["density_noise"])
    assert (worst > 5 * THRESHOLD) if noisy else (worst < THRESHOLD / 5)


def test_a_failed_run_gets_nan_in_every_metric(paper):
    """h = 0.02, sigma = 0.6, ppc 4 turns nonphysical at t = 0.137: every metric is NaN, the noise
    and the noisy flag included, and the row still has every column."""
    scene, _, ref = paper
    ds = run(scene, "pic", h=0.02, tau=0.6 * 0.02 / C0, ppc=4)
    assert ds.attrs["status"] == "nonphysical"
    row = evaluate(ds, scene, ref, ["cavity", "noise", "profiles"], {})
    assert set(row) >= {"central_entropy_err", "velocity_noise", "density_noise", "noisy", "l1_density"}
    assert all(math.isnan(v) for v in row.values()), row


# --- the linear pulse: L1 relative to the perturbation ---------------------------------------


def _acoustic_row(ds, scene, ref):
    return evaluate(ds, scene, ref, ["profiles"], {})


@pytest.fixture(scope="module")
def acoustic():
    scene = get_scene("acoustic", snapshots=[0.0, 0.35])
    # The pulse removed: the same scene with A = 1e-12, the ambient state everywhere to 1e-12.
    flat = run(get_scene("acoustic", A=1e-12, snapshots=[0.0, 0.35]), "pic", h=0.005, tau=0.5 * 0.005 / C0, ppc=8)
    return scene, flat


def test_a_run_without_the_pulse_scores_one_against_the_exact_pulse(acoustic):
    """Against the exact solution (pressure), a run that lost the pulse is 100% off: l1_pressure =
    1 (measured 1 - 7e-10, the remaining A = 1e-12 pulse; 1e-6 allows for round-off). Relative to
    the full pressure it would score the pulse's share of the norm, 8.8e-6, which is why a linear
    problem's errors are taken relative to the perturbation."""
    scene, flat = acoustic
    ref = reference_values(plan(validate(_cfg("acoustic", "exact"), root=ROOT))["s"], scene)
    assert PROBLEMS["acoustic"].linear
    assert _acoustic_row(flat, scene, ref)["l1_pressure"] == pytest.approx(1.0, abs=1e-6)
    x, f = profile(flat, scene.t_end)
    x_ref, f_ref = ref["profile"]
    assert metrics.l1_error(x, f["pressure"], x_ref, f_ref["pressure"], scene.length) < 1e-4  # measured 8.8e-6


def test_a_run_without_the_pulse_scores_one_against_a_lagrangian_pulse(acoustic):
    """With a Lagrangian reference (400 zones) every field is compared: density and pressure
    relative to their ambient values' perturbation, velocity (ambient 0) to the reference's own;
    the run without the pulse scores 1 in each (measured 1 - 8e-10)."""
    scene, flat = acoustic
    ref = lagrangian_reference(run(scene, "lagrangian", cells=400), scene, {})
    row = _acoustic_row(flat, scene, ref)
    for field in ("density", "velocity", "pressure"):
        assert row[f"l1_{field}"] == pytest.approx(1.0, abs=1e-6), field


@pytest.mark.parametrize(
    # measured l1_pressure: 0.098, 0.047, 0.039 (and 0.25, 0.14, 0.11 at sigma = 0.3)
    "h, bound",
    [(0.005, 0.2), (0.0025, 0.1), (0.002, 0.1)],
)
def test_a_good_pic_run_keeps_the_pulse(acoustic, h, bound):
    """PIC at sigma = 0.5, ppc 8 keeps the pulse: its L1 error relative to the pulse is 10 to 26
    times below the 1 of a run that lost it, and falls as h does (the bounds: about twice each)."""
    scene, _ = acoustic
    ref = reference_values(plan(validate(_cfg("acoustic", "exact"), root=ROOT))["s"], scene)
    ds = run(scene, "pic", h=h, tau=0.5 * h / C0, ppc=8)
    assert ds.attrs["status"] == "ok"
    assert _acoustic_row(ds, scene, ref)["l1_pressure"] < bound


# --- the registry, the plan and the tuning ------------------------------------------------------


def _cfg(problem, method, **scene):
    sweep = {"h": [0.02], "sigma": [0.2], "ppc": [4]}
    return {"scenes": {"s": {"problem": problem, "reference": {"method": method}, "sweep": sweep, **scene}}}


@pytest.mark.parametrize("problem", ["acoustic", "sod", "sedov"])
def test_an_exact_reference_refuses_the_noise(problem):
    """The noise is measured inside the reference's cavity radius, which no exact solution gives:
    the plan refuses it, naming the key, the value and the metrics the exact reference provides."""
    cfg = _cfg(problem, "exact", metrics=["noise"])
    with pytest.raises(ConfigError, match=r"scenes\.s\.metrics.*'noise'.*with the exact reference of"):
        plan(validate(cfg, root=ROOT))
    assert "noise" not in PROBLEMS[problem].metrics_with("exact")
    assert "noise" not in PROBLEMS[problem].default_metrics  # the default reference is the exact one


def test_a_lagrangian_reference_provides_the_noise_and_the_defaults_use_it():
    plans = plan(validate(_cfg("paper", "lagrangian"), root=ROOT))
    cols = plans["s"].error_columns
    for col in ("central_density_err", "central_temperature_err", "central_entropy_err"):
        assert col in cols
    assert cols[-2:] == ["velocity_noise", "density_noise"]
    assert "noise" in plan(validate(_cfg("stiff", "lagrangian"), root=ROOT))["s"].metrics


def test_a_non_positive_noise_threshold_is_refused():
    cfg = _cfg("paper", "lagrangian", metric_options={"noise_threshold": 0})
    with pytest.raises(ConfigError, match=r"noise_threshold.*0"):
        plan(validate(cfg, root=ROOT))


def test_the_default_combined_error_counts_the_central_values_and_the_noise(tmp_path):
    """Tuning with combine = [] (all error columns): of two runs equal in every other error, the
    quieter one is recommended, and the combined error is the RMS over all eleven columns."""
    cfg = _cfg("paper", "lagrangian", tuning={"enabled": True, "budgets": [0.5]})
    sp = plan(validate(cfg, root=ROOT))["s"]
    cols = sp.error_columns
    assert len(cols) == 11
    base = {c: 0.01 for c in cols}
    rows = [
        {**base, "run_file": "quiet", "velocity_noise": 0.001, "density_noise": 0.002},
        {**base, "run_file": "noisy", "velocity_noise": 0.03, "density_noise": 0.15},
    ]
    df = pd.DataFrame(rows).assign(
        scene="s", variant="pic", method="pic", h=0.01, tau=1e-3, sigma=0.2, ppc=4, status="ok", wall_seconds=1.0
    )
    df.to_csv(tmp_path / "metrics.csv", index=False)
    t = analysis.tuning(sp, tmp_path / "metrics.csv", tmp_path / "tuning.csv")
    best = t[t["kind"] == "best_for_ppc"].iloc[0]
    assert best["run_file"] == "quiet"
    want = math.sqrt((9 * 0.01**2 + 0.001**2 + 0.002**2) / 11)
    assert best["combined_error"] == pytest.approx(want, rel=1e-12)


@pytest.mark.parametrize("step", [{"tau": 0.002}, {"timestep": "adaptive", "courant": 0.6}])
def test_also_at_measures_the_run_up_to_each_time_as_a_run_that_ended_there(tmp_path, step):
    """metric_options.also_at: the columns at t = 0.1 of a run to 0.35 are those of a separate run
    that ends at t = 0.1, against the reference run to 0.1, bit for bit (both time-step policies land
    on every snapshot time), for the fixed and the adaptive step."""
    from pictune.results import write
    from pictune.study.columns import at_column
    from pictune.study.evaluate import evaluate_point

    cfg = _cfg("paper", "lagrangian", metric_options={"shock_from": 0.05, "also_at": [0.1]}, snapshot_dt=0.05)
    sp = plan(validate(cfg, root=ROOT))["s"]
    scene = sp.scene()
    write(run(scene, "lagrangian", cells=200), tmp_path / "ref.nc")
    ref = reference_values(sp, scene, tmp_path / "ref.nc")
    row = evaluate_point(sp, run(scene, "pic", h=0.02, ppc=4, **step), scene, ref)
    early = get_scene("paper", t_end=0.1, snapshots=[t for t in scene.snapshots if t <= 0.1])
    ref_early = lagrangian_reference(run(early, "lagrangian", cells=200), early, sp.options)
    own = evaluate(run(early, "pic", h=0.02, ppc=4, **step), early, ref_early, sp.metrics, sp.options)
    cols = [c for c in analysis.AGREEMENT if c in sp.error_columns] + ["noisy"]
    assert len(cols) == 7
    for c in cols:
        assert row[at_column(c, 0.1)] == own[c] or (np.isnan(own[c]) and np.isnan(row[at_column(c, 0.1)])), c
    assert row["central_density_err"] != row[at_column("central_density_err", 0.1)]  # another time


@pytest.mark.parametrize(
    "times, named", [([0.12], "a snapshot time"), ([0.35], "before t_end"), ([0.1, 0.1], "distinct")]
)
def test_also_at_is_refused_by_name_when_it_is_not_an_earlier_snapshot(times, named):
    cfg = _cfg("paper", "lagrangian", metric_options={"also_at": times}, snapshot_dt=0.05)
    with pytest.raises(ConfigError, match=rf"scenes\.s\.metric_options\.also_at.*{named}"):
        plan(validate(cfg, root=ROOT))


def test_also_at_is_refused_on_a_multid_scene():
    cfg = _cfg("paper", "lagrangian", grid="rz", metric_options={"also_at": [0.1]}, snapshot_dt=0.05)
    with pytest.raises(ConfigError, match=r"scenes\.s\.metric_options\.also_at.*only on a 1-D scene"):
        plan(validate(cfg, root=ROOT))


def test_front_level_is_refused_by_name_when_bad_or_with_an_exact_reference():
    """metric_options.front_level: 'own' or 'reference' (the schema names the key and the choices);
    'reference' needs the peaks of a Lagrangian reference's snapshots, which no exact one has."""
    with pytest.raises(ConfigError, match=r"front_level.*'peak'.*own.*reference"):
        plan(validate(_cfg("paper", "lagrangian", metric_options={"front_level": "peak"}), root=ROOT))
    with pytest.raises(ConfigError, match=r"scenes\.s\.metric_options\.front_level.*exact reference"):
        plan(validate(_cfg("sod", "exact", metric_options={"front_level": "reference"}), root=ROOT))
    sp = plan(validate(_cfg("paper", "lagrangian", metric_options={"front_level": "reference"}), root=ROOT))["s"]
    assert sp.options["front_level"] == "reference"


def test_the_reference_s_front_level_removes_the_shock_overshoot_from_the_early_front_speed():
    """The agreement member (config/agreement.yaml's entropy_drift) at h = 0.0005, courant 1.0,
    ppc 4, to t = 0.1 with snapshots 0.0025 apart: its shock's peak of r |P - P_amb| rises to 10%
    above the reference's (docs/findings.md, "The front speed at t = 0.1"), so its front, placed at
    10% of its own peak, falls behind and the fitted speed is 1.90% off (measured); at 10% of the
    reference's peak at each time it is 0.52% off (measured). The reference's own front speed is
    the same either way (its level is its own peak)."""
    scene = get_scene("paper", t_end=0.1, snapshot_dt=0.0025)
    ref_run = run(scene, "lagrangian", cells=4000)
    member = dict(kernel="quadratic", energy_carrier="entropy", transfer="blend", flip_fraction=0.5,
                  drift_correction=1.0)  # fmt: skip
    ds = run(scene, "pic", h=0.0005, ppc=4, timestep="adaptive", courant=1.0, **member)
    errors = {}
    for level in ("own", "reference"):
        options = {"front_level": level}
        ref = lagrangian_reference(ref_run, scene, options)
        errors[level] = evaluate(ds, scene, ref, ["front_speed"], options)["front_speed_err"]
        assert ref["front_speed"] == lagrangian_reference(ref_run, scene, {})["front_speed"]
    assert errors["own"] > 0.015 and errors["reference"] < 0.008, errors
