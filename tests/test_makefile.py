"""The Makefile's targets, in a scratch copy of the files they read: what each target runs (make -n,
and make itself with stand-ins for .venv's programs that record how they were called), and the
set-up step that does nothing once its stamp is newer than pyproject.toml and requirements.lock.
Nothing here installs, runs a study or a test: the stand-ins only write down their arguments."""

import os
import shutil
import stat
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MAKE = shutil.which("make")
pytestmark = pytest.mark.skipif(MAKE is None, reason="no make on this machine")

STANDIN = """#!/bin/sh
echo "$(basename "$0") $* | NUMBA_CACHE_DIR=$NUMBA_CACHE_DIR NUMBA_NUM_THREADS=$NUMBA_NUM_THREADS \
OMP_NUM_THREADS=$OMP_NUM_THREADS" >> "$CALLS"
"""


@pytest.fixture
def copy(tmp_path):
    """The Makefile and what its rules depend on, with .venv's python, snakemake, ruff, snakefmt and
    pictune replaced by stand-ins that append their arguments (and the exported thread settings) to calls.log."""
    for name in ("Makefile", "pyproject.toml", "requirements.lock"):
        shutil.copy(ROOT / name, tmp_path / name)
    (tmp_path / "config").mkdir()
    for name in ("config.yaml", "paper.yaml", "test.yaml"):
        shutil.copy(ROOT / "config" / name, tmp_path / "config" / name)
    bin_ = tmp_path / ".venv" / "bin"
    bin_.mkdir(parents=True)
    for prog in ("python", "snakemake", "ruff", "snakefmt", "pictune"):
        (bin_ / prog).write_text(STANDIN)
        (bin_ / prog).chmod((bin_ / prog).stat().st_mode | stat.S_IXUSR)
    return tmp_path


def _make(folder, *args):
    env = {k: v for k, v in os.environ.items() if not k.startswith(("MAKE", "NUMBA_", "OMP_"))}
    env["CALLS"] = str(folder / "calls.log")
    return subprocess.run([MAKE, "--no-print-directory", *args], cwd=folder, capture_output=True, text=True,
                          env=env, timeout=60)  # fmt: skip


def _calls(folder):
    log = folder / "calls.log"
    return log.read_text().splitlines() if log.exists() else []


def _installed(folder):
    """The stamp newer than the files it depends on (as after a completed `make install`)."""
    stamp = folder / ".venv" / ".installed"
    stamp.touch()
    for name in ("pyproject.toml", "requirements.lock"):
        os.utime(folder / name, (1_000_000_000, 1_000_000_000))


def _in_order(lines, wanted):
    """``wanted`` appear in ``lines`` in this order (other lines may come between)."""
    it = iter(lines)
    return all(any(line == w for line in it) for w in wanted)


@pytest.mark.parametrize(
    "target, commands",
    [
        ("test", [".venv/bin/python -m pytest -q -n 2 --dist loadfile --no-loadscope-reorder"]),
        (
            "kernels",
            [
                ".venv/bin/pictune compile --part multid & multid=$!; .venv/bin/pictune compile --part 1d "
                "&& wait $multid"
            ],
        ),
        (
            "study",
            [
                ".venv/bin/python -m pictune.study.guard --configfile config/config.yaml --cores 2 --rerun-incomplete",
                ".venv/bin/snakemake --configfile config/config.yaml --cores 2 --report reports/report.html",
            ],
        ),
        ("report", [".venv/bin/snakemake --configfile config/config.yaml --cores 2 --report reports/report.html"]),
        ("bench", [".venv/bin/python -m benchmarks"]),
        ("test-cluster", ["bash tests/cluster/run.sh"]),
        ("clean", ["rm -rf results/* results/.run-cache reports/* .snakemake"]),
        ("lint", [".venv/bin/ruff check .", ".venv/bin/ruff format --check ."]),
    ],
)
def test_make_n_of_each_target_lists_its_commands(copy, target, commands):
    """With the set-up done, `make -n TARGET` lists the target's commands in order and no
    installation (the stamp is current); lint also lints the workflow on the test study (that
    command is the sections-2 lint's to choose, so only its config is checked)."""
    _installed(copy)
    out = _make(copy, "-n", target)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert _in_order(lines, commands), lines
    assert not any("pip install" in line for line in lines), lines
    if target == "lint":
        assert any("config/test.yaml" in line for line in lines[2:]), lines
    assert _calls(copy) == []  # -n ran nothing


def test_the_study_and_its_report_take_the_config_given(copy):
    _installed(copy)
    out = _make(copy, "-n", "study", "CONFIG=config/paper.yaml", "CORES=4")
    assert out.returncode == 0, out.stderr
    assert _in_order(
        out.stdout.splitlines(),
        [
            ".venv/bin/python -m pictune.study.guard --configfile config/paper.yaml --cores 4 --rerun-incomplete",
            ".venv/bin/snakemake --configfile config/paper.yaml --cores 4 --report reports/report.html",
        ],
    ), out.stdout


def test_install_runs_once_and_then_is_a_no_op_until_its_inputs_change(copy):
    """The first `make install` installs the lock and the package (the stand-in python records the
    two pip calls) and writes the stamp; the second does nothing; a newer requirements.lock makes
    the next one install again."""
    pip = [
        "python -m pip install -q -r requirements.lock",
        "python -m pip install -q --no-deps --no-build-isolation -e .",
    ]
    first = _make(copy, "install")
    assert first.returncode == 0, first.stderr
    assert [c.split(" | ")[0] for c in _calls(copy)] == pip
    assert (copy / ".venv" / ".installed").exists()
    for name in ("pyproject.toml", "requirements.lock"):  # older than the stamp, whatever the clock's resolution
        os.utime(copy / name, (1_000_000_000, 1_000_000_000))
    second = _make(copy, "install")
    assert second.returncode == 0 and "Nothing to be done for 'install'" in second.stdout, second.stdout
    assert len(_calls(copy)) == 2
    os.utime(copy / "requirements.lock", None)  # a lock bump
    os.utime(copy / ".venv" / ".installed", (1_000_000_001, 1_000_000_001))
    third = _make(copy, "install")
    assert third.returncode == 0, third.stderr
    assert [c.split(" | ")[0] for c in _calls(copy)] == pip + pip


def test_make_test_runs_pytest_with_one_numba_cache_and_one_thread(copy):
    """`make test` compiles the kernels (both parts, side by side: their order in the log is the
    processes') and then runs the suite (the stand-ins record the calls), each with the exported
    settings: the checkout's numba cache and one thread per run; no installation when the stamp is
    current."""
    _installed(copy)
    out = _make(copy, "test")
    assert out.returncode == 0, out.stderr
    settings = f" | NUMBA_CACHE_DIR={copy}/.numba_cache NUMBA_NUM_THREADS=1 OMP_NUM_THREADS=1"
    *compile_calls, call = _calls(copy)
    assert sorted(compile_calls) == [f"pictune compile --part {part}{settings}" for part in ("1d", "multid")]
    assert call == f"python -m pytest -q -n 2 --dist loadfile --no-loadscope-reorder{settings}"
