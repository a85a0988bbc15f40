"""The bisection for the stability boundary, as an algorithm on any predicate: bracket from a first
step by doublings or halvings, then bisect (geometric midpoints) to a relative tolerance. What it
costs is planned from the same constants (:mod:`pictune.study.resources`)."""

from __future__ import annotations

import math
from collections.abc import Callable

# Doublings / halvings allowed while bracketing: 2^10 either way of the CFL step.
MAX_BRACKET_STEPS = 10


def find_tau_max(
    stable: Callable[[float], bool], tau_start: float, tolerance: float
) -> tuple[float, float, list[tuple[float, bool]]]:
    """Bisect for the largest tau with ``stable(tau)`` true.

    Parameters
    ----------
    stable : callable(float) -> bool
    tau_start : first probe.
    tolerance : stop when tau_hi / tau_lo <= 1 + tolerance.

    Returns
    -------
    (tau_lo, tau_hi, probes)
        The largest stable and the smallest unstable tau found (NaN if none), and every probe as
        (tau, stable) in order.
    """
    probes = []

    def probe(tau):
        ok = bool(stable(tau))
        probes.append((tau, ok))
        return ok

    lo = hi = math.nan
    tau = tau_start
    if probe(tau):
        lo = tau
        for _ in range(MAX_BRACKET_STEPS):
            tau *= 2.0
            if not probe(tau):
                hi = tau
                break
            lo = tau
    else:
        hi = tau
        for _ in range(MAX_BRACKET_STEPS):
            tau /= 2.0
            if probe(tau):
                lo = tau
                break
            hi = tau
    if math.isnan(lo) or math.isnan(hi):
        return lo, hi, probes
    while hi / lo > 1.0 + tolerance:
        mid = math.sqrt(lo * hi)
        if probe(mid):
            lo = mid
        else:
            hi = mid
    return lo, hi, probes


def bisection_probes(tolerance: float) -> int:
    """Probes :func:`find_tau_max` makes after its bracketing: each, the bracket's geometric
    midpoint, takes the square root of its factor (2 after the bracketing), so n probes leave
    tau_hi / tau_lo = 2^(2^-n), and it stops at the first n with 2^(2^-n) <= 1 + ``tolerance`` (4 at
    0.05, 6 at 0.02). The bracketing's own probes (two at least, eleven at most) are not counted."""
    return max(0, math.ceil(math.log2(math.log(2.0) / math.log1p(tolerance))))


__all__ = ["MAX_BRACKET_STEPS", "find_tau_max", "bisection_probes"]
