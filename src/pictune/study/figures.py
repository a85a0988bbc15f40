"""Stability and accuracy maps and error against run time, from a scene's metrics table only.

Figures never run a solver: they read ``results/{scene}/metrics.csv`` (and the reference's cost
from the reference file's attributes). Each is written as PNG (for the report) and PDF (vector, for
papers), with the same deterministic content.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.colors import LogNorm  # noqa: E402
from matplotlib.ticker import FixedLocator, FuncFormatter, NullFormatter  # noqa: E402

from .analysis import pareto_front  # noqa: E402

STYLE = {
    "font.size": 9,
    "axes.labelsize": 9,
    "axes.titlesize": 9,
    "legend.fontsize": 8,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "figure.dpi": 150,
    "savefig.dpi": 150,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "lines.linewidth": 1.2,
    # Fixed metadata so that two renderings of the same data give the same PDF bytes.
    "pdf.compression": 6,
    "svg.hashsalt": "pictune",
}
STATUS_STYLE = {
    "ok": dict(marker="o", color="tab:green", label="ok"),
    "unstable": dict(marker="x", color="tab:red", label="unstable"),
    "nonphysical": dict(marker="^", color="tab:orange", label="nonphysical"),
}
LABELS = {
    "shock_radius_err": "shock radius, max relative error",
    "front_speed_err": "front speed, relative error",
    "cavity_radius_err": "cavity radius, relative error",
    "central_density_err": "central density, relative error",
    "central_temperature_err": "central temperature, relative error",
    "density_jump_err": "density jump, relative error",
    "l1_density": "density, relative L1 error",
    "l1_velocity": "velocity, relative L1 error",
    "l1_pressure": "pressure, relative L1 error",
    "energy_err": "total energy, relative change",
}


def save(fig, out_png, out_pdf=None):
    """Write PNG and PDF (the PDF next to the PNG unless given) without timestamps."""
    out_png = Path(out_png)
    out_pdf = Path(out_pdf) if out_pdf else out_png.with_suffix(".pdf")
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, metadata={"Software": None}, bbox_inches="tight")
    fig.savefig(out_pdf, metadata={"CreationDate": None, "Producer": None, "Creator": None}, bbox_inches="tight")
    plt.close(fig)


def _panels(df, width=3.2, height=2.8):
    ppcs = sorted(df["ppc"].unique())
    with plt.rc_context(STYLE):
        fig, axes = plt.subplots(
            1, len(ppcs), figsize=(width * len(ppcs), height), squeeze=False, sharex=True, sharey=True
        )
    return fig, axes[0], ppcs


def _cfl_line(ax, df, cmax, boundary=None, ppc=None):
    hs = np.geomspace(df["h"].min() / 1.3, df["h"].max() * 1.3, 50)
    ax.plot(hs, hs / cmax, "k--", lw=1, label=r"CFL: $\tau = h / \max(c + |v|)$")
    if boundary is not None and ppc is not None:
        b = boundary[boundary["ppc"] == ppc].sort_values("h")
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
        handles, labels, loc="upper center", bbox_to_anchor=(0.45, -0.1), ncol=min(len(labels), 4), frameon=False
    )


def _axes_labels(ax, first, ppc, hs):
    ax.set_xscale("log")
    ax.set_yscale("log")
    # Ticks at the swept cell sizes, plainly written (log minor labels overlap on narrow panels).
    ax.xaxis.set_major_locator(FixedLocator(sorted(hs)))
    ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.tick_params(axis="x", labelrotation=45)
    ax.set_xlabel("cell size $h$")
    if first:
        ax.set_ylabel(r"time step $\tau$")
    ax.set_title(f"{ppc} particles per cell")


def stability_map(metrics_csv, scene, out_png, out_pdf=None, boundary_csv=None):
    """The (h, tau) plane for each ppc, every run marked ok / unstable / nonphysical."""
    df = pd.read_csv(metrics_csv)
    boundary = pd.read_csv(boundary_csv) if boundary_csv else None
    cmax = scene.max_signal_speed()
    fig, axes, ppcs = _panels(df)
    with plt.rc_context(STYLE):
        for i, (ax, ppc) in enumerate(zip(axes, ppcs)):
            sub = df[df["ppc"] == ppc]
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
            _cfl_line(ax, df, cmax, boundary, ppc)
            _axes_labels(ax, i == 0, ppc, df["h"].unique())
        _legend_below(fig, axes)
        fig.suptitle(f"{scene.name}: stability of PIC runs (max c + |v| = {cmax:.3g} at t = 0)", y=1.03)
    save(fig, out_png, out_pdf)


def accuracy_map(metrics_csv, scene, column, out_png, out_pdf=None, boundary_csv=None):
    """One metric's error over (h, tau) for each ppc, log colour scale, failed runs masked."""
    df = pd.read_csv(metrics_csv)
    if column not in df:
        raise KeyError(f"metrics table {metrics_csv} has no column {column!r}")
    boundary = pd.read_csv(boundary_csv) if boundary_csv else None
    good = df[(df["status"] == "ok") & np.isfinite(df[column]) & (df[column] > 0)]
    vmin, vmax = (good[column].min(), good[column].max()) if len(good) else (1e-3, 1.0)
    if vmin == vmax:
        vmin, vmax = vmin / 2, vmax * 2
    norm = LogNorm(vmin=vmin, vmax=vmax)
    cmax = scene.max_signal_speed()
    fig, axes, ppcs = _panels(df)
    with plt.rc_context(STYLE):
        sc = None
        for i, (ax, ppc) in enumerate(zip(axes, ppcs)):
            sub = good[good["ppc"] == ppc]
            sc = ax.scatter(
                sub["h"],
                sub["tau"],
                c=sub[column],
                norm=norm,
                cmap="viridis",
                s=70,
                marker="s",
                edgecolors="none",
                zorder=3,
            )
            bad = df[(df["ppc"] == ppc) & (df["status"] != "ok")]
            if len(bad):
                ax.scatter(
                    bad["h"], bad["tau"], s=28, marker="x", color="0.6", label="unstable / nonphysical", zorder=2
                )
            _cfl_line(ax, df, cmax, boundary, ppc)
            _axes_labels(ax, i == 0, ppc, df["h"].unique())
        _legend_below(fig, axes)
        cb = fig.colorbar(sc, ax=list(axes), shrink=0.9, pad=0.02)
        cb.set_label(LABELS.get(column, column))
        fig.suptitle(f"{scene.name}: {LABELS.get(column, column)}", x=0.45, y=1.03)
    save(fig, out_png, out_pdf)


def error_vs_runtime(metrics_csv, scene, columns, out_png, out_pdf=None, reference_seconds=None):
    """Every stable run as a point (error against wall seconds, coloured by ppc), with the Pareto
    front of each metric and the reference run's cost."""
    df = pd.read_csv(metrics_csv)
    ok = df[df["status"] == "ok"]
    ppcs = sorted(df["ppc"].unique())
    colours = dict(zip(ppcs, plt.get_cmap("plasma")(np.linspace(0.05, 0.8, len(ppcs)))))
    n = len(columns)
    ncol = min(n, 3)
    nrow = int(np.ceil(n / ncol))
    with plt.rc_context(STYLE):
        fig, axes = plt.subplots(nrow, ncol, figsize=(3.2 * ncol, 2.7 * nrow), squeeze=False)
        for ax, col in zip(axes.flat, columns):
            sub = ok[np.isfinite(ok[col]) & (ok[col] > 0)]
            for ppc in ppcs:
                s = sub[sub["ppc"] == ppc]
                ax.scatter(s["wall_seconds"], s[col], s=14, color=colours[ppc], label=f"ppc = {ppc}", zorder=3)
            if len(sub):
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
            if len(sub):
                ax.set_yscale("log")
            else:  # e.g. a front that never reaches the fit range: say so instead of an empty log axis
                ax.text(
                    0.5,
                    0.5,
                    "no stable run\nwith a finite error",
                    transform=ax.transAxes,
                    ha="center",
                    va="center",
                    color="0.4",
                )
            ax.set_xlabel("wall time per run (s)")
            ax.set_ylabel(LABELS.get(col, col))
        for ax in axes.flat[n:]:
            ax.set_visible(False)
        axes.flat[0].legend(loc="best")
        fig.suptitle(f"{scene.name}: error against run time ({len(ok)} stable of {len(df)} runs)")
        fig.tight_layout()
    save(fig, out_png, out_pdf)
