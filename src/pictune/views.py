"""One-dimensional views of a multi-D run, so that the 1-D metrics judge it unchanged.

A multi-D run file (:mod:`pictune.multid`) holds its fields on ``(time, z, r)`` (geometry ``rz``) or
``(time, x, y, z)`` (geometry ``xyz``), with the scene's own 1-D geometry as ``symmetry``. Each view
here is a 1-D run Dataset in the format of :func:`pictune.results.make_dataset` (dims time, r), so
every detector of :mod:`pictune.metrics` and the study's evaluation (:mod:`pictune.study.evaluate`)
apply as they stand (the study reads a multi-D run through them: :mod:`pictune.study.multid_metrics`;
this module imports nothing of the study). A view's attributes are the run's, with ``geometry`` set to the symmetry,
``grid`` to ``"1d"`` (what a 1-D file says; the run's grid is kept as ``view_grid``) and ``view``
naming the view: ``angle_average`` or ``ray_<name>``. ``total_mass`` and ``total_energy`` are the
run's own, over its whole domain.

Angle average (:func:`angle_average`)
    Shells of width h in R = |position| from 0 to ``length``, at the 1-D grid's cell centres
    (k + 1/2) h. Each cell gives each shell the share of its volume that lies in it, so a shell's
    density is sum(mass share) / sum(volume share), its radial velocity u . R_hat (at the cell
    centre) and specific internal energy are mass-weighted, and pressure and temperature follow by
    the gas law (:mod:`pictune.gas`): P = (gamma - 1) rho eps is then the volume-weighted mean of
    the cells' pressures. The shares are the exact overlap of the cell with the shell (the cell's
    value taken as uniform over the cell), not the cell binned by its centre. With the overlap the
    weighted mean radius of a shell's cells lies above the shell's centre by (5/24) h^2 / R on the
    (r, z) grid and h^2 / (4 R) in the octant (to leading order, derived and measured in
    tests/test_views.py), so a field of R alone comes back to O(h^2 (|f'| / R + |f''|)). Binned by
    centre, the offset does not fall with R (measured at h = 1/40 on the (r, z) grid: up to
    2.3 h^2 / R, against 0.20 with the overlap): an error of first order in h that moves a detected
    front. The overlap is closed-form on the (r, z) grid; in the octant the (y, z) face's area
    inside a circle is closed-form and its integral over x is 8-point Gauss-Legendre on each piece
    between the points where the circle passes a corner of the face (the integrand's kinks), which
    gives the shells' volumes to 9e-12. The octant's shares take 3.4 to 3.7 s at h = 1/50
    (measured on this machine's 2 cores at a load of 3), once per grid (:func:`shell_shares` is
    cached). What lies beyond R = length (the corners of the square or cube outside the inscribed
    quarter disc or ball) belongs to no shell: a 1-D view ends at the domain's radius, as the 1-D
    runs do. The average smooths grid-scale noise over a shell's cells, so its noise metric
    measures what is left of the noise after that; a ray's measures the cells' own.
Rays (:func:`ray`, :data:`RAYS`)
    The fields along a ray from the origin, sampled at the same R, by multilinear interpolation of
    the cell values (density, pressure, velocity components) between cell centres; temperature and
    specific internal energy from those by the gas law, velocity the component along the ray. Below
    the first cell centre the grid is reflected at each mirror plane (and the axis): density and
    pressure even, the velocity component normal to the plane odd. Interpolating point values of a
    smooth f errs by at most (h^2 / 8) sum_i max |d^2 f / dx_i^2|.
Planar symmetry
    A planar state varies along one axis (z on the (r, z) grid, x in the octant): its angle average
    is the average over each layer of cells across that axis (exactly the profile, if the state is
    planar), and its only ray is ``axis``, the axis itself. Other rays would cross the layers
    obliquely and stretch the profile, so they are refused, and planar runs have no anisotropy.
Anisotropy (:func:`anisotropy`)
    (max - min) / mean over the rays of a radius (shock, cavity): the grid's imprint.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import xarray as xr

from . import gas
from .grid import AXES
from .results import make_dataset

# The axis a planar state varies along (each geometry's spatial dims, in the run file's order:
# pictune.grid.AXES).
PLANAR_AXIS = {"rz": "z", "xyz": "x"}

_S2, _S3 = 1.0 / np.sqrt(2.0), 1.0 / np.sqrt(3.0)
# Each ray's unit direction, its components in the order of AXES[geometry].
RAYS = {
    "rz": {"axis": (1.0, 0.0), "plane": (0.0, 1.0), "diagonal": (_S2, _S2)},
    "xyz": {"axis": (1.0, 0.0, 0.0), "plane": (_S2, _S2, 0.0), "diagonal": (_S3, _S3, _S3)},
}
RAY_LABELS = {
    "rz": {"axis": "axis (along z, r = 0)", "plane": "mirror plane (along r, z = 0)", "diagonal": "diagonal r = z"},
    "xyz": {
        "axis": "axis (along x)",
        "plane": "face diagonal (x = y, z = 0)",
        "diagonal": "body diagonal (x = y = z)",
    },
}


class ViewError(ValueError):
    """A dataset that is not a multi-D run, or a ray or field it does not have."""


@dataclasses.dataclass(frozen=True)
class Grid:
    geometry: str
    symmetry: str
    dims: tuple
    h: float
    length: float
    n: int

    @property
    def centres(self) -> np.ndarray:
        return (np.arange(self.n) + 0.5) * self.h


def grid(ds: xr.Dataset) -> Grid:
    """The multi-D run's uniform grid, checked against its coordinates."""
    geometry = ds.attrs.get("geometry")
    if geometry not in AXES:
        raise ViewError(f"not a multi-D run: geometry {geometry!r}; valid: {', '.join(AXES)}")
    symmetry = ds.attrs.get("symmetry")
    if symmetry not in ("spherical", "planar"):
        raise ViewError(f"multi-D run with symmetry {symmetry!r}; valid: spherical, planar")
    dims = AXES[geometry]
    if ds["density"].dims != ("time", *dims):
        raise ViewError(f"geometry {geometry!r} stores its fields on {('time', *dims)}, not {ds['density'].dims}")
    h, length = float(ds.attrs["h"]), float(ds.attrs["length"])
    n = int(round(length / h))
    out = Grid(geometry, symmetry, dims, h, length, n)
    for d in dims:
        c = ds[d].values
        if c.shape != (n,) or not np.allclose(c, out.centres, rtol=0.0, atol=1e-9 * length):
            raise ViewError(f"coordinate {d} is not the cell centres of a uniform grid of h = {h:g} on [0, {length:g}]")
    return out


def ray_names(ds: xr.Dataset) -> tuple:
    """The rays of a run: every ray of its geometry, only ``axis`` for a planar state."""
    g = grid(ds)
    return ("axis",) if g.symmetry == "planar" else tuple(RAYS[g.geometry])


# --- the overlap of cells and shells ---------------------------------------------------------------

_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(8)


def _inside_rz(r0, r1, z0, z1, radius):
    """Volume (element 2 pi r dr dz) of the ring cell [r0, r1] x [z0, z1] inside R < ``radius``:
    pi * integral over z of clip(radius^2 - z^2, r0^2, r1^2) - r0^2."""
    a, b, rr = r0 * r0, r1 * r1, radius * radius
    za = np.clip(np.sqrt(np.maximum(rr - b, 0.0)), z0, z1)  # below za the cell's whole width is inside
    zb = np.clip(np.sqrt(np.maximum(rr - a, 0.0)), z0, z1)  # above zb none of it
    return np.pi * ((b - a) * (za - z0) + (rr - a) * (zb - za) - (zb**3 - za**3) / 3.0)


def _disc_area(rho, y0, y1, z0, z1):
    """Area of the rectangle [y0, y1] x [z0, z1] (y0, z0 >= 0) inside the disc of radius ``rho``."""
    rr = rho * rho
    ya = np.clip(np.sqrt(np.maximum(rr - z1 * z1, 0.0)), y0, y1)  # below ya the whole height is inside
    yb = np.clip(np.sqrt(np.maximum(rr - z0 * z0, 0.0)), y0, y1)  # above yb none of it
    ratio = lambda y: np.divide(y, rho, out=np.zeros_like(rho), where=rho > 0)  # noqa: E731
    prim = lambda y: 0.5 * (y * np.sqrt(np.maximum(rr - y * y, 0.0)) + rr * np.arcsin(np.clip(ratio(y), 0.0, 1.0)))  # noqa: E731
    return (z1 - z0) * (ya - y0) + prim(yb) - prim(ya) - z0 * (yb - ya)


def _inside_xyz(x0, x1, y0, y1, z0, z1, radius):
    """Volume of the box inside R < ``radius``: the (y, z) face's area inside the circle of radius
    sqrt(radius^2 - x^2), integrated over x by 8-point Gauss-Legendre on each piece between the x
    where the circle passes a corner of the face (the integrand's kinks)."""
    rr = radius * radius
    corners = np.stack([y0 * y0 + z0 * z0, y0 * y0 + z1 * z1, y1 * y1 + z0 * z0, y1 * y1 + z1 * z1], axis=-1)
    breaks = np.sort(np.clip(np.sqrt(np.maximum(rr[..., None] - corners, 0.0)), x0[..., None], x1[..., None]), -1)
    knots = np.concatenate([x0[..., None], breaks, x1[..., None]], axis=-1)
    lo, hi = knots[..., :-1, None], knots[..., 1:, None]
    x = 0.5 * (lo + hi) + 0.5 * (hi - lo) * _GAUSS_X
    ex = lambda a: a[..., None, None]  # noqa: E731
    rho = np.sqrt(np.maximum(ex(rr) - x * x, 0.0))
    area = _disc_area(rho, ex(y0), ex(y1), ex(z0), ex(z1))
    return (0.5 * (hi - lo)[..., 0] * (area * _GAUSS_W).sum(-1)).sum(-1)


@functools.lru_cache(maxsize=4)
def shell_shares(geometry: str, n: int, h: float) -> tuple:
    """Which shells each cell of the grid overlaps, and by what share of its volume.

    Returns
    -------
    shell, cell : int arrays
        The shell index (0 to n - 1) and the flat cell index (C order of the stored fields) of each
        overlap; a cell overlaps at most three shells (its radial extent is at most sqrt(3) h).
    share : float array
        The overlap's volume over the cell's volume. A cell's shares sum to 1 unless part of it lies
        beyond R = n h (that part is in no shell).
    """
    edges = np.arange(n + 1) * h
    lo = [a.ravel() for a in np.meshgrid(*[edges[:-1]] * len(AXES[geometry]), indexing="ij")]
    hi = [a + h for a in lo]
    near, far = (np.sqrt(sum(a * a for a in corner)) for corner in (lo, hi))
    first = np.floor(near / h + 1e-9).astype(np.int64)  # the innermost shell the cell reaches
    if geometry == "rz":  # stored (z, r)
        volume = np.pi * (hi[1] ** 2 - lo[1] ** 2) * h
        part = lambda c, radius: _inside_rz(lo[1][c], hi[1][c], lo[0][c], hi[0][c], radius)  # noqa: E731
    else:
        volume = np.full(near.size, h**3)
        part = lambda c, radius: _inside_xyz(*(a[c] for pair in zip(lo, hi) for a in pair), radius)  # noqa: E731

    def inside(radius):
        """each cell's volume inside R < radius (a radius per cell), computed where the sphere cuts it"""
        out = np.where(radius >= far, volume, 0.0)
        cut = np.flatnonzero((radius > near) & (radius < far))
        for i in range(0, cut.size, 20_000):  # in chunks: the octant's quadrature holds 40 points a cell
            c = cut[i : i + 20_000]
            out[c] = part(c, radius[c])
        return out

    v1, v2 = inside((first + 1) * h), inside((first + 2) * h)
    shares = np.stack([v1, v2 - v1, volume - v2]) / volume
    cell = np.broadcast_to(np.arange(near.size), shares.shape)
    shell = first + np.arange(3)[:, None]
    keep = (shell < n) & (shares != 0.0)
    return shell[keep], cell[keep], shares[keep]


# --- views -------------------------------------------------------------------------------------------


def _view(ds, g: Grid, name, density, velocity, pressure, energy=None) -> xr.Dataset:
    """A 1-D run Dataset from (time, R) arrays; energy from the gas law unless given."""
    temperature = gas.temperature(density, pressure)
    gamma = float(ds.attrs["gamma"])
    if energy is None:
        energy = temperature / (gamma - 1.0)
    attrs = dict(ds.attrs) | {"geometry": g.symmetry, "grid": "1d", "view_grid": g.geometry, "view": name}
    fields = {
        "density": density,
        "velocity": velocity,
        "pressure": pressure,
        "specific_internal_energy": energy,
        "temperature": temperature,
    }
    return make_dataset(
        times=ds["time"].values,
        time_actual=ds["time_actual"].values,
        r=g.centres,
        fields=fields,
        total_mass=ds["total_mass"].values,
        total_energy=ds["total_energy"].values,
        attrs=attrs,
    )


def radial_velocity(ds: xr.Dataset) -> np.ndarray:
    """u . R_hat at every cell centre, (time, *dims); for a planar state the component along its
    axis."""
    g = grid(ds)
    if g.symmetry == "planar":
        return ds[f"velocity_{PLANAR_AXIS[g.geometry]}"].values
    pos = np.meshgrid(*[g.centres] * len(g.dims), indexing="ij")
    radius = np.sqrt(sum(p * p for p in pos))
    return sum(ds[f"velocity_{d}"].values * (p / radius) for d, p in zip(g.dims, pos))


def angle_average(ds: xr.Dataset) -> xr.Dataset:
    """The volume-weighted angle average on shells of width h (see the module docstring).

    A shell with no mass (vacuum) has velocity and specific internal energy 0, as
    :func:`pictune.gas.temperature` gives vacuum T = 0; NaN snapshots (after a failure) stay NaN.
    """
    g = grid(ds)
    nt = ds.sizes["time"]
    if g.symmetry == "planar":
        layer = np.meshgrid(*[np.arange(g.n)] * len(g.dims), indexing="ij")[g.dims.index(PLANAR_AXIS[g.geometry])]
        shell, share = layer.ravel(), np.ones(layer.size)
        cell = np.arange(layer.size)
    else:
        shell, cell, share = shell_shares(g.geometry, g.n, g.h)
    volume = ds["cell_volume"].values.ravel()[cell] * share
    index = (np.arange(nt)[:, None] * g.n + shell).ravel()

    def total(a):
        """sum over each shell of a per-cell (time, cells) quantity times the volume share"""
        return np.bincount(index, (a.reshape(nt, -1)[:, cell] * volume).ravel(), nt * g.n).reshape(nt, g.n)

    rho = ds["density"].values
    mass = total(rho)
    density = mass / np.bincount(shell, volume, g.n)
    with np.errstate(invalid="ignore", divide="ignore"):
        per_mass = lambda a: np.where(mass == 0.0, 0.0, total(rho * a) / mass)  # noqa: E731
        velocity = per_mass(radial_velocity(ds))
        energy = per_mass(ds["specific_internal_energy"].values)
    pressure = gas.pressure(density, energy, float(ds.attrs["gamma"]))
    return _view(ds, g, "angle_average", density, velocity, pressure, energy)


def ray(ds: xr.Dataset, name: str) -> xr.Dataset:
    """The fields along ray ``name`` (:data:`RAYS`), at R = (k + 1/2) h up to ``length`` (see the
    module docstring)."""
    g = grid(ds)
    valid = ray_names(ds)
    if name not in valid:
        raise ViewError(
            f"ray {name!r} is not a ray of a {g.symmetry} state on grid {g.geometry!r}; valid: {', '.join(valid)}"
        )
    direction = np.asarray(RAYS[g.geometry][name])
    radius = g.centres
    # Index into the grid padded with one mirror cell below each axis: padded cell j is centred at
    # (j - 1/2) h, so the point p lies between j0 and j0 + 1 with weight w on j0 + 1.
    s = np.outer(radius, direction) / g.h + 0.5
    j0 = np.clip(np.floor(s).astype(np.int64), 0, g.n - 1)
    w = np.clip(s - j0, 0.0, 1.0)

    def sample(values, odd_axis=None):
        """multilinear interpolation along the ray of (time, *dims) cell values"""
        for axis in range(len(g.dims)):
            sign = -1.0 if axis == odd_axis else 1.0
            ghost = sign * np.take(values, [0], axis=axis + 1)
            values = np.concatenate([ghost, values], axis=axis + 1)
        out = 0.0
        for corner in np.ndindex(*[2] * len(g.dims)):
            weight = np.prod([w[:, a] if c else 1.0 - w[:, a] for a, c in enumerate(corner)], axis=0)
            out = out + weight * values[(slice(None), *(j0[:, a] + c for a, c in enumerate(corner)))]
        return out

    density = sample(ds["density"].values)
    pressure = sample(ds["pressure"].values)
    velocity = sum(
        direction[a] * sample(ds[f"velocity_{d}"].values, odd_axis=a) for a, d in enumerate(g.dims) if direction[a]
    )
    return _view(ds, g, f"ray_{name}", density, velocity, pressure)


def every_view(ds: xr.Dataset) -> dict:
    """{view name: 1-D Dataset}: the angle average, then each ray of :func:`ray_names`."""
    return {"angle_average": angle_average(ds)} | {f"ray_{r}": ray(ds, r) for r in ray_names(ds)}


# --- metrics -----------------------------------------------------------------------------------------


def anisotropy(values) -> float:
    """(max - min) / mean of a radius over the rays (a sequence or a dict of ray: value).

    NaN if any ray's value is NaN (its detector found no shock or cavity there): the missing ray
    may be the extreme one, so the spread of the others is no bound on the imprint. NaN also for
    fewer than two rays (one ray measures no imprint) and for a mean that is not positive.
    """
    v = np.asarray(list(values.values()) if isinstance(values, dict) else list(values), float)
    if v.size < 2 or not np.all(np.isfinite(v)) or v.mean() <= 0:
        return np.nan
    return float((v.max() - v.min()) / v.mean())


__all__ = [
    "RAYS",
    "RAY_LABELS",
    "ViewError",
    "angle_average",
    "anisotropy",
    "every_view",
    "grid",
    "radial_velocity",
    "ray",
    "ray_names",
    "shell_shares",
]
