"""Every file the study writes is written atomically (pictune.study.output): a crash injected into
any one of a writer's file writes leaves each of its outputs the old file or the complete new one,
and no temporary file beside them.

The crash: the n-th file opened for writing (anywhere, through ``open``, ``io.open`` or pathlib)
writes the first half of its first write and raises; it has no file descriptor, so nothing writes
past it (shutil's sendfile and PIL's encoders fall back to ``write``). Each writer is run with the
crash at its first, second, ... opened file until it completes. A writer that wrote a file in place
leaves it half-written, which the test sees (test_the_injected_crash_catches_an_in_place_write)."""

import builtins
import io
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402
import xarray as xr  # noqa: E402

from pictune import plots  # noqa: E402
from pictune.results import write  # noqa: E402
from pictune.run import run  # noqa: E402
from pictune.scenes import get_scene  # noqa: E402
from pictune.study import analysis, answer, boundary, cube, figures, headline, output, paper_figures, store, tables  # noqa: E402
from pictune.study.model import Point, ScenePlan  # noqa: E402


class InjectedCrash(Exception):
    """The crash the tests inject into a file write."""


class _Crashing:
    """A file opened for writing whose first write writes half its data, then raises."""

    def __init__(self, fh):
        self._fh = fh

    def write(self, data):
        self._fh.write(data[: len(data) // 2])
        self._fh.flush()
        raise InjectedCrash("a crash injected into a file write")

    def fileno(self):
        raise io.UnsupportedOperation("no descriptor: every write goes through write()")

    def __getattr__(self, name):
        return getattr(self._fh, name)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self._fh.close()


@contextmanager
def crash_at(n):
    """The n-th file opened for writing in this block crashes at its first write."""
    real = builtins.open
    opened = [0]

    def crashing_open(file, mode="r", *args, **kwargs):
        fh = real(file, mode, *args, **kwargs)
        if any(c in mode for c in "wax+"):
            opened[0] += 1
            if opened[0] == n:
                return _Crashing(fh)
        return fh

    with pytest.MonkeyPatch.context() as m:
        m.setattr(builtins, "open", crashing_open)
        m.setattr(io, "open", crashing_open)  # pathlib's
        yield opened


_TO_NETCDF = xr.Dataset.to_netcdf


def _to_netcdf_through_open(monkeypatch):
    """netCDF files are written by the C library, past ``open``: make xarray's writes copy the
    bytes it wrote into the target through ``open``, so that the crash reaches them too."""

    def to_netcdf(self, path, *args, **kwargs):
        with tempfile.TemporaryDirectory() as folder:
            _TO_NETCDF(self, Path(folder) / "drawn.nc", *args, **kwargs)
            data = (Path(folder) / "drawn.nc").read_bytes()
        with builtins.open(path, "wb") as fh:
            fh.write(data)

    monkeypatch.setattr(xr.Dataset, "to_netcdf", to_netcdf)


# ---------------------------------------------------------------- a scene's tables and runs
def _plan():
    batches = {
        "b1": [Point(0.02, t, 0.2, 4) for t in (1e-3, 2e-3)],
        "b2": [Point(0.01, t, 0.2, 4) for t in (5e-4, 1e-3)],
    }
    return ScenePlan(
        name="t",
        problem="paper",
        overrides={},
        reference={"method": "lagrangian", "cells": 100},
        metrics=["shock_radius", "front_speed"],
        options={},
        snapshots=(0.0, 0.35),
        limits={},
        batches=batches,
        boundary={"enabled": True, "tolerance": 0.02},
        tuning={"combine": [], "budget_metric": "shock_radius_err", "budgets": [0.05, 0.01]},
        step_axis="tau",
    )


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    """The tables and run files of a small scene, as its jobs would find them."""
    d = tmp_path_factory.mktemp("inputs")
    metrics = pd.DataFrame(
        {
            "scene": "t",
            "variant": "pic",
            "method": "pic",
            "h": [0.02, 0.02, 0.01, 0.01],
            "tau": [1e-3, 2e-3, 5e-4, 1e-3],
            "sigma": [0.083, 0.167, 0.083, 0.167],
            "ppc": 4,
            "status": ["ok", "ok", "ok", "unstable"],
            "wall_seconds": [1.0, 0.5, 4.0, 0.1],
            "shock_radius_err": [0.03, 0.04, 0.005, np.nan],
            "front_speed_err": [0.02, 0.01, 0.004, np.nan],
            "run_file": ["a.nc", "b.nc", "c.nc", "d.nc"],
        }
    )
    metrics.iloc[:2].to_csv(d / "b1.csv", index=False)
    metrics.iloc[2:].to_csv(d / "b2.csv", index=False)
    metrics.to_csv(d / "metrics.csv", index=False)
    b = pd.DataFrame(
        {
            "scene": "t",
            "variant": "pic",
            "timestep": "fixed",
            "h": [0.02, 0.01],
            "ppc": 4,
            "tau_max": [2.2e-3, 9e-4],
            "tau_unstable": [2.24e-3, 9.1e-4],
            "sigma_max": [0.18, 0.15],
            "courant_max": [0.6, 0.5],
            "runs": [8, 8],
            "tau_cfl": [2e-3, 1e-3],
            "tau_von_neumann": [1.5e-3, 7e-4],
            "sigma_von_neumann": [0.12, 0.12],
            "failure_reason_above": "energy",
            "tolerance": 0.02,
            "shock_radius_err": [0.002, 0.001],
            "front_speed_err": [0.003, 0.002],
            "wall_seconds": [0.4, 2.0],
            "run_file": ["e.nc", "f.nc"],
        }
    )
    b.iloc[:1].to_csv(d / "boundary-1.csv", index=False)
    b.iloc[1:].to_csv(d / "boundary-2.csv", index=False)
    b.to_csv(d / "boundary.csv", index=False)
    plan = _plan()
    analysis.tuning(plan, d / "metrics.csv", d / "tuning.csv", d / "boundary.csv")
    analysis.claim(plan, d / "metrics.csv", d / "boundary.csv", d / "claim.csv")
    scene = get_scene("paper", snapshots=[0.1, 0.2])
    write(run(scene, "lagrangian", cells=100), d / "ref.nc")
    write(run(scene, "pic", h=0.02, tau=0.002, ppc=2), d / "pic.nc")
    # the front page's picture reads the recommended run's file: every row's is that run here
    metrics.assign(run_file=str(d / "pic.nc")).to_csv(d / "metrics_runs.csv", index=False)
    return {"dir": d, "plan": plan, "scene": scene}


def _tables(i):
    return {k: i["dir"] / f"{k}.csv" for k in ("metrics", "boundary", "tuning", "claim")}


def _store_copy(i, out, monkeypatch):
    """The run store puts a cached run into a job's folder by a copy where it cannot link."""

    def no_link(*args):
        raise OSError("no hard links here")

    monkeypatch.setattr(os, "link", no_link)
    store.RunStore(out, out / "cache")._link(i["dir"] / "pic.nc", out / "run.nc")


def _figure(name, draw):
    return (lambda i, out, mp: draw(i, out / f"{name}.png")), [f"{name}.png", f"{name}.pdf"]


# Every writer of the study's jobs (pictune.study.jobs): (call(inputs, folder, monkeypatch), outputs).
WRITERS = {
    "tables.write_csv": (
        lambda i, out, mp: tables.write_csv(pd.read_csv(_tables(i)["metrics"]), out / "t.csv"),
        ["t.csv"],
    ),
    "tables.aggregate": (
        lambda i, out, mp: tables.aggregate(i["plan"], [i["dir"] / "b1.csv", i["dir"] / "b2.csv"], out / "m.csv"),
        ["m.csv"],
    ),
    "tables.metrics_html": (
        lambda i, out, mp: tables.metrics_html(_tables(i)["metrics"], i["plan"], out / "metrics.html"),
        ["metrics.html"],
    ),
    "cube.write_cube": (
        lambda i, out, mp: (
            _to_netcdf_through_open(mp),
            cube.write_cube(i["plan"], _tables(i)["metrics"], out / "m.nc"),
        ),
        ["m.nc"],
    ),
    "boundary.collect": (
        lambda i, out, mp: boundary.collect(
            i["plan"], [i["dir"] / "boundary-1.csv", i["dir"] / "boundary-2.csv"], out / "boundary.csv"
        ),
        ["boundary.csv"],
    ),
    "analysis.tuning": (
        lambda i, out, mp: analysis.tuning(
            i["plan"], _tables(i)["metrics"], out / "tuning.csv", _tables(i)["boundary"]
        ),
        ["tuning.csv"],
    ),
    "analysis.claim": (
        lambda i, out, mp: analysis.claim(i["plan"], _tables(i)["metrics"], _tables(i)["boundary"], out / "claim.csv"),
        ["claim.csv"],
    ),
    "analysis.summary": (
        lambda i, out, mp: analysis.summary(i["plan"], *_tables(i).values(), out / "summary.md", out / "summary.html"),
        ["summary.md", "summary.html"],
    ),
    "headline.headline": (
        lambda i, out, mp: headline.headline(
            {"t": i["plan"]}, {"t": {k: _tables(i)[k] for k in ("metrics", "boundary", "tuning")}}, out / "headline.rst"
        ),
        ["headline.rst"],
    ),
    "figures.stability_map": _figure(
        "stability_map",
        lambda i, png: figures.stability_map(
            _tables(i)["metrics"], i["scene"], png, boundary_csv=_tables(i)["boundary"]
        ),
    ),
    "figures.accuracy_map": _figure(
        "accuracy", lambda i, png: figures.accuracy_map(_tables(i)["metrics"], i["scene"], "shock_radius_err", png)
    ),
    "figures.error_vs_runtime": _figure(
        "error_vs_runtime",
        lambda i, png: figures.error_vs_runtime(_tables(i)["metrics"], i["scene"], i["plan"].error_columns, png),
    ),
    "figures.stability_map (PNG only)": (
        lambda i, out, mp: figures.stability_map(_tables(i)["metrics"], i["scene"], out / "s.png", False),
        ["s.png"],
    ),
    "paper_figures.error_vs_tau_ratio": _figure(
        "ratio",
        lambda i, png: paper_figures.error_vs_tau_ratio(i["plan"], _tables(i)["metrics"], _tables(i)["boundary"], png),
    ),
    "paper_figures.fig1_initial": _figure(
        "fig1", lambda i, png: paper_figures.fig1_initial(i["dir"] / "ref.nc", i["scene"], png)
    ),
    "paper_figures.fig2_final": _figure(
        "fig2", lambda i, png: paper_figures.fig2_final(i["dir"] / "pic.nc", i["dir"] / "ref.nc", i["scene"], png)
    ),
    "answer.answer_figure": _figure(
        "answer",
        lambda i, png: answer.answer_figure(i["plan"], i["dir"] / "metrics_runs.csv", None, i["dir"] / "ref.nc", png),
    ),
    "paper_figures.time_series": _figure(
        "series", lambda i, png: paper_figures.time_series(i["dir"] / "pic.nc", i["dir"] / "ref.nc", i["scene"], png)
    ),
    "store: a cached run copied": (_store_copy, ["run.nc"]),
}


def _same(path: Path, new: Path) -> bool:
    """The file at ``path`` is the complete new one (a netCDF file: the same data and attributes;
    the HDF5 bytes of two writes of one dataset may differ)."""
    if path.read_bytes() == new.read_bytes():
        return True
    if path.suffix == ".nc":
        try:
            with xr.open_dataset(path) as a, xr.open_dataset(new) as b:
                return a.load().identical(b.load())
        except (OSError, ValueError):
            return False
    return False


def _files(folder: Path) -> list:
    return sorted(p.name for p in folder.iterdir() if p.name != "cache")


# A figure writer draws its figure six times here (once per crash, twice whole): 4 to 20 s a writer
# at a load of 2 on 2 cores, so those are marked slow; the tables' writers take under a second.
@pytest.mark.parametrize("writer", [pytest.param(w, marks=pytest.mark.slow) if "figures." in w else w for w in WRITERS])
def test_a_crash_in_any_write_leaves_each_output_old_or_new(writer, inputs, tmp_path, monkeypatch):
    call, outputs = WRITERS[writer]
    clean = tmp_path / "clean"
    clean.mkdir()
    call(inputs, clean, monkeypatch)
    assert _files(clean) == sorted(outputs)  # exactly its outputs, no temporary file left
    crashes = 0
    for n in range(1, 50):
        out = tmp_path / f"crash-{n}"
        out.mkdir()
        old = {name: f"the old {name}\n".encode() for name in outputs}
        for name, data in old.items():
            (out / name).write_bytes(data)
        with crash_at(n):
            try:
                call(inputs, out, monkeypatch)
            except InjectedCrash:
                crashes += 1
            else:
                break
        for name in outputs:
            path = out / name
            assert path.exists() and (path.read_bytes() == old[name] or _same(path, clean / name)), (
                f"{writer}: a crash in file number {n} opened for writing left {name} missing or half-written"
            )
        assert _files(out) == sorted(outputs), f"a crash in file number {n} left a temporary file"
    else:
        pytest.fail(f"{writer} opened more than 49 files for writing")
    # it completed with the crash past its last file: every output is the new one
    assert all(_same(out / name, clean / name) for name in outputs)
    assert crashes >= len(outputs)  # each output's writing met a crash


# The study's writers before pictune.study.output: a file written in place.
IN_PLACE = {
    "Path.write_text": lambda path: path.write_text("<html>new page</html>\n" * 100),
    "DataFrame.to_csv": lambda path: pd.DataFrame({"a": range(1000)}).to_csv(path, index=False),
    "Figure.savefig": lambda path: plt.subplots()[0].savefig(path),
}


@pytest.mark.parametrize("how", list(IN_PLACE))
def test_the_injected_crash_catches_an_in_place_write(how, tmp_path):
    """The test above can fail: a file written in place is left neither old nor new by the crash."""
    path = tmp_path / ("x.png" if "savefig" in how else "x.txt")
    path.write_bytes(b"the old file\n")
    with crash_at(1), pytest.raises(InjectedCrash):
        IN_PLACE[how](path)
    assert path.read_bytes() != b"the old file\n"


@pytest.mark.parametrize("n", [1, 2])
def test_plots_save_which_pictune_plot_calls_leaves_each_file_old_or_new(n, tmp_path):
    """pictune.plots.save (the CLI's `pictune plot` and every study figure) under a crash in its
    first (the PNG) or second (the PDF) file: that file is the old one, the one before it new, and
    no temporary file is left."""
    old = {ext: f"the old {ext}\n".encode() for ext in ("png", "pdf")}
    for ext, data in old.items():
        (tmp_path / f"x.{ext}").write_bytes(data)
    with crash_at(n), pytest.raises(InjectedCrash):
        plots.save(plt.subplots()[0], tmp_path / "x.png")
    assert (tmp_path / "x.pdf").read_bytes() == old["pdf"]
    png = (tmp_path / "x.png").read_bytes()
    assert png == old["png"] if n == 1 else png.startswith(b"\x89PNG")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.pdf", "x.png"]


def test_a_write_removes_the_temporaries_a_killed_writer_left(tmp_path):
    """A writer killed mid-write leaves its temporary file (pictune.atomic's name for it); the next
    write of the same file removes it, and leaves another file's alone."""
    left = tmp_path / ".metrics.csv.k1ll3d.tmp"
    other = tmp_path / ".tuning.csv.k1ll3d.tmp"
    left.write_text("half")
    other.write_text("half")
    output.write_text(tmp_path / "metrics.csv", "a\n1\n")
    assert not left.exists() and other.exists()
    assert (tmp_path / "metrics.csv").read_text() == "a\n1\n"


def test_a_figure_saved_atomically_has_the_bytes_savefig_writes_in_place(tmp_path):
    """pictune.plots.save (and the study's figures.save, which calls it) writes through a temporary
    file with the format given, not taken from the name: the same PNG and PDF bytes as matplotlib's
    savefig writes to the named files with the same options."""

    def figure():
        fig, ax = plt.subplots(figsize=(3, 2))
        ax.plot([0, 1, 2], [1, 0, 2], "k-")
        ax.set_title("a figure")
        return fig

    fig = figure()
    bbox = fig.get_tightbbox(fig.canvas.get_renderer()).padded(plt.rcParams["savefig.pad_inches"])
    fig.savefig(
        tmp_path / "direct.png", metadata={"Software": None}, bbox_inches=bbox, pil_kwargs=plots.PNG_COMPRESSION
    )
    fig.savefig(tmp_path / "direct.pdf", metadata={"CreationDate": None, "Producer": None, "Creator": None},
                bbox_inches=bbox)  # fmt: skip
    plt.close(fig)
    plots.save(figure(), tmp_path / "atomic.png")
    figures.save(figure(), tmp_path / "study.png")
    for ext in ("png", "pdf"):
        direct = (tmp_path / f"direct.{ext}").read_bytes()
        assert (tmp_path / f"atomic.{ext}").read_bytes() == direct == (tmp_path / f"study.{ext}").read_bytes()
