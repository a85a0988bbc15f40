"""The problem registry: what the study knows about each problem, in one entry per problem.

A *problem* is a package scene (:mod:`pictune.scenes`: geometry, gas, initial profiles, end time)
seen by the study: whether it has a shock (shock metrics make sense only then), whether it is a
linear perturbation of a uniform state (its profile errors are then relative to the perturbation),
its exact solution if one exists and which metrics that solution provides (a Lagrangian reference
provides every metric; ``noise`` needs one, as it is measured inside the reference's cavity
radius), and the metrics and reference a study scene gets when its config does not name them. The
config schema's list of problems, the plan's checks and the evaluation of exact references all read
this table; adding a problem is one entry here (and its scene in :mod:`pictune.scenes`) plus its
tests.

Metric names are those of :data:`METRICS`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from . import exact, metrics
from .scenes import SCENES, Scene

METRICS = {
    "shock_radius": "radius of the leading shock (max relative error over the snapshots from shock_from)",
    "front_speed": "speed of the leading disturbance front, fitted over the snapshots",
    "cavity": "hot-cavity radius, central density, temperature and entropy (P / rho^gamma) at the end time",
    "profiles": "L1 errors of density, velocity and pressure at the end time",
    "density_jump": "peak density over ambient density at the end time (strong-shock limit (g+1)/(g-1))",
    "noise": "grid-scale noise of velocity and density inside the reference's cavity radius at the end time, "
    "and the noisy flag (needs a Lagrangian reference: the cavity radius is the reference's)",
}
# Metrics that read every snapshot; the others read only t = 0 and the end time.
SERIES_METRICS = ("shock_radius", "front_speed")
PROFILE_FIELDS = ("density", "velocity", "pressure")

# Exact profiles are sampled on this many points: 10x the finest PIC grid of the studies, so the
# sampling adds nothing visible to an L1 error.
EXACT_POINTS = 20000


@dataclass(frozen=True)
class Problem:
    """One problem of the study.

    Attributes
    ----------
    name : the package scene it is built on (a key of :data:`pictune.scenes.SCENES`).
    shock : whether its leading wave is a shock.
    linear : whether it is a small perturbation of a uniform (ambient) state, without a shock: its
        profile L1 errors are then relative to the perturbation, sum |f - f_ref| / sum |f_ref - f_amb|,
        not to the full field, in which the perturbation is lost (see :mod:`pictune.metrics`).
    exact : ``exact(scene, times, x, options) -> dict`` giving reference values (the keys of the
        metrics in ``exact_metrics``, as :func:`pictune.study.evaluate.lagrangian_reference` does for
        a Lagrangian run), or None when there is no exact solution.
    exact_metrics : the metrics the exact solution provides.
    exact_fields : the profile fields the exact solution provides (for the ``profiles`` metric).
    default_metrics : the metrics of a study scene that names none.
    """

    name: str
    shock: bool
    default_metrics: tuple
    linear: bool = False
    exact: Callable | None = None
    exact_metrics: frozenset = frozenset()
    exact_fields: tuple = ()

    @property
    def default_reference(self) -> str:
        return "exact" if self.exact else "lagrangian"

    def metrics_with(self, reference: str) -> tuple:
        """The metrics that make sense with ``reference`` ('exact' or a Lagrangian run)."""
        usable = [m for m in METRICS if self.shock or m not in ("shock_radius", "density_jump")]
        return tuple(m for m in usable if reference != "exact" or m in self.exact_metrics)

    def profile_fields(self, reference: str) -> tuple:
        return self.exact_fields if reference == "exact" else PROFILE_FIELDS

    def profile_ambient(self, scene: Scene) -> dict:
        """The value each profile field's L1 error is taken relative to (see ``linear``): the
        scene's ambient density and pressure and zero velocity for a linear problem, else zero."""
        if not self.linear:
            return dict.fromkeys(PROFILE_FIELDS, 0.0)
        return {"density": scene.ambient["density"], "velocity": 0.0, "pressure": scene.ambient["pressure"]}


def _acoustic(scene: Scene, times, x, options) -> dict:
    """Linear acoustics: the front travels at c0; the pressure profile by d'Alembert in r p."""
    p = scene.params
    c0 = scene.ambient_sound_speed
    p1 = lambda r: p["rho0"] * p["T0"] * p["A"] * np.exp(-((r / p["r_h"]) ** 2))  # noqa: E731
    pres = scene.ambient["pressure"] + exact.spherical_acoustic_pressure(x, scene.t_end, p1, c0)
    return {"front_speed": c0, "profile": (x, {"pressure": pres})}


def _sod(scene: Scene, times, x, options) -> dict:
    """The exact Riemann solution, measured by the same detectors as the runs."""
    p = scene.params
    left = {"density": p["rho_left"], "velocity": p["v_left"], "pressure": p["p_left"]}
    right = {"density": p["rho_right"], "velocity": p["v_right"], "pressure": p["p_right"]}
    opt = {**metrics.DEFAULTS, **options}
    p_amb = scene.ambient["pressure"]
    shock, front = [], []
    for t in times:
        if t > 0:
            pres = exact.riemann(x, t, left, right, scene.gamma, p["x0"])["pressure"]
            shock.append(metrics.shock_radius(x, pres, p_amb, scene.geometry))
            front.append(metrics.front_radius(x, pres, p_amb, scene.geometry, opt["front_fraction"]))
        else:
            shock.append(np.nan)
            front.append(np.nan)
    final = exact.riemann(x, scene.t_end, left, right, scene.gamma, p["x0"])
    return {
        "shock_radius": np.array(shock),
        "front_speed": metrics.front_speed(
            times, np.array(front), scene.length, opt["fit_min_radius"], opt["fit_max_radius"]
        ),
        "profile": (x, {k: final[k] for k in PROFILE_FIELDS}),
    }


def _sedov(scene: Scene, times, x, options) -> dict:
    """The similarity law R = xi0 (E t^2 / rho0)^(1/5) and the strong-shock density jump."""
    p = scene.params
    radius = exact.sedov_shock_radius(times, p["energy"], p["rho0"], scene.gamma)
    return {"shock_radius": np.where(times > 0, radius, np.nan), "density_jump": exact.sedov_density_jump(scene.gamma)}


_ALL = ("shock_radius", "front_speed", "cavity", "profiles", "noise")

PROBLEMS = {
    p.name: p
    for p in (
        Problem("paper", shock=True, default_metrics=_ALL),
        Problem(
            "acoustic",
            shock=False,
            linear=True,
            default_metrics=("front_speed", "profiles"),
            exact=_acoustic,
            exact_metrics=frozenset({"front_speed", "profiles"}),
            exact_fields=("pressure",),
        ),
        Problem("stiff", shock=True, default_metrics=("shock_radius", "cavity", "noise")),
        Problem(
            "sod",
            shock=True,
            default_metrics=("shock_radius", "front_speed", "profiles"),
            exact=_sod,
            exact_metrics=frozenset({"shock_radius", "front_speed", "profiles"}),
            exact_fields=PROFILE_FIELDS,
        ),
        Problem(
            "sedov",
            shock=True,
            default_metrics=("shock_radius", "density_jump"),
            exact=_sedov,
            exact_metrics=frozenset({"shock_radius", "density_jump"}),
        ),
    )
}
if set(PROBLEMS) != set(SCENES):  # every scene is a problem of the study, and nothing else is
    raise ImportError(f"problem registry {sorted(PROBLEMS)} and scenes {sorted(SCENES)} differ")
if any(p.linear and p.shock for p in PROBLEMS.values()):  # a linear perturbation has no shock
    raise ImportError("problem registry: a problem is marked both linear and with a shock")


def exact_reference(scene: Scene, options: dict) -> dict:
    """Reference values of ``scene`` from its problem's exact solution."""
    problem = PROBLEMS[scene.name]
    if problem.exact is None:
        raise ValueError(f"problem {scene.name!r} has no exact solution")
    times = np.asarray(scene.snapshots, float)
    x = (np.arange(EXACT_POINTS) + 0.5) * (scene.length / EXACT_POINTS)
    return {"times": times, "wall_seconds": np.nan, "cells": 0, **problem.exact(scene, times, x, options)}


__all__ = ["Problem", "PROBLEMS", "METRICS", "SERIES_METRICS", "PROFILE_FIELDS", "exact_reference"]
