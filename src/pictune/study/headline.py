"""The report's front page (``reports/headline.rst``, Snakemake's global ``report:`` description):
each scene's answer in a few lines, read from its tables only, with a link to its figures.

Above the text, a picture per tuned scene that has a reference run (:func:`pictured`; drawn by
:func:`pictune.study.answer.answer_figure`): the recommended run against the reference and each
variant's front of the combined error against run time. Per scene: how many runs are ok (and of
those noisy), unstable or nonphysical; where the scene bisects its stability boundary, sigma_max
per variant; and its best run: the tuned run (smallest combined error, results/{scene}/tuning.csv)
where the scene tunes, else the stable run with the smallest first error column, with its errors.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from . import output, paths
from .analysis import adaptive_row, combined_error, noisy_flags, rst_text
from .model import ScenePlan


def _counts(m: pd.DataFrame) -> str:
    ok = m["status"] == "ok"
    noisy = int((ok & noisy_flags(m)).sum())
    parts = [f"{int(ok.sum())} ok" + (f" ({noisy} noisy)" if "noisy" in m else "")]
    parts += [f"{n} {s}" for s, n in sorted(m.loc[~ok, "status"].value_counts().items())]
    return f"{len(m)} PIC runs: " + ", ".join(parts)


def _run(row, columns, plan=None) -> str:
    step = f"sigma {row['sigma']:.3g}" if adaptive_row(row, plan) else f"tau {row['tau']:.3g}"
    errs = ", ".join(f"{c} {row[c]:.2g}" for c in columns if c in row and np.isfinite(row[c]))
    return f"{row['variant']}, h {row['h']:g}, {step}, ppc {int(row['ppc'])} ({errs}; {row['wall_seconds']:.2g} s)"


def scene_lines(plan: ScenePlan, metrics_csv, boundary_csv=None, tuning_csv=None, carry_over_csv=None) -> list[str]:
    """The headline of one scene, as reStructuredText lines."""
    m = pd.read_csv(metrics_csv)
    lines = [f"- **{plan.name}** (`{plan.name}`_): {_counts(m)}."]
    if carry_over_csv:
        from .carry_over import verdict

        texts = verdict(pd.read_csv(carry_over_csv), plan)
        lines += [f"  Carry-over from {plan.carry_over['from']}: {text}" for text in texts]
    if boundary_csv:
        b = pd.read_csv(boundary_csv)
        ranges = [
            f"{v} {g['sigma_max'].min():.2g} to {g['sigma_max'].max():.2g}"
            for v, g in b.groupby("variant", sort=False)
            if np.isfinite(g["sigma_max"]).any()
        ]
        if ranges:
            lines.append(f"  Stability boundary sigma_max over h and ppc: {'; '.join(ranges)}.")
    columns = plan.error_columns
    if tuning_csv:
        lines += agreement_lines(plan, metrics_csv, boundary_csv)
        t = pd.read_csv(tuning_csv)
        best = t[t["kind"] == "best_for_ppc"].dropna(subset=["combined_error"])
        combine = (plan.tuning or {}).get("combine") or columns
        if len(best):
            row = best.loc[best["combined_error"].idxmin()]
            lines.append(f"  Tuned (combined error {row['combined_error']:.2g}): {_run(row, combine, plan)}.")
            return lines
    ok = m[m["status"] == "ok"].copy()
    if len(ok) and columns:
        ok["combined"] = combined_error(ok, columns)
        ok = ok[np.isfinite(ok["combined"])]
        if len(ok):
            lines.append(f"  Best run (RMS of the errors): {_run(ok.loc[ok['combined'].idxmin()], columns, plan)}.")
    return lines


def agreement_lines(plan: ScenePlan, metrics_csv, boundary_csv=None) -> list[str]:
    """The answer to the paper's claim on the front page: per variant, the cheapest run that agrees in
    detail (:func:`pictune.study.analysis.variants_table`: at the end time and at every time of
    ``metric_options.also_at``, confirmed by the next finer h where the sweep has one), its cost and the
    sigma range of the agreeing runs at its (h, ppc); the variants that never agree, by name."""
    from .analysis import variants_table

    v = variants_table(plan, metrics_csv, boundary_csv)
    times = plan.options.get("also_at", [])
    when = f" at t = {', '.join(f'{t:g}' for t in [*times, plan.scene().t_end])}" if times else ""
    tol = 100 * (plan.tuning or {}).get("agreement", 0.01)
    yes = [
        f"{r['variant']} at {r['agreement']} ({r['agreement_seconds']:.2g} s; {int(r['agreement_runs'])} runs agree, "
        f"sigma {r['agreement_sigma']} at that h and ppc)"
        for _, r in v.iterrows()
        if r["agreement"] != "none"
    ]
    no = [r["variant"] for _, r in v.iterrows() if r["agreement"] == "none"]
    text = f"  Agreement in detail (each quantity within {tol:g}%, not noisy{when}): "
    text += "; ".join(yes) if yes else "no run"
    if no:
        text += f"; never: {', '.join(no)}"
    return [text + "."]


def pictured(plans: dict) -> list[str]:
    """The scenes whose answer the front page shows as a picture: those that tune and have a
    reference run to draw the recommended run against."""
    return [name for name, p in plans.items() if p.tuning and p.has_reference_run]


def tables(plans: dict) -> dict:
    """{scene: {"metrics": path, and "boundary", "tuning", "carry_over" where the scene has them, and
    "reference" where the front page pictures it}}: the files the front page reads (rule headline's
    inputs)."""
    out = {}
    for name, p in plans.items():
        out[name] = {"metrics": paths.of(paths.METRICS, scene=name)}
        if p.boundary:
            out[name]["boundary"] = paths.of(paths.BOUNDARY, scene=name)
        if p.tuning:
            out[name]["tuning"] = paths.of(paths.TUNING, scene=name)
        if p.carry_over:
            out[name]["carry_over"] = paths.of(paths.CARRY_OVER, scene=name)
    for name in pictured(plans):
        out[name]["reference"] = paths.of(paths.REFERENCE, scene=name)
    return out


def picture_path(scene: str) -> str:
    """Where the front page's picture of ``scene`` is written (PNG; its PDF beside it where the study
    asks for PDFs), relative to the study folder, as the report embeds it."""
    return f"reports/{scene}/answer.png"


def headline(plans: dict, inputs: dict, out_rst, pictures: dict | None = None) -> str:
    """Write the front page for every scene of ``plans``; ``inputs`` maps a scene to its tables
    (``metrics``, and ``boundary`` and ``tuning`` where the scene has them); ``pictures`` maps a scene
    to its picture's (path, caption), embedded above the text (Snakemake's ``embeddedfigure``
    directive, which its report defines: the file is read from the study folder when the report is
    built)."""
    lines = [
        "pictune: PIC discretisation tuned against a Lagrangian reference",
        "=================================================================",
        "",
        "Each scene's answer, from its tables (``results/{scene}/metrics.csv``, ``metrics.nc``, "
        "``boundary.csv``, ``tuning.csv``); the link opens the scene's figures and tables. sigma is the "
        "Courant number on the ambient sound speed (on ``max(c + |v|)`` for an adaptive step); errors are "
        "relative to the reference (docs/metrics.md).",
        "",
    ]
    for path, text in (pictures or {}).values():
        lines += [f".. embeddedfigure:: {path}", "   :width: 100%", "", f"   {rst_text(text)}", ""]
    for name, plan in plans.items():
        f = inputs[name]
        lines += scene_lines(plan, f["metrics"], f.get("boundary"), f.get("tuning"), f.get("carry_over"))
    text = "\n".join(lines) + "\n"
    output.write_text(out_rst, text)
    return text
