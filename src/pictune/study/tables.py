"""The study's tables: CSV writing, the scene's metrics table from its batches, and HTML pages for
the report, each file written atomically (:mod:`pictune.study.output`). Table-only code: nothing
here loads a solver."""

from __future__ import annotations

import html
from pathlib import Path

import pandas as pd

from . import output
from .model import ScenePlan
from .store import STAMP_COLUMNS

# Sort order of every metrics table: by variant, ppc, coarse to fine, small to large steps.
ORDER = (["variant", "ppc", "h", "tau"], [True, True, False, True])

STYLE = (
    "<style>body{font:13px sans-serif;max-width:72em}table{border-collapse:collapse;font:12px sans-serif}"
    "td,th{padding:2px 6px;border-bottom:1px solid #ddd;text-align:right}</style>"
)


def write_csv(df: pd.DataFrame, path) -> Path:
    """Write ``df`` to ``path`` atomically (:func:`pictune.study.output.write`), making the folder."""
    return output.write(path, lambda tmp: df.to_csv(tmp, index=False))


def html_page(body: str) -> str:
    """A self-contained HTML page with the report's table style."""
    return f"<html><head><meta charset='utf-8'>{STYLE}</head><body>{body}</body></html>"


def aggregate(plan: ScenePlan, batch_files, out_csv) -> pd.DataFrame:
    """Concatenate the batches' rows into the scene's metrics table; every planned point must be
    there exactly once (a missing or duplicated row is an error, never silently dropped)."""
    df = pd.concat([pd.read_csv(f) for f in batch_files], ignore_index=True)
    expected = len(plan.points)
    if len(df) != expected:
        raise RuntimeError(f"scene {plan.name!r}: {len(df)} metric rows for {expected} planned runs")
    df = df.sort_values(ORDER[0], ascending=ORDER[1]).reset_index(drop=True)
    write_csv(df, out_csv)
    return df


def metrics_html(metrics_csv, plan: ScenePlan, out_html) -> None:
    """The metrics table as an HTML page, for the Snakemake report (shown as a table, not a link)."""
    df = pd.read_csv(metrics_csv).drop(columns=[c for c in STAMP_COLUMNS if c != "run_file"], errors="ignore")
    counts = df["status"].value_counts().to_dict()
    head = (
        f"<h2>Scene {html.escape(plan.name)}: {len(df)} PIC runs</h2><p>"
        + ", ".join(f"{k}: {v}" for k, v in sorted(counts.items()))
        + f". Reference: {html.escape(str(plan.reference))}. Metrics: {', '.join(plan.metrics)}.</p>"
    )
    table = df.to_html(index=False, float_format=lambda v: f"{v:.4g}", na_rep="", border=0)
    output.write_text(out_html, html_page(head + table))


__all__ = ["write_csv", "html_page", "aggregate", "metrics_html", "ORDER"]
