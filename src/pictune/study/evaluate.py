"""Metric values of a run and their relative errors against the scene's reference.

The reference is either a Lagrangian run (every metric, measured by the same detectors as the PIC
runs) or an exact solution (the metrics it provides, see the problem registry :mod:`pictune.problems`).
Definitions of the detectors are in :mod:`pictune.metrics`.

The ``noise`` metric has no reference value to subtract: its columns are the run's own grid-scale
noise inside the reference's cavity radius (a region common to every run of the scene), already
relative and dimensionless, and ``noisy`` says whether either exceeds ``noise_threshold``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .. import metrics
from ..problems import PROBLEMS, PROFILE_FIELDS, exact_reference
from ..results import profile, read
from .columns import AGREEMENT, METRIC_QUANTITIES, NOISE_COLUMNS, at_column


def _rel(value, ref):
    if value is None or ref is None or not np.isfinite(value) or not np.isfinite(ref) or ref == 0:
        return np.nan
    return float(abs(value - ref) / abs(ref))


def _series_values(ds, scene, options, ref=None):
    """Time series of the detectors and their times (actual snapshot times for PIC). With
    ``front_level`` 'reference' the front's level at each snapshot is the reference ``ref``'s peak
    at that time (interpolated between its snapshots)."""
    times = np.asarray(ds["time_actual"].values if "time_actual" in ds else ds["time"].values, float)
    peaks = None
    if ref is not None and options.get("front_level", "own") == "reference":
        if "front_peak" not in ref:
            raise ValueError("front_level 'reference' needs a reference measured on snapshots (a Lagrangian "
                             "reference: its front_peak); this reference has none")  # fmt: skip
        peaks = metrics.front_levels(options, times, ref["times"], ref["front_peak"])
    return metrics.time_series(ds, scene, options, peaks), times


def lagrangian_reference(ds, scene, options) -> dict:
    """Reference values measured on a Lagrangian run."""
    ts, times = _series_values(ds, scene, options)
    opt = {**metrics.DEFAULTS, **options}
    x, f = profile(ds, scene.t_end)
    cavity_radius = ts["cavity_radius"][-1]
    return {
        "times": times,
        "shock_radius": ts["shock_radius"],
        "front_speed": metrics.front_speed(
            times, ts["front_radius"], scene.length, opt["fit_min_radius"], opt["fit_max_radius"]
        ),
        "front_peak": ts["front_peak"],
        "cavity_radius": cavity_radius,
        "central_density": ts["central_density"][-1],
        "central_temperature": ts["central_temperature"][-1],
        "central_entropy": ts["central_entropy"][-1],
        # The reference's own noise, on its own cavity (for the record: no run's error depends on it).
        **metrics.noise(x, f["velocity"], f["density"], f["temperature"], scene.gamma, cavity_radius),
        "profile": (x, {k: f[k] for k in PROFILE_FIELDS}),
        "density_jump": float(np.nanmax(f["density"]) / scene.ambient["density"]),
        "wall_seconds": float(ds.attrs.get("wall_seconds", np.nan)),
        "cells": int(ds.sizes["r"]),
    }


def scene_up_to(scene, t: float):
    """``scene`` ending at its snapshot time t."""
    return dataclasses.replace(scene, t_end=float(t), snapshots=tuple(s for s in scene.snapshots if s <= t + 1e-9))


def up_to(ds, scene, t: float):
    """Run ``ds`` and its scene as they stood at snapshot time t: the snapshots up to t, and the
    scene ending there (what a run that ended at t gives every detector; both time-step policies
    land on every snapshot time, so it is that run)."""
    times = ds["time"].values
    j = int(np.argmin(np.abs(times - t)))
    return ds.isel(time=slice(0, j + 1)), scene_up_to(scene, times[j])


def reference_values(plan, scene, reference_file=None) -> dict:
    """The reference values of ``plan``'s scene: its exact solution, or measured on the
    Lagrangian reference run in ``reference_file``; with ``metric_options.also_at``, the values at
    each of those times under ``"at"`` (by time)."""
    exact = plan.reference["method"] == "exact"
    ds = None if exact else read(reference_file)

    def values(sc, d):
        return exact_reference(sc, plan.options) if exact else lagrangian_reference(d, sc, plan.options)

    ref = values(scene, ds)
    at = {}
    for t in plan.options.get("also_at", []):
        if exact:
            at[t] = values(scene_up_to(scene, t), None)
        else:
            d, sc = up_to(ds, scene, t)
            at[t] = values(sc, d)
    if at:
        ref["at"] = at
    return ref


def evaluate_at(ds, scene, ref: dict, plan) -> dict:
    """The columns ``metric_options.also_at`` adds to run ``ds``'s metrics row: the agreement
    quantities the scene measures and ``noisy``, each at each of those times
    (:func:`pictune.study.columns.at_column`), from its detectors on the run up to that time against
    the reference there (NaN for a run that did not finish)."""
    base = [c for c in AGREEMENT if c in plan.error_columns] + (["noisy"] if "noise" in plan.metrics else [])
    wanted = [m for m in plan.metrics if m in ("shock_radius", "front_speed", "cavity", "noise")]
    row = {}
    for t, r in ref.get("at", {}).items():
        d, sc = up_to(ds, scene, t)
        values = evaluate(d, sc, r, wanted, plan.options)
        row.update({at_column(c, t): values.get(c, np.nan) for c in base})
    return row


def evaluate(ds, scene, ref: dict, wanted, options) -> dict:
    """One metrics-table row (values and relative errors) for run ``ds``.

    A run that did not finish gets NaN in every metric, conservation included (its snapshots after
    the failure are NaN); its status stays in the row so that the aggregate never drops it.
    """
    opt = {**metrics.DEFAULTS, **options}
    row = {}
    m = ds["total_mass"].values
    e = ds["total_energy"].values
    ok = ds.attrs["status"] == "ok"
    row["mass_err"] = float((m[-1] - m[0]) / m[0]) if ok else np.nan
    row["energy_err"] = float((e[-1] - e[0]) / e[0]) if ok else np.nan
    ts, times = _series_values(ds, scene, opt, ref) if ok else ({}, None)
    for name in wanted:
        if name == "shock_radius":
            val, err = np.nan, np.nan
            if ok:
                # PIC snapshots sit on the nearest step: compare with the reference at that time.
                ref_r = np.interp(times, ref["times"], ref["shock_radius"], left=np.nan, right=np.nan)
                use = (times >= opt.get("shock_from", 0.0)) & (times > 0) & np.isfinite(ref_r)
                rel = np.abs(ts["shock_radius"][use] - ref_r[use]) / ref_r[use]
                val = float(ts["shock_radius"][-1])
                # A detector that finds no shock where the reference has one is an infinite error.
                err = float(np.max(np.where(np.isfinite(rel), rel, np.inf))) if rel.size else np.nan
            row["shock_radius"], row["shock_radius_err"] = val, err
        elif name == "front_speed":
            val = (
                metrics.front_speed(
                    times, ts["front_radius"], scene.length, opt["fit_min_radius"], opt["fit_max_radius"]
                )
                if ok
                else np.nan
            )
            row["front_speed"], row["front_speed_err"] = val, _rel(val, ref["front_speed"])
        elif name == "cavity":
            for key in METRIC_QUANTITIES["cavity"]:
                val = float(ts[key][-1]) if ok else np.nan
                row[key], row[f"{key}_err"] = val, _rel(val, ref[key])
        elif name == "noise":
            if ok:
                x, f = profile(ds, scene.t_end)
                out = metrics.noise(x, f["velocity"], f["density"], f["temperature"], scene.gamma, ref["cavity_radius"])
            else:
                out = dict.fromkeys(NOISE_COLUMNS, np.nan)
            row.update(out)
            row["noisy"] = metrics.is_noisy(out["velocity_noise"], out["density_noise"], opt["noise_threshold"])
        elif name == "profiles":
            x_ref, f_ref = ref["profile"]
            x, f = profile(ds, scene.t_end) if ok else (None, None)
            # Relative to the perturbation for a linear problem, else to the reference (the registry says which).
            ambient = PROBLEMS[scene.name].profile_ambient(scene)
            for field in PROFILE_FIELDS:
                if field in f_ref:
                    row[f"l1_{field}"] = (
                        metrics.l1_error(
                            x, f[field], x_ref, f_ref[field], scene.length, opt["grid_points"], ambient[field]
                        )
                        if ok
                        else np.nan
                    )
        elif name == "density_jump":
            val = float(np.nanmax(profile(ds, scene.t_end)[1]["density"]) / scene.ambient["density"]) if ok else np.nan
            row["density_jump"], row["density_jump_err"] = val, _rel(val, ref["density_jump"])
    return row


def evaluate_point(plan, ds, scene, ref: dict) -> dict:
    """The metrics row of a run of ``plan``'s scene: :func:`evaluate` for a 1-D scene; on a multi-D
    grid :func:`pictune.study.multid_metrics.view_metrics` against the same 1-D reference ``ref`` (the angle
    average's columns under the 1-D names, each ray's as ``ray_<ray>_<column>``, the anisotropies)."""
    if not plan.multid:
        return {**evaluate(ds, scene, ref, plan.metrics, plan.options), **evaluate_at(ds, scene, ref, plan)}
    from .multid_metrics import view_metrics  # which imports this module

    return view_metrics(ds, scene, ref, plan.metrics, plan.options)
