"""One-dimensional views of multi-D runs (pictune.views) on synthetic run files built here from
analytic fields, in the format the multi-D solver writes: the angle average and the rays give back
a field of R alone to their derived error bounds, a radial velocity field its speed, the mass inside
the inscribed sphere, the right weighting (a wrong one is shown to fail), the anisotropy of an
imprinted and an isotropic field, and a planar state's profile; and the figure of a multi-D run."""

import numpy as np
import pytest
import xarray as xr

from pictune import metrics, plots, results, views
from pictune.grid import AXES
from pictune.scenes import get_scene
from pictune.study import multid_metrics
from pictune.study.evaluate import lagrangian_reference

GAMMA = 5.0 / 3.0
SIZES = {"rz": 40, "xyz": 24}  # cells per axis: h = 1/40 and 1/24


def synthetic(geometry, n, state, symmetry="spherical", times=(0.0, 0.35)):
    """A multi-D run file on [0, 1]^D with n cells an axis whose cells hold the point values of
    ``state(pos, t)`` at their centres (density, pressure, velocity: one array per dim, in the
    file's order), and the exact geometric cell volumes."""
    h = 1.0 / n
    dims = AXES[geometry]
    centres = (np.arange(n) + 0.5) * h
    pos = np.meshgrid(*[centres] * len(dims), indexing="ij")
    if geometry == "rz":
        e = np.arange(n + 1) * h
        vol = np.broadcast_to(np.pi * (e[1:] ** 2 - e[:-1] ** 2) * h, (n, n)).copy()
    else:
        vol = np.full((n,) * 3, h**3)
    data = {k: [] for k in ("density", "pressure", *[f"velocity_{d}" for d in dims])}
    for t in times:
        s = state(pos, t)
        data["density"].append(np.broadcast_to(s["density"], vol.shape))
        data["pressure"].append(np.broadcast_to(s["pressure"], vol.shape))
        for d, u in zip(dims, s["velocity"]):
            data[f"velocity_{d}"].append(np.broadcast_to(u, vol.shape))
    data = {k: np.array(v, float) for k, v in data.items()}
    data["specific_internal_energy"] = data["pressure"] / ((GAMMA - 1.0) * data["density"])
    data["temperature"] = data["pressure"] / data["density"]
    kinetic = 0.5 * data["density"] * sum(data[f"velocity_{d}"] ** 2 for d in dims)
    axes = tuple(range(1, len(dims) + 1))
    fields = {k: (("time", *dims), v) for k, v in data.items()}
    totals = {
        "cell_volume": (dims, vol),
        "total_mass": ("time", (data["density"] * vol).sum(axes)),
        "total_energy": ("time", ((data["pressure"] / (GAMMA - 1.0) + kinetic) * vol).sum(axes)),
        "time_actual": ("time", np.array(times, float)),
    }
    attrs = dict(
        method="pic",
        scene="paper",
        status="ok",
        failure_time=np.nan,
        failure_reason="",
        h=h,
        length=1.0,
        gamma=GAMMA,
        ppc=4,
        tau=1e-3,
        wall_seconds=1.0,
        grid=geometry,
        geometry=geometry,
        symmetry=symmetry,
    )
    coords = {"time": np.array(times, float)} | {d: centres for d in dims}
    return xr.Dataset(fields | totals, coords=coords, attrs=attrs)


def radius(pos):
    return np.sqrt(sum(a * a for a in pos))


def gaussian(base, amplitude, width):
    """f = base + amplitude exp(-(R / width)^2) and its first and second derivatives in R."""
    g = lambda r: amplitude * np.exp(-((r / width) ** 2))
    return (
        lambda r: base + g(r),
        lambda r: -2.0 * r / width**2 * g(r),
        lambda r: (4.0 * r**2 / width**4 - 2.0 / width**2) * g(r),
    )


def at_rest(pos):
    return tuple(np.zeros_like(a) for a in pos)


def radial(speed):
    """u = U(R) R_hat, one component per dim."""
    return lambda pos: tuple(speed(radius(pos)) * a / radius(pos) for a in pos)


def interpolation_bound(field, points, h):
    """The error bound of multilinear interpolation at each point (an (n, D) array) between the
    centres of the cell around it: sum_i (x_i - a_i)(a_i + h - x_i) / 2 max |d^2 f / dx_i^2| over the
    cell (Taylor's remainder along each axis in turn), a_i the centre below x_i (-h/2 below the first,
    the grid reflected at the mirror). The max is sampled 8 times an axis over the cell (no sample
    falls on the origin, where the fields' formulas divide by R), the second derivatives by central
    differences of step h / 10 (steps h / 10 and h / 40 give bounds within 6e-4 of each other on the
    fronts of :func:`front_state`, two cells wide at h = 1/40; at h / 100 the differences' round-off,
    1e-16 / (h / 100)^2, exceeds the bound in a Gaussian's tail). Plus 1e-15 max |f|, the
    interpolation's own round-off."""
    d = points.shape[1]
    lower = (np.floor(points / h - 0.5) + 0.5) * h
    offsets = np.stack(np.meshgrid(*[np.linspace(0.0, h, 8)] * d, indexing="ij"), -1).reshape(-1, d)
    q = lower[:, None, :] + offsets[None]
    f = lambda x: field(tuple(x[..., j] for j in range(d)))  # noqa: E731
    step = h / 10.0
    total = 1e-15 * np.abs(f(q)).max()
    for i in range(d):
        e = np.zeros(d)
        e[i] = step
        second = np.abs(f(q + e) - 2.0 * f(q) + f(q - e)).max(axis=1) / step**2
        total = total + 0.5 * (points[:, i] - lower[:, i]) * (lower[:, i] + h - points[:, i]) * second
    return total


def ray_points(geometry, name, n):
    direction = np.asarray(views.RAYS[geometry][name])
    r = (np.arange(n) + 0.5) / n
    return r, np.outer(r, direction)


# --- the shells ---------------------------------------------------------------------------------


@pytest.mark.parametrize("geometry, n, tol", [("rz", 40, 1e-13), ("xyz", 20, 1e-10), ("xyz", 33, 1e-10)])
def test_shells_hold_their_exact_volume(geometry, n, tol):
    """The cells' shares of each shell add up to the shell's volume, (2 pi / 3) or (pi / 6) times
    R_{k+1}^3 - R_k^3 (a half or an eighth of the sphere's), and a cell wholly inside R < 1 is
    shared out entirely. On the (r, z) grid the overlap is closed-form (measured 3e-15, round-off);
    in the octant its integral over x is 8-point Gauss-Legendre between the kinks (measured 9e-12 at
    h = 1/20 and 1/50; 6 points give 1.2e-9, which this tolerance would catch)."""
    h = 1.0 / n
    shell, cell, share = views.shell_shares(geometry, n, h)
    e = np.arange(n + 1) * h
    if geometry == "rz":
        volume = np.broadcast_to(np.pi * (e[1:] ** 2 - e[:-1] ** 2) * h, (n, n)).ravel()
        part = 2.0 * np.pi / 3.0
    else:
        volume, part = np.full(n**3, h**3), np.pi / 6.0
    held = np.bincount(shell, volume[cell] * share, n)
    np.testing.assert_allclose(held, part * (e[1:] ** 3 - e[:-1] ** 3), rtol=tol, atol=0)
    far = radius(np.meshgrid(*[e[1:]] * len(AXES[geometry]), indexing="ij")).ravel()
    shared = np.bincount(cell, share, far.size)
    np.testing.assert_allclose(shared[far <= 1.0], 1.0, rtol=0, atol=1e-12)


# The weighted mean radius of a shell's cells, R_s + M1, and their mean square offset M2. Derived to
# leading order (cells small against R): with a cell's volume spread over R about its centre by
# delta = R(p) - R_c (mean (D - 1) h^2 / (24 R) from the curvature, plus h^2 / (12 R) on the (r, z)
# grid whose volume element grows with r; variance h^2 / 12) and the shells' R^2 growth tilting the
# cells a shell collects outward by var(delta) 2 / R = h^2 / (6 R), besides the shell's own mean
# radius R_s + h^2 / (6 R_s): M1 = (1/3 - (D - 1)/24 - [rz] 1/12) h^2 / R, that is 5/24 (rz) and 1/4
# (xyz), and M2 = h^2/12 + h^2/12 = h^2 / 6. Measured at h = 1/40 and 1/24: M1 R / h^2 up to 0.203
# and 0.2502, M2 / h^2 up to 0.160 and 0.1674. The bounds take 5% over the leading terms for the
# lattice's departure from them.
M1 = {"rz": 5.0 / 24.0, "xyz": 1.0 / 4.0}
M2 = 1.0 / 6.0
MARGIN = 1.05


def moments(geometry, n):
    """(R_s, M1, M2) of every shell: the angle averages of the fields R and R^2 (as densities)."""
    first = views.angle_average(
        synthetic(geometry, n, lambda p, t: dict(density=radius(p), pressure=1.0, velocity=at_rest(p)))
    )
    second = views.angle_average(
        synthetic(geometry, n, lambda p, t: dict(density=radius(p) ** 2, pressure=1.0, velocity=at_rest(p)))
    )
    r, m1, m2 = first["r"].values, first["density"].values[0], second["density"].values[0]
    return r, m1 - r, m2 - 2.0 * r * m1 + r * r


def moment_violations(geometry, n):
    """The shells whose moments break the derived bounds."""
    h = 1.0 / n
    r, m1, m2 = moments(geometry, n)
    return np.flatnonzero((m1 <= 0) | (m1 > MARGIN * M1[geometry] * h * h / r) | (m2 > MARGIN * M2 * h * h))


def centre_binned(geometry, n, h):
    """The shares of the tempting alternative: each cell wholly in the shell its centre lies in."""
    c = (np.arange(n) + 0.5) * h
    r = radius(np.meshgrid(*[c] * len(AXES[geometry]), indexing="ij")).ravel()
    shell = np.floor(r / h).astype(np.int64)
    keep = shell < n
    return shell[keep], np.arange(r.size)[keep], np.ones(keep.sum())


@pytest.mark.parametrize("geometry", ["rz", "xyz"])
def test_shell_moments_are_second_order(geometry, monkeypatch):
    """Every shell's mean cell radius lies h^2 / R above its centre, within the derived constant,
    and the spread is h^2 / 6 (see M1 above). Binning cells by their centre fails this: its offset
    does not fall with R (measured on the same grids: M1 R / h^2 up to 2.27 and 0.91)."""
    n = SIZES[geometry]
    assert moment_violations(geometry, n).size == 0
    monkeypatch.setattr(views, "shell_shares", centre_binned)
    assert moment_violations(geometry, n).size > n // 4


def angle_average_bound(geometry, n, f1, f2, r):
    """|f(R_s) - average| <= |f'(R_s)| M1 + max |f''| M2 / 2 (Taylor's theorem about R_s on the
    weighted mean of the cells' f(R_c)), with M1, M2 at their bounds and max |f''| over the cells
    a shell can hold, R_c within (1 + sqrt(D)) h / 2 of R_s."""
    h = 1.0 / n
    reach = (1.0 + np.sqrt(len(AXES[geometry]))) * h / 2.0
    near = r[:, None] + np.linspace(-reach, reach, 41)[None]
    curvature = np.abs(f2(np.abs(near))).max(axis=1)
    return np.abs(f1(r)) * MARGIN * M1[geometry] * h * h / r + 0.5 * curvature * MARGIN * M2 * h * h


# --- fields of R alone ----------------------------------------------------------------------------

RHO = gaussian(1.0, 0.5, 0.3)
PRESSURE = gaussian(1.0, 4.0, 0.2)
SPEED = (
    lambda r: 0.5 * (r / 0.25) * np.exp(-((r / 0.25) ** 2)),
    lambda r: 0.5 / 0.25 * (1.0 - 2.0 * (r / 0.25) ** 2) * np.exp(-((r / 0.25) ** 2)),
    lambda r: 0.5 / 0.25**2 * (4.0 * (r / 0.25) ** 3 - 6.0 * (r / 0.25)) * np.exp(-((r / 0.25) ** 2)),
)


def radial_state(pos, t):
    return dict(density=RHO[0](radius(pos)), pressure=PRESSURE[0](radius(pos)), velocity=radial(SPEED[0])(pos))


@pytest.mark.parametrize("geometry", ["rz", "xyz"])
def test_a_field_of_r_comes_back_from_the_angle_average(geometry):
    """Density and pressure (volume-weighted) of a state of R alone, and with a uniform density
    the mass-weighted radial speed U(R) and specific internal energy, each within the Taylor bound
    of :func:`angle_average_bound` at every shell; the view is a 1-D run file of the symmetry."""
    n = SIZES[geometry]
    view = views.angle_average(synthetic(geometry, n, radial_state))
    r = view["r"].values
    assert view.attrs["geometry"] == "spherical" and view.attrs["view"] == "angle_average"
    for name, (f, f1, f2) in (("density", RHO), ("pressure", PRESSURE)):
        err = np.abs(view[name].values - f(r))
        assert np.all(err <= angle_average_bound(geometry, n, f1, f2, r)), name
    uniform = lambda p, t: dict(density=1.0, pressure=PRESSURE[0](radius(p)), velocity=radial(SPEED[0])(p))
    view = views.angle_average(synthetic(geometry, n, uniform))
    assert np.all(np.abs(view["velocity"].values - SPEED[0](r)) <= angle_average_bound(geometry, n, *SPEED[1:], r))
    eps = [lambda r, f=g: f(r) / (GAMMA - 1.0) for g in PRESSURE]
    err = np.abs(view["specific_internal_energy"].values - eps[0](r))
    assert np.all(err <= angle_average_bound(geometry, n, eps[1], eps[2], r))
    np.testing.assert_allclose(view["temperature"].values, view["pressure"].values / view["density"].values, rtol=1e-14)


@pytest.mark.parametrize("geometry", ["rz", "xyz"])
@pytest.mark.parametrize("name", ["axis", "plane", "diagonal"])
def test_a_field_of_r_comes_back_along_every_ray(geometry, name):
    """Density and pressure of a state of R alone, and the radial speed U(R) of u = U(R) R_hat,
    along each ray within the multilinear interpolation bound (:func:`interpolation_bound`, at most
    (h^2 / 8) sum_i max |d^2 f / dx_i^2|; the velocity's: each component's, weighted by the ray's
    direction); the points below
    the first cell centre interpolate across the mirror planes (density even, the normal velocity
    odd) within the same bound."""
    n = SIZES[geometry]
    h = 1.0 / n
    view = views.ray(synthetic(geometry, n, radial_state), name)
    r, points = ray_points(geometry, name, n)
    assert view.attrs["view"] == f"ray_{name}"
    for field, (f, _, _) in (("density", RHO), ("pressure", PRESSURE)):
        bound = interpolation_bound(lambda p, f=f: f(radius(p)), points, h)
        assert np.all(np.abs(view[field].values[0] - f(r)) <= bound), field
    direction = np.asarray(views.RAYS[geometry][name])
    bound = sum(
        abs(direction[i]) * interpolation_bound(lambda p, i=i: radial(SPEED[0])(p)[i], points, h)
        for i in range(direction.size)
    )
    assert np.all(np.abs(view["velocity"].values[0] - SPEED[0](r)) <= bound)


@pytest.mark.parametrize("geometry, name", [("rz", "diagonal"), ("xyz", "plane"), ("xyz", "diagonal")])
def test_the_normal_velocity_is_odd_across_a_mirror(geometry, name):
    """A uniform velocity U0 along the first stored axis x_0 (z on the (r, z) grid, x in the octant;
    not a flow a mirror allows, which is the point): interpolated across that axis's mirror plane it
    reads U0 * 2 x_0 / h below the first cell centre x_0 = h/2 and U0 beyond, so the ray's radial
    component is d_0 times that exactly (an even reflection would give d_0 U0 everywhere); the
    density, uniform, stays uniform."""
    n, u0 = 16, 0.7
    ds = synthetic(geometry, n, lambda p, t: dict(density=2.0, pressure=1.0, velocity=(u0 + 0 * p[0], *at_rest(p)[1:])))
    view = views.ray(ds, name)
    h = 1.0 / n
    r, points = ray_points(geometry, name, n)
    d0 = views.RAYS[geometry][name][0]
    expected = d0 * u0 * np.minimum(2.0 * points[:, 0] / h, 1.0)
    assert points[0, 0] < h / 2  # the first sample lies below the first cell centre
    np.testing.assert_allclose(view["velocity"].values[0], expected, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(view["density"].values[0], 2.0, rtol=1e-15)


@pytest.mark.parametrize("geometry", ["rz", "xyz"])
def test_mass_of_the_angle_average_is_the_mass_inside_the_sphere(geometry):
    """Sum of the view's density times each shell's volume (2 pi / 3 or pi / 6 (R_{k+1}^3 - R_k^3))
    against the run's mass less the ambient density times the volume beyond R = 1 (the density is
    uniform there: its bump exp(-(R / 0.15)^2) is below 1e-15 beyond R = 0.9, and a cell reaches
    R = 1 only from R > 1 - sqrt(D) h). Round-off on the (r, z) grid; in the octant the shells'
    volumes are 9e-12 off (test_shells_hold_their_exact_volume), so 1e-10. The view's total_mass is
    the run's, corners included (a third of the cylinder, 1 - pi / 6 of the cube): not the mass the
    view's density holds."""
    n = SIZES[geometry]
    bump = gaussian(1.0, 3.0, 0.15)[0]
    ds = synthetic(geometry, n, lambda p, t: dict(density=bump(radius(p)), pressure=1.0, velocity=at_rest(p)))
    view = views.angle_average(ds)
    e = np.arange(n + 1) / n
    part = 2.0 * np.pi / 3.0 if geometry == "rz" else np.pi / 6.0
    viewed = (view["density"].values[0] * part * (e[1:] ** 3 - e[:-1] ** 3)).sum()
    box = np.pi if geometry == "rz" else 1.0
    inside = float(ds["total_mass"][0]) - 1.0 * (box - part)
    assert viewed == pytest.approx(inside, rel=1e-13 if geometry == "rz" else 1e-10)
    assert abs(float(ds["total_mass"][0]) - viewed) > 1e3 * 1e-10 * inside
    np.testing.assert_array_equal(view["total_mass"].values, ds["total_mass"].values)


# --- weighting ------------------------------------------------------------------------------------


@pytest.mark.parametrize("geometry", ["rz", "xyz"])
def test_the_average_weights_by_volume_and_by_mass(geometry):
    """Fields of angle alone, g = cos^2 of the angle from the z axis (x axis in the octant; its
    average over a shell is 1/3): density 1 + g must average to 4/3, and with it the specific
    internal energy and the radial speed 0.3 (1 + g) to their mass-weighted means (1 + 2/3 + 1/5) /
    (4/3) = 1.4 (and 0.42), not their volume-weighted 4/3. Tolerance: the cells' point values differ
    from their averages by (h^2 / 24) (lap g + [rz] g_r / r) with |lap g| <= 4 / R^2 and
    |g_r / r| <= 2 / R^2 (|lap (rho eps)| <= 16 / R^2, its g_r / r term 6 / R^2), so h^2 / (4 R^2) and
    h^2 / (6 R^2) for the density, and for the ratio (num + 1.4 den) / (4/3): 0.95 and 0.675
    h^2 / R^2; the cut cells' shares add terms of the same order whose leading parts cancel between
    a shell's faces (measured at every shell: 0.042 and 5e-8 for the density, 0.041 and 0.017 for
    the ratio, times h^2 / R^2). A volume-weighted energy, or on the (r, z) grid an average over cells (area,
    1 + 1/2), is asserted to be outside the tolerance at every shell from R = 0.2."""
    n = SIZES[geometry]
    h = 1.0 / n
    axis = AXES[geometry].index("z" if geometry == "rz" else "x")
    g = lambda p: p[axis] ** 2 / radius(p) ** 2
    state = lambda p, t: dict(
        density=1.0 + g(p),
        pressure=(GAMMA - 1.0) * (1.0 + g(p)) ** 2,
        velocity=tuple(0.3 * (1.0 + g(p)) * a / radius(p) for a in p),
    )
    view = views.angle_average(synthetic(geometry, n, state))
    r = view["r"].values
    den = {"rz": 6.0 / 24.0, "xyz": 4.0 / 24.0}[geometry]
    num = {"rz": 22.0 / 24.0, "xyz": 16.0 / 24.0}[geometry]
    tol_density = den * h * h / r**2
    tol_ratio = (num + 1.4 * den) / (4.0 / 3.0) * h * h / r**2
    assert np.all(np.abs(view["density"].values[0] - 4.0 / 3.0) <= tol_density)
    assert np.all(np.abs(view["specific_internal_energy"].values[0] - 1.4) <= tol_ratio)
    assert np.all(np.abs(view["velocity"].values[0] - 0.3 * 1.4) <= 0.3 * tol_ratio)
    far = r >= 0.2
    assert np.all(abs(1.4 - 4.0 / 3.0) > tol_ratio[far])
    if geometry == "rz":
        assert np.all(abs(1.5 - 4.0 / 3.0) > tol_density[far])


# --- anisotropy -----------------------------------------------------------------------------------

P_AMB = 5.0 / 3.0  # the paper scene's ambient pressure (rho0 T0), which its detectors compare with
# The fronts' radii and widths (4 and 8 cells at h = 1/80, 2 and 4 at h = 1/40): the wider cavity
# front keeps its interpolation error, and so its radius's bound, small where the cavity is small.
SHOCK, SHOCK_WIDTH = 0.6, 0.05
CAVITY, CAVITY_WIDTH = 0.3, 0.1


def imprint(geometry, pos, r0):
    """An angular imprint, 0 on the axis and the mirror plane's ray and 1 on the diagonal at R = r0:
    q(angle) (R / r0)^m exp(m (1 - R / r0)) with q R^m the polynomial 4 z^2 r^2 (rz, m = 4) or
    27 x^2 y^2 z^2 (xyz, m = 6). The window in R (1 at r0, flat there) keeps the field smooth at the
    origin, where q alone is not: its curvature there would swamp the core's interpolation bound."""
    m, poly = (4, 4.0 * pos[0] ** 2 * pos[1] ** 2) if geometry == "rz" else (6, 27.0 * np.prod([a * a for a in pos], 0))
    return poly / r0**m * np.exp(m * (1.0 - radius(pos) / r0))


def front_state(geometry, amount):
    """A pressure step of 2 at R_s (1 + amount imprint) over ambient P_AMB, and a cavity: density
    1 - 0.8 inside R_c (1 + amount imprint); tanh fronts. On the diagonal the fronts sit at
    r0 (1 + amount w) with the window w = (1 + amount)^m exp(-m amount) to first order: 0.9927 (xyz)
    and 0.9951 (rz), so the anisotropy is 0.0496 / (1 + 0.0496 / 3) = 0.0488 rather than 0.0492."""
    front = lambda pos, r0, w: (
        0.5 * (1.0 - np.tanh((radius(pos) - r0 * (1.0 + amount * imprint(geometry, pos, r0))) / w))
    )
    density = lambda pos: 1.0 - 0.8 * front(pos, CAVITY, CAVITY_WIDTH)
    pressure = lambda pos: P_AMB + 2.0 * front(pos, SHOCK, SHOCK_WIDTH)
    return density, pressure


def crossing_bound(d, err, level, level_err, h, inward=False):
    """First-order bound on how far the detector's crossing of ``level`` by the samples d moves when
    each sample moves by at most err and the level by at most level_err: the shift is at most
    (max err of the two samples bracketing it + level_err) / their secant slope."""
    if inward:  # the cavity: the first rise through the level from the core outward
        i = int(np.flatnonzero(d >= level)[0]) - 1
    else:  # the shock: the outermost point at or above the level
        i = int(np.flatnonzero(d >= level)[-1])
    slope = abs(d[i + 1] - d[i]) / h
    return (max(err[i], err[i + 1]) + level_err) / slope


@pytest.mark.parametrize("geometry, n", [("rz", 80), ("xyz", 40)])
@pytest.mark.parametrize("amount", [0.05, 0.0])
def test_anisotropy_of_an_imprinted_and_an_isotropic_front(geometry, n, amount):
    """Fronts 5% further out on the diagonal than on the axis and the mirror plane's ray
    (:func:`front_state`: an anisotropy of 0.0488 by design) and isotropic ones (0), in the columns
    of view_metrics against a 1-D reference run of the isotropic state. The expected value is the
    detectors' on the exact profile along each ray at the same samples, so that the detectors' own
    discretisation is the same on both sides: 0.0488 for the cavity, 0.0474 for the shock, whose
    detector finds each radius a little outside the front's middle (the half-height of
    R (P - P_amb), whose peak lies inside the front), by about the same length on every ray. Each
    ray's radius may then move by the interpolation error of its samples
    (:func:`interpolation_bound`) over the slope (:func:`crossing_bound`), and the anisotropy
    (max - min) / mean by (2 delta + A delta) / (mean - delta): measured within 1.3e-4 and 1.4e-4 of
    the expected value on the (r, z) grid (bounds 4.5e-4 and 1.1e-3; 2.3e-4 isotropic), within
    1.2e-3 and 5.5e-4 in the octant at h = 1/40 (bounds 5.3e-3 and 8.4e-3)."""
    h = 1.0 / n
    density, pressure = front_state(geometry, amount)
    ds = synthetic(geometry, n, lambda p, t: dict(density=density(p), pressure=pressure(p), velocity=at_rest(p)))
    scene = get_scene("paper")
    x = (np.arange(2000) + 0.5) / 2000
    rho_1d, p_1d = (f(np.array([x, 0 * x])) for f in front_state("rz", 0.0))
    fields = dict(density=np.tile(rho_1d, (2, 1)), velocity=np.zeros((2, x.size)), pressure=np.tile(p_1d, (2, 1)))
    fields["temperature"] = fields["pressure"] / fields["density"]
    fields["specific_internal_energy"] = fields["temperature"] / (GAMMA - 1.0)
    ref = results.make_dataset(
        times=[0.0, 0.35],
        time_actual=[0.0, 0.35],
        r=x,
        fields=fields,
        total_mass=[1.0, 1.0],
        total_energy=[1.0, 1.0],
        attrs=dict(ds.attrs, geometry="spherical", status="ok"),
    )
    row = multid_metrics.view_metrics(ds, scene, lagrangian_reference(ref, scene, {}), ("shock_radius", "cavity"))
    expected, slack = {}, {}
    for name in views.RAYS[geometry]:
        r, points = ray_points(geometry, name, n)
        p = pressure(tuple(points.T))
        rho = density(tuple(points.T))
        d = r * (p - P_AMB)
        e_d = r * interpolation_bound(pressure, points, h)
        shock = metrics.shock_radius(r, p, P_AMB, "spherical")
        cav = metrics.cavity(r, rho, p / rho, 1.0, "spherical", metrics.DEFAULTS["core_radius"])
        e_rho = interpolation_bound(density, points, h)
        core = r < metrics.DEFAULTS["core_radius"]
        expected[name] = (shock, cav["cavity_radius"])
        slack[name] = (
            crossing_bound(d, e_d, 0.5 * d.max(), 0.5 * e_d[np.argmax(d)], h),
            crossing_bound(rho, e_rho, 0.5 * (cav["central_density"] + 1.0), 0.5 * e_rho[core].max(), h, inward=True),
        )
        assert row[f"ray_{name}_shock_radius"] == pytest.approx(shock, abs=slack[name][0])
        assert row[f"ray_{name}_cavity_radius"] == pytest.approx(cav["cavity_radius"], abs=slack[name][1])
    for k, quantity in enumerate(("shock_radius", "cavity_radius")):
        values = [v[k] for v in expected.values()]
        a, delta, mean = views.anisotropy(values), max(s[k] for s in slack.values()), np.mean(values)
        assert row[f"anisotropy_{quantity}"] == pytest.approx(a, abs=(2 * delta + a * delta) / (mean - delta))
        if amount:
            assert a == pytest.approx(0.0488, rel=0.03)  # the shock's detector: 2.8% below, see the docstring
        else:
            assert a < 1e-15  # the rays' exact profiles are one function of R, up to round-off in R
    assert set(multid_metrics.error_columns(("shock_radius", "cavity"), "paper", "lagrangian", geometry)) <= set(row)


def test_anisotropy_is_nan_safe():
    """(max - min) / mean; NaN when a ray found nothing (it may be the extreme), for one ray, and for
    a mean that is not positive."""
    assert views.anisotropy([0.6, 0.6, 0.63]) == pytest.approx(0.03 / 0.61, rel=1e-14)
    assert views.anisotropy({"axis": 1.0, "diagonal": 1.0}) == 0.0
    assert np.isnan(views.anisotropy([0.6, np.nan, 0.63]))
    assert np.isnan(views.anisotropy([0.6]))
    assert np.isnan(views.anisotropy([-1.0, 1.0]))


# --- planar states, failed runs, the file format, the columns -----------------------------------


@pytest.mark.parametrize("geometry", ["rz", "xyz"])
def test_a_planar_state_is_its_profile_along_the_axis(geometry):
    """A state that varies along z (rz) or x (xyz) only: the angle average (the layer average) and
    the axis ray are the profile at the cell centres to round-off, with the velocity along the axis;
    other rays are refused by name, and view_metrics writes no anisotropy."""
    n = SIZES[geometry]
    axis = AXES[geometry].index(views.PLANAR_AXIS[geometry])
    rho = lambda s: 1.0 - 0.5 * np.tanh((s - 0.5) / 0.05)
    speed = lambda s: 0.3 * np.sin(np.pi * s)
    state = lambda p, t: dict(
        density=rho(p[axis]),
        pressure=rho(p[axis]) ** GAMMA,
        velocity=tuple(speed(p[axis]) if i == axis else 0.0 * p[i] for i in range(len(p))),
    )
    ds = synthetic(geometry, n, state, symmetry="planar")
    s = (np.arange(n) + 0.5) / n
    assert views.ray_names(ds) == ("axis",)
    for view in (views.angle_average(ds), views.ray(ds, "axis")):
        assert view.attrs["geometry"] == "planar"
        # round-off: sums over the 24^2 cells of a layer
        np.testing.assert_allclose(view["density"].values[0], rho(s), rtol=1e-13)
        np.testing.assert_allclose(view["velocity"].values[0], speed(s), rtol=1e-13, atol=1e-16)
        np.testing.assert_allclose(view["pressure"].values[0], rho(s) ** GAMMA, rtol=1e-13)
    with pytest.raises(views.ViewError, match="'diagonal' is not a ray of a planar state.*valid: axis"):
        views.ray(ds, "diagonal")
    row = multid_metrics.view_metrics(ds, get_scene("sod"), _sod_reference(), ("shock_radius",))
    assert "ray_axis_shock_radius" in row and not [k for k in row if k.startswith("anisotropy")]


def _sod_reference():
    """The Sod scene's exact reference values (its metrics need no Lagrangian run)."""
    from pictune.problems import exact_reference

    return exact_reference(get_scene("sod"), {})


def test_a_failed_run_stays_nan_and_views_are_run_files(tmp_path):
    """Snapshots after a failure (NaN) stay NaN in every view while the others are finite; a view
    writes and reads back as a 1-D run file, and the 1-D detectors run on it."""
    ds = synthetic("rz", SIZES["rz"], radial_state)
    for name in ("density", "pressure", "velocity_r", "velocity_z", "specific_internal_energy", "temperature"):
        ds[name].values[1] = np.nan
    ds.attrs.update(status="unstable", failure_time=0.2)
    for name, view in views.every_view(ds).items():
        assert np.all(np.isfinite(view["density"].values[0])) and np.all(np.isnan(view["density"].values[1])), name
        back = results.read(results.write(view, tmp_path / f"{name}.nc"))
        assert back.attrs["view"] == name and back.attrs["view_grid"] == "rz"
        series = metrics.time_series(back, get_scene("paper"))
        assert np.isfinite(series["shock_radius"][0]) and np.isnan(series["shock_radius"][1])


def test_columns_are_described():
    """Every column view_metrics writes has units and a long name: the 1-D ones for the angle
    average, the ray named for a ray's, the quantity for an anisotropy."""
    assert multid_metrics.describe("ray_axis_shock_radius", "rz") == (
        "length",
        "shock radius at the end time, along the axis (along z, r = 0) ray",
    )
    assert multid_metrics.describe("ray_diagonal_cavity_radius_err", "xyz")[1].endswith(
        "along the body diagonal (x = y = z) ray"
    )
    assert multid_metrics.describe("anisotropy_cavity_radius")[0] == "1"
    assert multid_metrics.describe("shock_radius_err")[0] == "1"
    cols = multid_metrics.error_columns(("shock_radius", "cavity", "noise"), "paper", "lagrangian", "xyz")
    assert "ray_plane_velocity_noise" in cols and "anisotropy_shock_radius" in cols and "mass_err" not in cols


def test_unknown_rays_and_foreign_files_are_refused():
    ds = synthetic("rz", 8, radial_state)
    with pytest.raises(views.ViewError, match="'body' is not a ray.*valid: axis, plane, diagonal"):
        views.ray(ds, "body")
    with pytest.raises(views.ViewError, match="not a multi-D run: geometry 'spherical'"):
        views.angle_average(ds.assign_attrs(geometry="spherical"))


# --- the figure -----------------------------------------------------------------------------------


@pytest.mark.parametrize("geometry", ["rz", "xyz"])
def test_multid_figure_writes_a_png(geometry, tmp_path):
    """The colour map with the rays and the profiles against a 1-D reference writes a non-empty
    PNG, for any field by name; the octant's title names its z = 0 slice."""
    ds = synthetic(geometry, 16, radial_state)
    ref = views.angle_average(ds)
    for field in ("density", "pressure", "velocity"):
        fig = plots.multid(ds, field, time=0.35, reference=ref)
        if geometry == "xyz":
            assert "z = 0" in fig.axes[0].get_title()
        out = tmp_path / f"{geometry}_{field}.png"
        plots.save(fig, out, out_pdf=False, tight=False)
        assert out.stat().st_size > 10_000 and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_multid_figure_refuses_an_unknown_field():
    ds = synthetic("rz", 8, radial_state)
    with pytest.raises(ValueError, match="unknown field 'entropy'; valid: density, .*velocity_r"):
        plots.multid(ds, "entropy")


def test_multid_figure_of_a_failed_snapshot_says_so(tmp_path):
    """A snapshot after a failure (NaN) draws a note with the verdict in place of the colour map."""
    ds = synthetic("rz", 8, radial_state)
    for name in ("density", "pressure", "velocity_r", "velocity_z", "specific_internal_energy", "temperature"):
        ds[name].values[1] = np.nan
    ds.attrs.update(status="unstable", failure_time=0.2)
    fig = plots.multid(ds, time=0.35)
    assert any("no data at t = 0.35" in t.get_text() and "unstable" in t.get_text() for t in fig.axes[0].texts)
    plots.save(fig, tmp_path / "failed.png", out_pdf=False, tight=False)
    assert (tmp_path / "failed.png").stat().st_size > 10_000


def test_the_views_import_nothing_of_the_study():
    """pictune.views is post-processing of a run file; the study reads multi-D runs through it
    (pictune.study.multid_metrics), not the other way round: no import cycle between the two."""
    from pictune import provenance

    assert not [m for m in provenance.closure("pictune.views") if m.startswith("pictune.study")]
    assert "pictune.views" in provenance.closure("pictune.study.multid_metrics")
