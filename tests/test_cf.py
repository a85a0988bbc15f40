"""The netCDF files as others read them: run files and the metrics cube pass the CF checks of the IOOS
compliance checker (compliance-checker, pinned in requirements.lock; its CF suite parses every
``units`` with UDUNITS through cf-units), at the CF version the files declare (pictune.cf)."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from pictune import cf
from pictune.run import run
from pictune.study.cube import open_cube

ROOT = Path(__file__).resolve().parents[1]
SUITE = "cf:" + cf.CONVENTIONS.removeprefix("CF-")

# The one finding accepted, for the run files only: the IOOS checker takes any dimension *named*
# "time" for a time axis and wants standard_name "time" on it; CF's standard name "time" needs units
# "<unit> since <epoch>" (the checker fails those too when it is set: section 4.4), and a snapshot
# time of these nondimensional problems has no epoch and no unit. (CF itself identifies a time axis
# by its units or its standard name, not by the variable's name.)
ACCEPTED = {"run": {"§5.1 Independent Latitude, Longitude, Vertical, and Time Axes"}, "cube": set()}

CONFIG = """\
batch_size: 4
variants:
  blend: {transfer: blend, flip_fraction: 0.5}
limits:
  max_wall_seconds: 60
scenes:
  paper:
    problem: paper
    reference: {method: lagrangian, cells: 100}
    metrics: [shock_radius, front_speed, cavity]
    snapshot_dt: 0.05
    sweep:
      h: [0.05]
      sigma: [0.3, 10.0]
      ppc: [2]
"""


def findings(path) -> dict:
    """{check name: its messages} of every CF check that ``path`` fails at any priority; a check
    that raised inside the checker fails the test (it would otherwise hide a finding)."""
    from compliance_checker.runner import CheckSuite

    suite = CheckSuite()
    suite.load_all_available_checkers()
    ds = suite.load_dataset(str(path))
    try:
        groups, errors = suite.run_all(ds, [SUITE], skip_checks=[])[SUITE]
    finally:
        ds.close()
    assert not errors, f"{path}: checks that raised: {errors}"
    assert groups, f"{path}: the checker ran no check"
    failed = {}
    for result in groups:
        value = result.value
        passed = value if isinstance(value, bool) else (value is None or value[0] == value[1])
        if not passed:
            failed[result.name] = result.msgs
    return failed


@pytest.fixture(scope="module")
def run_files(tmp_path_factory):
    """A PIC run, a PIC run that fails (NaN snapshots after its failure), a Lagrangian run (with
    ``position``), runs on the (r, z) grid and in the octant: small enough for a fraction of a second
    each."""
    folder = tmp_path_factory.mktemp("runs")
    files = {
        "pic": run("paper", "pic", h=0.05, tau=0.005, ppc=2, out=folder / "pic.nc"),
        "failed": run("paper", "pic", h=0.05, tau=0.5, ppc=2, out=folder / "failed.nc"),
        "lagrangian": run("paper", "lagrangian", cells=50, out=folder / "lagrangian.nc"),
        # the multi-D grids' files: fields on (time, z, r) and (time, x, y, z), cell volumes
        "rz": run("paper", "pic", grid="rz", h=0.1, tau=0.005, ppc=4, out=folder / "rz.nc"),
        "xyz": run("paper", "pic", grid="xyz", h=0.25, tau=0.01, ppc=8, out=folder / "xyz.nc"),
    }
    assert files["failed"].attrs["status"] != "ok"  # the case it stands for
    return {name: folder / f"{name}.nc" for name in files}


@pytest.mark.parametrize("name", ["pic", "failed", "lagrangian", "rz", "xyz"])
def test_run_files_pass_the_cf_checks(run_files, name):
    with xr.open_dataset(run_files[name]) as ds:
        assert ds.attrs["Conventions"] == cf.CONVENTIONS
        assert ds["density"].attrs["units"] == "1" and ds["density"].attrs["scene_units"] == "mass / length^3"
    failed = findings(run_files[name])
    assert set(failed) <= ACCEPTED["run"], failed
    # the accepted finding is that one and nothing else
    for msgs in failed.values():
        assert all(m == "Coordinate variable 'time' should have standard_name='time', found: 'None'" for m in msgs)


def test_the_checker_finds_what_the_files_used_to_have(run_files, tmp_path):
    """The check can fail: the run file as it was before CF (units in the scene's unit names, no
    Conventions, a fill value on the coordinates) fails the units, attribute and missing-data checks."""
    with xr.open_dataset(run_files["pic"]) as ds:
        old = ds.load()
    old["density"].attrs["units"] = "mass / length^3"
    del old.attrs["Conventions"]
    old.to_netcdf(tmp_path / "old.nc", encoding={"r": {"_FillValue": np.nan}})
    failed = findings(tmp_path / "old.nc")
    assert any("density" in m and "UDUNITS" in m for m in failed.get("§3.1 Units", [])), failed
    assert any("Conventions" in m for m in failed.get("§2.6 Attributes", [])), failed
    assert any("'r' must not have the _FillValue" in m for msgs in failed.values() for m in msgs), failed


@pytest.fixture(scope="module")
def cube_file(tmp_path_factory):
    """results/paper/metrics.nc of a two-variant study with a stable and an unstable point per
    variant (sigma 10 is past any variant's boundary), made by the workflow itself."""
    folder = tmp_path_factory.mktemp("study")
    (folder / "cf.yaml").write_text(CONFIG)
    cmd = [Path(sys.executable).parent / "snakemake", "results/paper/metrics.nc", "-s", ROOT / "Snakefile"]
    cmd += ["-d", folder, "-c2", "--configfile", folder / "cf.yaml"]
    out = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    return folder / "results" / "paper" / "metrics.nc"


def test_the_metrics_cube_passes_the_cf_checks(cube_file):
    failed = findings(cube_file)
    assert set(failed) <= ACCEPTED["cube"], failed
    ds = open_cube(cube_file)
    assert ds.attrs["Conventions"] == cf.CONVENTIONS
    assert ds["status"].sel(sigma=0.3).values.ravel().tolist() == ["ok", "ok"]
    assert "ok" not in ds["status"].sel(sigma=10.0).values  # NaN metrics and a failure reason there
    assert "units" not in ds["status"].attrs and ds["wall_seconds"].attrs["units"] == "s"
    assert ds["front_speed"].attrs["units"] == "1" and ds["front_speed"].attrs["scene_units"] == "length / time"
    assert list(ds["transfer"].sel(variant=["pic", "blend"]).values) == ["pic", "blend"]


def test_every_units_attribute_parses_in_udunits(run_files, cube_file):
    """The same through cf-units directly (the library the checker's units check calls): every
    ``units`` attribute of both kinds of file is a UDUNITS unit, and ``scene_units`` is never one
    there (it names the scene's dimensions, which UDUNITS cannot know)."""
    from cf_units import Unit

    for path in [*run_files.values(), cube_file]:
        with xr.open_dataset(path) as ds:
            for name in [*ds.data_vars, *ds.coords]:
                attrs = ds[name].attrs
                if "units" in attrs:
                    Unit(attrs["units"])  # raises ValueError on a unit UDUNITS cannot parse
                if "scene_units" in attrs:
                    assert attrs["units"] == "1", (path, name)
                    with pytest.raises(ValueError):
                        Unit(attrs["scene_units"])
