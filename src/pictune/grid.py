"""The grids a run may use, and the fixed grid's one rule about h: it divides the domain into a
whole number of cells."""

from __future__ import annotations

# The multi-D grids (pictune.multid): each one's axes in the order its fields are stored (C order,
# the last fastest) and its cylindrical axis, if any. '1d' is the scene's own geometry (spherical or
# planar, one axis). The one home of these facts: the run parameter ``grid``, the solver, the views
# and the study's cost model read them here.
AXES = {"rz": ("z", "r"), "xyz": ("x", "y", "z")}
CYLINDRICAL = {"rz": "r", "xyz": None}
GRIDS = ("1d", *AXES)


def dims(grid: str) -> int:
    """Spatial dimensions of ``grid`` (one of :data:`GRIDS`)."""
    return 1 if grid == "1d" else len(AXES[grid])


class GridError(ValueError):
    """A cell size that does not divide the domain length."""


def cell_count(length: float, h: float) -> int:
    """The number of cells of size ``h`` in a domain of ``length``: h must divide it exactly (to 1e-9
    relative; h is a study parameter and is never rounded behind the user's back).

    Raises :class:`GridError` naming h, the length and what is valid.
    """
    n = length / h if h > 0 else float("nan")
    if not n >= 0.5 or abs(n - round(n)) > 1e-9 * n:
        raise GridError(
            f"h = {h!r} does not divide the domain length {length} (L / h = {n:.6g}); "
            f"valid: L / n for a whole number n of cells"
        )
    return int(round(n))


__all__ = ["AXES", "CYLINDRICAL", "GRIDS", "GridError", "cell_count", "dims"]
