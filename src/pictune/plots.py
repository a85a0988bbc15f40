"""Figures of result files, for a quick look without a study (``pictune plot``) and as the
building blocks of the study's figures: the house style, a deterministic save, the profiles
of one or more runs at a time, as in the paper's Fig. 2, and a multi-D run's colour map with its
rays and their profiles (:func:`multid`).

    pictune plot run.nc reference.nc --time 0.35 --out fig.png
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .atomic import atomic_write  # noqa: E402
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
    # Titles at the top of their axes, not placed above whatever the axes hold: matplotlib's placing
    # lays each panel out once more before it draws (7% of a 12-panel map's time), and no figure
    # here has ticks or labels above its axes.
    "axes.titley": 1.0,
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


# zlib level 3 for PNGs: a 12-panel map (2227 x 1590 pixels) encodes in 0.086 s against 0.142 s at
# PIL's default 6, and takes 247 against 217 kB (levels 1 and 2 are no faster; measured on a map of
# the default study, 22 December).
PNG_COMPRESSION = {"compress_level": 3}


def save_drawn_png(fig, out_png) -> Path:
    """Write the PNG of what ``fig``'s Agg canvas holds now, without drawing it again (a figure
    redrawn in part, :func:`pictune.study.figures.accuracy_maps`): the bytes ``savefig`` writes
    after its own full draw, if the canvas holds the same pixels; atomically, as :func:`save`."""
    import matplotlib.image

    png = {"format": "png", "origin": "upper", "dpi": fig.dpi, "metadata": {"Software": None}}
    png["pil_kwargs"] = PNG_COMPRESSION
    atomic_write(
        Path(out_png), lambda tmp: matplotlib.image.imsave(tmp, fig.canvas.buffer_rgba(), **png), make_folder=True
    )
    return Path(out_png)


def save_pdf(fig, out_pdf, bbox=None) -> Path:
    """Write ``fig`` as a PDF without timestamps (cropped to ``bbox`` if given), atomically."""
    pdf = {"format": "pdf", "metadata": {"CreationDate": None, "Producer": None, "Creator": None}}
    atomic_write(Path(out_pdf), lambda tmp: fig.savefig(tmp, **pdf, bbox_inches=bbox), make_folder=True)
    return Path(out_pdf)


def save(fig, out_png, out_pdf=None, tight=True, close=True):
    """Write PNG and PDF without timestamps: the PDF next to the PNG unless given, none when
    ``out_pdf`` is False; each atomically (:func:`pictune.atomic.atomic_write`: a crash leaves the
    old file or the new one, never a half-written one), making the folder. ``tight``: crop to the
    drawn content (one layout pass more); a figure laid out with fixed margins saves without it.
    The figure is closed, whatever happens, unless ``close`` is False (a figure drawn again with
    other data; its caller closes it)."""
    out_png = Path(out_png)
    try:
        bbox = None
        if tight:
            # The tight bounding box once for both files (bbox_inches="tight" would lay the figure
            # out again for each), padded as savefig pads it.
            bbox = fig.get_tightbbox(fig.canvas.get_renderer()).padded(plt.rcParams["savefig.pad_inches"])
        # the format given: the temporary file's name has no suffix to take it from
        png = {"format": "png", "metadata": {"Software": None}, "bbox_inches": bbox, "pil_kwargs": PNG_COMPRESSION}
        atomic_write(out_png, lambda tmp: fig.savefig(tmp, **png), make_folder=True)
        if out_pdf is not False:
            save_pdf(fig, Path(out_pdf) if out_pdf else out_png.with_suffix(".pdf"), bbox)
    finally:
        if close:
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
    with plt.rc_context(COLUMN):
        fig, axes = plt.subplots(4, 1, figsize=(3.4, height), sharex=True)
        draw_profiles(axes, datasets, t)
        axes[0].set_title(title or f"t = {t:g}", fontsize=8)
        fig.tight_layout(h_pad=0.3)
    return fig


def draw_profiles(axes, datasets, t: float, labels=None) -> None:
    """:func:`profiles`' four panels (:data:`PANELS`, top to bottom) drawn into ``axes`` at the
    snapshot nearest ``t`` of each run, with the legend in the first (each run's :func:`run_label`,
    or ``labels[i]`` for ``datasets[i]`` where given) and the radius under the last."""
    if labels is not None:
        datasets = [ds.assign_attrs(legend=label) for ds, label in zip(datasets, labels)]
    # Lagrangian references first (underneath, in black), then the PIC runs in colour
    datasets = sorted(datasets, key=lambda ds: ds.attrs.get("method") != "lagrangian")
    refs = sum(ds.attrs.get("method") == "lagrangian" for ds in datasets)
    for i, ds in enumerate(datasets):
        colour = "k" if i < refs else COLOURS[1 + (i - refs) % (len(COLOURS) - 1)]
        x, f = profile(ds, t)
        label = ds.attrs.get("legend") or run_label(ds.attrs)
        if not np.isfinite(f["density"]).any():
            label += f" ({ds.attrs.get('status')} at t = {ds.attrs.get('failure_time', float('nan')):.3g})"
        for ax, (name, axis_label) in zip(axes, PANELS):
            ax.plot(x, f[name], "-", color=colour, lw=1.0 if i < refs else 0.9, label=label)
            ax.set_ylabel(axis_label)
    axes[0].legend(loc="upper right", frameon=False)
    axes[-1].set_xlabel("radius $r$ (boundary radius 1)")


# The rays' colours on both panels of :func:`multid`; the angle average's; references black.
RAY_COLOURS = {"axis": "tab:red", "plane": "tab:blue", "diagonal": "tab:green"}
AVERAGE_COLOUR = "tab:purple"


def multid(ds, field: str = "density", time: float | None = None, reference=None, title: str | None = None):
    """A multi-D run (:mod:`pictune.views`) at the snapshot nearest ``time`` (the last when None).

    Left, a colour map of ``field``: the (r, z) plane, or in the octant the z = 0 mirror plane (the
    cell layer next to it, z = h/2, which the mirror makes the plane's value for all but the normal
    velocity); the rays in the map's plane are drawn in their colours, and for a spherical state the
    arc R = length where the angle average ends. Right, the field along each ray and its angle
    average against R, the 1-D run ``reference`` (optional) in black underneath.

    Parameters
    ----------
    ds : a multi-D run file.
    field : any field of the run on its grid (``density``, ``pressure``, ``temperature``,
        ``specific_internal_energy``, ``velocity_<axis>``) or ``velocity``, the radial component
        u . R_hat; the profiles of a velocity field are the radial velocity.
    time, reference, title : the snapshot, a 1-D run to compare with, the figure's title (default:
        the run's label).

    Returns the figure, laid out with fixed margins: save it with ``save(fig, out, tight=False)``.
    Raises ValueError naming the valid fields for an unknown ``field`` (and
    :class:`pictune.views.ViewError`, a ValueError, for a file that is not a multi-D run).
    """
    from . import views  # only for this figure

    g = views.grid(ds)
    valid = [name for name in ds.data_vars if ds[name].dims == ("time", *g.dims)] + ["velocity"]
    if field not in valid:
        raise ValueError(f"unknown field {field!r}; valid: {', '.join(valid)}")
    t = snapshot_time(ds, time)
    j = int(np.argmin(np.abs(ds["time"].values - t)))
    values = views.radial_velocity(ds)[j] if field == "velocity" else ds[field].values[j]
    # the map's horizontal and vertical axes (indices into the stored dims) and the values on them
    across, up = (1, 0) if g.geometry == "rz" else (0, 1)
    plane = values if g.geometry == "rz" else values[:, :, 0].T
    edges = np.arange(g.n + 1) * g.h
    one_d = "velocity" if field.startswith("velocity") else field
    rays = views.ray_names(ds)
    with plt.rc_context(STYLE):
        fig = plt.figure(figsize=(7.2, 3.4))
        ax = fig.add_axes((0.07, 0.13, 0.32, 0.66))
        bar = fig.add_axes((0.40, 0.13, 0.012, 0.66))
        right = fig.add_axes((0.60, 0.13, 0.38, 0.66))
        if np.isfinite(plane).any():
            mesh = ax.pcolormesh(edges, edges, plane, cmap="viridis", shading="flat", rasterized=True)
            fig.colorbar(mesh, cax=bar, label=field)
        else:
            bar.set_axis_off()
            ax.text(0.5, 0.5, f"no data at t = {t:g}\n({ds.attrs.get('status')})", transform=ax.transAxes,
                    ha="center", va="center")  # fmt: skip
        for name in rays:
            d = np.asarray(views.RAYS[g.geometry][name])
            if g.geometry == "xyz" and d[2] != 0:
                continue  # out of the slice
            ax.plot([0, g.length * d[across]], [0, g.length * d[up]], color=RAY_COLOURS[name], lw=2.0, clip_on=False)
        if g.symmetry == "spherical":
            phi = np.linspace(0.0, 0.5 * np.pi, 100)
            ax.plot(g.length * np.cos(phi), g.length * np.sin(phi), "--", color="w", lw=0.8)
        ax.set_aspect("equal")
        ax.set_xlim(0, g.length)
        ax.set_ylim(0, g.length)
        ax.set_xlabel(g.dims[across])
        ax.set_ylabel(g.dims[up])
        ax.grid(False)
        where = "the (r, z) plane" if g.geometry == "rz" else "slice z = 0 (mirror plane: the cell layer z = h/2)"
        ax.set_title(f"{field} at t = {t:g}\n{where}", fontsize=8)
        if reference is not None:
            x, f = profile(reference, t)
            ax_label = f"reference: {run_label(reference.attrs)}"
            right.plot(x, f[one_d], "-", color="k", lw=1.6, label=ax_label)
        for name, view in views.every_view(ds).items():
            ray = name.removeprefix("ray_")
            if name == "angle_average":
                colour, label = AVERAGE_COLOUR, "angle average"
            else:
                colour, label = RAY_COLOURS[ray], views.RAY_LABELS[g.geometry][ray]
                if g.geometry == "xyz" and views.RAYS["xyz"][ray][2] != 0:
                    label += ", not in the slice"
            right.plot(view["r"].values, view[one_d].values[j], "-", color=colour, lw=1.0, label=label)
        right.set_xlabel("R" if g.symmetry == "spherical" else g.dims[g.dims.index(views.PLANAR_AXIS[g.geometry])])
        right.set_ylabel(one_d + (" (radial)" if one_d == "velocity" else ""))
        right.legend(loc="best", fontsize=6.5, framealpha=0.8)
        right.set_title(f"along the rays and averaged over angle, t = {t:g}", fontsize=8)
        fig.suptitle(title or f"{run_label(ds.attrs)} on grid {g.geometry}", fontsize=8, y=0.97)
    return fig
