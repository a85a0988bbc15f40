"""Shared fixtures: solver runs reused by several tests (each run is a fraction of a second)."""

import os
from pathlib import Path

import pytest

# One numba cache for every test process (the Makefile sets the same; this covers plain `pytest`).
os.environ.setdefault("NUMBA_CACHE_DIR", str(Path(__file__).resolve().parents[1] / ".numba_cache"))

from pictune.run import run  # noqa: E402  (after the cache location is set)
from pictune.scenes import get_scene  # noqa: E402


@pytest.fixture(scope="session")
def paper_pic():
    """The default PIC run of the paper scene (README's example parameters)."""
    return run("paper", "pic", h=0.005, tau=0.0005, ppc=8)


@pytest.fixture(scope="session")
def paper_refs():
    """Lagrangian references of the paper scene at 1000 and 2000 zones."""
    return {n: run("paper", "lagrangian", cells=n) for n in (1000, 2000)}


@pytest.fixture
def scene():
    return get_scene
