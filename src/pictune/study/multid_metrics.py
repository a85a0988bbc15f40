"""The metrics of a multi-D run: the scene's 1-D metrics on each of its 1-D views
(:mod:`pictune.views`: the angle average and the rays), judged by the 1-D evaluation
(:mod:`pictune.study.evaluate`) against the same 1-D reference, and the anisotropy of the shock and
cavity radii over the rays; the error columns that gives a scene, and their units and long names.
"""

from __future__ import annotations

import dataclasses

import xarray as xr

from ..views import RAY_LABELS, RAYS, anisotropy, every_view, grid
from . import columns
from .evaluate import evaluate, lagrangian_reference

# The radii whose spread over the rays is the anisotropy (end-time values of the metrics row).
ANISOTROPY = ("shock_radius", "cavity_radius")
# Columns that are the run's totals, the same in every view: written once, not per ray.
RUN_COLUMNS = ("mass_err", "energy_err")


def view_metrics(ds: xr.Dataset, scene, reference, wanted, options=None) -> dict:
    """The scene's 1-D metrics of multi-D run ``ds`` on its angle average and on every ray, and the
    anisotropy of the shock and cavity radii, as one flat metrics-table row.

    Parameters
    ----------
    ds : a multi-D run.
    scene : the 1-D scene (:class:`pictune.scenes.Scene`) whose metrics apply; its geometry is taken
        as the run's symmetry.
    reference : the reference values (:func:`pictune.study.evaluate.reference_values`), or a 1-D
        Lagrangian reference run (measured here by :func:`~pictune.study.evaluate.lagrangian_reference`).
    wanted : the metrics (names of :data:`pictune.problems.METRICS`).
    options : the metrics' options (:data:`pictune.metrics.DEFAULTS`).

    Returns
    -------
    dict
        The angle average's columns under the 1-D names (``shock_radius_err``, ...; ``mass_err``
        and ``energy_err`` are the run's totals); each ray's as ``ray_<ray>_<column>``
        (``ray_axis_shock_radius``); for a spherical state ``anisotropy_shock_radius`` and
        ``anisotropy_cavity_radius`` (end-time radii, :func:`anisotropy`) when their metric is wanted.
    """
    options = options or {}
    g = grid(ds)
    if scene.geometry != g.symmetry:
        scene = dataclasses.replace(scene, geometry=g.symmetry)
    if isinstance(reference, xr.Dataset):
        reference = lagrangian_reference(reference, scene, options)
    views = every_view(ds)
    row = evaluate(views.pop("angle_average"), scene, reference, wanted, options)
    rays = {}
    for name, view in views.items():
        rays[name] = {
            k: v for k, v in evaluate(view, scene, reference, wanted, options).items() if k not in RUN_COLUMNS
        }
        row |= {f"{name}_{k}": v for k, v in rays[name].items()}
    if g.symmetry == "spherical":
        for quantity in ANISOTROPY:
            if all(quantity in r for r in rays.values()):
                row[f"anisotropy_{quantity}"] = anisotropy([r[quantity] for r in rays.values()])
    return row


def error_columns(metrics, problem: str, reference_method: str, geometry: str, symmetry: str = "spherical") -> list:
    """The error columns :func:`view_metrics` writes for ``metrics`` (each would get an accuracy map):
    the angle average's (:func:`pictune.study.columns.error_columns`), each ray's, the anisotropies."""
    base = columns.error_columns(metrics, problem, reference_method)
    names = ("axis",) if symmetry == "planar" else tuple(RAYS[geometry])
    out = base + [f"ray_{r}_{c}" for r in names for c in base if c not in RUN_COLUMNS]
    if symmetry == "spherical":
        wanted = {"shock_radius": "shock_radius" in metrics, "cavity_radius": "cavity" in metrics}
        out += [f"anisotropy_{q}" for q in ANISOTROPY if wanted[q]]
    return out


def describe(column: str, geometry: str = "rz") -> tuple[str, str]:
    """(units, long_name) of a column of :func:`view_metrics`: a ray's names its ray, an anisotropy
    its radius; the rest (the angle average's, under the 1-D names) as
    :func:`pictune.study.columns.describe`."""
    for name, label in RAY_LABELS[geometry].items():
        if column.startswith(f"ray_{name}_"):
            units, long_name = columns.describe(column[len(f"ray_{name}_") :])
            return units, f"{long_name}, along the {label} ray"
    if column.startswith("anisotropy_") and column[len("anisotropy_") :] in ANISOTROPY:
        long_name = columns.COLUMNS[column[len("anisotropy_") :]][1]
        return "1", f"(max - min) / mean over the rays of the {long_name}"
    return columns.describe(column)
