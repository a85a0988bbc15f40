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


# The files whose tests take minutes of a core (their studies and fixtures: measured 75 to 200 s each
# in a serial run of a fresh clone, `pytest --durations=80`, at a load of 2), first in the order the
# tests run, heaviest first: `make test` runs the files side by side (pytest-xdist, --dist loadfile,
# which hands files to the workers in this order), so the long ones start at once and the two workers
# end together instead of one finishing the alphabetically last file alone.
FIRST = ("test_workflow.py", "test_integrity.py", "test_analysis.py", "test_robustness.py", "test_limits.py")


def pytest_collection_modifyitems(session, config, items):
    rank = {name: i for i, name in enumerate(FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(FIRST)))  # stable: the rest keep their order
