"""The Lagrangian reference and the study's answer against a solver written apart from pictune's:
tests/independent_euler.py, a MUSCL-Hancock finite-volume scheme with the HLL flux (shock-capturing,
Eulerian, nothing in common with the Lagrangian scheme or PIC but the scene's initial state and the
metrics' detectors). Measured numbers are in docs/verification.md ("An independent solver")."""

import pytest
from independent_euler import solve

from pictune import metrics
from pictune.results import snapshots
from pictune.run import run
from pictune.scenes import get_scene

TIMES = (0.1, 0.2, 0.35)


def _measures(x, rho, p, scene):
    pa, rho_a = scene.ambient["pressure"], scene.ambient["density"]
    cav = metrics.cavity(x, rho, p / rho, rho_a, "spherical", 0.05 * scene.length)
    return {"shock_radius": metrics.shock_radius(x, p, pa, "spherical"), **cav}


@pytest.fixture(scope="module")
def paper():
    scene = get_scene("paper")
    return scene, snapshots(run(scene, "lagrangian", cells=4000))


def test_the_lagrangian_reference_is_the_limit_of_an_independent_solver(paper):
    """On 500 and 1000 shells the independent scheme's shock radius, L1 density and central
    density approach the 4000-zone reference's at t = 0.1, 0.2 and 0.35, first order (its shock is
    first order): measured shock-radius gaps 0.00062-0.00089 and 0.00026-0.00040 (ratios 0.42-0.45),
    L1 density 0.0008-0.0011 and 0.00025-0.00044. On 1000 shells the shock is within 0.6 of the
    scheme's cell (1e-3: the half-height of a shock smeared over a few cells is placed to a fraction
    of a cell), the L1 density below 6e-4, the central density within 0.3% (measured at most 0.09%,
    at t = 0.35; 0.36% on 500 shells)."""
    scene, ref = paper
    gaps = {}
    for cells in (500, 1000):
        for t, (rc, rho, _, p) in zip(TIMES, solve(scene, cells, TIMES)):
            x, f = ref(t)
            mine, theirs = _measures(rc, rho, p, scene), _measures(x, f["density"], f["pressure"], scene)
            l1 = metrics.l1_error(rc, rho, x, f["density"], scene.length)
            gaps[cells, t] = abs(mine["shock_radius"] - theirs["shock_radius"]), l1
            if cells == 1000:
                assert gaps[cells, t][0] < 0.6e-3, (t, mine, theirs)
                assert l1 < 6e-4, (t, l1)
                assert abs(mine["central_density"] / theirs["central_density"] - 1) < 3e-3, (t, mine, theirs)
    for t in TIMES:
        assert gaps[1000, t][0] < 0.6 * gaps[500, t][0], gaps
        assert gaps[1000, t][1] < 0.6 * gaps[500, t][1], gaps


def test_the_study_s_answer_agrees_with_the_independent_solver_and_the_paper_s_pic_does_not():
    """The run the agreement study names (config/agreement.yaml's entropy_drift at h = 0.000625,
    courant 1.2, ppc 4; docs/findings.md) against the independent scheme on 2000 shells at t = 0.35:
    shock radius, cavity radius, central density and temperature within 0.5%, half the criterion of
    agreement in detail (measured 0.05% or less). The paper's PIC at h = 0.0025, sigma 0.2, ppc 16 is
    11.5% off in central density and 10.5% in temperature there (its cavity drained): the check
    tells the two apart."""
    scene = get_scene("paper")
    rc, rho, _, p = solve(scene, 2000, [0.35])[0]
    theirs = _measures(rc, rho, p, scene)
    member = dict(kernel="quadratic", energy_carrier="entropy", transfer="blend", flip_fraction=0.5,
                  drift_correction=1.0)  # fmt: skip
    tuned = run(scene, "pic", h=0.000625, ppc=4, timestep="adaptive", courant=1.2, **member)
    paper_pic = run(scene, "pic", h=0.0025, ppc=16, tau=0.2 * 0.0025 / scene.ambient_sound_speed)
    errors = {}
    for name, ds in (("tuned", tuned), ("paper", paper_pic)):
        assert ds.attrs["status"] == "ok"
        x, f = snapshots(ds)(0.35)
        mine = _measures(x, f["density"], f["pressure"], scene)
        errors[name] = {k: abs(mine[k] / theirs[k] - 1) for k in theirs}
    assert max(errors["tuned"].values()) < 5e-3, errors
    assert errors["paper"]["central_density"] > 0.05 and errors["paper"]["central_temperature"] > 0.05, errors
