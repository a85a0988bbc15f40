"""The von Neumann estimate of the PIC family (pictune.stability, docs/stability.md): the transfer
symbols against the solver's own kernels, the long-wave limits in closed form, and the bisected
boundary of the linear pulse approaching each variant's estimate on fine grids; and the bisection of
an adaptive step's Courant number."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from pictune.kernels import pic as k
from pictune.pic import mesh, particles
from pictune.run import run
from pictune.scenes import get_scene
from pictune.stability import amplification, remap_symbol, sigma_max, smoothing_beta, variant_sigma_max
from pictune.study import boundary
from pictune.study.bisection import find_tau_max
from pictune.study.plan import plan
from pictune.study.schema import validate

ROOT = Path(__file__).resolve().parents[1]
KERNELS = {"tophat": 0, "ngp": 1, "quadratic": 2}


def _measured_symbol(kernel, affine, ppc=4, wavelength=8):
    """The remap alone (tau = 0) applied by the solver's stage two to a velocity mode sin(theta j) of
    a uniform planar gas, 64 cells; the ratio measured away from the walls."""
    scene = get_scene("sod", rho_right=1.0, p_right=1.0)
    h, n = 1 / 64, 64
    edges, centres, _, vol = mesh(scene, h)
    x, m, _, _ = particles(scene, edges, ppc)
    theta = 2 * np.pi / wavelength
    v = np.sin(theta * np.arange(n))
    eps = np.ones(n)
    mass, mom, etot, rho, v_out, eps_out = (np.empty(n) for _ in range(6))
    cell, frac, frac2, grad, push = np.empty(x.size, np.int64), *(np.empty(x.size) for _ in range(4))
    up, qp = np.empty(x.size), np.empty(x.size)
    k.all_weights(x, h, 1.0, n, False, KERNELS[kernel], cell, frac, frac2)
    args = (x, m, up, qp, cell, frac)
    if kernel == "tophat":
        k.lagrangian_stage(*args, grad, push, v, v, v * 0.0, eps, eps, 0.0, h, 1.0, 0.0, False, mass, mom, etot, affine)
    else:
        k.stage_two(*args, frac2, grad, push, v, v, v * 0.0, eps, eps, 0.0, h, 1.0, 0.0, False, KERNELS[kernel],
                    mass, mom, etot, affine)  # fmt: skip
    k.grid_from_totals(mass, mom, etot, vol, rho, v_out, eps_out)
    inner = slice(16, 48)
    return theta, np.dot(v_out[inner], v[inner]) / np.dot(v[inner], v[inner])


@pytest.mark.parametrize(
    "kernel, affine", [("tophat", False), ("quadratic", False), ("ngp", False), ("tophat", True), ("quadratic", True)]
)
@pytest.mark.parametrize("wavelength", [3, 8])
def test_the_symbol_of_every_transfer_matches_its_kernels(kernel, affine, wavelength):
    """remap_symbol is derived from the kernels' weights alone; the solver's stage two (its own
    gather, affine slope and deposit) must multiply a mode by the same factor, to round-off."""
    theta, measured = _measured_symbol(kernel, affine, wavelength=wavelength)
    s = remap_symbol(theta, 4, kernel, affine)
    assert abs(s.imag) < 1e-12  # the even layout is symmetric: no phase error
    assert measured == pytest.approx(s.real, rel=1e-12)


def test_the_top_hat_symbol_is_the_closed_form():
    theta = np.linspace(0.01, np.pi, 50)
    for ppc in (1, 2, 4, 8):
        s = remap_symbol(theta, ppc)
        np.testing.assert_allclose(s.real, 1 - smoothing_beta(ppc) * (1 - np.cos(theta)), atol=1e-14)


def test_von_neumann_limit():
    """Long waves set the limit sigma_max = sqrt(2 beta); one centred particle per cell has none."""
    assert smoothing_beta(1) == 0 and sigma_max(1) == 0
    assert smoothing_beta(4) == pytest.approx(0.34375)
    assert sigma_max(4) == pytest.approx(np.sqrt(2 * 0.34375), rel=1e-3)
    assert sigma_max(64) == pytest.approx(np.sqrt(2 / 3), rel=1e-3)


@pytest.mark.parametrize("ppc", [2, 4, 8, 16])
def test_the_long_wave_limits_of_the_family(ppc):
    """A FLIP fraction alpha keeps 1 - alpha of the remap's damping: sigma_max = sqrt(2 beta (1 - alpha))
    (docs/stability.md); FLIP, APIC (its affine transfer reproduces the grid, S = 1) and NGP (S = 1)
    have none; the quadratic kernel's symbol 1 - (1 - cos theta)/2 + O(theta^4) gives sigma_max = 1."""
    beta = smoothing_beta(ppc)
    for alpha in (0.0, 0.5, 0.9):
        assert sigma_max(ppc, alpha=alpha) == pytest.approx(np.sqrt(2 * beta * (1 - alpha)), rel=1e-4)
    assert variant_sigma_max(ppc, {"transfer": "flip"}) == 0.0
    assert variant_sigma_max(ppc, {"transfer": "apic"}) == 0.0
    assert variant_sigma_max(ppc, {"transfer": "apic", "kernel": "quadratic"}) == 0.0
    assert variant_sigma_max(ppc, {"kernel": "ngp"}) == 0.0
    assert variant_sigma_max(ppc, {"kernel": "quadratic"}) == pytest.approx(1.0, rel=1e-4)
    # the options that do not enter the linear analysis leave it alone
    assert variant_sigma_max(ppc, {"energy_carrier": "internal", "resampling": "split_merge"}) == sigma_max(ppc)


def _bisected_sigma(options, h, ppc=8):
    scene = get_scene("acoustic")
    c = scene.max_signal_speed()
    stable = lambda tau: run(scene, "pic", h=h, tau=tau, ppc=ppc, **options).attrs["status"] == "ok"
    lo, _, _ = find_tau_max(stable, h / c, 0.02)
    return lo * c / h


def test_von_neumann_estimate_predicts_the_acoustic_boundary():
    """For the linear pulse (max sound speed = c0) the bisected boundary approaches the estimate
    as a run takes more steps: a verdict is finite-time stability, and an instability seeded by
    round-off needs many steps of growth to show. Measured sigma_max: 1.28 at h = 0.01 (~30 steps
    near the limit), 0.89 at h = 0.0025 (~150 steps), against 0.82 from the estimate; 15% is the
    allowance for the remaining finite-time and spherical effects."""
    measured = {h: _bisected_sigma({}, h) for h in (0.01, 0.0025)}
    assert measured[0.0025] == pytest.approx(sigma_max(8), rel=0.15)
    assert measured[0.01] > measured[0.0025]


@pytest.mark.parametrize(
    "options",
    [{"transfer": "blend", "flip_fraction": 0.5}, {"kernel": "quadratic"}],
    ids=["blend", "quadratic"],
)
def test_the_estimate_predicts_each_variants_boundary_on_a_fine_grid(options):
    """At h = 1/800 (about 600 steps at the limit) the bisected sigma_max of the pulse is within
    10% of the variant's estimate. Measured: blend 0.601 against 0.580, quadratic 1.055 against
    1.000 (the paper's PIC: 0.814 against 0.820); on coarse grids all sit higher (finite time)."""
    assert _bisected_sigma(options, 0.00125) == pytest.approx(variant_sigma_max(8, options), rel=0.10)


def test_flip_has_no_linear_limit_and_its_bisected_one_shrinks_with_the_run():
    """FLIP lets long waves grow at every step (estimate 0): its bisected sigma_max is a finite-time
    boundary, falling as runs take more steps. Measured: 1.10, 0.275, 0.153 at h = 0.01, 0.0025,
    1/800, below the paper's PIC at each h but the coarsest (1.28, 0.89, 0.81)."""
    flip = [_bisected_sigma({"transfer": "flip"}, h) for h in (0.0025, 0.00125)]
    assert flip[1] < 0.7 * flip[0]
    assert flip[1] < 0.5 * sigma_max(8)


def test_an_adaptive_variant_is_bisected_in_its_courant_number(tmp_path):
    """The boundary job of an adaptive-step variant bisects the Courant number on max(c + |v|):
    its row's sigma_max is that number, stable there and not 2% above it, and the nominal tau
    columns are sigma h / c0."""
    cfg = {
        "variants": {"adaptive": {"timestep": "adaptive"}},
        "scenes": {
            "pulse": {
                "problem": "acoustic",
                "reference": {"method": "exact"},
                "metrics": ["front_speed"],
                "snapshot_dt": 0.05,
                "boundary": {"enabled": True, "tolerance": 0.02},
                "sweep": {"variants": ["adaptive"], "h": [0.01], "sigma": [0.5], "ppc": [4]},
            }
        },
    }
    p = plan(validate(yaml.safe_load(yaml.safe_dump(cfg)), root=ROOT), root=ROOT)["pulse"]
    ((pair, q),) = p.boundary_pairs.items()
    assert q.variant == "adaptive"
    row = boundary.boundary_batch(p, [pair], tmp_path / "row.csv", tmp_path / "runs").iloc[0]
    assert row["timestep"] == "adaptive" and row["sigma_max"] == row["courant_max"]
    c0 = get_scene("acoustic").ambient_sound_speed
    assert row["tau_max"] == pytest.approx(row["sigma_max"] * 0.01 / c0)
    assert row["sigma_von_neumann"] == pytest.approx(sigma_max(4), rel=1e-6)
    scene = p.scene()
    ok = lambda courant: run(scene, "pic", h=0.01, ppc=4, timestep="adaptive", courant=courant).attrs["status"]
    assert ok(row["sigma_max"]) == "ok" and ok(row["sigma_max"] * 1.02) != "ok"


@pytest.mark.parametrize("ppc", [4, 16])
def test_xpic_s_symbol_is_pic_at_order_one_and_tends_to_flip(ppc):
    """XPIC(m)'s step on the grid is the FLIP form with alpha_m = 1 - (1 - S)^(m - 1) (module
    docstring): m = 1 is PIC's amplification exactly, and as m grows it tends to FLIP's, so long
    waves lose their damping (sigma_max 0 from m = 2, like FLIP's: the runs last as long as that
    growth takes to show)."""
    theta = np.linspace(1e-3, np.pi - 1e-4, 400)
    pic = amplification(theta, 0.5, ppc)
    assert np.array_equal(amplification(theta, 0.5, ppc, xpic_order=1), pic)
    flip = amplification(theta, 0.5, ppc, alpha=1.0)
    gaps = [np.max(np.abs(amplification(theta, 0.5, ppc, xpic_order=m) - flip)) for m in (2, 4, 8, 16)]
    assert all(b < a for a, b in zip(gaps, gaps[1:])), gaps
    assert variant_sigma_max(ppc, {"transfer": "xpic", "xpic_order": 2}) == 0.0


def test_the_entropy_carrier_s_kick_drift_step_outlasts_pic_s_boundary():
    """The entropy carrier's matrix has determinant S for PIC (kick-drift: neutral, then the
    velocity remap damps it), so its estimate lies far above PIC's (2.2 against 0.82 at ppc 8). On
    the acoustic pulse (h = 0.005, ppc 8) it is stable at sigma = 1.2, where PIC is nonphysical
    (measured: PIC's runs fail from 1.2, the entropy carrier's from 1.8; the estimate ignores the
    particles' motion and the spherical terms, as for PIC)."""
    theta = np.linspace(1e-3, np.pi - 1e-4, 400)
    s, sigma = remap_symbol(theta, 8), 0.7
    a, b, d = s, -1j * sigma * np.sin(theta) * s, 1 - sigma**2 * np.sin(theta) ** 2 * s
    np.testing.assert_allclose(a * d - b * b, s, atol=1e-14)  # the determinant is S
    assert variant_sigma_max(8, {"energy_carrier": "entropy"}) > 2.5 * variant_sigma_max(8, {})
    scene = get_scene("acoustic")
    tau = 1.2 * 0.005 / scene.ambient_sound_speed
    assert run(scene, "pic", h=0.005, tau=tau, ppc=8).attrs["status"] != "ok"
    assert run(scene, "pic", h=0.005, tau=tau, ppc=8, energy_carrier="entropy").attrs["status"] == "ok"
