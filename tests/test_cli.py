"""The command line: a run writes a complete file; every invalid option gives a one-line error
naming the option, exit status 2, and leaves no file behind."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pictune.cli import main
from pictune.results import read

PIC = ["run", "--scene", "paper", "--method", "pic"]


def test_pic_run_writes_a_complete_result(tmp_path, capsys):
    out = tmp_path / "run.nc"
    assert main([*PIC, "--h", "0.05", "--tau", "0.005", "--ppc", "2", "--out", str(out)]) == 0
    ds = read(out)
    for key in (
        "scene",
        "method",
        "h",
        "tau",
        "ppc",
        "package_version",
        "git_commit",
        "wall_seconds",
        "steps",
        "particles",
        "status",
        "failure_time",
        "failure_reason",
        "scene_A",
        "gamma",
    ):
        assert key in ds.attrs, key
    assert ds.attrs["status"] == "ok" and ds.attrs["particles"] == 40
    for name in ("density", "velocity", "pressure", "specific_internal_energy", "temperature"):
        assert ds[name].dims == ("time", "r") and ds[name].attrs["units"] and ds[name].attrs["long_name"]
    assert list(tmp_path.iterdir()) == [out]  # no temporary file left over
    assert "ok" in capsys.readouterr().out


def test_lagrangian_run_with_scene_override(tmp_path):
    out = tmp_path / "ref.nc"
    assert (
        main(
            [
                "run",
                "--scene",
                "paper",
                "--method",
                "lagrangian",
                "--cells",
                "100",
                "--set",
                "A=20",
                "--set",
                "t_end=0.1",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    ds = read(out)
    assert ds.attrs["scene_A"] == 20 and ds.attrs["t_end"] == 0.1
    assert ds["position"].dims == ("time", "r")


@pytest.mark.parametrize(
    "args, option",
    [
        (["--h", "-0.01", "--tau", "0.001", "--ppc", "4"], "--h"),
        (["--h", "0", "--tau", "0.001", "--ppc", "4"], "--h"),
        (["--h", "0.01", "--tau", "0", "--ppc", "4"], "--tau"),
        (["--h", "0.01", "--tau", "-1", "--ppc", "4"], "--tau"),
        (["--h", "0.01", "--tau", "0.001", "--ppc", "0"], "--ppc"),
        (["--h", "0.01", "--tau", "0.001", "--ppc", "2.5"], "--ppc"),
        (["--h", "0.003", "--tau", "0.001", "--ppc", "2"], "--h"),
        (["--h", "abc", "--tau", "0.001", "--ppc", "2"], "--h"),
        (["--h", "0.01", "--tau", "0.001"], "--ppc"),
        (["--h", "0.01", "--tau", "0.001", "--ppc", "2", "--cells", "10"], "--cells"),
        (["--h", "0.01", "--tau", "0.001", "--ppc", "2", "--gradient", "upwind"], "--gradient"),
    ],
)
def test_invalid_pic_options(tmp_path, capsys, args, option):
    out = tmp_path / "x.nc"
    assert main([*PIC, *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0
    assert option in err and "valid" in err
    assert not out.exists() and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["run", "--scene", "nope", "--method", "pic", "--h", "0.1", "--tau", "0.01", "--ppc", "1"], "--scene"),
        (["run", "--scene", "paper", "--method", "euler", "--h", "0.1", "--tau", "0.01", "--ppc", "1"], "--method"),
        (["run", "--scene", "paper", "--method", "lagrangian", "--cells", "1"], "--cells"),
        (
            [
                "run",
                "--scene",
                "paper",
                "--method",
                "pic",
                "--h",
                "0.1",
                "--tau",
                "0.01",
                "--ppc",
                "1",
                "--set",
                "A=-3",
            ],
            "A",
        ),
    ],
)
def test_invalid_scene_method_cells(tmp_path, capsys, argv, needle):
    out = tmp_path / "x.nc"
    assert main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and needle in err
    assert list(tmp_path.iterdir()) == []


def test_unwritable_output(tmp_path, capsys):
    missing = tmp_path / "no" / "such" / "folder" / "x.nc"
    assert main([*PIC, "--h", "0.1", "--tau", "0.01", "--ppc", "1", "--out", str(missing)]) == 2
    assert "--out" in capsys.readouterr().err
    assert main([*PIC, "--h", "0.1", "--tau", "0.01", "--ppc", "1", "--out", str(tmp_path)]) == 2
    assert "folder" in capsys.readouterr().err


def test_module_entry_point_lists_scenes():
    out = subprocess.run([sys.executable, "-m", "pictune.cli", "scenes"], check=False, capture_output=True, text=True)
    assert out.returncode == 0
    for name in ("paper", "acoustic", "stiff", "sod", "sedov"):
        assert name in out.stdout


CONSOLE = Path(sys.executable).parent / "pictune"  # the installed entry point (pyproject [project.scripts])


def test_installed_console_script_lists_scenes_and_runs(tmp_path):
    assert CONSOLE.is_file(), f"console script missing: {CONSOLE}"
    listing = subprocess.run([str(CONSOLE), "scenes"], check=False, capture_output=True, text=True, timeout=120)
    assert listing.returncode == 0, listing.stderr
    for name in ("paper", "acoustic", "stiff", "sod", "sedov"):
        assert name in listing.stdout
    out = tmp_path / "run.nc"
    done = subprocess.run(
        [str(CONSOLE), *PIC, "--h", "0.05", "--tau", "0.005", "--ppc", "2", "--out", str(out)],
        check=False,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    ds = read(out)
    assert ds.attrs["status"] == "ok" and ds.attrs["method"] == "pic" and ds.attrs["particles"] == 40
    assert ds.attrs["h"] == 0.05 and ds.attrs["tau"] == 0.005 and ds.attrs["ppc"] == 2
    assert list(tmp_path.iterdir()) == [out]
    assert str(out) in done.stdout and "ok" in done.stdout


def test_installed_console_script_refuses_an_invalid_value(tmp_path):
    out = tmp_path / "x.nc"
    bad = subprocess.run(
        [str(CONSOLE), *PIC, "--h", "0.05", "--tau", "-1", "--ppc", "2", "--out", str(out)],
        check=False,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert bad.returncode == 2
    err = bad.stderr.strip()
    assert err.count("\n") == 0 and err.startswith("pictune: error: --tau")
    assert "-1" in err and "valid" in err
    assert bad.stdout == "" and list(tmp_path.iterdir()) == []


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """A stable resampled FLIP-blend run, a run that fails, and a reference, from the command line."""
    d = tmp_path_factory.mktemp("runs")
    common = ["--h", "0.05", "--ppc", "4", "--set", "t_end=0.1", "--set", "snapshots=0,0.05,0.1"]
    assert main([*PIC, *common, "--tau", "0.002", "--transfer", "blend", "--resampling", "split_merge",
                 "--out", str(d / "ok.nc")]) == 0  # fmt: skip
    assert main([*PIC, *common, "--tau", "0.05", "--out", str(d / "bad.nc")]) == 0
    ref = ["run", "--scene", "paper", "--method", "lagrangian", "--cells", "200", "--set", "t_end=0.1"]
    assert main([*ref, "--set", "snapshots=0,0.05,0.1", "--out", str(d / "ref.nc")]) == 0
    return d


def test_info_shows_parameters_verdict_and_provenance(runs, capsys):
    capsys.readouterr()
    assert main(["info", str(runs / "ok.nc")]) == 0
    out = capsys.readouterr().out
    assert "PIC (blend 0.5, resampled), h = 0.05, tau = 0.002, ppc = 4" in out
    assert "transfer=blend" in out and "resampling=split_merge" in out  # the options that differ from the paper's
    assert "verdict   ok" in out and "splits" in out and "git " in out and "code " in out
    assert len(out.strip().splitlines()) <= 10  # a few lines
    assert main(["info", str(runs / "bad.nc")]) == 0
    bad = read(runs / "bad.nc").attrs
    assert (
        f"verdict   {bad['status']} at t = {bad['failure_time']:.4g} ({bad['failure_reason']})"
        in capsys.readouterr().out
    )
    assert main(["info", str(runs / "ref.nc")]) == 0
    assert "Lagrangian, 200 zones, VNR viscosity" in capsys.readouterr().out


@pytest.fixture
def drawn(monkeypatch):
    """The figures `pictune plot` draws, kept as matplotlib objects (then saved as usual)."""
    from pictune import plots

    figures, save = [], plots.save
    monkeypatch.setattr(plots, "save", lambda fig, *a, **k: (figures.append(fig), save(fig, *a, **k)))
    return figures


def _legend(fig):
    return [t.get_text() for t in fig.axes[0].get_legend().get_texts()]


def test_plot_draws_runs_and_reference(runs, tmp_path, capsys, drawn):
    """The nearest snapshot is drawn and said so; the Lagrangian reference is drawn black whatever
    its place on the command line, the PIC run in colour, each named in the legend; a run that
    failed before the time drawn has no line (its values are NaN there) and its legend names it as
    failed, with its verdict and time."""
    out = tmp_path / "fig.png"
    assert main(["plot", str(runs / "ok.nc"), str(runs / "ref.nc"), "--time", "0.06", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "no snapshot at t = 0.06" in text and "t = 0.05" in text  # the nearest snapshot, said so
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10_000
    assert out.with_suffix(".pdf").read_bytes()[:4] == b"%PDF"
    (fig,) = drawn
    assert fig.axes[0].get_title() == "t = 0.05"
    assert _legend(fig) == ["Lagrangian, 200 zones, VNR viscosity", "PIC (blend 0.5, resampled), h = 0.05, "
                            "$\\tau$ = 0.002, ppc = 4"]  # fmt: skip
    for ax in fig.axes:  # temperature, density, velocity, pressure: the reference black, then the run
        ref, pic = ax.get_lines()
        assert ref.get_color() == "k" and pic.get_color() != "k"
        assert np.isfinite(ref.get_ydata()).all() and np.isfinite(pic.get_ydata()).all()
    # a run that failed before the time asked for is drawn as absent and named as failed
    bad = read(runs / "bad.nc").attrs
    assert bad["status"] == "nonphysical" and bad["failure_time"] < 0.1  # failed before the last snapshot
    assert main(["plot", str(runs / "ok.nc"), str(runs / "bad.nc"), "--out", str(tmp_path / "bad.png")]) == 0
    fig = drawn[1]
    assert fig.axes[0].get_title() == "t = 0.1"
    ok_label, bad_label = _legend(fig)
    assert ok_label == _legend(drawn[0])[1]  # the stable run is not named as failed
    assert bad_label.endswith(f" (nonphysical at t = {bad['failure_time']:.3g})"), bad_label
    for ax in fig.axes:
        ok_line, bad_line = ax.get_lines()
        assert np.isfinite(ok_line.get_ydata()).all() and np.isnan(bad_line.get_ydata()).all()


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["info", "missing.nc"], "result file missing.nc does not exist"),
        (["plot", "missing.nc", "--out", "x.png"], "result file missing.nc does not exist"),
        (["plot", "RUN", "--out", "fig.jpg"], "valid: a .png file name"),
        (["plot", "RUN", "--out", "no/such/folder/fig.png"], "does not exist"),
    ],
)
def test_info_and_plot_refuse_bad_input_in_one_line(runs, tmp_path, capsys, argv, needle):
    argv = [str(runs / "ok.nc") if a == "RUN" else a for a in argv]
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1
    assert not list(tmp_path.glob("*.png"))


_ENTRY_POINTS = ["pic.advance", "pic.advance_to", "lagrangian.advance_to", "multid.advance", "multid.advance_to"]


@pytest.mark.parametrize(
    "part, kernels",
    [("1d", _ENTRY_POINTS[:3]), ("multid", _ENTRY_POINTS[3:]), ("all", _ENTRY_POINTS)],
)
def test_compile_loads_each_part_s_kernels_and_no_other(part, kernels):
    """`pictune compile --part P` (make kernels) leaves the part's solver entry points compiled in a
    fresh process, which means compiled into numba's cache or loaded from it (a tiny run of each,
    with a fixed and an adaptive step), and the other part's not: a fresh process, so nothing else
    compiled them."""
    code = (
        "import importlib, sys; from pictune.cli import main; assert main(['compile', '--part', sys.argv[1]]) == 0; "
        "print([n for n in sys.argv[2:] if getattr(importlib.import_module('pictune.kernels.' + n.split('.')[0]), "
        "n.split('.')[1]).signatures])"
    )
    out = subprocess.run([sys.executable, "-c", code, part, *_ENTRY_POINTS], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    first, *_, last = out.stdout.strip().splitlines()
    assert f"{part if part != 'all' else '1d'} kernels ready in" in first
    assert last == repr(kernels)


def test_compile_refuses_an_unknown_part(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["compile", "--part", "2d"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "--part" in err and "'2d'" in err and "'multid'" in err
