"""Error metrics: detectors on one profile, and their time series on a run.

Every detector works on a profile ``(x, fields)`` as returned by :func:`pictune.results.profile`,
so PIC cells, Lagrangian zones and exact solutions are measured by the same code.

Definitions (and why each threshold is what it is)
--------------------------------------------------
front radius
    The outermost x where the disturbance D = r^k |P - P_amb| (k = 1 in spherical geometry, 0 in
    planar) reaches ``front_fraction`` (default 0.1) of its maximum over the profile, located to
    sub-cell accuracy by linear interpolation. Linear spherical waves keep r (P - P_amb) = F(r - c t)
    unchanged in shape, so a fixed fraction of the peak of D travels exactly at the sound speed; a
    fixed level of |P - P_amb| would lag behind as the amplitude decays like 1/r. 10% sits well above
    PIC's noise ahead of the front (zero for the even layout, below 1% of the peak with jitter) and
    well below the peak, where the crossing would be sensitive to the pulse's shape.
    With ``front_level`` 'reference' (default 'own') a run's level is ``front_fraction`` of the
    reference's peak at the same time instead of its own (:func:`time_series`' ``front_peaks``), so
    that a run whose shock overshoots the reference's peak is not measured at a higher level: an
    overshoot growing in time otherwise moves the measured foot back and lowers the fitted speed
    (measured in docs/findings.md, "The front speed at t = 0.1").
front speed
    Least-squares slope of the front radius against time over the snapshots whose front lies inside
    [``fit_min_radius``, ``fit_max_radius``] (defaults 0.3 L and 0.85 L): after the pulse has left the
    initial hot spot and before it feels the wall.
shock radius
    The outermost x where r^k (P - P_amb) (k as for the front) reaches half of its maximum: the
    middle of the jump. The half-height crossing is the centre of a shock however many cells smear
    it, so a sharp Lagrangian shock and a diffused PIC shock are located alike, and noise much
    smaller than the jump cannot move it by more than a cell. The weight r makes the outgoing
    spherical shock the maximum (its r (P - P_amb) decays slowly) rather than a pressure spike of
    PIC's noisy centre cells, where r is small; across the few cells of a jump it shifts the
    half-height point by a negligible fraction of a cell.
cavity radius, central density, temperature and entropy
    The central region is hot and rarefied. Central density is the mean density (mass / volume) of
    the core r < ``core_radius`` (default 0.05 L: a few cells even on coarse grids, so PIC's noise
    averages out); central temperature is the mass-weighted mean T there, and central entropy the
    mass-weighted mean of the entropy function P / rho^gamma = T rho^(1 - gamma). The flow in the
    core is adiabatic (no shock passes through it), so the exact solution keeps each parcel's
    P / rho^gamma (the Lagrangian reference to 2e-5 per zone on the paper scene, 4e-4 on the
    stiffest, docs/metrics.md); PIC's transfer mixes the hot core with colder gas and lowers the
    value (measured in docs/metrics.md). The cavity radius is the first x outward from the core
    where the density rises to halfway between the central density and the ambient density.
grid-scale noise
    Inside a radius R (the study takes the reference's cavity radius, so every run of a scene is
    judged on the same region), the RMS over the points x < R of the deviation of a field from its
    binomial running mean f_s,i = (f_{i-1} + 2 f_i + f_{i+1}) / 4, taken point by point (the profile
    mirrored at x = 0: velocity odd, density even; the last point held). The deviation is
    f_i - f_s,i = -(f_{i-1} - 2 f_i + f_{i+1}) / 4: zero for a linear profile, h^2 f'' / 4 for a
    smooth one, exactly +-a for a +-a checkerboard (the filter removes the 2-cell wave completely;
    at x = 0 too for the odd velocity, while the even density's first cell is its own mirror).
    Velocity noise divides the deviation by the local sound speed sqrt(gamma T_s) (T_s the smoothed
    temperature, so that an empty PIC cell does not divide by zero), density noise by the smoothed
    density rho_s. Both are amplitudes of grid-scale disturbances in acoustic units (for a sound
    wave delta rho / rho = v / c) and are dimensionless. Why a running mean of three points and not
    a polynomial in r, nor the plain RMS of v: see docs/metrics.md (measured on the Lagrangian
    references and the default study). Fewer than three points inside R give NaN.
profile L1
    sum |f - f_ref| / sum |f_ref - f_amb| on a common uniform grid of ``grid_points`` points
    (default 400) over the domain, both profiles interpolated linearly, for density, velocity and
    pressure at the final time. f_amb is 0 (the relative L1 distance) except for a linear problem
    (a small perturbation of a uniform state, :attr:`pictune.problems.Problem.linear`), where it is
    the ambient value (pressure, density; 0 for velocity) so that the error is relative to the
    perturbation, not to the ambient state.
conservation
    (total(t_end) - total(0)) / total(0) for mass and energy.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .results import snapshots

DEFAULTS = {
    "front_fraction": 0.1,
    "fit_min_radius": 0.3,
    "fit_max_radius": 0.85,
    "core_radius": 0.05,
    "grid_points": 400,
    # Grid-scale noise above this (either field) marks a stable run as noisy; the measurements
    # behind 0.015 are in docs/metrics.md.
    "noise_threshold": 0.015,
}


def _outermost_crossing(x, y, level):
    """Outermost x where y >= level, interpolated linearly between the last point above the level
    and the next point outward. NaN if y never reaches the level."""
    above = np.nonzero(y >= level)[0]
    if above.size == 0:
        return np.nan
    i = above[-1]
    if i == x.size - 1:
        return float(x[i])
    y0, y1 = y[i], y[i + 1]
    return float(x[i] + (x[i + 1] - x[i]) * (y0 - level) / (y0 - y1))


def _disturbance(x, pressure, p_amb, geometry):
    return np.abs(np.asarray(pressure) - p_amb) * (x if geometry == "spherical" else 1.0)


def front_peak(x: ArrayLike, pressure: ArrayLike, p_amb: float, geometry: str) -> float:
    """The peak of the disturbance r^k |P - P_amb| over the profile (the front's level is a fraction of it)."""
    d = _disturbance(np.asarray(x, float), pressure, p_amb, geometry)
    return float(np.nanmax(d)) if d.size else 0.0


def front_radius(
    x: ArrayLike,
    pressure: ArrayLike,
    p_amb: float,
    geometry: str,
    fraction: float = DEFAULTS["front_fraction"],
    peak: float | None = None,
) -> float:
    """Radius of the leading disturbance front (see module docstring): where the disturbance falls
    to ``fraction`` of ``peak``, by default the profile's own peak (:func:`front_peak`)."""
    x = np.asarray(x, float)
    d = _disturbance(x, pressure, p_amb, geometry)
    if peak is None:
        peak = np.nanmax(d) if d.size else 0.0
    if not np.isfinite(peak) or peak <= 0:
        return np.nan
    return _outermost_crossing(x, d, fraction * peak)


def shock_radius(x: ArrayLike, pressure: ArrayLike, p_amb: float, geometry: str) -> float:
    """Radius of the leading shock: the outermost half-height crossing of the (r-weighted) overpressure."""
    x = np.asarray(x, float)
    d = (np.asarray(pressure) - p_amb) * (x if geometry == "spherical" else 1.0)
    peak = np.nanmax(d) if d.size else 0.0
    if not np.isfinite(peak) or peak <= 0:
        return np.nan
    return _outermost_crossing(x, d, 0.5 * peak)


def _core(x, geometry, core_radius):
    """Cell edges around positions x (midpoints) and the volume weights of the part inside the core."""
    x = np.asarray(x, float)
    edges = np.concatenate([[0.0], 0.5 * (x[1:] + x[:-1]), [x[-1] + 0.5 * (x[-1] - x[-2])]])
    lo, hi = edges[:-1], np.minimum(edges[1:], core_radius)
    if geometry == "spherical":
        w = np.clip(hi**3 - lo**3, 0.0, None)
    else:
        w = np.clip(hi - lo, 0.0, None)
    return w


def cavity(
    x: ArrayLike,
    density: ArrayLike,
    temperature: ArrayLike,
    rho_amb: float,
    geometry: str,
    core_radius: float = DEFAULTS["core_radius"],
) -> dict:
    """Cavity radius, central density and central temperature (see module docstring).

    Returns
    -------
    dict with ``cavity_radius``, ``central_density``, ``central_temperature`` (NaN if undefined).
    """
    x, rho, temp = (np.asarray(a, float) for a in (x, density, temperature))
    w = _core(x, geometry, core_radius)
    mass = w * rho
    if w.sum() <= 0 or mass.sum() <= 0:
        return {"cavity_radius": np.nan, "central_density": np.nan, "central_temperature": np.nan}
    rho_c = float(mass.sum() / w.sum())
    t_c = float((mass * temp).sum() / mass.sum())
    level = 0.5 * (rho_c + rho_amb)
    outside = np.nonzero((x > core_radius) & (rho >= level))[0]
    if rho_c >= rho_amb or outside.size == 0:
        r_c = np.nan
    else:
        # The rise to the level: from the last point below it (before the first point beyond the
        # core at or above it) to the next. That is usually just outside the core; when the density
        # has already risen inside the core, the cavity is smaller than the core and this finds it.
        below = np.nonzero(rho[: outside[0]] < level)[0]
        if below.size == 0:
            r_c = np.nan
        else:
            j = below[-1]
            r_c = float(x[j] + (x[j + 1] - x[j]) * (level - rho[j]) / (rho[j + 1] - rho[j]))
    return {"cavity_radius": r_c, "central_density": rho_c, "central_temperature": t_c}


def central_entropy(
    x: ArrayLike,
    density: ArrayLike,
    temperature: ArrayLike,
    geometry: str,
    gamma: float,
    core_radius: float = DEFAULTS["core_radius"],
) -> float:
    """Mass-weighted mean of the entropy function P / rho^gamma = T rho^(1 - gamma) over the core
    r < ``core_radius`` (the core of :func:`cavity`); NaN if the core holds no mass."""
    x, rho, temp = (np.asarray(a, float) for a in (x, density, temperature))
    mass = _core(x, geometry, core_radius) * rho
    full = mass > 0  # an empty cell has no entropy and no weight
    if not full.any():
        return np.nan
    s = temp[full] * rho[full] ** (1.0 - gamma)
    return float((mass[full] * s).sum() / mass[full].sum())


def _binomial(f, parity):
    """(f_{i-1} + 2 f_i + f_{i+1}) / 4, with f mirrored at x = 0 (f_{-1} = parity * f_0) and the
    last point held (f_n = f_{n-1})."""
    e = np.concatenate([[parity * f[0]], f, [f[-1]]])
    return 0.25 * e[:-2] + 0.5 * e[1:-1] + 0.25 * e[2:]


def noise(
    x: ArrayLike, velocity: ArrayLike, density: ArrayLike, temperature: ArrayLike, gamma: float, radius: float
) -> dict:
    """Grid-scale noise of velocity and density at the points x < ``radius`` (see module docstring).

    Returns
    -------
    dict with ``velocity_noise`` (RMS of (v - v_s) / sqrt(gamma T_s)) and ``density_noise`` (RMS of
    (rho - rho_s) / rho_s), NaN if fewer than three points lie inside ``radius`` or the smoothed
    profile has no sound speed or density there (three empty cells in a row).
    """
    x, v, rho, temp = (np.asarray(a, float) for a in (x, velocity, density, temperature))
    nan = {"velocity_noise": np.nan, "density_noise": np.nan}
    if radius is None or not np.isfinite(radius) or x.size < 3:
        return nan
    inside = x < radius
    if inside.sum() < 3:
        return nan
    rho_s, temp_s = _binomial(rho, 1.0)[inside], _binomial(temp, 1.0)[inside]
    if np.any(rho_s <= 0) or np.any(temp_s <= 0):
        return nan
    dv = (v - _binomial(v, -1.0))[inside] / np.sqrt(gamma * temp_s)
    drho = rho[inside] / rho_s - 1.0
    return {
        "velocity_noise": float(np.sqrt(np.mean(dv**2))),
        "density_noise": float(np.sqrt(np.mean(drho**2))),
    }


def is_noisy(velocity_noise: float, density_noise: float, threshold: float = DEFAULTS["noise_threshold"]):
    """True if either noise exceeds ``threshold``, False if neither does, NaN if one is undefined."""
    if not (np.isfinite(velocity_noise) and np.isfinite(density_noise)):
        return np.nan
    return bool(max(velocity_noise, density_noise) > threshold)


def front_speed(
    times: ArrayLike,
    radii: ArrayLike,
    length: float,
    fit_min: float = DEFAULTS["fit_min_radius"],
    fit_max: float = DEFAULTS["fit_max_radius"],
) -> float:
    """Least-squares speed of the front over the snapshots whose front lies in [fit_min, fit_max] L."""
    t, r = np.asarray(times, float), np.asarray(radii, float)
    ok = np.isfinite(r) & (r >= fit_min * length) & (r <= fit_max * length)
    if ok.sum() < 3:
        return np.nan
    return float(np.polyfit(t[ok], r[ok], 1)[0])


def l1_error(
    x: ArrayLike,
    f: ArrayLike,
    x_ref: ArrayLike,
    f_ref: ArrayLike,
    length: float,
    points: int = DEFAULTS["grid_points"],
    ambient: float = 0.0,
) -> float:
    """L1 distance sum|f - f_ref| / sum|f_ref - ambient| on a uniform grid of the domain: relative
    to the reference (``ambient`` 0), or to its perturbation of an ambient state (NaN if the
    reference does not differ from ``ambient``)."""
    grid = (np.arange(points) + 0.5) * (length / points)
    a = np.interp(grid, x, f)
    b = np.interp(grid, x_ref, f_ref)
    norm = np.abs(b - ambient).sum()
    return float(np.abs(a - b).sum() / norm) if norm > 0 else np.nan


def front_levels(options, times, ref_times, ref_peaks):
    """The peaks :func:`time_series` places a run's front by at its snapshot ``times``: None (each
    snapshot's own) unless ``options`` say ``front_level: reference``, then the reference's peaks
    ``ref_peaks`` at its times ``ref_times``, interpolated (NaN outside them). ``front_level`` is
    absent unless a config sets it: its default 'own' is not filled in, so that a scene without it
    keeps its fingerprint (pictune.study.model.ScenePlan.fingerprint)."""
    if (options or {}).get("front_level", "own") != "reference":
        return None
    return np.interp(times, ref_times, ref_peaks, left=np.nan, right=np.nan)


def time_series(ds, scene, options=None, front_peaks=None) -> dict:
    """Front, shock and cavity radii (and central density, temperature and entropy, and the
    front's peak, :func:`front_peak`) at every snapshot of a run.

    ``front_peaks`` (an array over ``ds.time``): the peaks whose ``front_fraction`` places the
    front at each snapshot (the reference's, for ``front_level`` 'reference'); by default each
    snapshot's own.

    Returns a dict of arrays over ``ds.time``; snapshots after a failure give NaN.
    """
    opt = {**DEFAULTS, **(options or {})}
    p_amb, rho_amb = scene.ambient["pressure"], scene.ambient["density"]
    keys = (
        "front_radius",
        "shock_radius",
        "cavity_radius",
        "central_density",
        "central_temperature",
        "central_entropy",
        "front_peak",
    )
    out = {k: np.full(ds.sizes["time"], np.nan) for k in keys}
    at = snapshots(ds)
    for j, t in enumerate(ds["time"].values):
        x, f = at(float(t))
        if not np.all(np.isfinite(f["pressure"])):
            continue
        out["front_peak"][j] = front_peak(x, f["pressure"], p_amb, scene.geometry)
        level = None if front_peaks is None else front_peaks[j]
        out["front_radius"][j] = front_radius(x, f["pressure"], p_amb, scene.geometry, opt["front_fraction"], level)
        out["shock_radius"][j] = shock_radius(x, f["pressure"], p_amb, scene.geometry)
        core = opt["core_radius"] * scene.length
        cav = cavity(x, f["density"], f["temperature"], rho_amb, scene.geometry, core)
        for k, v in cav.items():
            out[k][j] = v
        out["central_entropy"][j] = central_entropy(
            x, f["density"], f["temperature"], scene.geometry, scene.gamma, core
        )
    return out
