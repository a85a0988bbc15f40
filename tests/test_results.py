"""Result files: atomic writes, damaged files detected and named."""

import os

import numpy as np
import pytest

from pictune.results import ResultError, read, write
from pictune.run import run


@pytest.fixture(scope="module")
def small():
    return run("paper", "lagrangian", cells=50)


def test_round_trip(tmp_path, small):
    path = write(small, tmp_path / "a.nc")
    back = read(path)
    assert np.array_equal(back["density"].values, small["density"].values)
    assert back.attrs["status"] == "ok"
    assert back["density"].encoding.get("zlib") is True


def test_a_failed_write_leaves_no_file(tmp_path, small, monkeypatch):
    """A crash during writing (here: the encoder raises) leaves neither the target nor a temporary."""

    def boom(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(type(small), "to_netcdf", boom)
    with pytest.raises(RuntimeError):
        write(small, tmp_path / "b.nc")
    assert list(tmp_path.iterdir()) == []


def test_truncated_file_is_detected_and_named(tmp_path, small):
    path = write(small, tmp_path / "c.nc")
    size = path.stat().st_size
    with open(path, "r+b") as fh:
        fh.truncate(size // 2)
    with pytest.raises(ResultError, match="c.nc"):
        read(path)


def test_foreign_file_is_refused(tmp_path):
    path = tmp_path / "d.nc"
    path.write_bytes(os.urandom(1000))
    with pytest.raises(ResultError, match="d.nc"):
        read(path)
    with pytest.raises(ResultError, match="does not exist"):
        read(tmp_path / "missing.nc")


@pytest.mark.parametrize("query", [-1.0, 0.0, 0.05, 0.149, 0.15, 0.25, 0.3, 1.0])
def test_profile_takes_the_snapshot_that_dataset_sel_nearest_takes(query):
    """profile reads a snapshot by index (cheaper than Dataset.sel, which the metrics called 36 times
    a run); it must pick the same one, the later of two at equal distance (0.05) included."""
    import xarray as xr

    from pictune.results import FIELDS, profile

    times = np.array([0.0, 0.1, 0.2, 0.3])
    ds = xr.Dataset(
        {f: (("time", "r"), np.arange(8.0).reshape(4, 2) + 10 * i) for i, f in enumerate(FIELDS)},
        coords={"time": times, "r": [0.25, 0.75]},
    )
    _, fields = profile(ds, query)
    want = ds.sel(time=query, method="nearest")
    for f in FIELDS:
        np.testing.assert_array_equal(fields[f], want[f].values)
