"""The maps: log axes labelled in plain text (no mathtext to parse) at the ticks matplotlib chooses,
and what the stability and accuracy maps show, read back from matplotlib against the table."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402

from pictune.study.figures import few_minor_ticks, plain_power  # noqa: E402


@pytest.mark.parametrize(
    "value, label",
    [(1e-3, "10\u207b\u00b3"), (2e-3, "2\u00d710\u207b\u00b3"), (1.0, "1"), (10.0, "10"), (20.0, "20"), (1.5, "1.5"),
     (5e-5, "5\u00d710\u207b\u2075"), (1e12, "10\u00b9\u00b2")],
)  # fmt: skip
def test_a_log_label_is_a_plain_power_of_ten(value, label):
    assert plain_power(value) == label


def test_log_axes_label_their_decades_in_plain_text():
    fig, ax = plt.subplots()
    ax.scatter([1e-4, 1e-1], [3e-5, 2e-2])
    ax.set_xscale("log")
    ax.set_yscale("log")
    few_minor_ticks(ax)
    fig.canvas.draw()
    labels = [t.get_text() for t in ax.yaxis.get_ticklabels() + ax.xaxis.get_ticklabels() if t.get_text()]
    plt.close(fig)
    assert labels and not any("$" in t for t in labels)  # no mathtext
    assert "10\u207b\u00b2" in labels and "10\u207b\u00b3" in labels


# ---------------------------------------------------------------- what the maps show
def _table(tmp_path):
    """A metrics table of two variants x two ppc x two h x two tau, with a failed run of each kind
    and an error that is NaN (a stable run whose metric could not be taken): its values are known."""
    import numpy as np
    import pandas as pd

    rows = []
    for v, variant in enumerate(("pic", "blend")):
        for p, ppc in enumerate((4, 8)):
            for i, h in enumerate((0.02, 0.01)):
                for j, tau in enumerate((1e-4, 1e-3)):
                    status = "ok"
                    if (v, p, i, j) == (0, 0, 1, 1):
                        status = "unstable"
                    if (v, p, i, j) == (1, 1, 0, 1):
                        status = "nonphysical"
                    value = 10.0 ** -(1 + v + p + 0.5 * i + 0.25 * j)  # every cell its own value
                    if (v, p, i, j) == (1, 0, 0, 0):
                        value = np.nan
                    rows.append(dict(scene="paper", variant=variant, method="pic", h=h, tau=tau, sigma=tau * 5 / 3 / h,
                                     ppc=ppc, status=status, shock_radius_err=value if status == "ok" else np.nan,
                                     run_file=f"{variant}-{ppc}-{h}-{tau}.nc"))  # fmt: skip
    df = pd.DataFrame(rows)
    path = tmp_path / "metrics.csv"
    df.to_csv(path, index=False)
    return df, path


@pytest.fixture
def drawn(monkeypatch):
    """The figures the study's figure functions draw, kept as matplotlib objects (nothing saved),
    each drawn when it would have been saved (its artists then hold what the file would show; a
    figure closed after that draws nothing more)."""
    from pictune.study import figures

    kept = []

    def keep(fig, *args, **kwargs):
        fig.canvas.draw()
        kept.append(fig)

    monkeypatch.setattr(figures, "save", keep)
    monkeypatch.setattr(figures.plots, "save_drawn_png", keep)  # the maps' PNGs from kept pixels
    return kept


def _points(collection):
    return sorted(map(tuple, collection.get_offsets().data.tolist()))


def test_the_accuracy_map_draws_each_stable_run_in_its_cell_with_its_value(tmp_path, drawn):
    """Read back from matplotlib's objects: in each panel (variant by row, ppc by column) the
    coloured squares sit at the (h, tau) of exactly that panel's stable runs with a finite error,
    and each square's colour is the colour map at the table's value on the log scale spanning the
    table's smallest and largest error; failed runs are grey crosses at their own cells; a run with
    a NaN error is not drawn."""
    import numpy as np
    from matplotlib import colormaps

    from pictune.scenes import get_scene
    from pictune.study.figures import accuracy_map

    df, path = _table(tmp_path)
    accuracy_map(path, get_scene("paper"), "shock_radius_err", tmp_path / "map.png")
    (fig,) = drawn
    fig.canvas.draw()
    panels = [ax for ax in fig.axes if ax.get_title().endswith("particles per cell")]
    assert [ax.get_title() for ax in panels] == [
        "pic: 4 particles per cell", "pic: 8 particles per cell",
        "blend: 4 particles per cell", "blend: 8 particles per cell",
    ]  # fmt: skip
    good = df[(df["status"] == "ok") & np.isfinite(df["shock_radius_err"])]
    lo, hi = good["shock_radius_err"].min(), good["shock_radius_err"].max()
    drawn_cells = 0
    for ax in panels:
        variant, ppc = ax.get_title().split(": ")[0], int(ax.get_title().split(": ")[1].split()[0])
        rows = df[(df["variant"] == variant) & (df["ppc"] == ppc)]
        squares = [c for c in ax.collections if c.get_array() is not None]
        crosses = [c for c in ax.collections if c.get_array() is None]
        (sq,) = squares
        want = rows[(rows["status"] == "ok") & np.isfinite(rows["shock_radius_err"])]
        assert _points(sq) == sorted(zip(want["h"], want["tau"]))
        by_cell = dict(zip(zip(want["h"], want["tau"]), want["shock_radius_err"]))
        for (h, tau), value, colour in zip(sq.get_offsets().data.tolist(), sq.get_array(), sq.get_facecolors()):
            assert value == by_cell[(h, tau)]
            expected = colormaps["viridis"]((np.log10(value) - np.log10(lo)) / (np.log10(hi) - np.log10(lo)))
            assert np.allclose(colour, expected, atol=1 / 255), (variant, ppc, h, tau)
            drawn_cells += 1
        failed = rows[rows["status"] != "ok"]
        assert sorted(p for c in crosses for p in _points(c)) == sorted(zip(failed["h"], failed["tau"]))
    assert drawn_cells == len(good) == 13  # 16 runs, 2 failed, 1 without a value
    (bar,) = [ax for ax in fig.axes if ax not in panels]
    assert bar.get_ylabel() == "shock radius, max relative error"


def test_the_stability_map_marks_each_run_with_its_verdict(tmp_path, drawn):
    """Each panel marks exactly its runs, each at its (h, tau) with its verdict's marker, and the
    legend counts each verdict over all panels; the CFL line is tau = h / max(c + |v|)."""
    import numpy as np

    from pictune.scenes import get_scene
    from pictune.study.figures import STATUS_STYLE, stability_map

    df, path = _table(tmp_path)
    scene = get_scene("paper")
    stability_map(path, scene, tmp_path / "map.png")
    (fig,) = drawn
    panels = [ax for ax in fig.axes if ax.get_title().endswith("particles per cell")]
    assert len(panels) == 4
    for ax in panels:
        variant, ppc = ax.get_title().split(": ")[0], int(ax.get_title().split(": ")[1].split()[0])
        rows = df[(df["variant"] == variant) & (df["ppc"] == ppc)]
        for status, style in STATUS_STYLE.items():
            marks = [c for c in ax.collections if c.get_label().startswith(style["label"] + " (")]
            want = rows[rows["status"] == status]
            assert sorted(p for c in marks for p in _points(c)) == sorted(zip(want["h"], want["tau"])), status
            for c in marks:
                assert c.get_label() == f"{style['label']} ({int((df['status'] == status).sum())} in all panels)"
        (cfl,) = [line for line in ax.get_lines() if line.get_label().startswith("CFL")]
        assert np.allclose(cfl.get_ydata(), cfl.get_xdata() / scene.max_signal_speed())


def test_maps_drawn_together_are_the_maps_drawn_one_by_one(tmp_path):
    """accuracy_maps draws a table's panels once and each metric into them in turn, over the kept
    pixels of the panels: every map's PNG is byte for byte the map that a full draw of its own
    figure gives (accuracy_map alone, with every panel drawn again), the second and third included,
    whatever the metric's range or the runs that have its value."""
    import numpy as np

    from pictune.scenes import get_scene
    from pictune.study.figures import accuracy_map, accuracy_maps

    df, path = _table(tmp_path)
    df["cavity_radius_err"] = np.where(df["status"] == "ok", 3.0 ** -np.arange(len(df)), np.nan)
    df["front_speed_err"] = np.where(np.arange(len(df)) % 3 == 0, np.nan, 0.5)  # some runs without a value
    df.to_csv(path, index=False)
    columns = ["shock_radius_err", "cavity_radius_err", "front_speed_err"]
    together = [tmp_path / f"together-{c}.png" for c in columns]
    accuracy_maps(path, get_scene("paper"), columns, together, [False] * 3)
    for column, png in zip(columns, together):
        alone = tmp_path / f"alone-{column}.png"
        accuracy_maps(path, get_scene("paper"), [column], [alone], [False], redraw_panels=True)
        assert png.read_bytes() == alone.read_bytes(), column
        accuracy_map(path, get_scene("paper"), column, alone, False)  # the map of one metric, kept pixels
        assert png.read_bytes() == alone.read_bytes(), column
