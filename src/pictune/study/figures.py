"""Stability and accuracy maps and error against run time, from a scene's metrics table only.

Figures never run a solver: they read ``results/{scene}/metrics.csv`` (and the reference's cost
from the reference file's attributes). Each is written as PNG (for the report) and, where asked for
(config key figure_formats; the functions' ``out_pdf``), PDF (vector, for papers), with
deterministic content, each file atomically (:func:`save`).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.colors import LogNorm  # noqa: E402
from matplotlib.ticker import (  # noqa: E402
    FixedLocator,
    FuncFormatter,
    LogFormatterSciNotation,
    LogLocator,
    NullLocator,
)

from .. import plots  # noqa: E402
from ..plots import STYLE  # noqa: E402
from . import output  # noqa: E402
from .analysis import pareto_front  # noqa: E402
from .columns import label as column_label  # noqa: E402


def save(fig, out_png, out_pdf=None, tight=True, close=True) -> None:
    """:func:`pictune.plots.save` (PNG, and PDF beside it unless ``out_pdf`` is False, each written
    atomically: a crash leaves each file old or new, never half-written), after removing what a
    killed writer of the same files left (:func:`pictune.study.output.clear`)."""
    out_png = Path(out_png)
    out_pdf = False if out_pdf is False else Path(out_pdf) if out_pdf else out_png.with_suffix(".pdf")
    for out in (out_png, out_pdf):
        if out:
            output.clear(out)
    plots.save(fig, out_png, out_pdf, tight=tight, close=close)


STATUS_STYLE = {
    "ok": dict(marker="o", color="tab:green", label="ok"),
    "unstable": dict(marker="x", color="tab:red", label="unstable"),
    "nonphysical": dict(marker="^", color="tab:orange", label="nonphysical"),
    "not_run": dict(marker="s", color="0.6", label="not run (job's time limit)"),
}


def log_or_empty(ax, points: int) -> None:
    """A log error axis, or, for a panel with no point to draw (e.g. a front that never reaches the
    fit range), a note saying so instead of an empty log axis (which matplotlib cannot lay out)."""
    if points:
        ax.set_yscale("log")
    else:
        ax.text(0.5, 0.5, "no stable run\nwith a finite error", transform=ax.transAxes, ha="center", va="center",
                color="0.4")  # fmt: skip


_SUPERSCRIPT = str.maketrans("-0123456789", "\u207b\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076\u2077\u2078\u2079")


def plain_power(value: float) -> str:
    """A log axis label as plain text: 10\u207b\u00b3, 2\u00d710\u207b\u00b3, 1, 10 (no mathtext)."""
    exponent = int(np.floor(np.log10(value) + 1e-9))
    mantissa = value / 10.0**exponent
    power = {0: "1", 1: "10"}.get(exponent, "10" + str(exponent).translate(_SUPERSCRIPT))
    if abs(mantissa - 1.0) < 1e-6:
        return power
    lead = f"{mantissa:.3g}"
    return f"{lead}\u00d7{power}" if exponent not in (0, 1) else f"{value:g}"


class PlainLogFormatter(LogFormatterSciNotation):
    """Matplotlib's choice of which log ticks to label, written as plain text: a figure of panels
    spends most of its drawing time parsing mathtext tick labels (matplotlib parses each once per
    renderer, PNG and PDF apart)."""

    def __call__(self, x, pos=None):
        return plain_power(x) if x > 0 and super().__call__(x, pos) else ""


def few_minor_ticks(ax) -> None:
    """Log axes drawn cheaply: minor ticks at 2 and 5 of each decade (not 2 to 9: on grids of
    panels, matplotlib's tick objects are most of a figure's drawing time) and plain-text labels
    (:class:`PlainLogFormatter`), except where a fixed formatter is set already."""
    for axis in (ax.xaxis, ax.yaxis):
        if axis.get_scale() == "log":
            axis.set_minor_locator(LogLocator(subs=(2.0, 5.0)))
            if isinstance(axis.get_major_formatter(), LogFormatterSciNotation):
                axis.set_major_formatter(PlainLogFormatter(labelOnlyBase=True))
            if isinstance(axis.get_minor_formatter(), LogFormatterSciNotation):
                axis.set_minor_formatter(PlainLogFormatter(labelOnlyBase=False))


def variant_order(df) -> list:
    """The variants of a table, the paper's 'pic' first, then by name."""
    return sorted(set(df["variant"]), key=lambda v: (v != "pic", v)) if "variant" in df else ["pic"]


# Fixed margins (inches) of a grid of panels, so that a figure is saved without the tight bounding
# box (a layout pass of its own, a quarter of a figure's time): room for the panel titles and the
# figure's title above, the rotated h ticks, the axis label and the legend below, the tau ticks
# and label on the left, and on the right the colour bar's ticks and label where there is one.
MARGINS = {"left": 0.8, "right": 0.25, "top": 0.75, "bottom": 1.45}
COLORBAR_MARGIN = 1.0


def _panels(df, width=3.2, height=2.8, colorbar=False):
    """A grid of panels: one row per variant, one column per ppc (shared axes), with fixed margins
    (:data:`MARGINS`).

    Returns (fig, panels) with panels a list of (ax, variant, ppc, sub) in row order, ``sub`` the rows
    of ``df`` of that panel."""
    variants = variant_order(df)
    ppcs = sorted(df["ppc"].unique())
    right = MARGINS["right"] + (COLORBAR_MARGIN if colorbar else 0.0)
    w = width * len(ppcs) + MARGINS["left"] + right
    h = height * len(variants) + MARGINS["top"] + MARGINS["bottom"]
    with plt.rc_context(STYLE):
        fig, axes = plt.subplots(len(variants), len(ppcs), figsize=(w, h), squeeze=False, sharex=True, sharey=True)
    fig.subplots_adjust(
        left=MARGINS["left"] / w, right=1 - right / w, top=1 - MARGINS["top"] / h, bottom=MARGINS["bottom"] / h
    )
    panels = []
    for i, variant in enumerate(variants):
        for j, ppc in enumerate(ppcs):
            sub = df[(df["ppc"] == ppc) & ((df["variant"] == variant) if "variant" in df else True)]
            panels.append((axes[i, j], variant, ppc, sub))
    return fig, panels


def _title(fig, text, x=0.5):
    """The figure's title, in its top margin (its Text, the same one each time)."""
    return fig.suptitle(text, x=x, y=1 - 0.12 / fig.get_figheight(), va="top")


def _cfl_line(ax, df, cmax, boundary=None, ppc=None, variant="pic"):
    hs = np.geomspace(df["h"].min() / 1.3, df["h"].max() * 1.3, 50)
    ax.plot(hs, hs / cmax, "k--", lw=1, label=r"CFL: $\tau = h / \max(c + |v|)$")
    if boundary is not None and ppc is not None:
        b = boundary[(boundary["ppc"] == ppc) & (boundary["variant"] == variant)].sort_values("h")
        if len(b):
            ax.plot(b["h"], b["tau_max"], "-", color="tab:blue", lw=1.5, marker=".", label=r"measured $\tau_{max}$")


def _legend_below(fig, axes):
    """One legend for all panels, below them, so that it hides no run."""
    seen = {}
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            seen.setdefault(label.split(" (")[0], (handle, label))
    handles, labels = zip(*seen.values()) if seen else ((), ())
    fig.legend(
        handles,
        labels,
        loc="lower center",
        bbox_to_anchor=(0.45, 0.04 / fig.get_figheight()),
        ncol=min(len(labels), 4),
        frameon=False,
    )


def _axes_labels(ax, first, ppc, hs, variant=None, last_row=True):
    ax.set_xscale("log")
    ax.set_yscale("log")
    # Ticks at the swept cell sizes, plainly written (log minor labels overlap on narrow panels).
    ax.xaxis.set_major_locator(FixedLocator(sorted(hs)))
    ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    few_minor_ticks(ax)
    # no minor ticks on h: a major tick marks each swept h already (and tick objects are most of a
    # map's drawing time: a quarter of them were these)
    ax.xaxis.set_minor_locator(NullLocator())
    ax.tick_params(axis="x", labelrotation=45)
    if last_row:
        ax.set_xlabel("cell size $h$")
    if first:
        ax.set_ylabel(r"time step $\tau$")
    ax.set_title(f"{variant}: {ppc} particles per cell" if variant else f"{ppc} particles per cell")


def stability_map(metrics_csv, scene, out_png, out_pdf=None, boundary_csv=None, title=None):
    """The (h, tau) plane for each ppc, every run marked ok / unstable / nonphysical."""
    df = pd.read_csv(metrics_csv)
    boundary = pd.read_csv(boundary_csv) if boundary_csv else None
    cmax = scene.max_signal_speed()
    fig, panels = _panels(df)
    axes = [p[0] for p in panels]
    named = "variant" in df and df["variant"].nunique() > 1
    last = panels[-1][1]
    with plt.rc_context(STYLE):
        for ax, variant, ppc, sub in panels:
            for status, st in STATUS_STYLE.items():
                pts = sub[sub["status"] == status]
                if len(pts):
                    ax.scatter(
                        pts["h"],
                        pts["tau"],
                        s=28,
                        marker=st["marker"],
                        color=st["color"],
                        label=f"{st['label']} ({int((df['status'] == status).sum())} in all panels)",
                        zorder=3,
                    )
            _cfl_line(ax, df, cmax, boundary, ppc, variant)
            _axes_labels(ax, ppc == panels[0][2], ppc, df["h"].unique(), variant if named else None, variant == last)
        _legend_below(fig, axes)
        _title(fig, f"{title or scene.name}: stability of PIC runs (max c + |v| = {cmax:.3g} at t = 0)")
    save(fig, out_png, out_pdf, tight=False)


def accuracy_map(metrics_csv, scene, column, out_png, out_pdf=None, boundary_csv=None, title=None):
    """One metric's error over (h, tau) for each ppc, log colour scale, failed runs masked
    (:func:`accuracy_maps` of one metric)."""
    accuracy_maps(metrics_csv, scene, [column], [out_png], [out_pdf], boundary_csv=boundary_csv, title=title)


def accuracy_maps(
    metrics_csv, scene, columns, out_pngs, out_pdfs=None, boundary_csv=None, title=None, redraw_panels=False
):
    """The accuracy map of each metric in ``columns``, to ``out_pngs`` (and ``out_pdfs``, as
    :func:`save`): one metric's error over (h, tau) for each ppc, log colour scale, failed runs
    masked. Every map frames all runs of the table (the axes' limits do not follow which runs have
    a value of that metric).

    The maps of one table share their panels, so these are made once and each map changes only its
    squares, colour scale and title. Their pixels are drawn once too: the panels, ticks, CFL lines,
    failed runs and legend are drawn without the squares, colour bar and title, kept, and each PNG
    is that picture with its own squares, colour bar and title drawn over it (they lie above
    everything else, so the PNG is the one a full draw gives, byte for byte:
    tests/test_figures.py). Ticks and panels were most of a map's drawing time. ``redraw_panels``:
    draw every map in full instead (what the test compares with). PDFs are always drawn in full."""
    df = pd.read_csv(metrics_csv)
    for column in columns:
        if column not in df:
            raise KeyError(f"metrics table {metrics_csv} has no column {column!r}")
    out_pdfs = list(out_pdfs) if out_pdfs is not None else [None] * len(columns)
    boundary = pd.read_csv(boundary_csv) if boundary_csv else None
    cmax = scene.max_signal_speed()
    fig, panels = _panels(df, colorbar=True)
    axes = [p[0] for p in panels]
    named = "variant" in df and df["variant"].nunique() > 1
    last = panels[-1][1]
    try:
        with plt.rc_context(STYLE):
            squares = []
            for ax, variant, ppc, rows in panels:
                # every run of the panel, so that the axes frame them all; each map then shows its own
                squares.append(
                    ax.scatter(
                        rows["h"], rows["tau"], c=np.ones(len(rows)), norm=LogNorm(vmin=0.5, vmax=2.0),
                        cmap="viridis", s=70, marker="s", edgecolors="none", zorder=3,
                    )
                )  # fmt: skip
                bad = rows[rows["status"] != "ok"]
                if len(bad):
                    ax.scatter(
                        bad["h"], bad["tau"], s=28, marker="x", color="0.6", label="unstable / nonphysical", zorder=2
                    )
                _cfl_line(ax, df, cmax, boundary, ppc, variant)
                _axes_labels(
                    ax, ppc == panels[0][2], ppc, df["h"].unique(), variant if named else None, variant == last
                )
            _legend_below(fig, axes)
            cb = fig.colorbar(squares[-1], ax=list(axes), shrink=0.9, pad=0.02)
            heading = _title(fig, "", x=0.45)
            changing = [*squares, cb.ax, heading]
            background = None
            if not redraw_panels:
                for artist in changing:
                    artist.set_visible(False)
                fig.canvas.draw()
                background = fig.canvas.copy_from_bbox(fig.bbox)
                for artist in changing:
                    artist.set_visible(True)
            for column, png, pdf in zip(columns, out_pngs, out_pdfs):
                good = df[(df["status"] == "ok") & np.isfinite(df[column]) & (df[column] > 0)]
                vmin, vmax = (good[column].min(), good[column].max()) if len(good) else (1e-3, 1.0)
                if vmin == vmax:
                    vmin, vmax = vmin / 2, vmax * 2
                norm = LogNorm(vmin=vmin, vmax=vmax)
                for sq, (_, _, _, rows) in zip(squares, panels):
                    sub = rows[(rows["status"] == "ok") & np.isfinite(rows[column]) & (rows[column] > 0)]
                    sq.set_offsets(np.column_stack([sub["h"].to_numpy(float), sub["tau"].to_numpy(float)]))
                    sq.set_array(sub[column].to_numpy(float))
                    sq.set_norm(norm)
                # the colour bar follows the new norm of the squares it was made from (matplotlib
                # updates it), with its default ticks again
                cb.set_label(column_label(column))
                few_minor_ticks(cb.ax)
                _title(fig, f"{title or scene.name}: {column_label(column)}", x=0.45)  # its one title, set anew
                if background is None:
                    save(fig, png, pdf, tight=False, close=False)
                    continue
                fig.canvas.restore_region(background)
                for ax, sq in zip(axes, squares):
                    ax.draw_artist(sq)
                fig.draw_artist(cb.ax)
                fig.draw_artist(heading)
                output.clear(Path(png))
                plots.save_drawn_png(fig, png)
                if pdf is not False:
                    pdf = Path(pdf) if pdf else Path(png).with_suffix(".pdf")
                    output.clear(pdf)
                    plots.save_pdf(fig, pdf)
    finally:
        plt.close(fig)


def error_vs_runtime(metrics_csv, scene, columns, out_png, out_pdf=None, reference_seconds=None, title=None):
    """Every stable run as a point (error against wall seconds, coloured by ppc), with the Pareto
    front of each metric and the reference run's cost."""
    df = pd.read_csv(metrics_csv)
    if "variant" not in df:
        df["variant"] = "pic"
    ok = df[df["status"] == "ok"]
    variants = variant_order(df)
    # Colours by ppc for one variant; by variant (each with its own Pareto front) for several.
    by = "variant" if len(variants) > 1 else "ppc"
    groups = variants if by == "variant" else sorted(df["ppc"].unique())
    colours = dict(zip(groups, plt.get_cmap("tab10" if by == "variant" else "plasma")(
        np.arange(len(groups)) % 10 if by == "variant" else np.linspace(0.05, 0.8, len(groups)))))  # fmt: skip
    n = len(columns)
    ncol = min(n, 3)
    nrow = int(np.ceil(n / ncol))
    with plt.rc_context(STYLE):
        # fixed margins (inches) instead of tight_layout and a tight bounding box (see MARGINS)
        left, right, top, bottom, gap_w, gap_h = 0.75, 0.15, 0.6, 0.55, 0.85, 0.65
        width, height = 3.2 * ncol, 2.7 * nrow
        fig, axes = plt.subplots(nrow, ncol, figsize=(width, height), squeeze=False)
        panel_w = (width - left - right - (ncol - 1) * gap_w) / ncol
        panel_h = (height - top - bottom - (nrow - 1) * gap_h) / nrow
        fig.subplots_adjust(
            left=left / width,
            right=1 - right / width,
            top=1 - top / height,
            bottom=bottom / height,
            wspace=gap_w / panel_w,
            hspace=gap_h / panel_h,
        )
        for ax, col in zip(axes.flat, columns):
            sub = ok[np.isfinite(ok[col]) & (ok[col] > 0)]
            for g in groups:
                s = sub[sub[by] == g]
                ax.scatter(s["wall_seconds"], s[col], s=14, color=colours[g], label=f"{by} = {g}", zorder=3)
                if by == "variant" and len(s):
                    idx = pareto_front(s["wall_seconds"].values, s[col].values)
                    ax.step(s["wall_seconds"].values[idx], s[col].values[idx], where="post", color=colours[g], lw=1)
            if by == "ppc" and len(sub):
                idx = pareto_front(sub["wall_seconds"].values, sub[col].values)
                ax.step(
                    sub["wall_seconds"].values[idx],
                    sub[col].values[idx],
                    where="post",
                    color="k",
                    lw=1,
                    label="Pareto front",
                )
            if reference_seconds is not None and np.isfinite(reference_seconds):
                ax.axvline(reference_seconds, color="tab:blue", ls=":", lw=1.2, label="reference run")
            ax.set_xscale("log")
            log_or_empty(ax, len(sub))
            few_minor_ticks(ax)
            ax.set_xlabel("wall time per run (s)")
            ax.set_ylabel(column_label(col))
        for ax in axes.flat[n:]:
            ax.set_visible(False)
        axes.flat[0].legend(loc="best")
        _title(fig, f"{title or scene.name}: error against run time ({len(ok)} stable of {len(df)} runs)")
    save(fig, out_png, out_pdf, tight=False)


def picture_run(df: pd.DataFrame, variant: str):
    """The run a multi-D scene's picture shows for ``variant``: its stable runs' finest h, and there
    the largest stable sigma (nearest the stability boundary, where the paper tunes PIC); None when
    the variant has no stable run."""
    ok = df[(df["variant"] == variant) & (df["status"] == "ok")]
    if ok.empty:
        return None
    finest = ok[ok["h"] == ok["h"].min()]
    return finest.sort_values(["sigma", "ppc"]).iloc[-1]


def multid_runs(metrics_csv, plan, reference, outs, pdfs, title=None) -> None:
    """One picture per variant of a multi-D scene (:func:`pictune.plots.multid`): the density of
    :func:`picture_run`'s run at its last snapshot, its rays and angle average against the 1-D
    reference run file ``reference`` (None: no reference); a variant without a stable run gets a
    figure that says so."""
    from ..results import read

    df = pd.read_csv(metrics_csv)
    ref = read(reference) if reference else None
    for variant, png, pdf in zip(plan.variants, outs, list(pdfs) or [False] * len(outs)):
        row = picture_run(df, variant)
        if row is None:
            f, ax = plt.subplots(figsize=(6, 2))
            ax.axis("off")
            ax.text(0.5, 0.5, f"{title or plan.name}, {variant}: no stable run in the sweep", ha="center", va="center")
            save(f, png, pdf)
            continue
        ds = read(row["run_file"])
        label = f"{title or plan.name}, {variant}: h = {row['h']:g}, sigma = {row['sigma']:g}, ppc = {int(row['ppc'])}"
        save(plots.multid(ds, "density", reference=ref, title=label), png, pdf, tight=False)
