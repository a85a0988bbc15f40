"""The plan of a study: a checked, schema-validated config expanded into a :class:`ScenePlan` per
enabled scene (its settings, its sweep cut into batches, its bisections into jobs).

The checks are :mod:`pictune.study.checks` and :mod:`pictune.study.variants`, the expansion
:mod:`pictune.study.expand`, the cutting into jobs :mod:`pictune.study.batching`. The workflow
plans once per Snakemake process and writes the plan to a file that each job reads its own entry
from (:mod:`pictune.study.planfile`).
"""

from __future__ import annotations

from pathlib import Path

from ..scenes import SceneError, get_scene
from . import checks
from .batching import bisection_batches, sweep_batches
from .errors import ConfigError, invalid
from .expand import points as sweep_points
from .model import Pair, ScenePlan
from .variants import NAME, check_option, check_variants, sweep_options


def plan(config: dict, root: Path | None = None) -> dict:
    """Check a (schema-validated, defaults filled) config and expand it into {scene: ScenePlan}.

    Raises :class:`~pictune.study.errors.ConfigError` naming the key, the value and what is valid.
    """
    variants = check_variants(config.get("variants") or {})
    plans = {}
    for name, sc in config["scenes"].items():
        key = f"scenes.{name}"
        if not NAME.match(name):
            raise invalid(key, name, "a scene name of letters, digits, '_' and '-' (it becomes a folder name)")
        if sc.get("enabled", True):
            plans[name] = scene_plan(name, sc, config, variants, root)
    if not plans:
        raise ConfigError("config key 'scenes': no scene is enabled; enable at least one")
    for name, sp in plans.items():  # a multi-D scene's 1-D source must be planned first
        if sp.carry_over is not None:
            sp.carry_over = checks.carry_over(f"scenes.{name}", sp, plans)
    return plans


def scene_plan(name: str, sc: dict, config: dict, variants: dict, root=None) -> ScenePlan:
    """The plan of scene ``name`` (its config ``sc``) of a study with the checked ``variants``."""
    key = f"scenes.{name}"
    try:
        scene = get_scene(sc["problem"], **sc.get("overrides", {}))
    except SceneError as exc:
        raise ConfigError(f"config key '{key}.problem/overrides': {exc}") from None
    ref = checks.reference(key, sc, root)
    metrics = checks.metrics(key, sc, ref["method"])
    sp = ScenePlan(
        name=name,
        problem=sc["problem"],
        overrides=dict(sc.get("overrides", {})),
        reference=ref,
        metrics=metrics,
        options=checks.metric_options(key, config, sc, scene.t_end),
        snapshots=checks.snapshots(key, sc, scene.t_end, metrics),
        limits=dict(config["limits"]),
    )
    sweep = sc["sweep"]
    names = sweep.get("variants") or list(variants)
    unknown = [v for v in names if v not in variants]
    if unknown:
        raise invalid(f"{key}.sweep.variants", unknown[0], f"a variant of the study: {', '.join(variants)}")
    sp.variants = {v: variants[v] for v in dict.fromkeys(names)}
    checks.sweep(key, sweep, scene.length)
    fixed = {k: check_option(f"{key}.sweep.pic", k, v) for k, v in sorted(sweep.get("pic", {}).items())}
    sp.grid = checks.grid(key, sc, scene, sweep)
    checks.also_at(key, sp)
    if sp.multid:  # every point of every variant runs on the scene's grid (a 1-D scene's points stay as they were)
        fixed["grid"] = sp.grid
    speeds = scene.max_signal_speed(), scene.length, scene.t_end
    batches = {}
    for variant, options in sp.variants.items():
        sp.extras[variant] = sweep_options(f"{key}.sweep", fixed, variant, options)
        pts = sweep_points(key, sweep, scene.ambient_sound_speed, variant, sp.extras[variant])
        batches.update(sweep_batches(variant, pts, speeds, sp.limits, config["batch_size"], config["batch_seconds"]))
    sp.batches = batches
    sp.n_points = sum(len(b) for b in batches.values())
    sp.step_axis = "tau" if sweep.get("tau") else "sigma"
    # every (variant, h, ppc) of the sweep, by variant, ppc, h: those bisected where the scene bisects
    hs, ppcs = sorted(set(sweep["h"])), sorted(set(sweep["ppc"]))
    pairs = sorted(
        (Pair(v, h, ppc) for v in sp.variants for h in hs for ppc in ppcs), key=lambda q: (q.variant, q.ppc, q.h)
    )
    sp.boundary_pairs = {q.id: q for q in pairs}
    if sc.get("boundary", {}).get("enabled"):
        sp.boundary = dict(sc["boundary"])
        sp.boundary_batches = bisection_batches(sp, config["batch_size"], config["batch_seconds"])
    if sc.get("tuning", {}).get("enabled"):
        sp.tuning = dict(sc["tuning"])
        for col in [*sp.tuning.get("combine", []), sp.tuning["budget_metric"]]:
            if col not in sp.table_error_columns:
                valid = ", ".join(sp.table_error_columns)
                raise invalid(f"{key}.tuning", col, f"an error column of this scene: {valid}")
    if sc.get("carry_over"):
        sp.carry_over = dict(sc["carry_over"])  # checked against the other scenes by plan()
    sp.paper_figures = bool(sc.get("paper_figures", False))
    if sp.paper_figures and (not sp.has_reference_run or not sp.tuning):
        raise invalid(f"{key}.paper_figures", True, "true only with a Lagrangian reference and tuning enabled")
    if sp.paper_figures and sp.multid:
        raise invalid(f"{key}.paper_figures", True, f"false on grid {sp.grid!r} (the paper's figures draw 1-D runs)")
    return sp


__all__ = ["plan", "scene_plan"]
