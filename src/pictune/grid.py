"""The fixed grid's one rule about h: it divides the domain into a whole number of cells."""

from __future__ import annotations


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


__all__ = ["GridError", "cell_count"]
