"""Run verdicts: every run ends ``ok``, ``unstable`` or ``nonphysical``, with a time and a reason.

- ``unstable``: the discrete solution blew up: a non-finite value, a total energy that moved by more
  than the stated bound (``energy_tol``, relative to the initial energy), a particle that left the
  domain in one step, or the step / wall-time limit of the run was exceeded before the end time.
- ``nonphysical``: the solution stayed finite but left the physical states: a negative internal
  energy (or density), or a tangled Lagrangian mesh (a zone of negative volume).
"""

from dataclasses import dataclass

from .kernels import codes as _codes

OK, UNSTABLE, NONPHYSICAL = "ok", "unstable", "nonphysical"
STATUSES = (OK, UNSTABLE, NONPHYSICAL)

# Kernel return codes shared by both kernels' modules (same numbering) and the driver's limits.
NONFINITE = _codes.NONFINITE
ENERGY_GROWTH = _codes.ENERGY_GROWTH
NEGATIVE_ENERGY = _codes.NEGATIVE_ENERGY
ESCAPED = _codes.ESCAPED
TANGLED = _codes.TANGLED
STEP_LIMIT = 6
WALL_LIMIT = 7

_VERDICT = {
    NONFINITE: (UNSTABLE, "non-finite value"),
    ENERGY_GROWTH: (UNSTABLE, "total energy changed beyond the bound"),
    ESCAPED: (UNSTABLE, "a particle crossed more than the domain in one step"),
    STEP_LIMIT: (UNSTABLE, "step limit reached before the end time"),
    WALL_LIMIT: (UNSTABLE, "wall-time limit reached before the end time"),
    NEGATIVE_ENERGY: (NONPHYSICAL, "negative internal energy"),
    TANGLED: (NONPHYSICAL, "Lagrangian mesh tangled (zone of negative volume)"),
}


@dataclass(frozen=True)
class Verdict:
    status: str = OK
    failure_time: float = float("nan")
    reason: str = ""

    @property
    def ok(self) -> bool:
        return self.status == OK


def verdict(code: int, time: float, detail: str = "") -> Verdict:
    """The verdict for a kernel or driver return code at simulation time ``time``."""
    if code == _codes.OK:
        return Verdict()
    status, reason = _VERDICT[code]
    return Verdict(status, float(time), f"{reason}{': ' + detail if detail else ''}")
