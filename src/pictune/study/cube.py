"""The metrics table as an xarray cube: ``results/{scene}/metrics.nc``.

Dimensions ``variant``, ``h``, the sweep's step axis (``sigma`` or ``tau``, whichever the config
gives; the other is a coordinate over (h, axis)) and ``ppc``. Every metric is a variable with
``long_name`` and, unless it is a string, ``units`` (from :data:`pictune.study.columns.COLUMNS`, as
CF has them, :mod:`pictune.cf`: ``"1"`` with the scene's unit in ``scene_units``); the verdict is
the string variable ``status``; the variant's options are variables along ``variant``; the study's
provenance (scene, problem, reference, metrics, package version, git commit, solver code hash) are
attributes. A multi-D scene's cube (its attribute ``grid``: rz or xyz) also holds each ray's columns
``ray_<ray>_<column>`` and the anisotropies, described by :func:`pictune.study.multid_metrics.describe`; a 1-D
scene's has none of them. The CSV stays for spreadsheets.

On disk (:func:`write_cube`) the file follows CF: a coordinate variable is numeric, so the variants'
names are the label variable ``variant_name(variant)`` (CF 6.1), and :func:`open_cube` reads the
file back with ``variant`` indexed by name again. For example::

    from pictune.study.cube import open_cube
    ds = open_cube("results/paper/metrics.nc")
    ds.shock_radius_err.sel(variant="pic", ppc=8).plot()       # an accuracy map over (h, sigma)
    (ds.status == "ok").sum(["h", "sigma"])                      # stable runs per variant and ppc
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from .. import __version__, cf
from ..params import PIC, resolve
from ..provenance import git_commit, solver_hash
from . import output
from .columns import describe
from .model import ScenePlan

# Columns that are the cube's coordinates or that only locate a run's file.
_INDEX = ("variant", "h", "tau", "sigma", "ppc")
_DROP = ("scene", "method", "run_bytes", "run_mtime_ns")


def metrics_cube(plan: ScenePlan, metrics_csv):
    """The scene's metrics table as an xarray Dataset (see the module docstring)."""

    df = pd.read_csv(metrics_csv, keep_default_na=False, na_values=[""])
    axis = plan.step_axis
    other = "tau" if axis == "sigma" else "sigma"
    # The sweep's values exactly as planned (the CSV's floats round-trip exactly).
    # A multi-D scene's grid is an option of every point (column grid): the cube has it as an attribute.
    df = df.drop(columns=[c for c in (*_DROP, *(("grid",) if plan.multid else ())) if c in df])
    per_variant = [c for c in df.columns if c not in _INDEX and c in _variant_columns(plan)]
    values = [c for c in df.columns if c not in _INDEX and c not in per_variant and c != other]
    index = ["variant", "h", axis, "ppc"]
    if df.duplicated(index).any():
        raise ValueError(f"scene {plan.name!r}: two runs at one (variant, h, {axis}, ppc)")
    cube = df.set_index(index)[values].to_xarray()
    for name in values:
        column = df[name].dropna()
        if len(column) and column.isin([True, False]).all():  # flags (noisy): 1 or 0, NaN without a value
            cube[name] = df.set_index(index)[name].map({True: 1.0, False: 0.0}).astype(float).to_xarray()
        elif not pd.api.types.is_numeric_dtype(df[name]):  # strings: status, failure reasons, run files
            cube[name] = cube[name].fillna("").astype(str)
    cube = cube.reindex(variant=list(plan.variants))  # the config's order of the variants
    coord = df.groupby(["h", axis])[other].first().to_xarray()
    cube = cube.assign_coords({other: coord})
    # The options some variant sets, as each variant's run resolves them (an option a variant does not
    # set has the paper's value; flip_fraction is the alpha in use, 0 for PIC)
    resolved = {v: _resolved(dict(opts)) for v, opts in plan.variants.items()}
    for name in per_variant:
        column = [resolved[v][name] for v in plan.variants]
        cube[name] = ("variant", np.array(["" if c is None else c for c in column] if PIC[name].kind is str else
                                          [np.nan if c is None else c for c in column]))  # fmt: skip
    describe_column = describe
    if plan.multid:  # the rays' and the anisotropies' columns, named for the scene's grid
        from .multid_metrics import describe as view_describe

        def describe_column(name):
            return view_describe(name, plan.grid)

    for name in [*cube.data_vars, *cube.coords]:
        cube[name].attrs.update(cf.attrs(*describe_column(name)))
    commit = git_commit()
    cube.attrs.update(
        {
            "Conventions": cf.CONVENTIONS,
            "title": f"pictune metrics of scene {plan.name}",
            "history": f"written by pictune {__version__} (git commit {commit or 'unknown'})",
            "scene": plan.name,
            "problem": plan.problem,
            "overrides": json.dumps(plan.overrides, sort_keys=True),
            "reference": json.dumps(plan.reference, sort_keys=True),
            "metrics": ", ".join(plan.metrics),
            "variants": json.dumps({k: dict(v) for k, v in plan.variants.items()}, sort_keys=True),
            "step_axis": axis,
            **({"grid": plan.grid} if plan.multid else {}),
            "package_version": __version__,
            "git_commit": commit,
            "code_hash": solver_hash(),
            "plan_fingerprint": plan.fingerprint(),
        }
    )
    return cube


def _resolved(options: dict) -> dict:
    """A variant's PIC options completed as its runs resolve them (h, ppc and the step are dummies)."""
    step = {} if options.get("timestep") == "adaptive" else {"tau": 1.0}
    return resolve("pic", {"h": 1.0, "ppc": 1, **step, **options})


def _variant_columns(plan: ScenePlan) -> set:
    """The metrics table's columns that hold a variant's options (constant along the variant)."""
    return {k for opts in plan.variants.values() for k, _ in opts}


def write_cube(plan: ScenePlan, metrics_csv, out_nc):
    """Write :func:`metrics_cube` to ``out_nc`` atomically (netCDF4), the variants' names as the CF
    label variable ``variant_name`` (see the module docstring)."""
    cube = metrics_cube(plan, metrics_csv)
    cube = cube.rename_vars(variant="variant_name").drop_indexes("variant_name")
    encoding = {n: {"zlib": True, "complevel": 4} for n, v in cube.data_vars.items() if v.dtype.kind == "f"}
    encoding |= cf.coordinate_encoding(cube)
    return output.write(out_nc, lambda tmp: cube.to_netcdf(tmp, engine="netcdf4", encoding=encoding))


def open_cube(path) -> xr.Dataset:
    """A metrics cube written by :func:`write_cube`, loaded, with ``variant`` indexed by the variants'
    names as :func:`metrics_cube` returns it (so ``ds.sel(variant="pic")`` works)."""
    with xr.open_dataset(Path(path), engine="netcdf4") as ds:
        ds = ds.load()
    names = ds["variant_name"]
    return ds.drop_vars("variant_name").assign_coords(variant=("variant", names.values, names.attrs))


__all__ = ["metrics_cube", "open_cube", "write_cube"]
