"""The paper's figures, from result files only (they never run a solver).

- ``fig1_initial``: initial temperature, density, velocity and pressure, top to bottom (the
  reference run's t = 0 snapshot).
- ``fig2_t<time>``: the final frame (t = 0.35 for the paper scene): PIC at the tuned parameters
  and the Lagrangian reference on the same axes, the same four profiles.
- ``time_series``: shock, front and cavity radius against time for both methods.

Column width styling: 3.4 in wide, 8-9 pt fonts, labelled axes with units.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from .. import metrics  # noqa: E402
from ..plots import COLUMN, PANELS, STYLE, profiles  # noqa: E402
from ..results import profile, read  # noqa: E402
from .figures import log_or_empty, save  # noqa: E402


def tuned_run(tuning_csv) -> pd.Series:
    """The tuned PIC run: the best_for_ppc row with the smallest combined error."""
    t = pd.read_csv(tuning_csv)
    best = t[t["kind"] == "best_for_ppc"].dropna(subset=["combined_error"])
    if not len(best):
        raise ValueError(f"{tuning_csv} has no tuned run (no stable run with every metric)")
    return best.loc[best["combined_error"].idxmin()]


def _stack(height=5.2):
    with plt.rc_context(COLUMN):
        fig, axes = plt.subplots(4, 1, figsize=(3.4, height), sharex=True)
    return fig, axes


def fig1_initial(reference_file, scene, out_png, out_pdf=None):
    ref = read(reference_file)
    x, f = profile(ref, 0.0)
    fig, axes = _stack()
    with plt.rc_context(COLUMN):
        for ax, (name, label) in zip(axes, PANELS):
            ax.plot(x, f[name], "k-")
            ax.set_ylabel(label)
        axes[-1].set_xlabel("radius $r$ (boundary radius 1)")
        p = scene.params
        axes[0].set_title(
            f"initial state: $T_0(1 + A e^{{-(r/r_h)^2}})$, A = {p.get('A', float('nan')):g}, "
            f"$r_h$ = {p.get('r_h', float('nan')):g}",
            fontsize=8,
        )
        fig.tight_layout(h_pad=0.3)
    save(fig, out_png, out_pdf)


def fig2_final(run_file, reference_file, scene, out_png, out_pdf=None):
    """The reference and the tuned run at the end time (:func:`pictune.plots.profiles`)."""
    title = f"t = {scene.t_end:g}; ambient sound speed {scene.ambient_sound_speed:.4g}"
    save(profiles([read(reference_file), read(run_file)], scene.t_end, title), out_png, out_pdf)


def time_series(run_file, reference_file, scene, out_png, out_pdf=None, options=None):
    run, ref = read(run_file), read(reference_file)
    ts_ref = metrics.time_series(ref, scene, options)
    t_run = run["time_actual"].values
    t_ref = ref["time"].values
    peaks = metrics.front_levels(options, t_run, t_ref, ts_ref["front_peak"])  # metric_options.front_level
    ts_run = metrics.time_series(run, scene, options, peaks)
    shock_from = (options or {}).get("shock_from", 0.0)
    with plt.rc_context(COLUMN):
        fig, ax = plt.subplots(figsize=(3.4, 2.6))
        for key, label, style in (
            ("shock_radius", "shock", "-"),
            ("front_radius", "front", "--"),
            ("cavity_radius", "cavity", ":"),
        ):
            use_ref = t_ref >= (shock_from if key == "shock_radius" else 0)
            use_run = t_run >= (shock_from if key == "shock_radius" else 0)
            ax.plot(t_ref[use_ref], ts_ref[key][use_ref], style, color="k", label=f"{label}, Lagrangian")
            ax.plot(t_run[use_run], ts_run[key][use_run], style, color="tab:red", label=f"{label}, PIC")
        ax.set_xlabel("time $t$")
        ax.set_ylabel("radius")
        ax.legend(ncol=2, frameon=False, loc="upper left")
        ax.set_ylim(0, scene.length)
        fig.tight_layout()
    save(fig, out_png, out_pdf)


def error_vs_tau_ratio(plan, metrics_csv, boundary_csv, out_png, out_pdf=None):
    """Each metric's error against tau / tau_max for every (variant, h, ppc) of the boundary table."""
    from .analysis import candidates

    df = candidates(metrics_csv, boundary_csv)
    df = df[np.isfinite(df.get("tau_ratio", pd.Series(dtype=float)))]
    cols = plan.error_columns
    hs = sorted(df["h"].unique())
    ppcs = sorted(df["ppc"].unique())
    colours = dict(zip(hs, plt.get_cmap("viridis")(np.linspace(0, 0.85, len(hs)))))
    styles = dict(zip(ppcs, ["-", "--", ":", "-."] * 4))
    variants = list(dict.fromkeys(df["variant"])) if len(df) else []
    markers = dict(zip(variants, [".", "s", "^", "D", "v", "x", "+", "*"] * 4))
    ncol = min(len(cols), 3)
    nrow = int(np.ceil(len(cols) / ncol))
    handles = [plt.Line2D([], [], color=colours[h], label=f"h = {h:g}") for h in hs]
    handles += [plt.Line2D([], [], color="k", ls=styles[p], label=f"ppc = {p}") for p in ppcs]
    if len(variants) > 1:
        handles += [plt.Line2D([], [], color="k", ls="", marker=markers[v], label=v) for v in variants]
    legend_ncol = max(min(len(handles), 6), 1)
    # fixed margins (inches), not tight_layout, which laid the figure out again and took a third of
    # its time: the suptitle above, the y labels and ticks on the left, the x labels, ticks and the
    # legend's rows below; room between panels for their own tick labels and y labels
    left, right, top = 0.85, 0.2, 0.45
    bottom = 0.55 + 0.2 * int(np.ceil(len(handles) / legend_ncol)) + 0.1
    width, height = 3.2 * ncol + left + right, 2.6 * nrow + top + bottom
    with plt.rc_context(STYLE):
        fig, axes = plt.subplots(nrow, ncol, figsize=(width, height), squeeze=False, sharex=True)
        fig.subplots_adjust(
            left=left / width, right=1 - right / width, top=1 - top / height, bottom=bottom / height,
            wspace=0.45, hspace=0.35,
        )  # fmt: skip
        for ax, col in zip(axes.flat, cols):
            drawn = 0
            for (variant, h, ppc), sub in df.groupby(["variant", "h", "ppc"]):
                sub = sub.sort_values("tau_ratio")
                sub = sub[np.isfinite(sub[col]) & (sub[col] > 0)]
                ax.plot(sub["tau_ratio"], sub[col], styles[ppc], marker=markers[variant], ms=3, color=colours[h], lw=1)
                drawn += len(sub)
            ax.axvline(1.0, color="0.5", lw=0.8)
            ax.set_xscale("log")
            log_or_empty(ax, drawn)
            ax.set_xlabel(r"$\tau / \tau_{max}$")
            ax.set_ylabel(col)
        for ax in axes.flat[len(cols) :]:
            ax.set_visible(False)
        fig.legend(
            handles=handles, loc="lower center", bbox_to_anchor=(0.5, 0.05 / height), ncol=legend_ncol, frameon=False
        )
        fig.suptitle(
            f"{plan.name}: error against $\\tau / \\tau_{{max}}$ (stable runs; 1 = the stability boundary)",
            y=1 - 0.08 / height, va="top",
        )  # fmt: skip
    save(fig, out_png, out_pdf, tight=False)
