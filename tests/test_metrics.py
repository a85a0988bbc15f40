"""The detectors of pictune.metrics on synthetic profiles whose answer is known in closed form.

Grid used throughout unless stated: cell centres x_i = (i + 1/2) dx on [0, 1], dx = 0.01, so a
step placed on a cell edge k dx lies exactly halfway between two centres.
"""

import math
import warnings
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml

from pictune import metrics
from pictune.scenes import get_scene

DX = 0.01
X = (np.arange(100) + 0.5) * DX
P_AMB = 5 / 3  # the paper scene's ambient pressure (rho0 T0)


def step(x, radius, height, base=P_AMB):
    """base + height behind ``radius`` (x < radius), base ahead of it."""
    return np.where(x < radius, base + height, base)


# --- shock radius -------------------------------------------------------------------------------


@pytest.mark.parametrize("geometry", ["spherical", "planar"])
@pytest.mark.parametrize("k", [10, 37, 84])
def test_shock_radius_of_a_step_on_a_cell_edge_is_exact(geometry, k):
    """A jump between the centres x_{k-1} and x_k: the half-height crossing of the (r-weighted)
    overpressure is, by linear interpolation, exactly the midpoint k dx. The r weight does not move
    it: the weighted jump still falls from its value at x_{k-1} to zero across that one interval."""
    r = k * DX
    got = metrics.shock_radius(X, step(X, r, 3.0), P_AMB, geometry)
    # Only round-off: the interpolation x_{k-1} + dx * 0.5 is computed from sums of O(1) numbers.
    assert got == pytest.approx(r, abs=1e-12)


@pytest.mark.parametrize("geometry", ["spherical", "planar"])
def test_shock_radius_of_a_step_between_grid_points(geometry):
    """A jump anywhere inside [x_{k-1}, x_k] is reported at the midpoint of that interval: the
    detector's resolution is half a cell."""
    for r in np.linspace(0.4051, 0.4149, 7):  # all between x_40 = 0.405 and x_41 = 0.415
        got = metrics.shock_radius(X, step(X, r, 2.0), P_AMB, geometry)
        assert got == pytest.approx(0.41, abs=1e-12)  # round-off only (see above)
        assert abs(got - r) <= 0.5 * DX


def test_shock_radius_of_a_smeared_planar_shock_is_its_centre():
    """A tanh jump (width w = 3 cells) centred at R: the half-height point is R by symmetry. Linear
    interpolation between the two straddling centres errs only at third order (tanh has no
    curvature at its centre): measured at most 3.5e-5 (0.0035 cells) over 201 positions of R
    across one cell. 5e-5 bounds that and is 100 times below half a cell."""
    w = 0.03
    for r in np.linspace(0.5, 0.51, 11):
        p = P_AMB + 0.5 * 4.0 * (1 - np.tanh((X - r) / w))
        assert metrics.shock_radius(X, p, P_AMB, "planar") == pytest.approx(r, abs=5e-5)


def _continuous_half_height(g, lo, hi):
    """Outermost point in [lo, hi] where g falls to half its maximum (g decreasing beyond lo)."""
    fine = np.linspace(0.0, 1.0, 1_000_001)
    half = 0.5 * g(fine).max()
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if g(mid) >= half else (lo, mid)
    return lo


@pytest.mark.parametrize("r", [0.2, 0.5, 0.8])
def test_shock_radius_of_a_smeared_spherical_shock_is_the_half_height_of_r_dp(r):
    """In spherical geometry the detector's definition is the half-height of r (P - P_amb). For a
    smeared jump that point lies outward of the jump's centre R: the peak of r (P - P_amb) sits at
    about R - 1.7 w, where r is smaller, so half of it is reached beyond R. The detector finds the
    half-height point of the continuous profile (computed here by bisection) to within 2e-4
    (0.02 cells): measured 1.4e-4 at R = 0.2, up to 1.0e-4 around 0.5, 1.1e-5 at 0.8 (the chord
    error and the sampled peak's deficit). The outward bias itself, for w = 3 cells: 0.86, 0.41
    and 0.29 cells at R = 0.2, 0.5, 0.8 (it scales like w^2 / R)."""
    w = 0.03
    g = lambda x: x * 0.5 * (1 - np.tanh((x - r) / w))
    want = _continuous_half_height(g, r - w, 1.0)
    p = P_AMB + 4.0 * g(X) / X
    assert metrics.shock_radius(X, p, P_AMB, "spherical") == pytest.approx(want, abs=2e-4)


def test_shock_radius_ignores_noise_much_smaller_than_the_jump():
    """Noise of 1% of the jump behind and ahead of it moves the half-height crossing by less than
    one cell: just behind the shock the weighted overpressure stays above half its (noisy) peak,
    everywhere ahead of it below, so the crossing stays in the straddling interval."""
    rng = np.random.default_rng(7)
    r, dp = 0.63, 2.0
    for _ in range(20):
        p = step(X, r, dp) + 0.01 * dp * rng.uniform(-1, 1, X.size)
        assert abs(metrics.shock_radius(X, p, P_AMB, "spherical") - r) < DX


def test_shock_radius_takes_the_outgoing_shock_not_a_spike_at_the_centre():
    """The r weight: a spike of 20 times the shock's height in the first cell (PIC's noisy centre)
    has r (P - P_amb) = 0.005 * 42 = 0.21, below the shock's 0.595 * 2 = 1.19, so the shock at 0.6
    is still found; without the weight the half level (21) would sit above the shock's jump and
    the detector would report the spike."""
    p = step(X, 0.6, 2.0)
    p[0] += 40.0
    assert metrics.shock_radius(X, p, P_AMB, "spherical") == pytest.approx(0.6, abs=1e-12)
    assert metrics.shock_radius(X, p, P_AMB, "planar") < 0.02  # the unweighted detector is fooled


@pytest.mark.parametrize("geometry", ["spherical", "planar"])
def test_shock_radius_is_nan_without_overpressure(geometry):
    """Uniform ambient pressure, a pure rarefaction (P <= P_amb everywhere) and an empty profile
    have no shock: NaN (the peak of the overpressure is not positive)."""
    assert math.isnan(metrics.shock_radius(X, np.full(X.size, P_AMB), P_AMB, geometry))
    assert math.isnan(metrics.shock_radius(X, step(X, 0.5, -0.5), P_AMB, geometry))
    assert math.isnan(metrics.shock_radius(np.array([]), np.array([]), P_AMB, geometry))


def test_shock_radius_skips_nan_cells_and_is_nan_for_an_all_nan_profile():
    p = step(X, 0.5, 1.0)
    p[70] = np.nan  # a NaN ahead of the shock is neither above nor below: ignored
    assert metrics.shock_radius(X, p, P_AMB, "spherical") == pytest.approx(0.5, abs=1e-12)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # numpy: "All-NaN slice encountered"
        assert math.isnan(metrics.shock_radius(X, np.full(X.size, np.nan), P_AMB, "spherical"))


def test_shock_at_the_last_point_is_reported_there():
    """Overpressure up to the wall: the outermost point above half height is the last one."""
    p = np.full(X.size, P_AMB + 1.0)
    assert metrics.shock_radius(X, p, P_AMB, "planar") == X[-1]


# --- front radius -------------------------------------------------------------------------------

FINE = (np.arange(2000) + 0.5) * 5e-4  # dx = 5e-4 for smooth pulses
W = 0.05  # pulse width


def gaussian_front(centre, fraction=0.1):
    """Outer point where exp(-((x - centre) / W)^2) = fraction."""
    return centre + W * math.sqrt(math.log(1 / fraction))


# Two errors of the detector on a sampled smooth pulse f: linear interpolation places a level
# crossing within dx^2 / 8 * |f''| / |f'| of the true one (for the Gaussian, |f''| / |f'| =
# (4 z^2 - 2) / (2 z W) at z = sqrt(ln(1 / fraction)): 2.4 / W at 10%, 2.9 / W at 5%, i.e. 1.5e-6
# and 1.8e-6 on FINE), and the sampled peak falls short of the true one by up to (dx / 2W)^2 =
# 2.5e-5 relative when the centre sits between grid points, which moves the 5% crossing by
# 2.5e-5 W / (2z) = 3.6e-7. Measured over 101 pulse positions across one cell: at most 2.1e-6
# (5%), 1.6e-6 (10%), 1.0e-6 (50%), 1.7e-6 (90%). 2.5e-6 covers them; a detector off by one
# cell (5e-4) fails by 200 times it.
FRONT_TOL = 2.5e-6


@pytest.mark.parametrize("centre", [0.3, 0.4567, 0.7])
def test_planar_front_of_a_gaussian_pulse(centre):
    p = P_AMB + 0.2 * np.exp(-(((FINE - centre) / W) ** 2))
    got = metrics.front_radius(FINE, p, P_AMB, "planar")
    assert got == pytest.approx(gaussian_front(centre), abs=FRONT_TOL)


@pytest.mark.parametrize("centre", [0.3, 0.4567, 0.7])
def test_spherical_front_follows_r_times_the_perturbation(centre):
    """An outgoing linear spherical wave has P - P_amb = F(r - c t) / r. The detector weights by r,
    so it sees F itself and finds F's 10% point; the unweighted |P - P_amb| would place the front
    inside it (it falls faster than F ahead of the peak)."""
    dp = 0.2 * np.exp(-(((FINE - centre) / W) ** 2)) / FINE
    got = metrics.front_radius(FINE, P_AMB + dp, P_AMB, "spherical")
    assert got == pytest.approx(gaussian_front(centre), abs=FRONT_TOL)
    unweighted = metrics.front_radius(FINE, P_AMB + dp, P_AMB, "planar")
    assert unweighted < got - 1e-3  # measured: 1.7e-3 (at 0.7) to 3.8e-3 (at 0.3) inside, 3 to 7 cells


def test_front_of_a_rarefaction_is_found_like_a_compression():
    """|P - P_amb|: a negative pulse has the same front as the positive one (exactly: the same
    numbers up to sign)."""
    g = 0.2 * np.exp(-(((FINE - 0.5) / W) ** 2))
    assert metrics.front_radius(FINE, P_AMB - g, P_AMB, "planar") == metrics.front_radius(
        FINE, P_AMB + g, P_AMB, "planar"
    )


@pytest.mark.parametrize("fraction", [0.05, 0.5, 0.9])
def test_front_fraction_sets_the_level(fraction):
    p = P_AMB + 0.2 * np.exp(-(((FINE - 0.5) / W) ** 2))
    got = metrics.front_radius(FINE, p, P_AMB, "planar", fraction=fraction)
    # FRONT_TOL: measured errors at these levels are listed with it
    assert got == pytest.approx(gaussian_front(0.5, fraction), abs=FRONT_TOL)


def test_front_of_a_step_is_nine_tenths_of_a_cell_beyond_the_last_high_point():
    """D falls from its peak to zero across one interval; the 10% level is 0.9 of the way."""
    r = 0.42  # on a cell edge: last high centre 0.415
    got = metrics.front_radius(X, step(X, r, 1.0), P_AMB, "planar")
    assert got == pytest.approx(0.415 + 0.9 * DX, abs=1e-12)  # round-off only


@pytest.mark.parametrize("geometry", ["spherical", "planar"])
def test_front_radius_is_nan_without_a_disturbance(geometry):
    assert math.isnan(metrics.front_radius(X, np.full(X.size, P_AMB), P_AMB, geometry))
    assert math.isnan(metrics.front_radius(np.array([]), np.array([]), P_AMB, geometry))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # numpy: "All-NaN slice encountered"
        assert math.isnan(metrics.front_radius(X, np.full(X.size, np.nan), P_AMB, geometry))


def test_front_radius_default_fraction_is_the_documented_one():
    p = P_AMB + 0.2 * np.exp(-(((FINE - 0.5) / W) ** 2))
    assert metrics.front_radius(FINE, p, P_AMB, "planar") == metrics.front_radius(FINE, p, P_AMB, "planar", 0.1)


# --- front speed --------------------------------------------------------------------------------

T = np.linspace(0.0, 0.35, 36)


def test_front_speed_recovers_a_constant_speed():
    """Fronts r = 0.1 + c t: the least-squares slope is c (round-off only: polyfit of exact data)."""
    c = 5 / 3
    assert metrics.front_speed(T, 0.1 + c * T, 1.0) == pytest.approx(c, rel=1e-12)


def test_front_speed_ignores_fronts_outside_the_fit_window():
    """Before 0.3 L the front sits in the hot spot (here: stuck at 0.12 while the pulse forms),
    beyond 0.85 L it feels the wall (here: stuck at 0.95). Only the window's points enter the fit,
    so the speed is that of the straight middle part exactly; a fit over all points would be far
    off (it is checked to be)."""
    c = 2.0
    r = np.clip(-0.1 + c * T, 0.12, 0.95)
    r[T > 0.3] = 0.95
    assert metrics.front_speed(T, r, 1.0) == pytest.approx(c, rel=1e-12)
    # the window matters for this series: a fit over all points gives 2.29 (measured), 15% off
    assert abs(np.polyfit(T, r, 1)[0] / c - 1) > 0.1


def test_front_speed_window_scales_with_the_domain_length_and_is_inclusive():
    """The window is [fit_min, fit_max] times L, both ends included."""
    t = np.array([0.0, 1.0, 2.0, 3.0])
    r = np.array([0.6, 1.0, 1.4, 1.7])  # L = 2: the window is [0.6, 1.7]
    slope_inner = np.polyfit(t, r, 1)[0]
    assert metrics.front_speed(t, r, 2.0) == pytest.approx(slope_inner, rel=1e-12)
    assert math.isnan(metrics.front_speed(t, r, 1.0))  # L = 1: only 0.6 lies in [0.3, 0.85]
    assert metrics.front_speed(t, r, 2.0, fit_min=0.0, fit_max=1.0) == pytest.approx(slope_inner, rel=1e-12)


def test_front_speed_needs_three_finite_points_in_the_window():
    t = np.array([0.0, 0.1, 0.2, 0.3, 0.4])
    r = np.array([0.4, 0.5, np.nan, np.nan, 0.99])  # two usable points
    assert math.isnan(metrics.front_speed(t, r, 1.0))
    r[2] = 0.6
    assert metrics.front_speed(t, r, 1.0) == pytest.approx(1.0, rel=1e-12)


# --- cavity, central density and temperature -------------------------------------------------


@pytest.mark.parametrize("geometry", ["spherical", "planar"])
def test_uniform_fields_give_their_value_and_no_cavity(geometry):
    rho, temp = 0.37, 4.2
    out = metrics.cavity(X, np.full(X.size, rho), np.full(X.size, temp), rho, geometry)
    # mass / volume and a mass-weighted mean of constants: round-off of sums of 5 terms.
    assert out["central_density"] == pytest.approx(rho, rel=1e-14)
    assert out["central_temperature"] == pytest.approx(temp, rel=1e-14)
    assert math.isnan(out["cavity_radius"])  # no rarefied centre: no cavity
    # A uniformly rarefied gas never rises back halfway to the ambient density: still no cavity.
    out = metrics.cavity(X, np.full(X.size, rho), np.full(X.size, temp), 1.0, geometry)
    assert math.isnan(out["cavity_radius"]) and out["central_density"] == pytest.approx(rho, rel=1e-14)


def test_central_density_is_mass_over_volume_of_the_core():
    """Core r < 0.05 = the first five cells. Density 0.1 in the first cell, 1 beyond: spherical
    (0.1 * 0.01^3 + (0.05^3 - 0.01^3)) / 0.05^3 = 0.9928, planar (0.1 * 0.01 + 0.04) / 0.05 = 0.82.
    Cells outside the core do not count (a change there leaves the value unchanged)."""
    rho = np.ones(X.size)
    rho[0] = 0.1
    temp = np.full(X.size, 2.0)
    for geometry, want in (("spherical", 0.9928), ("planar", 0.82)):
        got = metrics.cavity(X, rho, temp, 0.5, geometry)["central_density"]
        assert got == pytest.approx(want, rel=1e-13)  # round-off only
        rho_out = rho.copy()
        rho_out[5:] = 7.0
        assert metrics.cavity(X, rho_out, temp, 0.5, geometry)["central_density"] == pytest.approx(want, rel=1e-13)


def test_central_temperature_is_mass_weighted():
    """Planar core of five equal cells: two with (rho, T) = (0.1, 50), three with (1, 1):
    T_c = (2 * 0.1 * 50 + 3 * 1 * 1) / (2 * 0.1 + 3) = 13 / 3.2; a volume-weighted mean would give 20.6."""
    rho, temp = np.ones(X.size), np.ones(X.size)
    rho[:2], temp[:2] = 0.1, 50.0
    out = metrics.cavity(X, rho, temp, 0.5, "planar")
    assert out["central_temperature"] == pytest.approx(13 / 3.2, rel=1e-13)  # round-off only


@pytest.mark.parametrize("geometry", ["spherical", "planar"])
def test_cavity_radius_of_a_linear_wall(geometry):
    """Density 0.2 out to 0.1, rising linearly to the ambient 1 at 0.3: the halfway density 0.6 is
    reached at 0.2, exactly (linear interpolation of a linear ramp; both neighbours lie on it)."""
    rho = np.interp(X, [0.0, 0.1, 0.3, 1.0], [0.2, 0.2, 1.0, 1.0])
    out = metrics.cavity(X, rho, np.ones(X.size), 1.0, geometry)
    assert out["central_density"] == pytest.approx(0.2, rel=1e-14)
    assert out["cavity_radius"] == pytest.approx(0.2, abs=1e-12)  # round-off only


def test_cavity_radius_is_found_outward_of_the_core():
    """A density bump inside the core (above the halfway level) is not the cavity wall: the search
    starts beyond core_radius."""
    rho = np.interp(X, [0.0, 0.1, 0.3, 1.0], [0.2, 0.2, 1.0, 1.0])
    rho[1] = 0.9  # 0.015 < core radius 0.05; raises the core mean to 0.2 + 0.7 * 7 / 125 = 0.2392
    out = metrics.cavity(X, rho, np.ones(X.size), 1.0, "spherical")
    level = 0.5 * (out["central_density"] + 1.0)
    want = 0.1 + 0.2 * (level - 0.2) / 0.8  # on the ramp
    assert out["central_density"] == pytest.approx(0.2 + 0.7 * (0.02**3 - 0.01**3) / 0.05**3, rel=1e-13)
    assert out["cavity_radius"] == pytest.approx(want, abs=1e-12)


def test_cavity_core_radius_option():
    rho = np.where(X < 0.1, 0.5, 1.0)
    out = metrics.cavity(X, rho, np.ones(X.size), 0.5, "spherical", core_radius=0.2)
    # core of 20 cells: 10 at 0.5 (r < 0.1) and 10 at 1: (0.5 * 0.1^3 + (0.2^3 - 0.1^3)) / 0.2^3
    assert out["central_density"] == pytest.approx((0.5e-3 + 7e-3) / 8e-3, rel=1e-13)


def test_cavity_inside_the_core_is_found_where_the_density_rises():
    """A rarefied first cell only (density 0.1, then 1 = ambient): the core mean is 0.9928 and the
    halfway level 0.9964, first reached beyond the core at x_5 = 0.055 whose neighbour is as dense.
    The rise is between x_0 and x_1, so the cavity radius is the linear crossing there,
    0.005 + 0.01 (0.9964 - 0.1) / 0.9 (once this divided by zero and returned -inf)."""
    rho = np.ones(X.size)
    rho[0] = 0.1
    out = metrics.cavity(X, rho, np.ones(X.size), 1.0, "spherical")
    level = 0.5 * (out["central_density"] + 1.0)
    assert out["cavity_radius"] == pytest.approx(0.005 + 0.01 * (level - 0.1) / 0.9, rel=1e-12)


def test_empty_core_gives_nan():
    """Vacuum in the core: no mass, so no central density, temperature or cavity (all NaN)."""
    rho = np.where(X < 0.06, 0.0, 1.0)
    out = metrics.cavity(X, rho, np.ones(X.size), 1.0, "spherical")
    assert all(math.isnan(v) for v in out.values())


# --- central entropy ----------------------------------------------------------------------------

GAMMA = 5 / 3


@pytest.mark.parametrize("geometry", ["spherical", "planar"])
def test_central_entropy_of_a_uniform_gas_is_p_over_rho_to_the_gamma(geometry):
    rho, p = 0.3, 1.7
    got = metrics.central_entropy(X, np.full(X.size, rho), np.full(X.size, p / rho), geometry, GAMMA)
    assert got == pytest.approx(p / rho**GAMMA, rel=1e-14)  # a mean of constants: round-off


@pytest.mark.parametrize("geometry", ["spherical", "planar"])
def test_central_entropy_of_an_isentropic_gas_is_its_constant(geometry):
    """P = K rho^gamma with the density varying through the core (a cavity wall at 0.03): every
    parcel has P / rho^gamma = K, so the mass-weighted mean is K whatever the weights."""
    k = 2.5
    rho = np.interp(X, [0.0, 0.02, 0.04, 1.0], [0.05, 0.05, 1.0, 1.0])
    temp = k * rho**GAMMA / rho
    assert metrics.central_entropy(X, rho, temp, geometry, GAMMA) == pytest.approx(k, rel=1e-13)


def test_central_entropy_is_mass_weighted_over_the_core():
    """Planar core of five equal cells: two with (rho, K) = (0.1, 10), three with (1, 1), K =
    P / rho^gamma: (2 * 0.1 * 10 + 3 * 1 * 1) / 3.2 = 5 / 3.2; a cell outside the core (x_5 = 0.055)
    does not count, and an empty cell has no weight."""
    rho = np.ones(X.size)
    k = np.ones(X.size)
    rho[:2], k[:2] = 0.1, 10.0
    k[5] = 1e6
    temp = k * rho ** (GAMMA - 1)
    assert metrics.central_entropy(X, rho, temp, "planar", GAMMA) == pytest.approx(5 / 3.2, rel=1e-13)
    rho[2], temp[2] = 0.0, 0.0  # vacuum: mass 0, and T rho^(1 - gamma) = 0 * inf would be NaN
    assert metrics.central_entropy(X, rho, temp, "planar", GAMMA) == pytest.approx(4 / 2.2, rel=1e-13)
    assert math.isnan(metrics.central_entropy(X, np.zeros(X.size), np.zeros(X.size), "planar", GAMMA))


# --- grid-scale noise ----------------------------------------------------------------------------

N_FINE = 400
XN = (np.arange(N_FINE) + 0.5) / N_FINE  # dx = 0.0025, the cavity radius 0.19 holds 76 cells
R_CAV = 0.19


def checkerboard(n, start=0):
    """+1, -1, +1, ... from cell ``start`` on, 0 before it."""
    out = np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
    out[:start] = 0.0
    return out


def smooth_cavity(x):
    """A paper-like cavity at rest but for a linear inflow: density 0.25 rising smoothly to 1 at
    the wall, T chosen so that c = sqrt(gamma T) = 3, inflow v = -0.05 x."""
    rho = 0.25 + 0.75 * (1 - np.cos(np.pi * np.clip(x / 0.3, 0, 1))) / 2
    return -0.05 * x, rho, np.full(x.size, 9.0 / GAMMA)


def test_noise_of_a_linear_profile_is_zero_and_of_a_smooth_one_falls_like_dx_squared():
    """The deviation from the binomial mean is -(f_{i-1} - 2 f_i + f_{i+1}) / 4: zero for the linear
    (odd, so the mirror at x = 0 continues it exactly) inflow, dx^2 f'' / 4 for the smooth density.
    Halving dx quarters the density noise (measured 5.5e-4, 1.4e-4 and 3.5e-5 on 200, 400 and 800
    cells: ratios 3.997 and 3.999); the ratio lies within 2% of 4."""
    got = []
    for n in (200, 400, 800):
        x = (np.arange(n) + 0.5) / n
        v, rho, temp = smooth_cavity(x)
        out = metrics.noise(x, v, rho, temp, GAMMA, R_CAV)
        assert out["velocity_noise"] < 1e-15  # round-off of a linear function's second difference
        got.append(out["density_noise"])
    assert got[0] < 1e-3  # measured 5.5e-4 on 200 cells: 27 times below the noise threshold 0.015
    assert got[0] / got[1] == pytest.approx(4, rel=0.02)
    assert got[1] / got[2] == pytest.approx(4, rel=0.02)


@pytest.mark.parametrize("amplitude", [1e-3, 0.02, 0.3])
def test_a_velocity_checkerboard_of_amplitude_a_gives_a_over_c(amplitude):
    """v = v_smooth +- a: the binomial mean removes the 2-cell wave completely, also in the first
    cell (velocity is odd: the mirrored neighbour is -v_0), so every cell deviates by exactly a
    and the RMS over the cavity is a / c with c = 3; the linear inflow adds nothing."""
    v, rho, temp = smooth_cavity(XN)
    out = metrics.noise(XN, v + amplitude * checkerboard(N_FINE), rho, temp, GAMMA, R_CAV)
    assert out["velocity_noise"] == pytest.approx(amplitude / 3.0, rel=1e-12)


@pytest.mark.parametrize("amplitude", [1e-3, 0.02, 0.3])
def test_a_density_checkerboard_of_relative_amplitude_a_gives_about_a(amplitude):
    """rho = rho_smooth (1 +- a) away from the centre (cells 1 on): there the binomial mean of the
    +-a wave is the smooth density up to its curvature, so the relative deviation is +-a. The RMS
    over the 76 cells inside the cavity is then a sqrt(75 / 76), up to the smooth profile's own
    1.4e-4 (added in quadrature: measured +0.7% at a = 1e-3) and the wave's cross terms with the
    curvature (measured -0.2% at a = 0.02 and 0.3); 1% bounds both. The first cell has the mirror
    image as its inner neighbour and is left out of the wave here."""
    v, rho, temp = smooth_cavity(XN)
    noisy = rho * (1 + amplitude * checkerboard(N_FINE, start=1))
    got = metrics.noise(XN, v, noisy, temp, GAMMA, R_CAV)["density_noise"]
    inside = int(np.sum(XN < R_CAV))  # 76 cells, of which 75 carry the wave
    assert got == pytest.approx(amplitude * math.sqrt((inside - 1) / inside), rel=0.01, abs=1e-4)


def test_noise_counts_only_the_points_inside_the_radius():
    """A checkerboard of amplitude 0.5 that starts beyond the outer neighbour of the last point
    inside the radius changes nothing: only the points inside and their neighbours enter."""
    v, rho, temp = smooth_cavity(XN)
    start = int(np.sum(XN < R_CAV)) + 1  # last inside cell 75, its neighbour 76: the wave from 77 on
    wave = 0.5 * checkerboard(N_FINE, start)
    out = metrics.noise(XN, v + wave, rho * (1 + wave), temp, GAMMA, R_CAV)
    assert out == metrics.noise(XN, v, rho, temp, GAMMA, R_CAV)


def test_noise_is_nan_without_a_region_to_measure():
    """Fewer than three points inside the radius (the binomial mean needs both neighbours), no
    radius (a reference without a cavity), or three empty cells in a row (no smoothed density)."""
    v, rho, temp = smooth_cavity(XN)
    for radius in (XN[2], np.nan, None):  # XN[2]: two points inside
        assert all(math.isnan(x) for x in metrics.noise(XN, v, rho, temp, GAMMA, radius).values())
    rho_vac, temp_vac = rho.copy(), temp.copy()
    rho_vac[10:13], temp_vac[10:13] = 0.0, 0.0
    assert all(math.isnan(x) for x in metrics.noise(XN, v, rho_vac, temp_vac, GAMMA, R_CAV).values())
    rho_vac[11:13], temp_vac[11:13] = rho[11:13], temp[11:13]  # one empty cell: a deviation of -1 there
    out = metrics.noise(XN, v, rho_vac, temp_vac, GAMMA, R_CAV)
    assert np.isfinite(out["density_noise"]) and out["density_noise"] > 1 / math.sqrt(76)


def test_noisy_flag_splits_at_the_threshold():
    assert metrics.is_noisy(0.001, 0.014) is False
    assert metrics.is_noisy(0.016, 0.001) is True and metrics.is_noisy(0.001, 0.016) is True
    assert metrics.is_noisy(0.03, 0.03, threshold=0.05) is False
    assert math.isnan(metrics.is_noisy(np.nan, 0.5))


# --- profile L1 ---------------------------------------------------------------------------------


def test_l1_of_a_profile_with_itself_is_zero():
    f = np.sin(7 * X) + 2
    assert metrics.l1_error(X, f, X, f, 1.0) == 0.0


def test_l1_of_a_constant_offset():
    """f = f_ref + c with f_ref = a + b x > 0: sum |c| / sum |f_ref| over the grid's midpoints,
    where the midpoint rule sums a linear function exactly: c / (a + b L / 2)."""
    a, b, c, length = 1.5, -0.5, 0.03, 2.0
    x = np.linspace(0, length, 57)
    got = metrics.l1_error(x, a + b * x + c, x, a + b * x, length)
    assert got == pytest.approx(c / (a + b * length / 2), rel=1e-12)  # round-off of 400-term sums


def test_l1_interpolates_both_profiles_on_the_common_grid():
    """The same linear function sampled on two unrelated grids: linear interpolation is exact,
    so the distance is zero up to round-off (a few ulps of O(1) values per point, so the ratio is
    of order 1e-16; 1e-14 leaves margin and is far below any real profile error)."""
    xa, xb = np.linspace(0, 1, 31), np.sort(np.random.default_rng(0).uniform(0, 1, 200))
    xb[0], xb[-1] = 0.0, 1.0
    f = lambda x: 2 + 3 * x
    assert metrics.l1_error(xa, f(xa), xb, f(xb), 1.0) < 1e-14
    assert metrics.l1_error(xa, f(xa), xb, f(xb), 1.0, points=10) < 1e-14


def test_l1_normalises_by_the_reference_and_is_nan_for_a_zero_reference():
    f_ref = np.full(X.size, 2.0)
    assert metrics.l1_error(X, f_ref * 1.5, X, f_ref, 1.0) == pytest.approx(0.5, rel=1e-14)
    assert metrics.l1_error(X, f_ref, X, f_ref * 1.5, 1.0) == pytest.approx(1 / 3, rel=1e-14)
    assert math.isnan(metrics.l1_error(X, f_ref, X, np.zeros(X.size), 1.0))


def test_l1_relative_to_the_perturbation_of_an_ambient_state():
    """A pulse dp on the ambient P_amb: a profile that lost it (ambient everywhere) is 100% off
    the perturbation (exactly 1), and one with the pulse 10% too high 10% off, while relative to
    the full field (ambient 0) both look nearly perfect (the pulse's share of the norm)."""
    dp = 1e-3 * np.exp(-(((X - 0.6) / 0.05) ** 2))
    ref = P_AMB + dp
    flat = np.full(X.size, P_AMB)
    assert metrics.l1_error(X, flat, X, ref, 1.0, ambient=P_AMB) == pytest.approx(1.0, rel=1e-12)
    assert metrics.l1_error(X, P_AMB + 1.1 * dp, X, ref, 1.0, ambient=P_AMB) == pytest.approx(0.1, rel=1e-9)
    share = np.abs(dp).sum() / np.abs(ref).sum()  # 5.3e-5 of the norm: the relative L1 of losing it all
    assert metrics.l1_error(X, flat, X, ref, 1.0) == pytest.approx(share, rel=0.05)
    assert math.isnan(metrics.l1_error(X, flat, X, flat, 1.0, ambient=P_AMB))  # no perturbation to compare


# --- time series on a run ---------------------------------------------------------------------


def _synthetic_run(radii, times, nan_from=None):
    """A PIC-like dataset of the paper scene: a pressure step (height 2) at each radius, a cavity
    (density 0.25 out to 0.1, linear to 1 at 0.2), temperature P / rho."""
    rows = {name: [] for name in ("density", "velocity", "pressure", "specific_internal_energy", "temperature")}
    rho = np.interp(X, [0.0, 0.1, 0.2, 1.0], [0.25, 0.25, 1.0, 1.0])
    for j, r in enumerate(radii):
        p = step(X, r, 2.0)
        fields = {
            "density": rho,
            "velocity": np.zeros(X.size),
            "pressure": p,
            "specific_internal_energy": 1.5 * p / rho,
            "temperature": p / rho,
        }
        for name, f in fields.items():
            rows[name].append(np.full(X.size, np.nan) if nan_from is not None and j >= nan_from else f)
    return xr.Dataset(
        {k: (("time", "r"), np.array(v)) for k, v in rows.items()}, coords={"time": np.asarray(times), "r": X}
    )


def test_time_series_applies_the_detectors_to_every_snapshot():
    scene = get_scene("paper")
    times = [0.0, 0.1, 0.2, 0.3]
    radii = [0.25, 0.45, 0.65, 0.85]  # cell edges: the shock radius is exact, the front 0.4 dx beyond
    ts = metrics.time_series(_synthetic_run(radii, times, nan_from=3), scene)
    assert set(ts) == {
        "front_radius",
        "shock_radius",
        "cavity_radius",
        "central_density",
        "central_temperature",
        "central_entropy",
        "front_peak",
    }
    # round-off only (every value below is an interpolation or mean of exact data)
    # the front's peak r |P - P_amb|: 2 at the outermost cell centre behind the step, half a cell inside it
    np.testing.assert_allclose(ts["front_peak"][:3], 2.0 * (np.array(radii[:3]) - 0.5 * DX), rtol=1e-13)
    np.testing.assert_allclose(ts["shock_radius"][:3], radii[:3], atol=1e-12)
    np.testing.assert_allclose(ts["front_radius"][:3], np.array(radii[:3]) + 0.4 * DX, atol=1e-12)
    np.testing.assert_allclose(ts["central_density"][:3], 0.25, rtol=1e-13)
    np.testing.assert_allclose(ts["central_temperature"][:3], (P_AMB + 2) / 0.25, rtol=1e-13)
    # the core is uniform (rho 0.25, P = P_amb + 2 behind the step): its entropy is P / rho^gamma
    np.testing.assert_allclose(ts["central_entropy"][:3], (P_AMB + 2) / 0.25**scene.gamma, rtol=1e-13)
    # halfway between 0.25 and the ambient 1 is 0.625, on the ramp at 0.1 + 0.1 * 0.375 / 0.75
    np.testing.assert_allclose(ts["cavity_radius"][:3], 0.15, atol=1e-12)
    for key, values in ts.items():  # a failed snapshot (NaN fields) gives NaN everywhere
        assert math.isnan(values[3]), key
    # and the fitted front speed of the series is the step's, 2 (its three finite fronts lie in [0.2, 0.85])
    speed = metrics.front_speed(np.array(times), ts["front_radius"], scene.length, fit_min=0.2)
    assert speed == pytest.approx(2.0, rel=1e-12)  # polyfit on exact data; round-off only


def test_time_series_passes_its_options_on():
    """front_fraction = 0.5 puts the step's front at the step; core_radius is a fraction of L."""
    scene = get_scene("paper")
    ds = _synthetic_run([0.45], [0.1])
    ts = metrics.time_series(ds, scene, {"front_fraction": 0.5, "core_radius": 0.15})
    assert ts["front_radius"][0] == pytest.approx(0.45, abs=1e-12)
    # core r < 0.15: 10 cells at 0.25 and 5 on the ramp 0.25 + 7.5 (x - 0.1): mass / volume
    edges = np.arange(16) * DX
    rho = np.interp(X[:15], [0.0, 0.1, 0.2], [0.25, 0.25, 1.0])
    want = np.sum(rho * np.diff(edges**3)) / 0.15**3
    assert ts["central_density"][0] == pytest.approx(want, rel=1e-13)


# --- defaults -----------------------------------------------------------------------------------


def test_defaults_are_the_documented_thresholds():
    """README and module docstring: 10% front level, fit window [0.3, 0.85] L, core 0.05 L, 400
    points, noise threshold 0.015 (docs/metrics.md); and the config schema documents the same
    defaults for metric_options."""
    assert metrics.DEFAULTS == {
        "front_fraction": 0.1,
        "fit_min_radius": 0.3,
        "fit_max_radius": 0.85,
        "core_radius": 0.05,
        "grid_points": 400,
        "noise_threshold": 0.015,
    }
    schema = yaml.safe_load(
        (Path(__file__).resolve().parents[1] / "workflow" / "schemas" / "config.schema.yaml").read_text()
    )
    documented = schema["$defs"]["metric_options"]["properties"]
    for key, value in metrics.DEFAULTS.items():
        assert documented[key]["default"] == value, key
    # front_level: no default filled in (absent is 'own'), so that a scene without it keeps its fingerprint
    assert "default" not in documented["front_level"] and documented["front_level"]["enum"] == ["own", "reference"]


def test_the_front_at_a_given_peak_ignores_an_overshoot_of_the_profile_s_own():
    """front_radius with ``peak``: the level is that fraction of the given peak. A spike at the
    peak (10% above the smooth profile's) raises the level of the front placed at its own peak,
    which moves inward, and leaves the one placed at the smooth profile's peak where the smooth
    profile's is, to round-off. The profile: r |P - P_amb| = exp(-(r - 0.5)^2 / 0.01)."""
    x = np.linspace(0.0, 1.0, 2001)
    smooth = 1.0 + np.exp(-((x - 0.5) ** 2) / 0.01) / np.maximum(x, 1e-12)  # P with P_amb = 1
    spiked = smooth.copy()
    spiked[1000] = 1.0 + 1.1 * (smooth[1000] - 1.0)  # the peak, 10% higher
    peak = metrics.front_peak(x, smooth, 1.0, "spherical")
    assert metrics.front_peak(x, spiked, 1.0, "spherical") == pytest.approx(1.1 * peak)
    base = metrics.front_radius(x, smooth, 1.0, "spherical", 0.1)
    assert metrics.front_radius(x, spiked, 1.0, "spherical", 0.1) < base - 1e-3  # the level rose by 10%
    assert metrics.front_radius(x, spiked, 1.0, "spherical", 0.1, peak) == pytest.approx(base, abs=1e-12)
