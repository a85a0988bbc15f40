"""The checks of a study config that its JSON schema cannot express, scene by scene: the reference
and the metrics must fit the problem, snapshots and shock_from must lie inside the run, the sweep
must give exactly one step axis and cell sizes that divide the domain. Each returns what it
checked, in the form the plan keeps; each raises :class:`~pictune.study.errors.ConfigError`
naming the key, the value and what is valid.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..grid import GRIDS, GridError, cell_count, dims
from ..params import ParameterError, resolve
from ..problems import METRICS, PROBLEMS, SERIES_METRICS
from ..scenes import SceneError
from .errors import ConfigError, invalid


def reference(key: str, sc: dict, root) -> dict:
    """The scene's reference, {method: exact}, {method: file, path} (a project file) or
    {method: lagrangian, options...} (options checked), by default the problem's."""
    entry = PROBLEMS[sc["problem"]]
    ref = dict(sc.get("reference") or {"method": entry.default_reference})
    if ref.get("method", "lagrangian") == "exact":
        if entry.exact is None:
            with_exact = [n for n, p in PROBLEMS.items() if p.exact]
            raise invalid(
                f"{key}.reference",
                {"method": "exact"},
                f"a Lagrangian reference ({sc['problem']!r} has no exact solution; "
                f"exact solutions exist for {', '.join(with_exact)})",
            )
        return {"method": "exact"}
    if ref.get("method") == "file":
        return {"method": "file", "path": str(project_file(f"{key}.reference.path", ref.get("path"), root))}
    ref = {"method": "lagrangian", **{k: v for k, v in ref.items() if k not in ("method", "path")}}
    try:
        resolve("lagrangian", {k: v for k, v in ref.items() if k != "method"})
    except ParameterError as exc:
        raise ConfigError(f"config key '{key}.reference.{exc.key}': {exc}") from None
    return ref


def metrics(key: str, sc: dict, method: str) -> list:
    """The scene's metrics (by default those its problem and reference support), each one the
    problem has and its reference provides."""
    problem = sc["problem"]
    entry = PROBLEMS[problem]
    usable = entry.metrics_with(method)
    out = list(dict.fromkeys(sc.get("metrics") or [m for m in entry.default_metrics if m in usable]))
    for m in out:
        if m not in METRICS:
            raise invalid(f"{key}.metrics", m, ", ".join(METRICS))
        if m not in entry.metrics_with("lagrangian"):
            raise invalid(f"{key}.metrics", m, f"a metric of a scene with a shock ({problem!r} has none)")
    if method == "exact":
        missing = [m for m in out if m not in entry.exact_metrics]
        if missing:
            raise invalid(
                f"{key}.metrics",
                missing[0],
                f"with the exact reference of {problem!r}: {', '.join(sorted(entry.exact_metrics))}",
            )
    return out


def snapshots(key: str, sc: dict, t_end: float, wanted: list) -> tuple:
    """The snapshot times: the given ones, or every ``snapshot_dt`` where a time-series metric reads
    them, else t = 0 and the end time only; always with 0 and t_end."""
    if sc.get("snapshots"):
        bad = [t for t in sc["snapshots"] if not 0 <= t <= t_end]
        if bad:
            raise invalid(f"{key}.snapshots", bad[0], f"times in [0, t_end = {t_end}]")
        return tuple(sorted({0.0, t_end, *map(float, sc["snapshots"])}))
    if not any(m in SERIES_METRICS for m in wanted):
        return (0.0, t_end)
    dt = sc.get("snapshot_dt", 0.01)
    n = int(math.floor(t_end / dt + 1e-9))
    return tuple(sorted({round(k * dt, 12) for k in range(n + 1)} | {t_end}))


def metric_options(key: str, config: dict, sc: dict, t_end: float) -> dict:
    """The study's metric options with the scene's on top; shock_from inside the run."""
    options = {**config.get("metric_options", {}), **sc.get("metric_options", {})}
    if options.get("shock_from", 0.0) > t_end:
        raise invalid(f"{key}.metric_options.shock_from", options["shock_from"], f"a time in [0, t_end = {t_end}]")
    if options.get("front_level") == "reference" and sc.get("reference", {}).get("method") == "exact":
        valid = "'own' with an exact reference ('reference' needs the peaks of a Lagrangian reference's snapshots)"
        raise invalid(f"{key}.metric_options.front_level", "reference", valid)
    return options


def also_at(key: str, sp) -> None:
    """metric_options.also_at: snapshot times of the scene before its end, on a 1-D scene. An empty
    list is dropped from the options, so that a scene without it keeps its fingerprint."""
    times = sp.options.pop("also_at", None) or []
    if not times:
        return
    if sp.multid:
        raise invalid(f"{key}.metric_options.also_at", times, "only on a 1-D scene (grid '1d')")
    end = sp.snapshots[-1]
    for t in times:
        if t >= end or not any(abs(t - s) <= 1e-9 for s in sp.snapshots):
            raise invalid(f"{key}.metric_options.also_at", t, f"a snapshot time of the scene before t_end = {end:g}")
    if len(set(times)) != len(times):
        raise invalid(f"{key}.metric_options.also_at", times, "distinct times")
    sp.options["also_at"] = sorted(float(t) for t in times)


def sweep(key: str, sweep: dict, length: float) -> None:
    """Non-empty h and ppc, exactly one of tau and sigma, and cell sizes that divide ``length``
    (:func:`pictune.grid.cell_count`)."""
    for k in ("h", "ppc"):
        if not sweep.get(k):
            raise invalid(f"{key}.sweep.{k}", sweep.get(k), "a non-empty list")
    has_tau, has_sigma = bool(sweep.get("tau")), bool(sweep.get("sigma"))
    if has_tau == has_sigma:
        given = "both 'tau' and 'sigma'" if has_tau else "neither 'tau' nor 'sigma'"
        raise ConfigError(f"config key '{key}.sweep': {given} given; valid: exactly one of them, a non-empty list")
    for h in sweep["h"]:
        try:
            cell_count(length, h)
        except GridError:
            raise invalid(
                f"{key}.sweep.h", h, f"a positive cell size that divides the domain length {length}"
            ) from None


def grid(key: str, sc: dict, scene, sweep: dict) -> str:
    """The scene's grid (``grid``, by default '1d'). On a multi-D grid every ppc of the sweep must
    be s^D (s particles along each axis, :func:`pictune.multid.per_axis`) and the problem's initial
    state point-wise (:meth:`pictune.scenes.Scene.point_state`)."""
    value = sc.get("grid", "1d")
    if value not in GRIDS:
        raise invalid(f"{key}.grid", value, ", ".join(GRIDS))
    d = dims(value)
    if d == 1:
        return value
    for ppc in sweep["ppc"]:
        s = round(ppc ** (1.0 / d))
        if s**d != ppc:
            powers = ", ".join(str(j**d) for j in range(1, 6))
            what = "square" if d == 2 else "cube"
            raise invalid(
                f"{key}.sweep.ppc",
                ppc,
                f"on grid {value!r} a {what} s^{d} (s particles along each axis): {powers}, ...",
            )
    if scene.geometry == "spherical":
        try:
            scene.point_state(np.zeros(1))
        except SceneError as exc:
            raise ConfigError(f"config key '{key}.problem' with grid {value!r}: {exc}") from None
    return value


# A multi-D scene's carry-over (config key carry_over, pictune.study.carry_over): the 1-D ppc that
# stands for a multi-D ppc s^D, and the defaults.
CARRY_OVER_RULES = ("total", "per_axis")
CARRY_OVER_DEFAULTS = {"ppc": "total", "tolerance": 0.1}


def counterpart_ppc(ppc: int, grid: str, rule: str = "total") -> int:
    """The 1-D ppc whose runs stand for a multi-D ppc (s^D on ``grid``): ``ppc`` itself under the
    rule 'total', s under 'per_axis'."""
    if rule == "total":
        return int(ppc)
    return int(round(ppc ** (1.0 / dims(grid))))


def _sigmas(plan) -> dict:
    """{(variant, h, ppc): set of sigma (rounded to 12 digits)} of every point of ``plan``."""
    out = {}
    for p in plan.points:
        out.setdefault((p.variant, p.h, p.ppc), set()).add(round(p.sigma, 12))
    return out


def carry_over(key: str, plan, plans: dict) -> dict:
    """The checked ``carry_over`` settings of multi-D scene ``plan`` against the study's ``plans``:
    the source scene exists, is 1-D, solves the same problem with the same overrides, and sweeps
    every (variant, h, sigma) of ``plan`` at the counterpart ppc. Raises
    :class:`~pictune.study.errors.ConfigError` naming the key, the value and what is valid."""
    cfg = {**CARRY_OVER_DEFAULTS, **plan.carry_over}
    source = cfg.get("from")
    if not plan.multid:
        raise invalid(f"{key}.carry_over", dict(plan.carry_over), "only on a scene whose grid is 'rz' or 'xyz'")
    if cfg["ppc"] not in CARRY_OVER_RULES:
        raise invalid(f"{key}.carry_over.ppc", cfg["ppc"], ", ".join(CARRY_OVER_RULES))
    if not (isinstance(cfg["tolerance"], (int, float)) and cfg["tolerance"] >= 0):
        raise invalid(f"{key}.carry_over.tolerance", cfg["tolerance"], "a number >= 0 (relative)")
    one_d = [n for n, p in plans.items() if not p.multid]
    if source not in plans or plans[source].multid:
        valid = f"an enabled 1-D scene of this study: {', '.join(one_d) or 'none'}"
        raise invalid(f"{key}.carry_over.from", source, valid)
    src = plans[source]
    if (src.problem, src.overrides) != (plan.problem, plan.overrides):
        raise invalid(
            f"{key}.carry_over.from",
            source,
            f"a 1-D scene of the same problem and overrides ({plan.problem!r}, {plan.overrides}); "
            f"{source!r} solves ({src.problem!r}, {src.overrides})",
        )
    have = _sigmas(src)
    for (variant, h, ppc), sigmas in sorted(_sigmas(plan).items()):
        ppc1 = counterpart_ppc(ppc, plan.grid, cfg["ppc"])
        missing = sorted(sigmas - have.get((variant, h, ppc1), set()))
        if missing:
            raise invalid(
                f"{key}.carry_over.from",
                source,
                f"a 1-D scene that sweeps every point of {plan.name!r} at its counterpart ppc ({cfg['ppc']}); "
                f"{source!r} has no run of variant {variant!r} at h {h:g}, ppc {ppc1}, sigma {missing[0]:g}",
            )
    return cfg


def project_file(key, path, root) -> Path:
    """A path inside the project (relative to ``root``, the project folder) that exists."""
    root = Path(root or ".").resolve()
    if not path:
        raise invalid(key, path, "the path of a pictune result file inside the project")
    full = (root / path).resolve()
    if not full.is_relative_to(root):
        raise invalid(key, path, f"a path inside the project folder {root}")
    if not full.is_file():
        raise invalid(key, path, "an existing pictune result file (netCDF)")
    return full.relative_to(root)


__all__ = ["reference", "metrics", "snapshots", "metric_options", "sweep", "grid", "project_file"]
