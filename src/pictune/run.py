"""``run(scene, method, **params)``: the one entry point used by the CLI, the workflow and the tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from . import lagrangian, multid, pic
from .params import resolve
from .results import make_dataset, make_dataset_multid, write
from .scenes import Scene, get_scene

SOLVERS = {"pic": pic.solve, "lagrangian": lagrangian.solve}


def run(scene: Scene | str, method: str, *, out: str | Path | None = None, **params) -> xr.Dataset:
    """Solve ``scene`` (a :class:`~pictune.scenes.Scene` or a scene name) with ``method``.

    Parameters
    ----------
    scene : Scene or str
    method : {"pic", "lagrangian"}
    out : path, optional
        Write the result there (netCDF-4, atomically: :func:`pictune.results.write`).
    **params
        Solver parameters (:mod:`pictune.params`: ``h``, ``tau``, ``ppc`` for PIC; ``cells`` for the
        Lagrangian scheme; limits for both).

    Returns
    -------
    xarray.Dataset
        The result (see :mod:`pictune.results`). A run that blows up is stopped and recorded in the
        ``status``, ``failure_time`` and ``failure_reason`` attributes; it never raises.
    """
    if isinstance(scene, str):
        scene = get_scene(scene)
    resolved = resolve(method, params)
    if method == "pic":
        pic.mesh(scene, resolved["h"])  # refuse an h that does not divide the domain before any work
        if resolved["grid"] != "1d":
            return _run_multid(scene, resolved, out)
    raw = SOLVERS[method](scene, resolved)
    extra = {}
    if method == "pic":
        extra["cells"] = raw["r"].size
        for key in ("particles_final", "particles_per_cell_min", "splits", "merges", "shock_heat", "shock_cell_steps"):
            extra[key] = raw[key]
    ds = make_dataset(
        times=scene.snapshots,
        time_actual=raw["time_actual"],
        r=raw["r"],
        fields=raw["fields"],
        total_mass=raw["total_mass"],
        total_energy=raw["total_energy"],
        position=raw.get("position"),
        attrs=_attrs(method, scene, resolved, raw, extra),
    )
    if out is not None:
        write(ds, out)
    return ds


def _attrs(method: str, scene: Scene, resolved: dict, raw: dict, extra: dict) -> dict:
    """A run file's attributes: the method, the scene's and the solver's parameters, the cost and the
    verdict, then the solver's own ``extra`` attributes and the energy drift."""
    verdict = raw["verdict"]
    attrs = {
        "method": method,
        **scene.resolved(),
        **resolved,
        "wall_seconds": raw["wall_seconds"],
        "steps": raw["steps"],
        "particles": raw["particles"],
        "status": verdict.status,
        "failure_time": verdict.failure_time,
        "failure_reason": verdict.reason,
        **extra,
    }
    energy = raw["total_energy"]
    # the largest relative change of the total energy over the snapshots reached (NaN after a failure)
    attrs["energy_drift"] = float(np.nanmax(np.abs(energy / energy[0] - 1.0))) if np.isfinite(energy[0]) else np.nan
    return attrs


def _run_multid(scene: Scene, resolved: dict, out) -> xr.Dataset:
    """:func:`run` on the (r, z) grid or the octant (:mod:`pictune.multid`)."""
    multid.check(scene, resolved)
    raw = multid.solve(scene, resolved)
    extra = {
        # the grid's geometry; the scene's own 1-D geometry (what its state is a function of) as symmetry
        "geometry": raw["grid"],
        "symmetry": scene.geometry,
        "particles_final": raw["particles"],
        **{key: raw[key] for key in ("particles_per_cell_min", "cells", "shock_heat", "shock_cell_steps")},
    }
    ds = make_dataset_multid(
        times=scene.snapshots,
        time_actual=raw["time_actual"],
        axes=raw["axes"],
        centres=raw["centres"],
        cell_volume=raw["cell_volume"],
        fields=raw["fields"],
        total_mass=raw["total_mass"],
        total_energy=raw["total_energy"],
        attrs=_attrs("pic", scene, resolved, raw, extra),
    )
    if out is not None:
        write(ds, out)
    return ds


def warm_up(methods=("pic", "lagrangian"), grid: str = "1d", variants=((),)) -> None:
    """Load (or compile) the kernels of ``methods`` with a tiny run, PIC's on ``grid`` ('1d', 'rz' or
    'xyz': the multi-D kernels are others) once for each of ``variants`` (PIC options as (key,
    value) pairs: a variant's transfer, kernel, energy carrier or time step runs kernels, or kernel
    specialisations, of its own), so that the wall time recorded by the runs that follow, and their
    wall-clock limit, measure the solver, not numba's cache loading (tenths of a second) or, with a
    cold cache, its compiling (a minute and more for the multi-D kernels)."""
    scene = get_scene("paper", t_end=1e-3, snapshots=[1e-3])
    for method in methods:
        if method != "pic":
            SOLVERS[method](scene, resolve(method, {"cells": 4}))
            continue
        for variant in variants:
            options = dict(variant)
            tiny = {"h": 0.25, "ppc": 1 if grid == "1d" else 2 ** len(grid)}
            tiny |= {"courant": 0.5} if options.get("timestep") == "adaptive" else {"tau": 1e-3}
            if grid != "1d":
                tiny["grid"] = grid
            p = resolve("pic", {**options, **tiny})
            (multid.solve if grid != "1d" else SOLVERS["pic"])(scene, p)
