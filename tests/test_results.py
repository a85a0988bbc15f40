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
