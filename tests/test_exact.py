"""Physics checks of the exact reference solutions in :mod:`pictune.exact`."""

import numpy as np
import pytest

from pictune.exact import (
    SOD_GAMMA,
    SOD_LEFT,
    SOD_RIGHT,
    riemann,
    riemann_star,
    sedov_density_jump,
    sedov_shock_radius,
    spherical_acoustic_pressure,
)

GAMMA = 1.4  # every Toro test in chapter 4 uses gamma = 1.4


def state(density, velocity, pressure):
    return {"density": density, "velocity": velocity, "pressure": pressure}


def within_printed(got, printed):
    """True if ``got`` agrees with a value as Toro prints it (a string, e.g. "0.30313").

    The printed figure is rounded, so half a unit in its last place is allowed. Beyond that, the
    table comes from an iterative program stopped at a finite tolerance, and test 5's inputs are
    six-figure roundings of other results, so it can differ from the exact solution of the
    printed inputs by a few 1e-6 relative (4e-6 for test 5's p*): allow 1e-5 for that.
    """
    decimals = len(printed.split(".")[1]) if "." in printed else 0
    want = float(printed)
    return abs(got - want) <= 0.5 * 10.0**-decimals + 1e-5 * abs(want)


def star_densities(left, right, gamma, t=1.0, x0=0.5):
    """Density just left and just right of the contact, sampled from the exact solution."""
    _, u_star = riemann_star(left, right, gamma)
    # 1e-9 off the contact at t = 1 is far inside the star region, whose other edges move at
    # speeds differing from u* by O(1).
    x = x0 + u_star * t + np.array([-1e-9, 1e-9])
    rho = riemann(x, t, left, right, gamma, x0=x0)["density"]
    return rho[0], rho[1]


def locate_jump(left, right, gamma, t, lo, hi, x0=0.5):
    """Bisect for the position of a density jump known to lie in (lo, hi)."""

    def rho(x):
        return riemann(np.array([x]), t, left, right, gamma, x0=x0)["density"][0]

    rho_lo = rho(lo)
    while hi - lo > 4.0 * np.spacing(max(abs(lo), abs(hi))):
        mid = 0.5 * (lo + hi)
        if rho(mid) == rho_lo:
            lo = mid
        else:
            hi = mid
    return lo, hi


# --------------------------------------------------------------------------------------------
# Riemann problem
# --------------------------------------------------------------------------------------------
def test_sod_star_state_matches_toro_table_4_2():
    """Sod's star pressure and velocity agree with Toro Table 4.2, test 1."""
    p_star, u_star = riemann_star(SOD_LEFT, SOD_RIGHT, SOD_GAMMA)
    # Tolerance: printed rounding plus Toro's iteration tolerance, see within_printed.
    assert within_printed(p_star, "0.30313")
    assert within_printed(u_star, "0.92745")


def test_sod_star_densities_and_shock_position():
    """Sod's star densities are 0.42632 / 0.26557 and the shock is at x0 + 1.75216 t."""
    rho_star_l, rho_star_r = star_densities(SOD_LEFT, SOD_RIGHT, SOD_GAMMA)
    # Tolerance: printed rounding plus Toro's iteration tolerance, see within_printed.
    assert within_printed(rho_star_l, "0.42632")
    assert within_printed(rho_star_r, "0.26557")

    t, x0 = 0.2, 0.5
    x_shock = x0 + 1.75216 * t
    # The speed is printed to 5 decimals, so the jump is within 0.5e-5 * t = 1e-6 of x_shock;
    # probing 1e-5 either side brackets it, and the contact (at x ~ 0.69) is far away.
    rho = riemann(np.array([x_shock - 1e-5, x_shock + 1e-5]), t, SOD_LEFT, SOD_RIGHT, SOD_GAMMA, x0=x0)["density"]
    assert rho[0] == pytest.approx(rho_star_r, rel=1e-15)  # both are the same star value
    assert rho[1] == SOD_RIGHT["density"]  # ahead of the shock the gas is untouched


# Toro (2009) Table 4.1 initial data and Table 4.2 exact star values (p*, u*, rho*L, rho*R).
TORO_TESTS = {
    "test1": (state(1.0, 0.0, 1.0), state(0.125, 0.0, 0.1), ("0.30313", "0.92745", "0.42632", "0.26557")),
    "test2": (state(1.0, -2.0, 0.4), state(1.0, 2.0, 0.4), ("0.00189", "0.00000", "0.02185", "0.02185")),
    "test3": (state(1.0, 0.0, 1000.0), state(1.0, 0.0, 0.01), ("460.894", "19.5975", "0.57506", "5.99924")),
    "test4": (state(1.0, 0.0, 0.01), state(1.0, 0.0, 100.0), ("46.0950", "-6.19633", "5.99242", "0.57511")),
    "test5": (
        state(5.99924, 19.5975, 460.894),
        state(5.99242, -6.19633, 46.0950),
        ("1691.64", "8.68975", "14.2823", "31.0426"),
    ),
}


@pytest.mark.parametrize("name", sorted(TORO_TESTS))
def test_star_states_match_toro_table_4_2(name):
    """All five of Toro's chapter-4 tests reproduce Table 4.2 (p*, u*, rho*L, rho*R)."""
    left, right, printed = TORO_TESTS[name]
    p_star, u_star = riemann_star(left, right, GAMMA)
    got = (p_star, u_star, *star_densities(left, right, GAMMA))
    # Tolerance: printed rounding plus Toro's iteration tolerance, see within_printed.
    for value, expected in zip(got, printed):
        assert within_printed(value, expected), (name, value, expected)


def test_strong_two_shock_collision():
    """Toro test 5 (two strong shocks colliding) gives two shocks with p* = 1691.64."""
    left, right, printed = TORO_TESTS["test5"]
    p_star, _ = riemann_star(left, right, GAMMA)
    assert p_star > left["pressure"] and p_star > right["pressure"]  # both waves are shocks
    # Tolerance: printed rounding plus Toro's iteration tolerance, see within_printed.
    assert within_printed(p_star, printed[0])


# (problem, which side's shock)
SHOCKS = [("test1", "right"), ("test3", "right"), ("test4", "left"), ("test5", "left"), ("test5", "right")]


@pytest.mark.parametrize(("name", "side"), SHOCKS)
def test_rankine_hugoniot_across_shock(name, side):
    """Mass, momentum and energy fluxes are continuous across the sampled shock (shock frame)."""
    left, right, _ = TORO_TESTS[name]
    p_star, u_star = riemann_star(left, right, GAMMA)
    t, x0 = 1.0, 0.5
    # Bracket the shock between the contact and a point beyond every wave (|speeds| < 50 here).
    if side == "right":
        lo, hi = locate_jump(left, right, GAMMA, t, x0 + u_star * t + 1e-9, x0 + 50.0, x0=x0)
    else:
        lo, hi = locate_jump(left, right, GAMMA, t, x0 - 50.0, x0 + u_star * t - 1e-9, x0=x0)
    speed = (0.5 * (lo + hi) - x0) / t
    sol = riemann(np.array([lo, hi]), t, left, right, GAMMA, x0=x0)
    rho, u, p = sol["density"], sol["velocity"], sol["pressure"]
    w = u - speed  # velocity relative to the shock
    mass = rho * w
    momentum = rho * w**2 + p
    enthalpy = GAMMA / (GAMMA - 1.0) * p / rho + 0.5 * w**2  # energy flux per unit mass flux
    assert p.max() == pytest.approx(p_star, rel=1e-15)  # the shocked side is the star state
    # Round-off in the states and in the bisected position is ~1e-15 relative; 1e-10 leaves ample
    # room while any error in the shock formulae would show at O(1).
    assert mass[0] == pytest.approx(mass[1], rel=1e-10)
    assert momentum[0] == pytest.approx(momentum[1], rel=1e-10)
    assert enthalpy[0] == pytest.approx(enthalpy[1], rel=1e-10)


# (problem, side of the fan)
FANS = [("test1", "left"), ("test2", "left"), ("test2", "right"), ("test3", "left"), ("test4", "right")]


@pytest.mark.parametrize(("name", "side"), FANS)
def test_rarefaction_fan_is_isentropic_and_self_similar(name, side):
    """Inside a fan p/rho^gamma and the Riemann invariant are constant and u -/+ c = x/t."""
    left, right, _ = TORO_TESTS[name]
    p_star, u_star = riemann_star(left, right, GAMMA)
    outer = left if side == "left" else right
    sign = 1.0 if side == "left" else -1.0  # the left fan carries u - c = xi, the right u + c
    c_outer = np.sqrt(GAMMA * outer["pressure"] / outer["density"])
    head = outer["velocity"] - sign * c_outer
    t, x0 = 1.0, 0.5
    xi = np.linspace(min(head, u_star), max(head, u_star), 2001)
    sol = riemann(x0 + xi * t, t, left, right, GAMMA, x0=x0)
    rho, u, p = sol["density"], sol["velocity"], sol["pressure"]
    fan = (p > min(p_star, outer["pressure"])) & (p < max(p_star, outer["pressure"]))
    assert fan.sum() > 100  # the fan is resolved, not an empty selection
    c = np.sqrt(GAMMA * p[fan] / rho[fan])
    entropy = outer["pressure"] / outer["density"] ** GAMMA
    invariant = outer["velocity"] + sign * 2.0 * c_outer / (GAMMA - 1.0)
    # Each quantity is a few flops from the fan formulae, so round-off is ~1e-15 relative; the
    # 1e-10 of the specification is far above it. The characteristic check is absolute because
    # xi passes through zero.
    np.testing.assert_allclose(p[fan] / rho[fan] ** GAMMA, entropy, rtol=1e-10)
    np.testing.assert_allclose(u[fan] + sign * 2.0 * c / (GAMMA - 1.0), invariant, rtol=1e-10)
    np.testing.assert_allclose(u[fan] - sign * c, xi[fan], rtol=0, atol=1e-10 * c_outer)


@pytest.mark.parametrize("velocity", [1.0, -1.0], ids=["colliding", "separating"])
def test_mirror_symmetric_problem_gives_antisymmetric_velocity(velocity):
    """Mirror-image states give u antisymmetric and rho, p symmetric about x0."""
    left = state(1.0, velocity, 1.0)
    right = state(1.0, -velocity, 1.0)
    t, x0 = 0.3, 0.3
    d = np.linspace(0.0, 1.0, 1001)
    plus = riemann(x0 + d, t, left, right, GAMMA, x0=x0)
    minus = riemann(x0 - d, t, left, right, GAMMA, x0=x0)
    # Only round-off in x0 +/- d - x0 (~1e-16) breaks the symmetry, moving a fan sample by that
    # much; 1e-12 is far above it and far below the O(1) jumps a wrong side would give.
    np.testing.assert_allclose(plus["velocity"], -minus["velocity"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(plus["density"], minus["density"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(plus["pressure"], minus["pressure"], rtol=0, atol=1e-12)
    assert plus["velocity"][0] == 0.0  # the contact is at rest


def test_vacuum_generation_raises():
    """States separating faster than 2 (cL + cR) / (gamma - 1) raise ValueError (vacuum)."""
    # c = sqrt(1.4 * 0.4) = 0.748 on each side, so the limit is 7.48 < u_R - u_L = 8.
    left, right = state(1.0, -4.0, 0.4), state(1.0, 4.0, 0.4)
    with pytest.raises(ValueError, match="vacuum"):
        riemann_star(left, right, GAMMA)
    with pytest.raises(ValueError, match="vacuum"):
        riemann(np.linspace(0.0, 1.0, 5), 0.1, left, right, GAMMA)


def test_initial_time_returns_initial_states_and_consistent_energy():
    """At t = 0 the initial states are returned, with eps = p / ((gamma - 1) rho)."""
    x = np.array([[0.1, 0.49], [0.5, 0.9]])
    sol = riemann(x, 0.0, SOD_LEFT, SOD_RIGHT, SOD_GAMMA)
    np.testing.assert_array_equal(sol["density"], [[1.0, 1.0], [0.125, 0.125]])
    np.testing.assert_array_equal(sol["pressure"], [[1.0, 1.0], [0.1, 0.1]])
    np.testing.assert_array_equal(sol["velocity"], np.zeros((2, 2)))
    # eps = 1 / 0.4 = 2.5 and 0.1 / (0.4 * 0.125) = 2; one division each, so 1 ulp.
    np.testing.assert_allclose(sol["specific_internal_energy"], [[2.5, 2.5], [2.0, 2.0]], rtol=1e-15)


def test_unphysical_input_raises():
    """Non-positive density, a missing key, negative time or gamma <= 1 raise ValueError."""
    with pytest.raises(ValueError, match="positive"):
        riemann_star(state(-1.0, 0.0, 1.0), SOD_RIGHT, GAMMA)
    with pytest.raises(ValueError, match="pressure"):
        riemann_star({"density": 1.0, "velocity": 0.0}, SOD_RIGHT, GAMMA)
    with pytest.raises(ValueError, match="t must be"):
        riemann([0.5], -1.0, SOD_LEFT, SOD_RIGHT, GAMMA)
    with pytest.raises(ValueError, match="gamma"):
        riemann_star(SOD_LEFT, SOD_RIGHT, 1.0)


# --------------------------------------------------------------------------------------------
# Sedov
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("gamma", [5.0 / 3.0, 1.4])
def test_sedov_radius_grows_as_t_to_the_two_fifths(gamma):
    """R(t2) / R(t1) = (t2 / t1)^(2/5) and R scales as (E / rho0)^(1/5)."""
    t = np.array([0.01, 0.37])
    radius = sedov_shock_radius(t, 2.0, 3.0, gamma)
    # A power and a division each: a few ulp, so 1e-14.
    assert radius[1] / radius[0] == pytest.approx((t[1] / t[0]) ** 0.4, rel=1e-14)
    scaled = sedov_shock_radius(t, 2.0 * 32.0, 3.0, gamma)
    np.testing.assert_allclose(scaled / radius, 2.0, rtol=1e-14)  # 32^(1/5) = 2


def _sedov_xi0_by_integration(gamma, steps=1400):
    """xi0 from the similarity equations, integrated with RK4 in s = ln(r / R) from 0 to -7.

    With v = (r/t) U, rho = rho0 G, p = rho0 (r/t)^2 H, a = U - 2/5 and ' = d/ds, the spherical
    Euler equations become a G'/G + 3U + U' = 0, a U' + U^2 - U + (H/G)(2 + H'/H) = 0 and
    a (H'/H - gamma G'/G) + 2 (U - 1) = 0, started from the strong-shock jump at s = 0. The
    energy E = 4 pi rho0 (R^5 / t^2) J with J = int lambda^5 (G U^2 / 2 + H / (gamma - 1)) ds,
    so xi0 = (4 pi J)^(-1/5). J is integrated as a fourth ODE component; below lambda = e^-7
    the integrand is < 1e-9 of its peak.
    """

    def rhs(s, y):
        u, g, h, _ = y
        w, a = h / g, u - 0.4
        du = (a * (u - u * u) + w * (3.0 * gamma * u - 1.2)) / (a * a - gamma * w)
        dg = -g * (3.0 * u + du) / a
        dh = h * (gamma * dg / g - 2.0 * (u - 1.0) / a)
        return np.array([du, dg, dh, -np.exp(5.0 * s) * (g * u * u / 2.0 + h / (gamma - 1.0))])

    y = np.array([4.0 / (5.0 * (gamma + 1.0)), (gamma + 1.0) / (gamma - 1.0), 8.0 / (25.0 * (gamma + 1.0)), 0.0])
    step = -7.0 / steps
    for i in range(steps):
        s = i * step
        k1 = rhs(s, y)
        k2 = rhs(s + 0.5 * step, y + 0.5 * step * k1)
        k3 = rhs(s + 0.5 * step, y + 0.5 * step * k2)
        k4 = rhs(s + step, y + step * k3)
        y = y + step / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return (4.0 * np.pi * y[3]) ** -0.2


@pytest.mark.parametrize("gamma", [5.0 / 3.0, 1.4])
def test_sedov_constant_matches_similarity_solution(gamma):
    """The tabulated xi0 (R at E = rho0 = t = 1) matches an integration of the Sedov equations."""
    # The table is rounded to six figures (<= 5e-6); RK4 with 1400 steps is within 2e-7 of its
    # converged value (halving the step changes it by less than that), so 6e-6 in all. The
    # 1.03275 sometimes quoted for gamma = 1.4 is 2.7e-5 off and would fail.
    assert sedov_shock_radius(1.0, 1.0, 1.0, gamma) == pytest.approx(_sedov_xi0_by_integration(gamma), abs=6e-6)


def test_sedov_density_jump_strong_shock_limit():
    """The strong-shock density jump is 4 for gamma = 5/3 and 6 for gamma = 1.4."""
    # (gamma + 1) / (gamma - 1) with gamma = 5/3 or 1.4 in floating point: a few ulp.
    assert sedov_density_jump(5.0 / 3.0) == pytest.approx(4.0, rel=1e-14)
    assert sedov_density_jump(1.4) == pytest.approx(6.0, rel=1e-14)


def test_sedov_unknown_gamma_raises():
    """A gamma without a tabulated constant raises ValueError naming the valid ones."""
    with pytest.raises(ValueError, match=r"5/3 and 1\.4"):
        sedov_shock_radius(1.0, 1.0, 1.0, gamma=1.3)


# --------------------------------------------------------------------------------------------
# Spherical acoustics
# --------------------------------------------------------------------------------------------
C0 = 1.5
WIDTH = 0.1
AMPLITUDE = 1e-3


def gaussian(r):
    return AMPLITUDE * np.exp(-((r / WIDTH) ** 2))


def test_acoustic_initial_condition():
    """At t = 0 the pressure is the initial perturbation p1."""
    r = np.linspace(0.0, 1.0, 101)
    np.testing.assert_array_equal(spherical_acoustic_pressure(r, 0.0, gaussian, C0), gaussian(r))


def test_acoustic_far_field_travels_at_c0_and_decays_as_one_over_r():
    """Far from the origin r p translates rigidly at c0, so the peak moves at c0 and p ~ 1/r."""
    t1, t2 = 2.0 / C0, 4.0 / C0  # the pulse centre is 20 and 40 widths out
    r1 = np.linspace(1.0, 3.0, 20001)
    r2 = r1 + C0 * (t2 - t1)
    rp1 = r1 * spherical_acoustic_pressure(r1, t1, gaussian, C0)
    rp2 = r2 * spherical_acoustic_pressure(r2, t2, gaussian, C0)
    # The incoming half, p1 at r + c0 t >= 3 = 30 widths, is exp(-900) = 0, so r p is exactly
    # the outgoing wave: only round-off (~1e-16 of |r p|, amplified by ~10 through the
    # Gaussian's slope) separates the two profiles.
    np.testing.assert_allclose(rp2, rp1, rtol=0, atol=1e-12 * np.abs(rp1).max())
    # The peak of p itself sits where d(rp)/dr = rp / r; that moves it O(WIDTH^2 / r) from the
    # peak of r p, i.e. at most 1.5e-3 here, a change in peak speed of ~1e-3: allow 5e-3 plus
    # two grid spacings (1e-4 each) for the argmax.
    p1, p2 = rp1 / r1, rp2 / r2
    peak1, peak2 = r1[np.argmax(p1)], r2[np.argmax(p2)]
    assert (peak2 - peak1) / (t2 - t1) == pytest.approx(C0, abs=5e-3 + 2e-4 / (t2 - t1))
    # The amplitude ratio differs from r2 / r1 by the same shape effect, bounded by
    # (WIDTH / r1)^2 = 2.5e-3 (2e-4 measured); a 1/r^0.9 or 1/r^1.1 law would be 7 % off.
    assert p1.max() / p2.max() == pytest.approx(peak2 / peak1, rel=2.5e-3)


def _wave_equation_residual(spacing):
    """max |p_tt - c0^2 (p_rr + 2 p_r / r)| by central differences (dr = spacing, dt = dr / 2c0).

    Returns the residual and max |p_tt| as its scale. The radii stay clear of the 2 / r
    singularity of the operator; the pulse, 0.9 out at t = 0.6, lies well inside them.
    """
    t, dt = 0.6, 0.5 * spacing / C0
    r = np.arange(0.2, 2.0, spacing)
    in_r = [spherical_acoustic_pressure(r + k * spacing, t, gaussian, C0) for k in (-1, 0, 1)]
    in_t = [spherical_acoustic_pressure(r, t + k * dt, gaussian, C0) for k in (-1, 0, 1)]
    p_tt = (in_t[0] - 2.0 * in_t[1] + in_t[2]) / dt**2
    p_rr = (in_r[0] - 2.0 * in_r[1] + in_r[2]) / spacing**2
    p_r = (in_r[2] - in_r[0]) / (2.0 * spacing)
    return np.abs(p_tt - C0**2 * (p_rr + 2.0 * p_r / r)).max(), np.abs(p_tt).max()


def test_acoustic_solution_satisfies_spherical_wave_equation():
    """Finite differences confirm p_tt = c0^2 (p_rr + 2 p_r / r), converging at second order."""
    residual, scale = _wave_equation_residual(1e-3)
    residual_fine, _ = _wave_equation_residual(5e-4)
    # Central differences err by O(h^2) times fourth derivatives, i.e. (h / WIDTH)^2 = 1e-4 of
    # max |p_tt| times an O(1) factor (0.5 measured); round-off, eps |p| / dt^2 ~ 1e-9 of it, is
    # negligible. Allow 2e-4.
    assert residual < 2e-4 * scale
    # A truncation-error residual falls by 4 when h halves; a wrong solution would not.
    assert residual / residual_fine == pytest.approx(4.0, rel=0.1)


def test_acoustic_centre_value_is_the_symmetric_limit():
    """At r = 0 the pressure equals the limit p1(c0 t) + c0 t p1'(c0 t)."""
    t = 0.05 / C0
    s = C0 * t
    exact = gaussian(s) * (1.0 - 2.0 * s**2 / WIDTH**2)  # (s p1(s))' for the Gaussian
    # The offset evaluation is documented as accurate to ~4e-11 relative; allow 1e-9.
    assert spherical_acoustic_pressure(np.array([0.0]), t, gaussian, C0)[0] == pytest.approx(exact, rel=1e-9)


@pytest.mark.parametrize("front", [0.05, 0.2, 1.0])
def test_acoustic_volume_integral_is_conserved(front):
    """The integral of r^2 p over r (total excess pressure / 4 pi) is constant in time."""
    # d/dt of the volume integral of p is -rho0 c0^2 times the outflow of u through a sphere
    # beyond the pulse, which is zero, so the integral keeps its t = 0 value.
    t = front / C0
    r = np.linspace(0.0, front + 1.0, 40001)
    initial = np.trapezoid(r**2 * gaussian(r), r)
    later = np.trapezoid(r**2 * spherical_acoustic_pressure(r, t, gaussian, C0), r)
    # r^2 p is smooth and even in r and negligible at the outer end (10 widths past the front),
    # so the trapezoid rule is spectrally accurate (Euler-Maclaurin end terms vanish), and the
    # r = 0 offset is weighted by r^2 = 0: only round-off in the 4e4-term sum is left (1e-15
    # measured), so 1e-12 relative.
    assert later == pytest.approx(initial, rel=1e-12)


def test_acoustic_input_validation():
    """Negative radius or time, or non-positive c0, raise ValueError."""
    with pytest.raises(ValueError, match="radii"):
        spherical_acoustic_pressure(np.array([-0.1]), 1.0, gaussian, C0)
    with pytest.raises(ValueError, match="t must be"):
        spherical_acoustic_pressure(np.array([0.1]), -1.0, gaussian, C0)
    with pytest.raises(ValueError, match="c0"):
        spherical_acoustic_pressure(np.array([0.1]), 1.0, gaussian, 0.0)
