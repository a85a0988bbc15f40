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
    assert back["density"].encoding.get("zlib") is False  # a 1-D run file is uncompressed (results.write)


def test_the_direct_writer_writes_what_xarray_writes(tmp_path, small):
    """results.write writes with the netCDF4 library directly; read back, its file is identical to
    the one Dataset.to_netcdf writes (values, NaN snapshots, attributes, the fill values: NaN on the
    data, none on the coordinates)."""
    import netCDF4
    import xarray as xr

    from pictune import cf

    ds = small.copy(deep=True)
    ds["density"][-1, :5] = np.nan  # a failed run's snapshots are NaN
    ds.to_netcdf(tmp_path / "xr.nc", engine="netcdf4", encoding=cf.coordinate_encoding(ds))
    write(ds, tmp_path / "direct.nc")
    xr.testing.assert_identical(read(tmp_path / "direct.nc"), read(tmp_path / "xr.nc"))
    with netCDF4.Dataset(tmp_path / "direct.nc") as a, netCDF4.Dataset(tmp_path / "xr.nc") as b:
        for name in b.variables:
            assert a[name].ncattrs() == b[name].ncattrs(), name
            assert a[name].dtype == b[name].dtype and a[name].dimensions == b[name].dimensions
        assert a.ncattrs() == b.ncattrs()
        assert np.isnan(a["density"].getncattr("_FillValue"))


def test_a_multid_run_file_is_compressed(tmp_path, small):
    """Only a multi-D run file (attribute grid 'rz' or 'xyz') is compressed: zlib and shuffle on the
    data, the coordinates contiguous; the values come back unchanged."""
    import netCDF4

    write(small.assign_attrs(grid="rz"), tmp_path / "rz.nc")
    write(small, tmp_path / "1d.nc")
    with netCDF4.Dataset(tmp_path / "rz.nc") as rz, netCDF4.Dataset(tmp_path / "1d.nc") as one:
        assert rz["density"].filters()["zlib"] and rz["density"].filters()["shuffle"]
        assert not one["density"].filters()["zlib"]
        assert rz["r"].chunking() == "contiguous" and not rz["r"].filters()["zlib"]
        assert np.array_equal(rz["density"][:].data, small["density"].values, equal_nan=True)


def test_a_failed_write_leaves_no_file(tmp_path, small, monkeypatch):
    """A crash during writing (here: the encoder raises) leaves neither the target nor a temporary."""

    def boom(*args, **kwargs):
        raise RuntimeError("disk full")

    import pictune.results

    monkeypatch.setattr(pictune.results, "_write_netcdf", boom)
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
