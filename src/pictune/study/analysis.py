"""The paper's question answered from the tables: error against tau / tau_max, tuned parameters,
and the summary. Everything here reads results tables only (metrics.csv, boundary.csv)."""

from __future__ import annotations

import re

import numpy as np
import pandas as pd

from . import output
from .columns import AGREEMENT, NOISE_COLUMNS, at_column
from .model import ScenePlan
from .tables import html_page, write_csv


def candidates(metrics_csv, boundary_csv=None) -> pd.DataFrame:
    """Every stable run with metrics: the sweep's rows and the boundary runs (tau = tau_max),
    with tau / tau_max where the boundary of its (variant, h, ppc) is known."""
    df = pd.read_csv(metrics_csv).assign(source="sweep")
    if boundary_csv:
        b = pd.read_csv(boundary_csv)
        at = b[np.isfinite(b["tau_max"])].assign(
            source="boundary", status="ok", tau=lambda d: d["tau_max"], sigma=lambda d: d["sigma_max"]
        )
        df = pd.concat(
            [df, at.drop(columns=[c for c in at if c not in df and c not in ("source",)])], ignore_index=True
        )
        df = df.merge(b[["variant", "h", "ppc", "tau_max"]], on=["variant", "h", "ppc"], how="left")
        df["tau_ratio"] = df["tau"] / df["tau_max"]
    return df[df["status"] == "ok"].reset_index(drop=True)


def pareto_front(cost: np.ndarray, err: np.ndarray) -> np.ndarray:
    """Indices of the runs no other run beats in both cost and error, by increasing cost."""
    order = np.lexsort((err, cost))
    front, best = [], np.inf
    for i in order:
        if err[i] < best:
            front.append(i)
            best = err[i]
    return np.array(front, dtype=int)


def combined_error(df: pd.DataFrame, columns) -> pd.Series:
    """Root mean square of the relative errors in ``columns`` (NaN if any is missing). The default
    columns (a scene's :attr:`~pictune.study.model.ScenePlan.error_columns`) include the central
    density, temperature and entropy errors and the noise columns where the scene measures them; a
    noise of 0.1 (RMS v / c or delta rho / rho) weighs like a 10% relative error."""
    return np.sqrt((df[list(columns)] ** 2).mean(axis=1, skipna=False))


def tuning(plan: ScenePlan, metrics_csv, out_csv, boundary_csv=None) -> pd.DataFrame:
    """For each variant and ppc the run with the smallest combined error; for each variant and error
    budget on ``budget_metric`` the cheapest run (wall seconds) that meets it."""
    cfg = plan.tuning
    columns = cfg.get("combine") or plan.error_columns
    df = candidates(metrics_csv, boundary_csv)
    df["combined_error"] = combined_error(df, columns)
    keep = (
        ["variant", "ppc", "h", "tau", "sigma"]
        + (["tau_ratio"] if "tau_ratio" in df else [])
        + ["combined_error", *columns]
        + (["noisy"] if "noisy" in df else [])
        + ["wall_seconds", "source", "run_file"]
    )
    rows = []
    for _, sub in df.groupby(["variant", "ppc"]):
        sub = sub[np.isfinite(sub["combined_error"])]
        if len(sub):
            rows.append({"kind": "best_for_ppc", "budget": np.nan, **sub.loc[sub["combined_error"].idxmin(), keep]})
    metric = cfg["budget_metric"]
    for variant in plan.variants:
        of_variant = df[df["variant"] == variant]
        for budget in cfg["budgets"]:
            ok = of_variant[of_variant[metric] <= budget]
            row = {"kind": f"cheapest_{metric}", "budget": budget, "variant": variant}
            rows.append({**row, **ok.loc[ok["wall_seconds"].idxmin(), keep]} if len(ok) else row)
    out = pd.DataFrame(rows)
    write_csv(out, out_csv)
    return out


def claim(plan: ScenePlan, metrics_csv, boundary_csv, out_csv) -> pd.DataFrame:
    """Per (variant, h, ppc) and metric: the error at the smallest tau of the sweep and at tau_max,
    and their ratio (above 1: the run at the boundary is the more accurate)."""
    df = candidates(metrics_csv, boundary_csv)
    rows = []
    for (variant, h, ppc), sub in df.groupby(["variant", "h", "ppc"]):
        sub = sub.sort_values("tau")
        small = sub[sub["source"] == "sweep"].head(1)
        edge = sub[sub["source"] == "boundary"]
        if not len(small) or not len(edge):
            continue
        for col in plan.error_columns:
            e_small, e_edge = float(small[col].iloc[0]), float(edge[col].iloc[0])
            rows.append(
                {
                    "variant": variant,
                    "h": h,
                    "ppc": ppc,
                    "metric": col,
                    "tau_small": float(small["tau"].iloc[0]),
                    "tau_ratio_small": float(small["tau_ratio"].iloc[0]),
                    "error_small_tau": e_small,
                    "tau_max": float(edge["tau"].iloc[0]),
                    "error_at_tau_max": e_edge,
                    "improvement": e_small / e_edge if e_edge > 0 else np.nan,
                }
            )
    out = pd.DataFrame(rows)
    write_csv(out, out_csv)
    return out


def _table(df: pd.DataFrame, fmt="{:.3g}") -> pd.DataFrame:
    """``df`` as the summary shows it: finite floats to 3 digits, missing values empty, the rest as
    text (the same cells in the Markdown and the HTML)."""

    def cell(v):
        if isinstance(v, (float, np.floating)):
            return fmt.format(v) if np.isfinite(v) else ""
        return str(v)

    return df.map(cell)


PAPER_METHOD = "the paper's method"


def noisy_flags(df: pd.DataFrame) -> pd.Series:
    """The ``noisy`` flag as booleans (the CSV holds text), the one reading of it (the summary's
    agreement and the front page's counts). A scene that does not measure noise has no ``noisy``
    column and no noisy run; a run whose flag is missing (its noise could not be measured, e.g. too
    few cells in the cavity: :func:`pictune.metrics.is_noisy` gives NaN) counts as noisy, so it never
    passes for clean."""
    if "noisy" not in df:
        return pd.Series(False, index=df.index)
    return df["noisy"].map(lambda v: str(v).strip().lower() not in ("false", "0", "0.0"))


def adaptive_row(row, plan: ScenePlan | None = None) -> bool:
    """Whether a table row is a run of an adaptive step (its tau is then nominal, sigma h / c0): the
    row's option column ``timestep`` where the table has one (metrics.csv), else the variant's options
    in the plan (tuning.csv has no option columns)."""
    options = dict(plan.variants.get(row["variant"], ())) if plan is not None else {}
    return str(row.get("timestep", options.get("timestep", "fixed"))) == "adaptive"


def run_where(run, plan: ScenePlan | None = None) -> str:
    step = f"courant={run['sigma']:g}" if adaptive_row(run, plan) else f"tau={run['tau']:.3g}"
    return f"h={run['h']:g} {step} ppc={int(run['ppc'])}"


def agreement_frame(plan: ScenePlan, df: pd.DataFrame, tol: float) -> pd.DataFrame:
    """Per run of ``df`` (a metrics table): ``excess``, the largest error over ``tol`` among the
    criteria of agreement in detail (:data:`AGREEMENT` that the scene measures, at the end and at
    each time of ``metric_options.also_at``); ``agrees``, whether it is at most 1 and the run is not
    noisy at any of those times; and ``confirmed``, whether the run at the sweep's next finer h with
    the same variant, sigma (or tau) and ppc agrees too (False where the sweep has no finer h)."""
    times = plan.options.get("also_at", [])
    base = [c for c in AGREEMENT if c in plan.error_columns]
    criteria = base + [at_column(c, t) for t in times for c in base]
    out = pd.DataFrame(index=df.index)
    out["excess"] = df[criteria].div(tol).max(axis=1, skipna=False) if criteria else 0.0
    noisy = noisy_flags(df)
    if "noisy" in df:  # a scene that measures noise measures it at every time
        for t in times:
            col = at_column("noisy", t)
            noisy = noisy | noisy_flags(df[[col]].rename(columns={col: "noisy"}))
    out["noisy_any"] = noisy
    out["agrees"] = (out["excess"] <= 1) & ~noisy
    step = "tau" if plan.step_axis == "tau" else "sigma"
    hs = sorted(df["h"].unique())
    agreeing = {
        (r.variant, round(float(r.h), 12), round(float(getattr(r, step)), 12), int(r.ppc))
        for r in df[out["agrees"]].itertuples()
    }

    def finer(r):
        smaller = [h for h in hs if h < r.h * (1 - 1e-9)]
        if not smaller:
            return None
        return (r.variant, round(float(max(smaller)), 12), round(float(getattr(r, step)), 12), int(r.ppc)) in agreeing

    check = [finer(r) for r in df.itertuples()]
    out["has_finer"] = [c is not None for c in check]
    out["confirmed"] = [bool(a) and bool(c) for a, c in zip(out["agrees"], check)]
    out.attrs["criteria"] = criteria
    return out


def agreement_pick(runs: pd.DataFrame, verdicts: pd.DataFrame):
    """The run of ``runs`` that answers the paper's claim: the cheapest (wall seconds) whose next
    finer h agrees too, else the cheapest that agrees; None when none agrees. ``verdicts`` is
    :func:`agreement_frame` of those runs."""
    v = verdicts.loc[runs.index]
    pick = runs[v["confirmed"]] if v["confirmed"].any() else runs[v["agrees"]]
    return pick.loc[pick["wall_seconds"].idxmin()] if len(pick) else None


def scored(plan: ScenePlan, metrics_csv, boundary_csv=None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The tuned scene's stable runs (:func:`candidates`) with their ``combined_error`` (the tuning's
    columns), and their :func:`agreement_frame` at the tuning's tolerance."""
    cfg = plan.tuning or {}
    df = candidates(metrics_csv, boundary_csv)
    df["combined_error"] = combined_error(df, cfg.get("combine") or plan.error_columns)
    return df, agreement_frame(plan, df, cfg.get("agreement", 0.01))


def recommended_run(plan: ScenePlan, metrics_csv, boundary_csv=None, runs=None) -> tuple[pd.Series, str]:
    """The run the front page shows for a tuned scene, and why it is that one: over every variant,
    the cheapest run that agrees in detail (:func:`agreement_pick`), else the tuned run (the smallest
    combined error of :func:`tuning`'s columns; :func:`variants_table` gives both per variant).
    ``runs``: :func:`scored` of the same tables, where the caller has it already."""
    df, verdicts = runs if runs is not None else scored(plan, metrics_csv, boundary_csv)
    run = agreement_pick(df, verdicts)
    if run is not None:
        confirmed = bool(verdicts.loc[run.name, "confirmed"])
        return run, "the cheapest run that agrees in detail" + (
            ", confirmed by the next finer h" if confirmed else " (its next finer h does not confirm it)"
        )
    ranked = df[np.isfinite(df["combined_error"])]
    if not len(ranked):
        raise ValueError(f"{metrics_csv}: no stable run with every error measured, so no run to recommend")
    return ranked.loc[ranked["combined_error"].idxmin()], "no run agrees in detail; the smallest combined error"


def variants_table(plan: ScenePlan, metrics_csv, boundary_csv=None) -> pd.DataFrame:
    """Per variant: tau_max at the reference point (h, ppc), the errors, noise and cost of its best
    run (smallest combined error), and the cheapest run that agrees in detail: every quantity of
    :data:`AGREEMENT` that the scene measures within the tuning's ``agreement``, and not noisy. When
    no run agrees, the run closest to agreeing (smallest largest error over the tolerance) and the
    criteria it fails, with their values."""
    cfg = plan.tuning or {}
    tol = cfg.get("agreement", 0.01)
    point = cfg.get("reference_point", {})
    h0, ppc0 = point.get("h", 0.005), point.get("ppc", 8)
    columns = cfg.get("combine") or plan.error_columns
    criteria = [c for c in AGREEMENT if c in plan.error_columns]
    df = candidates(metrics_csv, boundary_csv)
    df["combined_error"] = combined_error(df, columns)
    verdicts = agreement_frame(plan, df, tol)
    every = verdicts.attrs["criteria"]
    noise = [c for c in NOISE_COLUMNS if c in df]
    b = pd.read_csv(boundary_csv) if boundary_csv else None
    rows = []
    for variant in plan.variants:
        sub = df[df["variant"] == variant]
        row = {"variant": variant}
        if b is not None:
            at = b[(b["variant"] == variant) & np.isclose(b["h"], h0) & (b["ppc"] == ppc0)]
            row[f"tau_max(h={h0:g}, ppc={ppc0})"] = float(at["tau_max"].iloc[0]) if len(at) else np.nan
        ranked = sub[np.isfinite(sub["combined_error"])]
        if len(ranked):
            best = ranked.loc[ranked["combined_error"].idxmin()]
            row["best"] = run_where(best, plan)
            row.update(best_combined_error=best["combined_error"], best_seconds=best["wall_seconds"])
            row.update({f"best_{c}": best[c] for c in [*criteria, *noise]})
        # The largest error over its tolerance, over the criteria (noise counts as failed when noisy).
        v = verdicts.loc[sub.index]
        excess = v["excess"]
        agree = sub[v["agrees"]]
        confirmed = sub[v["confirmed"]]
        row["agreement_runs"] = len(agree)
        if len(agree):
            run = agreement_pick(sub, v)
            same = agree[np.isclose(agree["h"], run["h"]) & (agree["ppc"] == run["ppc"])]
            why = "the next finer h does not agree" if v.loc[run.name, "has_finer"] else "no finer h in the sweep"
            row.update(
                agreement=run_where(run, plan) + ("" if len(confirmed) else f" (unconfirmed: {why})"),
                agreement_seconds=run["wall_seconds"],
                agreement_sigma=f"{same['sigma'].min():g} to {same['sigma'].max():g}",
                fails="",
            )
        else:
            closest = sub[np.isfinite(excess)]
            if len(closest):
                near = closest.loc[excess[closest.index].idxmin()]
                failed = [f"{c} {near[c]:.3g}" for c in every if near[c] > tol]
                failed += (
                    ["noisy (" + ", ".join(f"{c} {near[c]:.3g}" for c in noise) + ")"]
                    if verdicts.loc[near.name, "noisy_any"]
                    else []
                )
                fails = f"closest {run_where(near, plan)}: " + "; ".join(failed)
                row.update(agreement="none", agreement_seconds=np.nan, fails=fails)
            else:
                row.update({"agreement": "none", "agreement_seconds": np.nan, "fails": "no stable run measured"})
        rows.append(row)
    return pd.DataFrame(rows)


def variant_list(plan: ScenePlan) -> str:
    """'pic (the paper's method), blend (transfer=blend, flip_fraction=0.5)': each variant and its options."""
    return ", ".join(
        f"{name} ({', '.join(f'{k}={v}' for k, v in opts) or PAPER_METHOD})" for name, opts in plan.variants.items()
    )


def summary(plan: ScenePlan, metrics_csv, boundary_csv, tuning_csv, claim_csv, out_md, out_html) -> str:
    """The paper's question and this run's answer, in numbers from the tables only."""
    m = pd.read_csv(metrics_csv)
    b = pd.read_csv(boundary_csv)
    t = pd.read_csv(tuning_csv)
    c = pd.read_csv(claim_csv)
    counts = m["status"].value_counts().to_dict()
    lines = [
        f"# Scene {plan.name}: tuning PIC against the reference",
        "",
        "**The paper's question.** Can the discretisation (h, tau, particles per cell) of the PIC method be "
        "chosen so that its scheme viscosity does not distort adiabatic dynamics? The paper's answer: at the "
        "stability boundary of the full scheme, PIC and the Lagrangian solution agree in detail.",
        "",
        f"**This run.** {len(m)} sweep runs ({', '.join(f'{v} {k}' for k, v in sorted(counts.items()))}) and "
        f"{int(b['runs'].sum())} bisection runs for {len(b)} (variant, h, ppc); variants: "
        f"{variant_list(plan)}; reference: {plan.reference}.",
        "",
        "## The stability boundary",
        "",
        "tau_max is the largest stable tau, bisected to a bracket of "
        f"{100 * float(b['tolerance'].iloc[0]):.0f}%; sigma_max = c0 tau_max / h; courant_max = "
        "max(c + |v|) tau_max / h on the initial state; tau_cfl = h / max(c + |v|); tau_von_neumann is the "
        "linear estimate of the variant (docs/stability.md; 0 where every step lets some mode grow). A variant "
        "with an adaptive step is bisected in its Courant number (sigma_max = courant_max), its tau columns "
        "the nominal steps sigma h / c0.",
        "",
        _table(b[["variant", "h", "ppc", "tau_max", "sigma_max", "courant_max", "tau_cfl", "tau_von_neumann", "runs"]]),
        "",
    ]
    r_cfl = b["tau_max"] / b["tau_cfl"]
    estimated = b["tau_von_neumann"] > 0
    r_vn = b["tau_max"][estimated] / b["tau_von_neumann"][estimated]
    lines += [
        f"tau_max / tau_cfl: median {r_cfl.median():.3g} (range {r_cfl.min():.3g} to {r_cfl.max():.3g}); "
        + (
            f"tau_max / tau_von_neumann where the estimate is positive: median {r_vn.median():.3g} "
            f"(range {r_vn.min():.3g} to {r_vn.max():.3g})."
            if len(r_vn)
            else "no variant has a positive linear estimate."
        ),
        "",
    ]
    unconditional = sorted(set(b.loc[~estimated, "variant"]))
    if unconditional:
        lines += [
            f"Linearly unstable at every step ({', '.join(unconditional)}): their tau_max is how long the growth "
            "takes to show within the run, so it shrinks as runs take more steps.",
            "",
        ]
    merged = m.merge(b[["variant", "h", "ppc", "tau_max"]], on=["variant", "h", "ppc"])
    above = merged[merged["tau"] > merged["tau_max"] * (1 + b["tolerance"].max())]
    lines += [
        f"Sweep runs above tau_max (by more than the bracket): {len(above)}, of which stable: "
        f"{int((above['status'] == 'ok').sum())} (stability is not monotonic in tau near the boundary "
        f"when this is above zero).",
        "",
    ]
    lines += [
        "## The paper's claim, measured",
        "",
        "For each (variant, h, ppc), the error of the sweep's smallest tau against the error at tau_max "
        "(improvement = error at the smallest tau / error at tau_max; above 1 means the boundary run is the "
        "more accurate).",
        "",
    ]
    if len(c):
        agg = (
            c.groupby(["variant", "metric"])
            .agg(
                pairs=("improvement", "size"),
                boundary_better=("improvement", lambda s: int((s > 1).sum())),
                median_improvement=("improvement", "median"),
                median_error_at_tau_max=("error_at_tau_max", "median"),
                median_error_small_tau=("error_small_tau", "median"),
            )
            .reset_index()
        )
        lines += [_table(agg), ""]
        better = int(agg["boundary_better"].sum())
        total = int(agg["pairs"].sum())
        lines += [
            f"Over all metrics and pairs, the run at tau_max is the more accurate in {better} of {total} comparisons.",
            "",
        ]
    v = variants_table(plan, metrics_csv, boundary_csv)
    tol = (plan.tuning or {}).get("agreement", 0.01)
    lines += [
        "## The PIC family: agreement in detail",
        "",
        f"Per variant ({variant_list(plan)}): tau_max at the reference point, the best run (smallest "
        "combined error) with its errors, noise and cost, and the cheapest run that agrees in detail: "
        f"{', '.join(c for c in AGREEMENT if c in plan.error_columns)} each within {100 * tol:g}% of the "
        "reference and not noisy"
        + (
            f", at t = {plan.scene().t_end:g} and at t = {', '.join(f'{t:g}' for t in plan.options['also_at'])} "
            "(metric_options.also_at)"
            if plan.options.get("also_at")
            else ""
        )
        + ", preferring a run whose next finer h at the same step and ppc agrees too (agreement_runs: how many "
        "runs agree; agreement_sigma: the sigma range of those at the chosen h and ppc). Where none does, the "
        "run closest to it and what it fails.",
        "",
        _table(v),
        "",
    ]
    lines += [
        "## Tuned parameters",
        "",
        "best_for_ppc: the smallest combined error (root mean square of the relative errors) for each variant "
        "and ppc; "
        f"cheapest_*: the cheapest run whose {plan.tuning['budget_metric']} is within the budget.",
        "",
        _table(t.drop(columns=["run_file"], errors="ignore")),
        "",
    ]
    lines += [
        "## Figures",
        "",
        "stability_map, accuracy_<metric>, error_vs_runtime, error_vs_tau_ratio"
        + (", fig1_initial, fig2, time_series" if plan.paper_figures else "")
        + " (beside this file, in the formats the study asks for: config key figure_formats).",
        "",
    ]
    text = _markdown(lines)
    output.write_text(out_md, text)
    output.write_text(out_html, summary_html(lines))
    return text


def _markdown(blocks) -> str:
    """The summary's blocks (lines of text, '# ' and '## ' headings, tables) as Markdown."""

    def table(df):  # a '|' inside a cell would end it; cells unpadded, so that a value reads the same anywhere
        md = df.map(lambda v: v.replace("|", "\\|")).to_markdown(index=False, disable_numparse=True)
        rows = [re.split(r"(?<!\\)\|", line.strip())[1:-1] for line in md.splitlines()]
        return "\n".join("| " + " | ".join(c.strip() for c in row) + " |" for row in rows)

    return "\n".join(table(b) if isinstance(b, pd.DataFrame) else b for b in blocks)


_RST_SPECIAL = str.maketrans({c: "\\" + c for c in "\\*`_|[]<>"})


def rst_text(line: str) -> str:
    """A line of the summary as reStructuredText: its ``**bold**`` kept, every other markup
    character escaped."""
    return "**".join(part.translate(_RST_SPECIAL) for part in line.split("**"))


def summary_html(blocks) -> str:
    """The summary's blocks as an HTML page, rendered by docutils from reStructuredText."""
    from docutils.core import publish_parts

    rst = []
    for b in blocks:
        if isinstance(b, pd.DataFrame):
            rst += ["", b.map(rst_text).to_markdown(index=False, tablefmt="grid", disable_numparse=True), ""]
        elif b.startswith("# ") or b.startswith("## "):
            title = rst_text(b.lstrip("#").strip())
            rst += ["", title, ("=" if b.startswith("# ") else "-") * len(title), ""]
        else:
            rst.append(rst_text(b))
    body = publish_parts(
        "\n".join(rst),
        writer="html5",
        settings_overrides={"report_level": 2, "halt_level": 2, "doctitle_xform": False, "output_encoding": "unicode"},
    )["body"]
    return html_page(body)
