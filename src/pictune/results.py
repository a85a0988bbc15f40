"""One result format for both solvers, written atomically to netCDF4.

A run is an ``xarray.Dataset`` with dims ``time`` (the scene's snapshot times) and ``r``:

- PIC: ``r`` is the fixed cell centre.
- Lagrangian: ``r`` is the zone's Lagrangian label, its centre at t = 0; the variable
  ``position(time, r)`` holds the zone centre at each snapshot. Data stay on the moving mesh (no
  interpolation, so shocks keep their sharpness); :func:`profile` returns (x, fields) for either.

Variables: ``density``, ``velocity``, ``pressure``, ``specific_internal_energy``, ``temperature``
(time, r); ``total_mass``, ``total_energy`` and ``time_actual`` (time); every variable has
``units`` and ``long_name`` following CF (:mod:`pictune.cf`: ``units`` is ``"1"``, the problems
being nondimensional, and ``scene_units`` gives the quantity's dimension in the scene's units, e.g.
``"mass / length^3"``). Snapshots after a failure are NaN. Attributes hold ``Conventions``,
``title``, ``history``, the scene, the method, every resolved parameter, the package version, git
commit and ``code_hash`` (of the solver sources, :func:`pictune.provenance.solver_hash`),
``wall_seconds``, ``steps``, ``particles``, ``status``, ``failure_time`` and ``failure_reason``;
PIC runs also ``cells``, ``particles_final`` (after resampling), ``particles_per_cell_min`` (fewest
particles in a cell that holds mass at the end: the rarefied cavity's count), ``splits`` and
``merges`` (by resampling) and ``energy_drift`` (the largest change of the total energy, relative);
with the entropy carrier ``shock_heat`` and ``shock_cell_steps`` (the internal energy its shock
switch added, and the flagged cells summed over the steps). Multi-D runs (:mod:`pictune.multid`)
hold their fields on (time, z, r) or (time, x, y, z) and also ``geometry`` (the grid, ``rz`` or
``xyz``) and ``symmetry`` (the scene's own 1-D geometry, of which its initial state is a function).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from . import __version__, cf
from .atomic import atomic_write
from .provenance import git_commit, solver_hash

FIELDS = {
    "density": ("mass / length^3", "density"),
    "velocity": ("length / time", "radial velocity"),
    "pressure": ("mass / (length time^2)", "pressure"),
    "specific_internal_energy": ("length^2 / time^2", "specific internal energy"),
    "temperature": ("length^2 / time^2", "temperature T = P / rho"),
}


class ResultError(OSError):
    """A result file that cannot be read or is not a complete pictune result."""


def _attr(value):
    """netCDF attributes hold numbers and strings only."""
    if isinstance(value, bool):
        return int(value)
    if value is None:
        return ""
    return value


def make_dataset(*, times, time_actual, r, fields, total_mass, total_energy, position=None, attrs) -> xr.Dataset:
    """Assemble a run's Dataset. ``fields`` maps each name of :data:`FIELDS` to a (time, r) array."""
    data = {}
    for name, (units, long_name) in FIELDS.items():
        data[name] = (("time", "r"), fields[name], cf.attrs(units, long_name))
    data["total_mass"] = ("time", total_mass, cf.attrs("mass", "total mass"))
    energy = cf.attrs("mass length^2 / time^2", "total energy (kinetic + internal)")
    data["total_energy"] = ("time", total_energy, energy)
    data["time_actual"] = ("time", time_actual, cf.attrs("time", "time the snapshot was taken (nearest step)"))
    if position is not None:
        data["position"] = (("time", "r"), position, cf.attrs("length", "zone centre position"))
    coords = {
        "time": ("time", np.asarray(times, float), cf.attrs("time", "snapshot time")),
        "r": ("r", np.asarray(r, float), cf.attrs("length", "cell centre (PIC) or initial zone centre (Lagrangian)")),
    }
    full = _provenance(attrs)
    full.update(attrs)
    return xr.Dataset(data, coords=coords, attrs={k: _attr(v) for k, v in full.items()})


def _provenance(attrs) -> dict:
    """The attributes every run file starts with: conventions, title, history and provenance."""
    commit = git_commit()
    return {
        "Conventions": cf.CONVENTIONS,
        "title": f"pictune {attrs.get('method', '')} run of scene {attrs.get('scene', '')}",
        "history": f"written by pictune {__version__} (git commit {commit or 'unknown'})",
        "package_version": __version__,
        "git_commit": commit,
        "code_hash": solver_hash(),
    }


def field_names(ds: xr.Dataset) -> tuple:
    """The fields a run file holds: :data:`FIELDS` in 1-D; on a multi-D grid (attribute ``grid``
    'rz' or 'xyz') the velocity is one field per axis, ``velocity_<axis>``."""
    grid = ds.attrs.get("grid", "1d")
    if grid in ("", "1d"):
        return tuple(FIELDS)
    axes = [d for d in ds["density"].dims if d != "time"] if "density" in ds else []
    return tuple(f for f in FIELDS if f != "velocity") + tuple(f"velocity_{a}" for a in axes)


def make_dataset_multid(*, times, time_actual, axes, centres, cell_volume, fields, total_mass, total_energy,
                        attrs) -> xr.Dataset:  # fmt: skip
    """Assemble a multi-D run's Dataset (:mod:`pictune.multid`): the fields on (time, *axes) (axes
    (z, r) on the (r, z) grid, (x, y, z) in the octant; the same cell centres on every axis),
    ``velocity_<axis>`` for each axis instead of ``velocity``, and ``cell_volume`` on the axes: the
    effective volume that turns a cell's mass into its density (mass = density * cell_volume)."""
    dims = ("time", *axes)
    data = {}
    for name, (units, long_name) in FIELDS.items():
        if name != "velocity":
            data[name] = (dims, fields[name], cf.attrs(units, long_name))
    for axis in axes:
        velocity = cf.attrs("length / time", f"velocity along {axis}")
        data[f"velocity_{axis}"] = (dims, fields[f"velocity_{axis}"], velocity)
    data["cell_volume"] = (tuple(axes), cell_volume, cf.attrs("length^3", "effective cell volume (mass / density)"))
    data["total_mass"] = ("time", total_mass, cf.attrs("mass", "total mass"))
    energy = cf.attrs("mass length^2 / time^2", "total energy (kinetic + internal)")
    data["total_energy"] = ("time", total_energy, energy)
    data["time_actual"] = ("time", time_actual, cf.attrs("time", "time the snapshot was taken (nearest step)"))
    coords = {"time": ("time", np.asarray(times, float), cf.attrs("time", "snapshot time"))}
    for axis in axes:
        coords[axis] = (axis, np.asarray(centres, float), cf.attrs("length", f"cell centre along {axis}"))
    full = _provenance(attrs) | dict(attrs)
    return xr.Dataset(data, coords=coords, attrs={k: _attr(v) for k, v in full.items()})


def write(ds: xr.Dataset, path) -> Path:
    """Write ``ds`` to ``path`` atomically (:func:`pictune.atomic.atomic_write`): a crash at any
    point leaves either the old file or the new one, never a half-written file.

    A 1-D run file is written uncompressed, a multi-D one (attribute ``grid`` 'rz' or 'xyz') with
    zlib at level 1 and the shuffle filter. A study writes a 1-D file for each of its hundreds to
    thousands of runs, and zlib was most of that write's time for a fifth to a third less disk: by xarray, the
    paper scene's file of 36 snapshots of 200 cells took 20 ms at level 1 against 12 ms
    uncompressed (249 against 311 kB), of 1600 cells 49 to 65 ms against 9.8 ms (1.49 against 2.34
    MB; the median of 15 writes of each, 25 December). A multi-D file is one of a few, of tens of
    megabytes, after a solve of seconds to minutes.
    """
    compress = ds.attrs.get("grid", "1d") not in ("", "1d")
    try:
        return atomic_write(path, lambda tmp: _write_netcdf(ds, tmp, compress))
    except FileNotFoundError as exc:
        raise ResultError(str(exc)) from None


def _write_netcdf(ds: xr.Dataset, path, compress: bool) -> None:
    """``ds`` as a netCDF-4 file, by the netCDF4 library directly: what ``Dataset.to_netcdf`` writes
    for a run's dataset of float variables (the data variables with a NaN ``_FillValue``, the
    coordinates with none, CF 2.5.1), read back identical by :func:`read` (tests/test_results.py).
    Every variable is defined before any is written: a definition after a write takes the file back
    into define mode, and leaving it writes the file's metadata again (0.4 ms a variable). A small
    run file (36 snapshots of 200 cells, 11 variables, 54 attributes) took 5.8 ms so against 12 ms
    by xarray, uncompressed both (median of 40 writes, 25 December)."""
    import netCDF4

    with netCDF4.Dataset(path, "w", format="NETCDF4") as nc:
        for dim, size in ds.sizes.items():
            nc.createDimension(dim, size)
        data = []
        for name, var in (*ds.coords.items(), *ds.data_vars.items()):
            values = np.asarray(var.values)
            if values.dtype.kind != "f":
                raise TypeError(f"run file variable {name!r} has dtype {values.dtype}; run files hold floats only")
            options = {"fill_value": False} if name in ds.coords else {"fill_value": np.nan}
            if compress and name not in ds.coords:
                options |= {"zlib": True, "complevel": 1, "shuffle": True}
            out = nc.createVariable(name, values.dtype, var.dims, **options)
            out.setncatts(var.attrs)
            data.append((out, values))
        nc.setncatts(ds.attrs)
        for out, values in data:
            out[...] = values


def read(path) -> xr.Dataset:
    """Read a result file fully into memory; a missing, truncated or foreign file raises ResultError
    naming the file."""
    path = Path(path)
    try:
        with xr.open_dataset(path, engine="netcdf4") as ds:
            ds = ds.load()
    except FileNotFoundError:
        raise ResultError(f"result file {path} does not exist") from None
    except Exception as exc:  # netCDF4 raises OSError/RuntimeError/ValueError for damaged files
        raise ResultError(f"result file {path} is unreadable or truncated ({exc})") from None
    missing = [v for v in (*field_names(ds), "total_mass", "total_energy") if v not in ds]
    if missing or "status" not in ds.attrs:
        raise ResultError(f"result file {path} is not a complete pictune result (missing {missing or 'status'})")
    return ds


def profile(ds: xr.Dataset, time: float) -> tuple[np.ndarray, dict]:
    """Positions and fields of the snapshot nearest to ``time``.

    Returns
    -------
    x : (n,) array
        Cell centres (PIC) or the zones' current centres (Lagrangian), ascending.
    fields : dict of (n,) arrays, keyed by the names of :data:`FIELDS`.
    """
    return snapshots(ds)(time)


def snapshots(ds: xr.Dataset):
    """:func:`profile` of every time of ``ds`` with its arrays taken out of the dataset once: a
    function of the time, for code that reads many snapshots (a run's metrics over time: taking
    each field out of the dataset again for each snapshot was most of their cost)."""
    times = ds["time"].values
    positions = ds["position"].values if "position" in ds else None
    r = ds["r"].values if positions is None else None
    fields = {name: ds[name].values for name in FIELDS}

    def at(time: float) -> tuple[np.ndarray, dict]:
        d = np.abs(times - time)
        j = int(np.flatnonzero(d == d.min())[-1])  # the nearest snapshot, the later on a tie (as Dataset.sel)
        return (positions[j] if positions is not None else r), {name: a[j] for name, a in fields.items()}

    return at
