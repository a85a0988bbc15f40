"""The Lagrangian reference: conservation, exact solutions, convergence on the paper scene."""

import numpy as np
import pytest

from pictune import exact, metrics
from pictune.results import profile
from pictune.run import run
from pictune.scenes import get_scene


@pytest.mark.parametrize("viscosity", ["vnr", "none"])
def test_energy_and_mass_conserved_to_round_off(viscosity):
    """The compatible predictor-corrector conserves total energy exactly, with or without q."""
    ds = run("paper", "lagrangian", cells=400, viscosity=viscosity)
    e, m = ds["total_energy"].values, ds["total_mass"].values
    assert np.max(np.abs(e / e[0] - 1)) < 1e-12
    assert np.max(np.abs(m / m[0] - 1)) < 1e-14


@pytest.mark.parametrize("viscosity", ["vnr", "none"])
def test_acoustic_front_speed(viscosity):
    """Front speed within 1% of c0 (same detector as for PIC). Measured: 0.15% with viscosity
    (the linear term acts on the compressive half of the pulse), 0.002% without."""
    scene = get_scene("acoustic")
    ds = run(scene, "lagrangian", cells=1000, viscosity=viscosity)
    ts = metrics.time_series(ds, scene)
    assert metrics.front_speed(ds["time"].values, ts["front_radius"], 1.0) == pytest.approx(5 / 3, rel=0.01)


def test_acoustic_pulse_matches_linear_theory():
    """The dissipationless scheme reproduces the exact linear spherical pulse: the pressure
    perturbation at t = 0.3 agrees with d'Alembert's solution for r p to 1% of its peak (the
    nonlinear correction at A = 1e-3 is of relative order A ~ 0.1%, discretisation at 2000 zones
    smaller still)."""
    scene = get_scene("acoustic")
    ds = run(scene, "lagrangian", cells=2000, viscosity="none")
    x, f = profile(ds, 0.3)
    p0, a, rh = 5 / 3, scene.params["A"], scene.params["r_h"]
    p1 = lambda r: p0 * a * np.exp(-((r / rh) ** 2))
    dp_exact = exact.spherical_acoustic_pressure(x, 0.3, p1, 5 / 3)
    dp = f["pressure"] - p0
    assert np.max(np.abs(dp - dp_exact)) < 0.01 * np.max(np.abs(dp_exact))


def test_sod_against_the_exact_solution():
    """L1 density error halves with the zone size (first order, as a shock-capturing viscosity
    allows); measured 0.0105, 0.0053, 0.0026 for 100, 200, 400 zones."""
    grid = np.linspace(0, 1, 2001)
    ex = exact.riemann(grid, 0.2, exact.SOD_LEFT, exact.SOD_RIGHT, 1.4)
    errs = []
    for n in (100, 200, 400):
        x, f = profile(run("sod", "lagrangian", cells=n), 0.2)
        errs.append(metrics.l1_error(x, f["density"], grid, ex["density"], 1.0))
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] / errs[0] < 0.3  # between first (0.25) and half order (0.5)
    assert errs[2] < 0.004


def test_sedov_shock_radius_follows_the_similarity_law():
    """Shock radius within 0.4% of R = 1.15167 (E t^2 / rho0)^(1/5) at t = 0.1 and 0.3 with 400
    zones, and the density jump approaches (gamma+1)/(gamma-1) = 4. Measured +0.257% (t = 0.1) and
    +0.162% (t = 0.3) at this commit (the solver is deterministic); 0.4% is 1.5 times the larger,
    room for a change of the viscosity or the detector smaller than the resolution error itself
    (0.34% at 200 zones, docs/verification.md), while the old 2% let a solver ten times less
    accurate pass."""
    scene = get_scene("sedov")
    ds = run(scene, "lagrangian", cells=400)
    assert ds.attrs["status"] == "ok"
    ts = metrics.time_series(ds, scene)
    for t in (0.1, 0.3):
        j = int(np.argmin(np.abs(ds["time"].values - t)))
        r_exact = exact.sedov_shock_radius(t, scene.params["energy"], scene.params["rho0"])
        assert ts["shock_radius"][j] == pytest.approx(r_exact, rel=4e-3)  # measured 2.6e-3, 1.6e-3
    # Peak density at 400 zones: 4.01; the viscous shock of finite width limits it, so 5% is the
    # resolution's allowance, not a fit.
    x, f = profile(ds, 0.3)
    assert f["density"].max() == pytest.approx(exact.sedov_density_jump(scene.gamma), rel=0.05)


def test_paper_reference_has_converged(paper_refs):
    """Shock radius, cavity radius, central density and central temperature at t = 0.35 change by
    less than 2e-4 (0.02%) between 1000 and 2000 zones.

    Measured relative changes 1000 -> 2000 zones: shock radius 3.6e-5, cavity radius 6.4e-5,
    central density 8.7e-5, central temperature 6.2e-5. The cavity and central values converge at
    first order (their changes 250 -> 500 -> 1000 -> 2000: 1.9e-4, 1.1e-4, 6.4e-5 for the cavity,
    2.3e-4, 1.6e-4, 8.7e-5 for the density), so the 1000 -> 2000 change is the size of the
    2000-zone error; the shock's change is sub-zone noise of its position (2.3e-4, 5.5e-6, 3.6e-5:
    0.06 zones at 2000 zones). 2e-4 is 2.3 times the largest measured change, and below what the
    250 -> 500 pair changes (shock radius and central density both 2.3e-4), which the former
    bound of 0.5% let through twenty times over.
    """
    scene = get_scene("paper")
    last = {n: {k: v[-1] for k, v in metrics.time_series(ds, scene).items()} for n, ds in paper_refs.items()}
    for key in ("shock_radius", "cavity_radius", "central_density", "central_temperature"):
        assert last[2000][key] == pytest.approx(last[1000][key], rel=2e-4), key


def test_dissipationless_mode_rings_at_the_shock(paper_refs):
    """Why the reference adds viscosity: without it the steepened shock rings (post-shock
    oscillations), and its density overshoots the viscous solution's peak."""
    ring = run("paper", "lagrangian", cells=2000, viscosity="none")
    _, f_ring = profile(ring, 0.35)
    _, f_vnr = profile(paper_refs[2000], 0.35)
    assert f_ring["density"].max() > f_vnr["density"].max()
