"""``reference: {method: file, path: ...}`` (workflow/schemas/config.schema.yaml): a study judged
against a given Lagrangian result file. The workflow's reference job must copy that file (not run a
reference of its own), the metrics must be taken against it, and a change of the file must rerun
the jobs that read it."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from helpers import planned_jobs

from pictune import metrics
from pictune.results import read
from pictune.run import run
from pictune.study.plan import plan
from pictune.study.schema import validate

ROOT = Path(__file__).resolve().parents[1]
SNAKEMAKE = Path(sys.executable).parent / "snakemake"
# 150 zones: no study's default (the paper problem's default reference has 2000), so a reference
# the workflow ran itself could not pass for the given file.
ZONES = 150


def _study():
    return {
        "scenes": {
            "given": {
                "problem": "paper",
                "reference": {"method": "file", "path": "refs/given.nc"},
                "metrics": ["cavity"],
                "snapshot_dt": 0.35,
                "sweep": {"variants": ["pic"], "h": [0.05], "sigma": [0.3], "ppc": [2]},
            }
        }
    }


def _snakemake(work, *args):
    # the targets before --configfile, which takes every word after it
    cmd = [str(SNAKEMAKE), *args, "-s", str(ROOT / "Snakefile"), "-d", str(work), "-c1", "--configfile",
           str(work / "study.yaml")]  # fmt: skip
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """The given reference (a 150-zone Lagrangian run at the study's snapshots, written where the
    config names it) and the study's metrics table made against it."""
    work = tmp_path_factory.mktemp("given")
    (work / "refs").mkdir()
    (work / "study.yaml").write_text(yaml.safe_dump(_study()))
    # the file does not exist yet, and the plan refuses a missing file: plan with a placeholder
    (work / "refs" / "given.nc").write_bytes(b"")
    sp = plan(validate(yaml.safe_load((work / "study.yaml").read_text()), root=ROOT), root=work)["given"]
    run(sp.scene(), "lagrangian", cells=ZONES, out=work / "refs" / "given.nc")
    out = _snakemake(work, "results/given/metrics.csv")
    assert out.returncode == 0, out.stderr[-3000:]
    return work, sp


def test_the_reference_job_copies_the_given_file(study):
    """results/given/reference.nc is the given file: its 150 zones and its profiles at every
    snapshot, not a run of the workflow's own (which the log would report with a run time)."""
    work, sp = study
    given, copied = read(work / "refs" / "given.nc"), read(work / "results" / "given" / "reference.nc")
    assert copied.attrs["method"] == "lagrangian" and copied.attrs["cells"] == ZONES
    assert list(copied["time"].values) == list(sp.scene().snapshots)
    for name in ("density", "velocity", "pressure", "position"):
        assert np.array_equal(copied[name].values, given[name].sel(time=copied["time"]).values), name


def test_the_metrics_are_taken_against_the_given_file(study):
    """The run's errors are relative to the given file's values, read off it with the detectors:
    central density, temperature and cavity radius at t_end."""
    work, sp = study
    (row,) = pd.read_csv(work / "results" / "given" / "metrics.csv").to_dict("records")
    assert row["status"] == "ok"
    given = read(work / "refs" / "given.nc")
    ts = metrics.time_series(given, sp.scene(), sp.options)
    for key in ("central_density", "central_temperature", "cavity_radius"):
        ref = float(ts[key][-1])
        assert row[f"{key}_err"] == pytest.approx(abs(row[key] - ref) / ref, rel=1e-9), key


def test_a_changed_reference_file_reruns_the_jobs_that_read_it(study):
    """The given file is the reference job's input: once it is rewritten (another resolution), the
    reference, the batch judged against it and the table are planned again."""
    work, sp = study
    assert "Nothing to be done" in _snakemake(work, "-n", "results/given/metrics.csv").stdout
    run(sp.scene(), "lagrangian", cells=ZONES + 10, out=work / "refs" / "given.nc")
    out = _snakemake(work, "results/given/metrics.csv", "-n", "--quiet", "rules")
    assert out.returncode == 0, out.stderr[-2000:]
    assert planned_jobs(out) == {"reference": 1, "sweep_batch": 1, "metrics": 1}
