"""A scene's sweep expanded into points: for each variant, every (h, ppc, step) in the order the
batches take them (coarse h first, then ppc, then the step)."""

from __future__ import annotations

from .errors import invalid
from .model import Point


def points(key: str, sweep: dict, c0: float, variant: str, options: tuple) -> list:
    """The points of ``variant`` (with the PIC ``options`` of its points) in a checked ``sweep``
    (:func:`pictune.study.checks.sweep`); ``c0`` is the ambient sound speed that relates a step tau
    to its Courant number sigma = c0 tau / h. An adaptive step sweeps sigma only."""
    adaptive = dict(options).get("timestep") == "adaptive"
    if sweep.get("tau") and adaptive:
        raise invalid(
            f"{key}.sweep.tau",
            sweep["tau"],
            f"sigma, the Courant number of variant {variant!r}, whose time step is adaptive",
        )
    out = []
    for h in sorted(set(sweep["h"]), reverse=True):
        if sweep.get("tau"):
            steps = [(float(t), c0 * t / h) for t in sorted(set(sweep["tau"]))]
        else:
            steps = [(float(f"{s * h / c0:.10g}"), float(s)) for s in sorted(set(sweep["sigma"]))]
        for ppc in sorted(set(sweep["ppc"])):
            out += [Point(h, tau, sigma, ppc, options, variant) for tau, sigma in steps]
    return out


__all__ = ["points"]
