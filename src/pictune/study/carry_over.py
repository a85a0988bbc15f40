"""Does the 1-D tuning carry over to more dimensions? The carry-over table of a multi-D scene
(config key ``scenes.<name>.carry_over``; issue 23, section 4).

A multi-D scene names a 1-D scene of the same study (``carry_over: {from: <scene>}``) that sweeps
the same problem at the same (variant, h, sigma) and at the counterpart of each ppc: the same
particles per cell in total (``ppc: total``, the default: the same cost per cell), or the same
particles along each axis (``ppc: per_axis``: s for s^D, the same particle spacing along a ray).
:func:`pictune.study.checks.counterpart_ppc` is that mapping and
:func:`pictune.study.checks.carry_over` the plan's check of it.

Per (variant, h, ppc) the table gives the sigma that the 1-D sweep tunes (the smallest combined
error of its stable runs), the multi-D run at that sigma (stable or not, its combined error and
its anisotropies) against the multi-D run the multi-D sweep tunes itself, and their ratio; the
largest stable sigma of each sweep, and the bisected sigma_max of each scene that bisects. One
``overall`` row per variant does the same over every (h, sigma, ppc): the 1-D study's tuned run,
run on the multi-D grid, against the multi-D study's own tuned run.

The combined error (:func:`pictune.study.analysis.combined_error`) is taken over the error
columns both scenes measure (the multi-D scene's on its angle-averaged profile, under the 1-D
names), so both sides answer the same question; the anisotropies, which a 1-D run has not, are
shown beside it. The tuning carries over at a (variant, h, ppc) when the multi-D run at the 1-D
sigma is stable and its combined error is within ``tolerance`` (relative) of the multi-D best.

Table-only code: reads the two scenes' metrics.csv (and boundary.csv where they bisect).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from . import output
from .analysis import _markdown, _table, combined_error, summary_html
from .checks import counterpart_ppc
from .model import ScenePlan
from .tables import write_csv

KEY = ["variant", "h", "ppc"]


def _errors(df: pd.DataFrame, columns) -> pd.DataFrame:
    df = df.assign(sigma_key=df["sigma"].round(12), ok=df["status"] == "ok")
    df["combined_error"] = combined_error(df, columns)
    df.loc[~df["ok"], "combined_error"] = np.nan
    return df


def _best(df: pd.DataFrame):
    """The stable row with the smallest finite combined error, or None."""
    ok = df[df["ok"] & np.isfinite(df["combined_error"])]
    return None if ok.empty else ok.loc[ok["combined_error"].idxmin()]


def _largest_stable(df: pd.DataFrame) -> float:
    s = df.loc[df["ok"], "sigma"]
    return float(s.max()) if len(s) else np.nan


def _sigma_max(b, variant, h, ppc) -> float:
    """sigma_max of (variant, h, ppc) in boundary table ``b`` (None: the scene does not bisect)."""
    if b is None:
        return np.nan
    row = b[(b["variant"] == variant) & np.isclose(b["h"], h) & (b["ppc"] == ppc)]
    return float(row["sigma_max"].iloc[0]) if len(row) else np.nan


def _row(kind, variant, tuned_1d, md_at, best_md, anisotropy, tolerance) -> dict:
    """One row of the table: the 1-D tuned run, the multi-D run at its point, the multi-D tuned run."""
    row = {"kind": kind, "variant": variant}
    for name in ("h", "ppc", "sigma"):
        row[f"{name}_1d"] = np.nan if tuned_1d is None else tuned_1d[name]
    row["error_1d"] = np.nan if tuned_1d is None else tuned_1d["combined_error"]
    row["status_2d_at_1d"] = "" if md_at is None else md_at["status"]
    row["error_at_1d"] = np.nan if md_at is None else md_at["combined_error"]
    for c in anisotropy:
        row[f"{c}_at_1d"] = np.nan if md_at is None else md_at.get(c, np.nan)
    for name in ("h", "ppc", "sigma"):
        row[f"{name}_tuned"] = np.nan if best_md is None else best_md[name]
    row["error_tuned"] = np.nan if best_md is None else best_md["combined_error"]
    for c in anisotropy:
        row[f"{c}_tuned"] = np.nan if best_md is None else best_md.get(c, np.nan)
    ratio = row["error_at_1d"] / row["error_tuned"] if row["error_tuned"] > 0 else np.nan
    row["ratio"] = ratio
    row["carries_over"] = bool(md_at is not None and md_at["ok"] and np.isfinite(ratio) and ratio <= 1 + tolerance)
    return row


def table(plan: ScenePlan, source: ScenePlan, metrics_csv, source_metrics_csv, boundary_csv=None,
          source_boundary_csv=None) -> tuple[pd.DataFrame, list]:  # fmt: skip
    """The carry-over table of multi-D scene ``plan`` from 1-D scene ``source`` and the columns of its
    combined error. Rows ``pair`` (one per (variant, h, ppc) of ``plan``) and ``overall`` (one per
    variant); the grid's columns are named ``..._at_1d`` (the multi-D run at the 1-D tuned point)
    and ``..._tuned`` (the multi-D tuned run)."""
    cfg = plan.carry_over  # checked, defaults filled (pictune.study.checks.carry_over)
    columns = [c for c in plan.error_columns if c in source.error_columns]
    anisotropy = [c for c in plan.error_columns if c.startswith("anisotropy_")]
    md = _errors(pd.read_csv(metrics_csv), columns)
    od = _errors(pd.read_csv(source_metrics_csv), columns)
    # the 1-D runs that stand for the multi-D points: the counterpart ppc, the multi-D sweep's sigmas
    pairs = md[KEY].drop_duplicates()
    counterpart = {ppc: counterpart_ppc(ppc, plan.grid, cfg["ppc"]) for ppc in pairs["ppc"].unique()}
    shadow = []
    for (variant, h, ppc), sub in md.groupby(KEY):
        mine = od[(od["variant"] == variant) & np.isclose(od["h"], h) & (od["ppc"] == counterpart[ppc])]
        shadow.append(mine[mine["sigma_key"].isin(sub["sigma_key"])].assign(ppc=ppc))
    od = pd.concat(shadow, ignore_index=True)

    def at(frame, point):
        if point is None:
            return None
        hit = frame[
            (frame["variant"] == point["variant"])
            & np.isclose(frame["h"], point["h"])
            & (frame["ppc"] == point["ppc"])
            & (frame["sigma_key"] == point["sigma_key"])
        ]
        return None if hit.empty else hit.iloc[0]

    bounds = [None if f is None else pd.read_csv(f) for f in (source_boundary_csv, boundary_csv)]
    rows = []
    for (variant, h, ppc), sub in md.groupby(KEY, sort=False):
        one = od[(od["variant"] == variant) & np.isclose(od["h"], h) & (od["ppc"] == ppc)]
        tuned = _best(one)
        row = _row("pair", variant, tuned, at(sub, tuned), _best(sub), anisotropy, cfg["tolerance"])
        row["ppc_1d"] = counterpart[ppc]  # the 1-D runs' own ppc (ppc_1d above names the multi-D point's)
        row["sigma_stable_1d"] = _largest_stable(one)
        row["sigma_stable_2d"] = _largest_stable(sub)
        row["sigma_max_1d"] = _sigma_max(bounds[0], variant, h, counterpart[ppc])
        row["sigma_max_2d"] = _sigma_max(bounds[1], variant, h, ppc)
        rows.append(row)
    for variant in plan.variants:
        sub, one = md[md["variant"] == variant], od[od["variant"] == variant]
        tuned = _best(one)
        row = _row("overall", variant, tuned, at(sub, tuned), _best(sub), anisotropy, cfg["tolerance"])
        row["ppc_1d"] = np.nan if tuned is None else counterpart[tuned["ppc"]]
        row["sigma_stable_1d"] = _largest_stable(one)
        row["sigma_stable_2d"] = _largest_stable(sub)
        rows.append(row)
    out = pd.DataFrame(rows)
    out = out.rename(columns={c: c.replace("_2d", f"_{plan.grid}") for c in out if "_2d" in c})
    return out, columns


def verdict(df: pd.DataFrame, plan: ScenePlan) -> list[str]:
    """The table's answer in sentences: per variant, at how many (h, ppc) the 1-D sigma carries
    over, and how the 1-D tuned run does on the grid against the grid's own."""
    tol = plan.carry_over["tolerance"]
    lines = []
    for variant, sub in df.groupby("variant", sort=False):
        pairs = sub[sub["kind"] == "pair"]
        unstable = pairs[pairs["status_" + plan.grid + "_at_1d"].ne("ok") & pairs["sigma_1d"].notna()]
        text = (
            f"{variant}: the 1-D sigma carries over (stable, combined error within {100 * tol:g}% of the grid's "
            f"best) at {int(pairs['carries_over'].sum())} of {len(pairs)} (h, ppc)"
        )
        if len(unstable):
            text += f"; at {len(unstable)} the {plan.grid} run at the 1-D sigma is not stable"
        overall = sub[sub["kind"] == "overall"]
        if len(overall) and np.isfinite(overall["error_tuned"].iloc[0]):
            o = overall.iloc[0]
            text += (
                f". The 1-D tuned run (h {o['h_1d']:g}, sigma {o['sigma_1d']:g}, ppc {int(o['ppc_1d'])}) "
                f"has the combined error {o['error_1d']:.3g} in 1-D and {o['error_at_1d']:.3g} on the {plan.grid} "
                f"grid ({o['status_' + plan.grid + '_at_1d']}), against {o['error_tuned']:.3g} for the {plan.grid} "
                f"grid's own tuned run (h {o['h_tuned']:g}, sigma {o['sigma_tuned']:g}, ppc {int(o['ppc_tuned'])})"
            )
        lines.append(text + ".")
    return lines


def write(plan: ScenePlan, source: ScenePlan, metrics_csv, source_metrics_csv, out_csv, out_md, out_html,
          boundary_csv=None, source_boundary_csv=None) -> pd.DataFrame:  # fmt: skip
    """Write the carry-over table (CSV) and its page (Markdown and HTML, for the report)."""
    df, columns = table(plan, source, metrics_csv, source_metrics_csv, boundary_csv, source_boundary_csv)
    write_csv(df, out_csv)
    cfg = plan.carry_over
    g = plan.grid
    rule = "the same particles per cell in total" if cfg["ppc"] == "total" else "the same particles along each axis"
    blocks = [
        f"# Scene {plan.name}: does the 1-D tuning of {source.name} carry over to the {g} grid?",
        "",
        f"The 1-D scene {source.name} sweeps the same (variant, h, sigma) at the counterpart ppc "
        f"({rule}). "
        f"The combined error is the root mean square of {', '.join(columns)} (on the {g} grid taken on the "
        "angle-averaged profile); the anisotropies ((max - min) / mean over the rays) are the grid's imprint. "
        "*_1d: the 1-D tuned run (smallest combined error of the stable runs); *_at_1d: the "
        f"{g} run at that point; *_tuned: the {g} grid's own tuned run; ratio = error_at_1d / error_tuned. "
        "sigma_stable_*: the largest stable sigma of each sweep; sigma_max_*: the bisected boundary where "
        "the scene bisects.",
        "",
        *verdict(df, plan),
        "",
        _table(df),
        "",
    ]
    output.write_text(out_md, _markdown(blocks))
    output.write_text(out_html, summary_html(blocks))
    return df


__all__ = ["table", "verdict", "write"]
