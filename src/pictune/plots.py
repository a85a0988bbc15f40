"""Figures of result files, for a quick look without a study (``pictune plot``) and as the
building blocks of the study's figures: the house style, a deterministic save, and the profiles
of one or more runs at a time, as in the paper's Fig. 2.

    pictune plot run.nc reference.nc --time 0.35 --out fig.png
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .results import profile  # noqa: E402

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
# One column of a paper: 3.4 in wide, 7-8 pt fonts.
COLUMN = {
    **STYLE,
    "font.size": 8,
    "axes.labelsize": 8,
    "legend.fontsize": 7,
    "xtick.labelsize": 7,
    "ytick.labelsize": 7,
}
PANELS = (("temperature", "$T = P/\\rho$"), ("density", "$\\rho$"), ("velocity", "$v$"), ("pressure", "$P$"))
# Line colours: references black, then the PIC runs in order.
COLOURS = ("k", "tab:red", "tab:blue", "tab:green", "tab:purple", "tab:orange")


def save(fig, out_png, out_pdf=None, tight=True):
    """Write PNG and PDF without timestamps: the PDF next to the PNG unless given, none when
    ``out_pdf`` is False. ``tight``: crop to the drawn content (one layout pass more); a figure
    laid out with fixed margins saves without it."""
    out_png = Path(out_png)
    out_png.parent.mkdir(parents=True, exist_ok=True)
    bbox = None
    if tight:
        # The tight bounding box once for both files (bbox_inches="tight" would lay the figure out
        # again for each), padded as savefig pads it.
        bbox = fig.get_tightbbox(fig.canvas.get_renderer()).padded(plt.rcParams["savefig.pad_inches"])
    fig.savefig(out_png, metadata={"Software": None}, bbox_inches=bbox)
    if out_pdf is not False:
        out_pdf = Path(out_pdf) if out_pdf else out_png.with_suffix(".pdf")
        fig.savefig(out_pdf, metadata={"CreationDate": None, "Producer": None, "Creator": None}, bbox_inches=bbox)
    plt.close(fig)


def variant_label(attrs) -> str:
    """The PIC variant of a run, from its file: 'pic', 'blend 0.5', 'flip, internal energy', ...;
    options at the paper's values are not named."""
    transfer = attrs.get("transfer", "pic")
    parts = [f"blend {attrs['flip_fraction']:g}" if transfer == "blend" else transfer]
    if attrs.get("kernel", "tophat") != "tophat":
        parts.append(f"{attrs['kernel']} kernel")
    if attrs.get("energy_carrier", "total") == "internal":
        parts.append("internal energy")
    if attrs.get("resampling", "none") != "none":
        parts.append("resampled")
    if attrs.get("timestep", "fixed") == "adaptive":
        parts.append("adaptive step")
    return ", ".join(parts)


def run_label(attrs, tex: bool = True) -> str:
    """One line naming a run: method, variant and discretisation (``tex``: for a figure)."""
    if attrs.get("method") == "lagrangian":
        visc = "dissipationless" if attrs.get("viscosity") == "none" else "VNR viscosity"
        return f"Lagrangian, {attrs.get('cells')} zones, {visc}"
    tau = "$\\tau$" if tex else "tau"
    step = f"courant = {attrs['courant']:g}" if attrs.get("timestep") == "adaptive" else f"{tau} = {attrs['tau']:.3g}"
    return f"PIC ({variant_label(attrs)}), h = {attrs['h']:g}, {step}, ppc = {attrs['ppc']}"


def snapshot_time(ds, time: float | None) -> float:
    """The snapshot nearest ``time`` (the last one when None)."""
    times = ds["time"].values
    return float(times[-1] if time is None else times[np.argmin(np.abs(times - time))])


def profiles(datasets, time: float | None = None, title: str | None = None, height: float = 5.2):
    """Temperature, density, velocity and pressure against radius, top to bottom, of every run in
    ``datasets`` at the snapshot nearest ``time`` in the first of them (its last snapshot when
    None), in one column; Lagrangian references in black underneath, PIC runs in colour. Returns the
    figure. A run with no data there (it failed earlier) says so in the legend."""
    t = snapshot_time(datasets[0], time)
    # Lagrangian references first (underneath, in black), then the PIC runs in colour
    datasets = sorted(datasets, key=lambda ds: ds.attrs.get("method") != "lagrangian")
    with plt.rc_context(COLUMN):
        fig, axes = plt.subplots(4, 1, figsize=(3.4, height), sharex=True)
        refs = sum(ds.attrs.get("method") == "lagrangian" for ds in datasets)
        for i, ds in enumerate(datasets):
            colour = "k" if i < refs else COLOURS[1 + (i - refs) % (len(COLOURS) - 1)]
            x, f = profile(ds, t)
            label = run_label(ds.attrs)
            if not np.isfinite(f["density"]).any():
                label += f" ({ds.attrs.get('status')} at t = {ds.attrs.get('failure_time', float('nan')):.3g})"
            for ax, (name, axis_label) in zip(axes, PANELS):
                ax.plot(x, f[name], "-", color=colour, lw=1.0 if i < refs else 0.9, label=label)
                ax.set_ylabel(axis_label)
        axes[0].legend(loc="upper right", frameon=False)
        axes[-1].set_xlabel("radius $r$ (boundary radius 1)")
        axes[0].set_title(title or f"t = {t:g}", fontsize=8)
        fig.tight_layout(h_pad=0.3)
    return fig
