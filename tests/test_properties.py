"""Property tests (hypothesis): detectors, the boundary bisection, the Pareto front, parameter checks.

Every property holds for all inputs the strategies draw; the tolerances are those of the
deterministic tests in test_metrics.py, whose comments give the measurements behind them.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pictune import metrics
from pictune.params import PIC, ParameterError
from pictune.study.analysis import pareto_front
from pictune.study.boundary import find_tau_max

SETTINGS = settings(max_examples=60, deadline=None)

P_AMB = 5 / 3
DX = 5e-4
FINE = (np.arange(2000) + 0.5) * DX  # cell centres on [0, 1]
W = 0.05
# Each detection of a Gaussian pulse's front on FINE is within 2.5e-6 of the exact crossing
# (interpolation bound 1.8e-6 plus the sampled peak's deficit 3.6e-7 at the lowest level used;
# measured at most 2.1e-6: see FRONT_TOL in test_metrics.py). A shift compares two detections.
FRONT_TOL = 2.5e-6


def pulse(centre, amplitude=0.2, geometry="planar"):
    """Pressure of a Gaussian pulse; in spherical geometry r (P - P_amb) is the Gaussian, as for an
    outgoing linear wave."""
    g = amplitude * np.exp(-(((FINE - centre) / W) ** 2))
    return P_AMB + (g / FINE if geometry == "spherical" else g)


# --- detectors ----------------------------------------------------------------------------------


@SETTINGS
@given(
    centre=st.floats(0.2, 0.6),
    shift=st.floats(-0.1, 0.2),
    geometry=st.sampled_from(["planar", "spherical"]),
    fraction=st.sampled_from([0.05, 0.1, 0.5]),
)
def test_shifting_a_pulse_shifts_its_front(centre, shift, geometry, fraction):
    """front(pulse at c + d) - front(pulse at c) = d: the detector has no preferred position."""
    a = metrics.front_radius(FINE, pulse(centre, geometry=geometry), P_AMB, geometry, fraction)
    b = metrics.front_radius(FINE, pulse(centre + shift, geometry=geometry), P_AMB, geometry, fraction)
    assert b - a == pytest.approx(shift, abs=2 * FRONT_TOL)


@SETTINGS
@given(cell=st.integers(40, 1200), cells=st.integers(-30, 500), geometry=st.sampled_from(["planar", "spherical"]))
def test_shifting_a_pulse_by_whole_cells_shifts_its_front_exactly(cell, cells, geometry):
    """Centred on a grid point and moved by whole cells, the sampled pulse is the same numbers at
    other indices (up to the rounding of x_i - c, 1e-16), so the front moves by exactly that many
    cells: 1e-12 leaves 10^4 ulps of position for the round-off."""
    c = FINE[cell]
    a = metrics.front_radius(FINE, pulse(c, geometry=geometry), P_AMB, geometry)
    b = metrics.front_radius(FINE, pulse(FINE[cell + cells], geometry=geometry), P_AMB, geometry)
    assert b - a == pytest.approx(cells * DX, abs=1e-12)


X = (np.arange(100) + 0.5) * 0.01  # coarse grid for steps, dx = 0.01


@SETTINGS
@given(
    radius=st.floats(0.05, 0.6),
    shift=st.floats(-0.04, 0.35),
    height=st.floats(0.01, 1e3),
    geometry=st.sampled_from(["planar", "spherical"]),
)
def test_shifting_a_step_shifts_its_shock_to_the_grid_resolution(radius, shift, height, geometry):
    """A step anywhere between two centres is reported at their midpoint (within half a cell of
    the step), so moving the step by d moves the detected shock by d to within one cell."""
    step = lambda r: np.where(X < r, P_AMB + height, P_AMB)
    a = metrics.shock_radius(X, step(radius), P_AMB, geometry)
    b = metrics.shock_radius(X, step(radius + shift), P_AMB, geometry)
    assert abs(a - radius) <= 0.005 + 1e-12  # half a cell; 1e-12: round-off of the interpolation
    assert abs((b - a) - shift) <= 0.01 + 1e-12


@SETTINGS
@given(
    edge=st.integers(5, 60),
    cells=st.integers(-4, 35),
    height=st.floats(0.01, 1e3),
    geometry=st.sampled_from(["planar", "spherical"]),
)
def test_shifting_a_step_by_whole_cells_shifts_its_shock_exactly(edge, cells, height, geometry):
    """A step on a cell edge is found exactly on it; moved by whole cells, it is found there."""
    step = lambda k: np.where(X < k * 0.01, P_AMB + height, P_AMB)
    a = metrics.shock_radius(X, step(edge), P_AMB, geometry)
    b = metrics.shock_radius(X, step(edge + cells), P_AMB, geometry)
    assert a == pytest.approx(edge * 0.01, abs=1e-12)  # round-off only
    assert b - a == pytest.approx(cells * 0.01, abs=1e-12)


@SETTINGS
@given(
    centre=st.floats(0.2, 0.7),
    log_amp=st.floats(-4, 4),
    sign=st.sampled_from([1.0, -1.0]),
    geometry=st.sampled_from(["planar", "spherical"]),
)
def test_front_radius_does_not_depend_on_the_amplitude(centre, log_amp, sign, geometry):
    """Scaling P - P_amb by any factor (of either sign) leaves the front where it is: the level
    is a fraction of the profile's own peak. The only change is the rounding of P_amb + a g,
    at most ulp(P) / 2 per point, i.e. 1.1e-16 / (0.1 * 0.2 * 1e-4) = 5.6e-11 of the 10% level at
    the smallest amplitude; the crossing moves by that times g / g' = W / (2 sqrt(ln 10)) = 0.016,
    so by 1e-12 (measured over 2000 random cases: at most 8.6e-13). 1e-10 allows that with
    margin, and is 5000 times below a cell; a fixed absolute
    level would move the front by about W sqrt(ln a), thousands of cells."""
    ref = metrics.front_radius(FINE, pulse(centre, 0.2, geometry), P_AMB, geometry)
    got = metrics.front_radius(FINE, pulse(centre, sign * 0.2 * 10**log_amp, geometry), P_AMB, geometry)
    assert got == pytest.approx(ref, abs=1e-10)


@SETTINGS
@given(radius=st.floats(0.05, 0.9), log_amp=st.floats(-4, 4), geometry=st.sampled_from(["planar", "spherical"]))
def test_shock_radius_does_not_depend_on_the_jump_height(radius, log_amp, geometry):
    """A smeared jump (tanh, 3 cells wide) of any height is found at the same radius; only the
    rounding of P_amb + a g differs, as in the front's case (measured over 2000 random cases: at
    most 9e-14); 1e-10 with the front's margin."""
    shape = 0.5 * (1 - np.tanh((X - radius) / 0.03))
    ref = metrics.shock_radius(X, P_AMB + shape, P_AMB, geometry)
    got = metrics.shock_radius(X, P_AMB + 10**log_amp * shape, P_AMB, geometry)
    assert got == pytest.approx(ref, abs=1e-10)


finite = st.floats(-1e6, 1e6, allow_nan=False)
# Away from the underflow range, so that scaling by 2^-10 keeps every digit (a subnormal loses them).
magnitude = st.floats(1e-6, 1e6)
normal = st.one_of(st.just(0.0), magnitude, magnitude.map(lambda v: -v))


@SETTINGS
@given(f=st.lists(finite, min_size=2, max_size=50), length=st.floats(0.5, 5.0))
def test_l1_of_any_profile_with_itself_is_zero(f, length):
    f = np.array(f)
    x = np.linspace(0.0, length, f.size)
    got = metrics.l1_error(x, f, x, f, length)
    if np.any(f != 0):
        assert got == 0.0
    else:  # a zero reference has no relative error
        assert math.isnan(got)


@SETTINGS
@given(
    f=st.lists(normal, min_size=2, max_size=30), g=st.lists(normal, min_size=2, max_size=30), power=st.integers(-10, 10)
)
def test_l1_is_non_negative_and_scale_free(f, g, power):
    """A relative error: scaling both profiles by 2^k leaves it unchanged, to the last bit (a
    power of two scales every interpolation, difference and sum exactly)."""
    xf, xg = np.linspace(0, 1, len(f)), np.linspace(0, 1, len(g))
    f, g = np.array(f), np.array(g)
    base = metrics.l1_error(xf, f, xg, g, 1.0)
    scaled = metrics.l1_error(xf, 2.0**power * f, xg, 2.0**power * g, 1.0)
    if math.isnan(base):
        assert math.isnan(scaled)
    else:
        assert base >= 0
        assert scaled == base


# --- bisection of the stability boundary ---------------------------------------------------------


@SETTINGS
@given(log_t=st.floats(-6, 2), log2_ratio=st.floats(-12, 12), tolerance=st.floats(1e-3, 0.5))
def test_bisection_finds_the_threshold_of_a_synthetic_oracle(log_t, log2_ratio, tolerance):
    """stable(tau) = tau <= T. Start within 2^10 of T: a bracket lo <= T < hi with hi / lo <= 1 +
    tolerance, found with the number of geometric bisections the tolerance needs. Start further
    away: the missing end is NaN and the other end is the last probe of the 10 doublings or
    halvings."""
    t_max = 10.0**log_t
    tau_start = t_max * 2.0**log2_ratio
    oracle = lambda tau: tau <= t_max
    lo, hi, probes = find_tau_max(oracle, tau_start, tolerance)
    assert probes[0][0] == tau_start
    for tau, ok in probes:
        assert ok == oracle(tau)
    stable = [tau for tau, ok in probes if ok]
    unstable = [tau for tau, ok in probes if not ok]
    if tau_start <= t_max and tau_start * 2.0**10 <= t_max:  # never unstable within 2^10 above
        assert math.isnan(hi) and lo == tau_start * 2.0**10 and len(probes) == 11
        return
    if tau_start > t_max and tau_start * 2.0**-10 > t_max:  # never stable within 2^10 below
        assert math.isnan(lo) and hi == tau_start * 2.0**-10 and len(probes) == 11
        return
    assert lo <= t_max < hi
    assert hi / lo <= 1 + tolerance
    assert lo == max(stable) and hi == min(unstable)
    # Bracketing ends when the verdict first changes; the bracket is then a factor 2, and each
    # geometric bisection halves log(hi / lo): after j of them hi / lo = 2^(2^-j), so exactly
    # ceil(q) bisections are needed, q = log2(ln 2 / ln(1 + tol)). The computed ratio is off by a
    # few ulps, which moves q by about 1e-13; only within 1e-9 of an integer may rounding decide.
    first = probes[0][1]
    bracketing = next(i for i, (_, ok) in enumerate(probes) if ok != first) + 1
    bisections = len(probes) - bracketing
    q = math.log2(math.log(2) / math.log1p(tolerance))
    if abs(q - round(q)) < 1e-9:
        assert bisections in (round(q), round(q) + 1)
    else:
        assert bisections == math.ceil(q)


@SETTINGS
@given(tau_start=st.floats(1e-8, 1e3), tolerance=st.floats(1e-3, 0.5))
def test_bisection_without_a_boundary_reports_nan_for_the_missing_end(tau_start, tolerance):
    lo, hi, probes = find_tau_max(lambda tau: True, tau_start, tolerance)
    assert math.isnan(hi) and lo == tau_start * 2.0**10
    assert [tau for tau, _ in probes] == [tau_start * 2.0**i for i in range(11)] and all(ok for _, ok in probes)
    lo, hi, probes = find_tau_max(lambda tau: False, tau_start, tolerance)
    assert math.isnan(lo) and hi == tau_start * 2.0**-10
    assert [tau for tau, _ in probes] == [tau_start * 2.0**-i for i in range(11)] and not any(ok for _, ok in probes)


# --- Pareto front -------------------------------------------------------------------------------

# Small integers make ties in cost, in error and in both frequent; floats cover the rest.
value = st.one_of(st.integers(0, 6).map(float), st.floats(0.0, 100.0))


@SETTINGS
@given(points=st.lists(st.tuples(value, value), min_size=1, max_size=40))
def test_pareto_front_is_exactly_the_non_dominated_points(points):
    cost = np.array([c for c, _ in points])
    err = np.array([e for _, e in points])
    idx = pareto_front(cost, err)
    n = len(points)
    dominates = lambda i, j: cost[i] <= cost[j] and err[i] <= err[j] and (cost[i] < cost[j] or err[i] < err[j])
    assert len(idx) >= 1 and len(set(idx.tolist())) == len(idx) and all(0 <= i < n for i in idx)
    for i in idx:  # nothing beats a front point
        assert not any(dominates(j, i) for j in range(n))
    on_front = set(idx.tolist())
    for j in set(range(n)) - on_front:  # everything else is beaten or ties another point
        assert any(cost[i] <= cost[j] and err[i] <= err[j] for i in range(n) if i != j)
    # by increasing cost, each point cheaper and worse than the next
    assert np.all(np.diff(cost[idx]) > 0) and np.all(np.diff(err[idx]) < 0)
    # every non-dominated (cost, error) pair is on the front, once
    pairs = {(cost[j], err[j]) for j in range(n) if not any(dominates(i, j) for i in range(n))}
    assert {(cost[i], err[i]) for i in idx} == pairs


def test_pareto_front_of_nothing_is_empty():
    assert pareto_front(np.array([]), np.array([])).size == 0


# --- parameter checks ---------------------------------------------------------------------------


def refused(name, value):
    """The ParameterError of PIC[name].check(value), which must name the parameter and the value."""
    with pytest.raises(ParameterError) as exc:
        PIC[name].check(value)
    msg = str(exc.value)
    assert exc.value.key == name
    assert msg.startswith(f"{name} = {value!r} is invalid") and "valid:" in msg and "\n" not in msg
    return msg


positive = st.floats(min_value=5e-324, max_value=1e300)
not_positive = st.one_of(st.floats(max_value=0.0, allow_nan=False, allow_infinity=False), st.integers(max_value=0))
non_finite = st.sampled_from([math.inf, -math.inf, math.nan, "inf", "-inf", "nan", "Infinity"])


def _not_a_number(s):
    try:
        float(s)
    except ValueError:
        return True
    return False


non_numeric = st.text(max_size=12).filter(_not_a_number)


@SETTINGS
@given(name=st.sampled_from(["h", "tau"]), value=positive)
def test_h_and_tau_accept_positive_numbers(name, value):
    assert PIC[name].check(value) == value
    assert PIC[name].check(repr(value)) == value  # the CLI passes strings
    assert type(PIC[name].check(value)) is float


@SETTINGS
@given(name=st.sampled_from(["h", "tau"]), value=st.integers(1, 10**6))
def test_h_and_tau_accept_integers_as_floats(name, value):
    got = PIC[name].check(value)
    assert got == value and type(got) is float


@SETTINGS
@given(
    name=st.sampled_from(["h", "tau", "ppc"]),
    value=st.one_of(
        not_positive,
        non_finite,
        st.booleans(),
        non_numeric,
        not_positive.map(repr),
        st.none(),
        st.lists(st.integers(1, 5), max_size=2),
    ),
)
def test_invalid_values_are_refused_naming_parameter_and_value(name, value):
    refused(name, value)


@SETTINGS
@given(value=st.integers(1, 10**6))
def test_ppc_accepts_integers_and_integer_valued_floats(value):
    for given_as in (value, float(value), str(value), f"{value}.0"):
        got = PIC["ppc"].check(given_as)
        assert got == value and type(got) is int


@SETTINGS
@given(value=st.floats(0.0, 1e6).filter(lambda v: v != int(v)))
def test_ppc_refuses_non_integers(value):
    refused("ppc", value)
    refused("ppc", repr(value))


def test_ppc_accepts_numpy_integers():
    """ppc taken from a numpy array (np.arange(1, 9), a pandas column) is an integer >= 1."""
    assert PIC["ppc"].check(np.int64(4)) == 4
