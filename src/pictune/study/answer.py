"""The picture at the top of the report's front page, one per tuned scene (rule headline): the
recommended run against the reference at the end time, as in the paper's Fig. 2, beside each
variant's front of the combined error against run time.

The recommended run is :func:`pictune.study.analysis.recommended_run`: the cheapest run that agrees
in detail where one does, else the smallest combined error. The front is every stable run of the
variant (the sweep's and the bisection's), its Pareto front (no run is both cheaper and more
accurate than a point on it), the runs that agree in detail ringed, and the reference run's cost.
Reads the scene's tables and two result files; runs no solver.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .. import plots  # noqa: E402
from ..grid import AXES  # noqa: E402
from ..results import read  # noqa: E402
from ..views import angle_average  # noqa: E402
from .analysis import pareto_front, recommended_run, run_where, scored  # noqa: E402
from .figures import save, variant_order  # noqa: E402
from .model import ScenePlan  # noqa: E402

# Fixed margins (inches) instead of a tight bounding box, so that the layout is computed once.
# The legend of the front sits right of it (a study can compare 16 variants).
WIDTH, HEIGHT = 8.6, 5.2
LEFT, RIGHT, TOP, BOTTOM, GAP = 0.55, 1.45, 0.6, 0.45, 1.0


def caption(plan: ScenePlan, run, why: str) -> str:
    """The picture's caption on the front page: what it shows and why that run."""
    return (
        f"{plan.name}: left, {run['variant']} at {run_where(run, plan)} ({run['wall_seconds']:.2g} s; {why}) "
        f"against the reference at t = {plan.scene().t_end:g}; right, each variant's combined error (RMS of "
        f"{', '.join((plan.tuning or {}).get('combine') or plan.error_columns)}) against run time, with its "
        "Pareto front; ringed: the runs that agree in detail; star: the run on the left."
    )


def answer_figure(plan: ScenePlan, metrics_csv, boundary_csv, reference_file, out_png, out_pdf=None) -> str:
    """Draw the scene's picture; return its caption (:func:`caption`)."""
    df, verdicts = scored(plan, metrics_csv, boundary_csv)
    run, why = recommended_run(plan, metrics_csv, boundary_csv, (df, verdicts))
    agrees = verdicts["agrees"]
    reference = read(reference_file)
    t_end = plan.scene().t_end
    variants = [v for v in variant_order(df) if v in plan.variants]
    palette = plt.get_cmap("tab10" if len(variants) <= 10 else "tab20")
    colours = dict(zip(variants, palette(np.arange(len(variants)) % palette.N)))
    with plt.rc_context(plots.COLUMN):
        fig = plt.figure(figsize=(WIDTH, HEIGHT))
        grid = fig.add_gridspec(
            4, 2, width_ratios=[1, 1.15], left=LEFT / WIDTH, right=1 - RIGHT / WIDTH, top=1 - TOP / HEIGHT,
            bottom=BOTTOM / HEIGHT, wspace=GAP / ((WIDTH - LEFT - RIGHT) / 2), hspace=0.12,
        )  # fmt: skip
        left = [fig.add_subplot(grid[0, 0])]
        left += [fig.add_subplot(grid[i, 0], sharex=left[0]) for i in range(1, 4)]
        for ax in left[:-1]:
            ax.tick_params(labelbottom=False)
        t = plots.snapshot_time(reference, t_end)
        labels = [f"reference ({reference.attrs.get('cells')} zones)", "the recommended run (star)"]
        best = read(run["run_file"])
        if best.attrs.get("geometry") in AXES:  # a multi-D run: its angle average, the profile its metrics read
            best = angle_average(best)
            labels[1] += ", angle-averaged"
        plots.draw_profiles(left, [reference, best], t, labels)
        left[0].set_title(f"t = {t:g}", fontsize=8)
        front = fig.add_subplot(grid[:, 1])
        ok = df[np.isfinite(df["combined_error"]) & (df["combined_error"] > 0)]
        for v in variants:
            s = ok[ok["variant"] == v]
            if not len(s):
                continue
            front.scatter(s["wall_seconds"], s["combined_error"], s=7, color=colours[v], alpha=0.35, lw=0)
            idx = pareto_front(s["wall_seconds"].values, s["combined_error"].values)
            x, y = s["wall_seconds"].values[idx], s["combined_error"].values[idx]
            front.step(x, y, where="post", color=colours[v], lw=1.2, label=v)
        ringed = ok[agrees.loc[ok.index]]
        if len(ringed):
            front.scatter(ringed["wall_seconds"], ringed["combined_error"], s=40, facecolors="none",
                          edgecolors="k", lw=0.8, label="agrees in detail", zorder=4)  # fmt: skip
        front.scatter([run["wall_seconds"]], [run["combined_error"]], s=140, marker="*", color="gold",
                      edgecolors="k", lw=0.8, label="recommended (left)", zorder=5)  # fmt: skip
        seconds = reference.attrs.get("wall_seconds")
        if seconds is not None and np.isfinite(seconds):
            front.axvline(seconds, color="0.3", ls=":", lw=1.0, label="reference run")
        front.set_xscale("log")
        front.set_yscale("log")
        front.set_xlabel("wall time per run (s)")
        front.set_ylabel("combined error (RMS of the relative errors)")
        front.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False, borderaxespad=0)
        name = f"{plan.name}: {run['variant']} at {run_where(run, plan)}, {run['wall_seconds']:.2g} s"
        fig.suptitle(f"{name}\n{why}", fontsize=8)
    save(fig, out_png, out_pdf, tight=False)
    return caption(plan, run, why)
