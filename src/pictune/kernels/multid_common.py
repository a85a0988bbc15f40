"""What the multi-D kernels share (:mod:`pictune.kernels.multid`, the top-hat kernel's, and
:mod:`pictune.kernels.multid_quadratic`, the quadratic B-spline's): the layout of the grid's work
arrays ``take`` and ``aux``, a particle's reflection at the boundary planes, and the blend."""

import numpy as np
from numba import njit

_FAST = {"cache": True, "error_model": "numpy"}


# Columns of the (N, TAKE_COLUMNS) array ``take`` that stage one fills for stage two, one row per
# cell so that a particle's gather reads each of its cells' values from one cache line: the new
# velocity (D columns from U_NEW), the time-centred velocity theta (D from THETA(D)), the new carried
# energy, then the old velocity and carried energy (the FLIP increments).
@njit(cache=True, inline="always")
def columns(dims):
    """(U_NEW, THETA, Q_NEW, U_OLD, Q_OLD, SHADOW, width) of the ``take`` array for ``dims`` axes
    (SHADOW: the entropy carrier's |u^{n+1}|^2 / 2, whose deposit measures the kinetic energy the
    velocity transfer removes)."""
    return 0, dims, 2 * dims, 2 * dims + 1, 3 * dims + 1, 3 * dims + 2, 3 * dims + 3


# Rows of the entropy carrier's (AUX_ROWS, N) grid work array ``aux``: the grid's A before and after
# the shock increment (carried from one step to the next), the pressure, and the detector's flags;
# then the drift correction's (:func:`pictune.kernels.multid.drift_fields`): the pressure at t^n and
# the central pressure gradient along each axis (rows DRIFT_G + d). (Its density is the grid's own
# ``rho``, which stage one leaves at t^n until stage two has deposited.)
A_OLD, A_NEW, PRESS, RAW, FLAGS, DRIFT_P, DRIFT_G = range(7)
AUX_ROWS = DRIFT_G + 3


@njit(**_FAST, inline="always")
def _reflect(x0, push, tau, length):
    """A particle coordinate moved by tau push and reflected at 0 and at L, and 1 if it left the
    domain even so (a blow-up: then clipped into it, a non-finite move keeping the old position)."""
    xn = x0 + tau * push
    xn = -xn if xn < 0.0 else xn
    xn = 2.0 * length - xn if xn > length else xn
    inside = (xn >= 0.0) & (xn <= length)
    clipped = min(max(xn, 0.0), length) if np.isfinite(xn) else x0
    return (xn if inside else clipped), (0 if inside else 1)


@njit(**_FAST, inline="always")
def _blend(flip, alpha, beta, own, new, old):
    """PIC's new value, or with ``flip`` alpha (own + new - old) + (1 - alpha) new."""
    return alpha * (own + new - old) + beta * new if flip else new
