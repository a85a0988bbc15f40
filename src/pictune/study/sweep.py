"""Workflow steps: the reference run, a batch of sweep points, the aggregate metrics table.

Each sweep point's result is its own file, ``results/{scene}/runs/{point id}.nc``, carrying a
``run_key`` attribute: a hash of the scene (with its snapshot times), the solver parameters, the
run limits and the solver code. A batch reuses a stored file whose key matches and that reads back
completely; anything else (missing, truncated, corrupt, stale) is recomputed and said so in the log.
So an interrupted or changed sweep recomputes only the points that need it.
"""
from __future__ import annotations

import csv
import hashlib
import json
import logging
import os
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from ..results import ResultError, code_hash, read, write
from ..run import run
from .config import ScenePlan
from .evaluate import evaluate, exact_reference, lagrangian_reference

log = logging.getLogger("pictune.study")

ID_COLUMNS = ["scene", "method", "h", "tau", "sigma", "ppc", "status", "failure_time", "failure_reason",
              "wall_seconds", "steps", "particles", "run_file"]


def run_key(scene, params: dict) -> str:
    blob = json.dumps([scene.resolved(), list(scene.snapshots), params, code_hash()], sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:20]


def stored_or_run(path: Path, scene, method: str, params: dict):
    """Reuse the run stored at ``path`` if it reads back and its run_key matches, else run and
    store it. Returns (dataset, reused)."""
    key = run_key(scene, params)
    if path.exists():
        try:
            ds = read(path)
            if ds.attrs.get("run_key") == key:
                return ds, True
            log.info("%s: stale (different scene, parameters or solver code); recomputing", path)
        except ResultError as exc:
            log.warning("%s; recomputing", exc)
    ds = run(scene, method, **params)
    ds.attrs["run_key"] = key
    write(ds, path)
    return ds, False


def write_csv(df: pd.DataFrame, path) -> None:
    """Atomic CSV write (temporary file, then rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        df.to_csv(tmp, index=False)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def run_reference(plan: ScenePlan, out) -> None:
    """The scene's Lagrangian reference run, at the snapshots the scene's metrics need; with
    ``method: file``, the given file, checked (same problem, every needed snapshot) and copied."""
    if plan.reference["method"] == "file":
        copy_reference(plan, plan.reference["path"], out)
        return
    params = {k: v for k, v in plan.reference.items() if k != "method"}
    params.update(plan.limits)
    ds, reused = stored_or_run(Path(out), plan.scene(), "lagrangian", params)
    log.info("reference %s: %s (%s)", out, ds.attrs["status"], "reused" if reused else f"{ds.attrs['wall_seconds']:.2f} s")
    if ds.attrs["status"] != "ok":
        raise RuntimeError(f"the reference run of scene {plan.name!r} failed: {ds.attrs['failure_reason']} at "
                           f"t = {ds.attrs['failure_time']:.4g}; refine it or change its parameters "
                           f"(config key 'scenes.{plan.name}.reference')")


def copy_reference(plan: ScenePlan, path, out) -> None:
    ds = read(path)
    scene = plan.scene()
    times = ds["time"].values
    missing = [t for t in scene.snapshots if not np.any(np.abs(times - t) < 1e-9)]
    if ds.attrs.get("scene") != scene.name or missing:
        raise ResultError(f"reference file {path} does not fit scene {plan.name!r}: it holds scene "
                          f"{ds.attrs.get('scene')!r}" + (f" and lacks the snapshots {missing}" if missing else ""))
    write(ds.sel(time=list(scene.snapshots), method="nearest"), out)


def reference_values(plan: ScenePlan, scene, reference_file=None) -> dict:
    if plan.reference["method"] == "exact":
        return exact_reference(scene, plan.options)
    return lagrangian_reference(read(reference_file), scene, plan.options)


def _stamp(path: Path) -> dict:
    """Size and modification time of a stored run, recorded with its row: a later change of the file
    (truncation, overwrite, deletion) is then seen without reading it (:func:`damaged_runs`)."""
    st = path.stat()
    return {"run_bytes": st.st_size, "run_mtime_ns": st.st_mtime_ns}


def damaged_runs(plan: ScenePlan, root=".") -> dict:
    """Batches of ``plan`` whose recorded run files are now missing or changed.

    Returns {batch csv path: [damaged run files]} for the batches whose table exists. The workflow
    removes such a batch's table before building the DAG, so the batch reruns: it recomputes the
    damaged points and reuses the others.
    """
    out = {}
    for batch in plan.batches:
        table = Path(root) / "results" / plan.name / "batches" / f"{batch}.csv"
        if not table.exists():
            continue
        with open(table, newline="") as fh:
            rows = list(csv.DictReader(fh))
        bad = []
        for row in rows:
            run_file = Path(root) / row.get("run_file", "")
            try:
                st = run_file.stat()
                changed = (str(st.st_size) != row.get("run_bytes") or str(st.st_mtime_ns) != row.get("run_mtime_ns"))
            except OSError:
                changed = True
            if changed:
                bad.append(str(run_file))
        if bad:
            out[str(table)] = bad
    return out


def run_batch(plan: ScenePlan, batch: str, out_csv, runs_dir, reference_file=None) -> pd.DataFrame:
    """Run (or reuse) every point of one batch and write its rows of the metrics table."""
    scene = plan.scene()
    ref = reference_values(plan, scene, reference_file)
    runs_dir = Path(runs_dir)
    runs_dir.mkdir(parents=True, exist_ok=True)
    rows = []
    for point in plan.batches[batch]:
        params = {**point.params(), **plan.limits}
        path = runs_dir / f"{point.id}.nc"
        for stale in runs_dir.glob(f".{path.name}.*.tmp"):  # left by a killed job of this batch
            stale.unlink(missing_ok=True)
        ds, reused = stored_or_run(path, scene, "pic", params)
        a = ds.attrs
        log.info("%s: %s%s, %.3f s%s", point.id, a["status"], f" ({a['failure_reason']})" if a["failure_reason"] else "",
                 a["wall_seconds"], " (stored)" if reused else "")
        row = {"scene": plan.name, "method": "pic", "h": point.h, "tau": point.tau, "sigma": point.sigma,
               "ppc": point.ppc, "status": a["status"], "failure_time": a["failure_time"],
               "failure_reason": a["failure_reason"], "wall_seconds": a["wall_seconds"], "steps": a["steps"],
               "particles": a["particles"], "run_file": str(path), **_stamp(path)}
        row.update(dict(point.extra))
        row.update(evaluate(ds, scene, ref, plan.metrics, plan.options))
        rows.append(row)
    df = pd.DataFrame(rows)
    write_csv(df, out_csv)
    return df


def aggregate(plan: ScenePlan, batch_files, out_csv) -> pd.DataFrame:
    """Concatenate the batches' rows into the scene's metrics table; every planned point must be
    there exactly once (a missing or duplicated row is an error, never silently dropped)."""
    df = pd.concat([pd.read_csv(f) for f in batch_files], ignore_index=True)
    expected = len(plan.points)
    if len(df) != expected:
        raise RuntimeError(f"scene {plan.name!r}: {len(df)} metric rows for {expected} planned runs")
    df = df.sort_values(["ppc", "h", "tau"], ascending=[True, False, True]).reset_index(drop=True)
    write_csv(df, out_csv)
    return df


def metrics_html(metrics_csv, plan: ScenePlan, out_html) -> None:
    """The metrics table as an HTML page, for the Snakemake report (shown as a table, not a link)."""
    df = pd.read_csv(metrics_csv).drop(columns=["run_file", "run_bytes", "run_mtime_ns"], errors="ignore")
    counts = df["status"].value_counts().to_dict()
    head = (f"<h2>Scene {plan.name}: {len(df)} PIC runs</h2><p>"
            + ", ".join(f"{k}: {v}" for k, v in sorted(counts.items()))
            + f". Reference: {plan.reference}. Metrics: {', '.join(plan.metrics)}.</p>")
    table = df.to_html(index=False, float_format=lambda v: f"{v:.4g}", na_rep="", border=0, classes="metrics")
    style = ("<style>table.metrics{border-collapse:collapse;font:12px sans-serif}"
             "table.metrics td,table.metrics th{padding:2px 6px;border-bottom:1px solid #ddd;text-align:right}</style>")
    Path(out_html).write_text(f"<html><head><meta charset='utf-8'>{style}</head><body>{head}{table}</body></html>")


def configure_logging(path=None):
    """Log to the job's log file (Snakemake ``log:``) and to stderr."""
    handlers = [logging.StreamHandler()]
    if path:
        handlers.append(logging.FileHandler(path, mode="w"))
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(message)s", handlers=handlers, force=True)


__all__ = ["run_reference", "run_batch", "aggregate", "metrics_html", "configure_logging", "write_csv"]
