"""The solver jobs of the workflow: the scene's reference run and a batch of PIC sweep points.

Runs go through the run store (:mod:`pictune.study.store`): each batch's run files are its declared
output folder ``results/{scene}/runs/{batch}/``, and a run already made with the same inputs and
code is taken from the cache instead of being solved again. Each batch writes its rows of the
metrics table (its manifest), each row naming its run file with the file's size and time.
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

import numpy as np
import pandas as pd

from ..atomic import remove_leftovers
from ..results import ResultError, read, write
from .evaluate import evaluate_point, reference_values
from .model import ScenePlan
from .store import RunStore, manifest_frame, stamp
from .tables import write_csv

log = logging.getLogger("pictune.study")


def run_reference(plan: ScenePlan, out, cache=None) -> None:
    """The scene's Lagrangian reference run, at the snapshots the scene's metrics need; with
    ``method: file``, the given file, checked (same problem, every needed snapshot) and copied."""
    if plan.reference["method"] == "file":
        copy_reference(plan, plan.reference["path"], out)
        return
    params = {k: v for k, v in plan.reference.items() if k not in ("method", "path")}
    params.update(plan.limits)
    out = Path(out)
    store = RunStore(out.parent, cache)
    ds, reused = store.get(out.stem, plan.scene(), "lagrangian", params)
    log.info(
        "reference %s: %s (%s)", out, ds.attrs["status"], "reused" if reused else f"{ds.attrs['wall_seconds']:.2f} s"
    )
    if ds.attrs["status"] != "ok":
        raise RuntimeError(
            f"the reference run of scene {plan.name!r} failed: {ds.attrs['failure_reason']} at "
            f"t = {ds.attrs['failure_time']:.4g}; refine it or change its parameters "
            f"(config key 'scenes.{plan.name}.reference')"
        )


def copy_reference(plan: ScenePlan, path, out) -> None:
    ds = read(path)
    scene = plan.scene()
    times = ds["time"].values
    missing = [t for t in scene.snapshots if not np.any(np.abs(times - t) < 1e-9)]
    if ds.attrs.get("scene") != scene.name or missing:
        raise ResultError(
            f"reference file {path} does not fit scene {plan.name!r}: it holds scene "
            f"{ds.attrs.get('scene')!r}" + (f" and lacks the snapshots {missing}" if missing else "")
        )
    out = Path(out)
    if out.parent.is_dir():  # the temporary file a killed copy left (pictune.results.write is atomic)
        remove_leftovers(out.parent, out.name)
    write(ds.sel(time=list(scene.snapshots), method="nearest"), out)


# The status of a point a batch did not solve because its job's time or memory limit would not allow it.
NOT_RUN = "not_run"


def _point_columns(plan: ScenePlan, point) -> dict:
    return {
        "scene": plan.name,
        "variant": point.variant,
        "method": "pic",
        "h": point.h,
        "tau": point.tau,
        "sigma": point.sigma,
        "ppc": point.ppc,
    }


def run_row(plan: ScenePlan, point, ds, path) -> dict:
    """The identifying columns of a run's metrics row (the metrics themselves come from evaluate)."""
    a = ds.attrs
    return {
        **_point_columns(plan, point),
        "status": a["status"],
        "failure_time": a["failure_time"],
        "failure_reason": a["failure_reason"],
        "wall_seconds": a["wall_seconds"],
        "steps": a["steps"],
        "particles": a["particles"],
        **stamp(path),
        **dict(point.extra),
    }


def _refusal(plan: ScenePlan, point, left, time_limit, mem_limit_mb) -> str | None:
    """Why a point must not be solved within its job's limits (None: it fits)."""
    from .resources import BASE_MB, point_mb, point_seconds

    if left is not None and point_seconds(plan, point) > left:
        return (f"not run: its planned cost ({point_seconds(plan, point):.0f} s at most) exceeds what is left "
                f"({max(left, 0):.0f} s) of the job's time limit ({time_limit:.0f} s); rerun with more "
                f"runtime (--set-resources sweep_batch:runtime=...)")  # fmt: skip
    if mem_limit_mb is not None and BASE_MB["solver"] + point_mb(plan, point) > mem_limit_mb:
        return (f"not run: its planned memory ({point_mb(plan, point):.1f} MB of arrays beside the job's "
                f"{BASE_MB['solver']} MB) exceeds the job's memory limit ({mem_limit_mb:.0f} MB); rerun with "
                f"more memory (--set-resources sweep_batch:mem_mb=...)")  # fmt: skip
    return None


def run_batch(
    plan: ScenePlan,
    batch: str,
    out_csv,
    runs_dir,
    reference_file=None,
    cache=None,
    time_limit=None,
    mem_limit_mb=None,
) -> pd.DataFrame:
    """Run (or take from the cache) every point of one batch and write its rows of the metrics table.

    ``time_limit`` (seconds) and ``mem_limit_mb``: the limits of this job's scheduler, which kills a
    job that passes either (None: no limit). A point that is not in the cache and whose planned
    cost (:func:`pictune.study.resources.point_seconds`, an upper bound) no longer fits in what is
    left of the time, or whose planned arrays (:func:`pictune.study.resources.point_mb`) beside the
    job's resident base do not fit in its memory, is not solved: its row has status ``not_run`` and
    says why, so the job ends within its limits with every finished run recorded. The job's params
    carry its runtime and memory, so a rerun with more (``--set-resources sweep_batch:runtime=...``
    or ``mem_mb=...``) reruns it, taking the finished runs from the cache and solving the rest."""
    start = time.monotonic()
    scene = plan.scene()
    ref = reference_values(plan, scene, reference_file)
    store = RunStore(runs_dir, cache)
    rows = []
    for point in plan.batches[batch]:
        params = {**point.params(), **plan.limits}
        left = None if time_limit is None else time_limit - (time.monotonic() - start)
        limited = left is not None or mem_limit_mb is not None
        reason = None
        if limited and not store.has(point.id, scene, "pic", params):
            reason = _refusal(plan, point, left, time_limit, mem_limit_mb)
        if reason:
            log.warning("%s: %s", point.id, reason)
            rows.append({**_point_columns(plan, point), "status": NOT_RUN, "failure_reason": reason})
            continue
        ds, reused = store.get(point.id, scene, "pic", params)
        a = ds.attrs
        log.info(
            "%s: %s%s, %.3f s%s",
            point.id,
            a["status"],
            f" ({a['failure_reason']})" if a["failure_reason"] else "",
            a["wall_seconds"],
            " (stored)" if reused else "",
        )
        rows.append({**run_row(plan, point, ds, store.path(point.id)), **evaluate_point(plan, ds, scene, ref)})
    df = manifest_frame(rows)
    write_csv(df, out_csv)
    return df


__all__ = ["run_reference", "copy_reference", "run_batch", "run_row", "NOT_RUN"]
