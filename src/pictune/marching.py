"""The time loop of a PIC run, shared by the 1-D solver (:func:`pictune.pic.solve`) and the multi-D
one (:func:`pictune.multid.solve`): from snapshot to snapshot, in chunks of the compiled kernels'
steps, within the run's step and wall-clock limits.

With ``timestep='fixed'`` it takes steps of ``tau`` and records each snapshot at the step nearest its
time (``time_actual``); with ``'adaptive'`` the kernels choose each step and land on every snapshot
time. A failure stops the loop; its time is the end of the failing step (an energy-bound failure
completes its step, the other failures stop inside it), or the time reached for the step and wall
limits.
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable

import numpy as np

from . import status as st
from .kernels.codes import ENERGY_GROWTH, OK


def limit_reached(steps: int, p: dict, t_start: float) -> int:
    """The code of the run's limit reached before its next chunk of steps (``max_steps``, then
    ``max_wall_seconds`` from ``t_start``), or OK: checked between kernel calls, by every solver."""
    if steps >= p["max_steps"]:
        return st.STEP_LIMIT
    if _time.perf_counter() - t_start > p["max_wall_seconds"]:
        return st.WALL_LIMIT
    return OK


def march(
    snapshots,
    p: dict,
    t_start: float,
    chunk: int,
    advance: Callable[[int], tuple],
    advance_to: Callable[[float, float, int], tuple],
    record: Callable[[int], None],
    every: int | None = None,
    resample: Callable[[], int] | None = None,
) -> tuple[int, int, np.ndarray, float]:
    """Run the time loop.

    Parameters
    ----------
    snapshots : the snapshot times.
    p : the run's resolved parameters (``timestep``, ``tau``, ``max_steps``, ``max_wall_seconds``).
    t_start : ``time.perf_counter()`` at the run's start (the wall-clock limit counts from there).
    chunk : the most steps one kernel call takes (the limits are checked between calls).
    advance : ``advance(nsteps) -> (code, done)``, fixed steps of ``tau``.
    advance_to : ``advance_to(t, t_target, max_steps) -> (code, done, t, last_tau)``, adaptive steps.
    record : ``record(j)``, called when snapshot ``j`` is reached.
    every, resample : resample the particles every ``every`` steps by ``resample() -> code`` (none
        when ``every`` is None).

    Returns
    -------
    (code, steps, time_actual, fail_time)
        The final return code, the steps taken, each snapshot's actual time, and the failure time.
    """
    adaptive = p["timestep"] == "adaptive"
    snaps = np.asarray(snapshots)
    snap_steps = np.zeros(snaps.size, np.int64) if adaptive else np.rint(snaps / p["tau"]).astype(np.int64)
    time_actual = snaps.copy() if adaptive else snap_steps * p["tau"]
    # steps at which the particles are next resampled (never, without resampling)
    next_resample = every if every else np.iinfo(np.int64).max
    steps, code, t, fail_time = 0, OK, 0.0, 0.0
    for j, target in enumerate(snap_steps):
        while code == OK and (t < snaps[j] if adaptive else steps < target):
            code = limit_reached(steps, p, t_start)
            if code != OK:
                break
            limit = min(chunk, p["max_steps"] - steps, next_resample - steps)
            if adaptive:
                code, done, t, last = advance_to(t, float(snaps[j]), int(limit))
                fail_time = t + last if code not in (OK, ENERGY_GROWTH) else t
            else:
                code, done = advance(int(min(target - steps, limit)))
                # The failure time is the end of the failing step (an energy-bound failure completes it).
                fail_time = (steps + done + (code not in (OK, ENERGY_GROWTH))) * p["tau"]
            steps += done
            if code == OK and steps == next_resample:
                code = resample()
                fail_time = t if adaptive else steps * p["tau"]
                next_resample += every
        if code != OK:
            break
        record(j)
    if code in (st.STEP_LIMIT, st.WALL_LIMIT):
        fail_time = t if adaptive else steps * p["tau"]
    return code, steps, time_actual, fail_time
