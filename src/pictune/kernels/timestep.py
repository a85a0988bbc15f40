"""The adaptive time step of both PIC solvers (:func:`pictune.kernels.pic.advance_to` on 1-D grids,
:func:`pictune.kernels.multid.advance_to` on (r, z) and 3-D ones): tau = courant h / max(c + |v|),
the local Courant number fixed, the last step shortened to land on the target time exactly.
"""

from __future__ import annotations

from numba import njit

# A step that would end within this fraction of the target time is stretched to end on it (so that
# round-off in t + tau never leaves a sliver of a step for the end).
LANDING = 1e-14


@njit(cache=True)
def adaptive_tau(t, t_target, courant, h, speed):
    """The step from ``t`` towards ``t_target``: courant h / ``speed`` (the grid's max(c + |v|)), or
    what is left to ``t_target`` where there is no signal or the step would end within
    :data:`LANDING` of it."""
    tau = courant * h / speed if speed > 0.0 else t_target - t
    if t + tau >= t_target * (1.0 - LANDING):
        tau = t_target - t
    return tau


@njit(cache=True)
def time_after(t, tau, t_target):
    """The time after a completed step ``tau`` from ``t``: ``t_target`` itself for the landing step."""
    return t_target if tau == t_target - t else t + tau


__all__ = ["LANDING", "adaptive_tau", "time_after"]
