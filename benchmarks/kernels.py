"""Baseline kernels of the benchmarks (importable, so numba caches them like the solver's)."""

from numba import njit


@njit(cache=True)
def streaming_bound(x, m, nsteps, tau):
    """The memory traffic no PIC step can avoid: read every particle's position and mass and write
    its position once per step (a stand-in for x += tau U that needs no grid)."""
    for _ in range(nsteps):
        for p in range(x.shape[0]):
            x[p] = x[p] + tau * m[p]
    return x[0]
