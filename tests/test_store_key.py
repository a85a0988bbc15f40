"""The run cache's key (pictune.study.store.run_key) holds every library and machine fact that changes
a run's numbers, so that a lock bump, another C library or another CPU solves again instead of
serving runs made by other code."""

import platform

import llvmlite
import numba
import numpy
import pytest

from pictune.scenes import get_scene
from pictune.study import store
from pictune.study.store import RunStore, environment, run_key

PARAMS = {"h": 0.05, "tau": 0.002, "ppc": 2}


@pytest.fixture
def small_scene():
    return get_scene("paper", t_end=0.01, snapshots=[0.01])


def test_the_environment_names_the_installed_libraries():
    """The versions in the key are those of the modules the solvers import (read here from the
    modules themselves, not from the package metadata the store reads)."""
    env = environment()
    assert env["numba"] == numba.__version__
    assert env["llvmlite"] == llvmlite.__version__
    assert env["numpy"] == numpy.__version__
    assert env["libc"] == "-".join(platform.libc_ver())
    assert env["cpu"]  # some identification of the CPU, on any system


@pytest.mark.parametrize(
    "fact, value",
    [("numba", "0.69.0"), ("llvmlite", "0.51.0"), ("numpy", "2.5.0"), ("libc", "glibc-2.41"), ("cpu", "other")],
)
def test_each_fact_changes_the_key(monkeypatch, small_scene, fact, value):
    before = run_key(small_scene, "pic", PARAMS)
    bumped = {**environment(), fact: value}
    monkeypatch.setattr(store, "environment", lambda: bumped)
    assert run_key(small_scene, "pic", PARAMS) != before


def test_a_cpu_named_to_numba_is_the_cpu_of_the_key(monkeypatch):
    """NUMBA_CPU_NAME (with NUMBA_CPU_FEATURES) makes numba compile for that CPU: the key follows it."""
    environment.cache_clear()
    monkeypatch.setenv("NUMBA_CPU_NAME", "generic")
    monkeypatch.delenv("NUMBA_CPU_FEATURES", raising=False)
    try:
        assert environment()["cpu"] == "generic"
    finally:
        environment.cache_clear()  # the next call reads the real environment again


def test_a_lock_bump_solves_again(tmp_path, monkeypatch, small_scene):
    """The store reuses a cached run under the same libraries and solves again after numba's version
    changes (the cache keeps both runs, each under its own key)."""
    cache = tmp_path / "cache"
    first, reused = RunStore(tmp_path / "a", cache).get("p", small_scene, "pic", PARAMS)
    assert not reused
    _, reused = RunStore(tmp_path / "b", cache).get("p", small_scene, "pic", PARAMS)
    assert reused
    bumped = {**environment(), "numba": "0.69.0"}
    monkeypatch.setattr(store, "environment", lambda: bumped)
    after, reused = RunStore(tmp_path / "c", cache).get("p", small_scene, "pic", PARAMS)
    assert not reused and after.attrs["run_key"] != first.attrs["run_key"]
    assert len(list(cache.glob("*.nc"))) == 2
