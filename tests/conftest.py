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


# The files whose tests take the longest, heaviest first, first in the order the tests run: `make
# test` runs the files side by side (pytest-xdist, --dist loadfile --no-loadscope-reorder, which hands
# files to the workers in this order; without the second option xdist orders them by their number
# of tests), so the long ones start at once and the two workers end together instead of one
# finishing the last file alone. With numba's cache warm, a fresh clone's files took (s of a worker,
# --durations=0, 25 December, a slow day; 5:39 in all): test_workflow 184, test_integrity 181,
# test_robustness 57, test_limits 26, test_atomic_outputs 25, and no other above 24. On a cold cache
# the first multi-D test of a worker compiles the multi-D kernels (186 s that day; `make kernels`
# compiles them ahead).
FIRST = ("test_workflow.py", "test_integrity.py", "test_robustness.py", "test_limits.py", "test_atomic_outputs.py")


def pytest_collection_modifyitems(session, config, items):
    rank = {name: i for i, name in enumerate(FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(FIRST)))  # stable: the rest keep their order
