"""Solver parameters: one documented home for each, with its default and what is valid.

:func:`resolve` turns user values (from Python, the CLI or a config) into a complete, checked
parameter dict, or raises :class:`ParameterError` naming the key, the value and what is valid.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from .grid import AXES, GRIDS


class ParameterError(ValueError):
    """An unknown, missing or invalid solver parameter; ``key`` names it."""

    def __init__(self, key: str, message: str):
        super().__init__(message)
        self.key = key


REQUIRED = object()


@dataclass(frozen=True)
class Param:
    name: str
    default: object
    kind: type
    description: str
    minimum: float | None = None
    exclusive_minimum: bool = False
    maximum: float | None = None
    choices: tuple | None = None

    def valid(self) -> str:
        """What a valid value looks like, for error messages."""
        if self.choices:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        word = "an integer" if self.kind is int else "a number"
        parts = []
        if self.minimum is not None:
            parts.append(f"{'>' if self.exclusive_minimum else '>='} {self.minimum:g}")
        if self.maximum is not None:
            parts.append(f"<= {self.maximum:g}")
        return word + (" " + " and ".join(parts) if parts else "")

    def check(self, value):
        bad = ParameterError(self.name, f"{self.name} = {value!r} is invalid; valid: {self.valid()}")
        if self.choices:
            if value not in self.choices:
                raise bad
            return value
        if isinstance(value, (bool, np.bool_)):
            raise bad
        if isinstance(value, str):
            try:
                value = float(value)
            except ValueError:
                raise bad from None
        if not isinstance(value, numbers.Real) or not math.isfinite(value):  # numpy scalars included
            raise bad
        if self.kind is int:
            if int(value) != value:
                raise bad
            value = int(value)
        else:
            value = float(value)
        if self.minimum is not None and (value < self.minimum or (self.exclusive_minimum and value == self.minimum)):
            raise bad
        if self.maximum is not None and value > self.maximum:
            raise bad
        return value


def _pos(name, description, kind=float, default=REQUIRED):
    return Param(name, default, kind, description, minimum=0, exclusive_minimum=True)


LIMITS = {
    p.name: p
    for p in (
        Param(
            "energy_tol",
            0.05,
            float,
            "relative change of total energy beyond which a run is declared unstable. Stable runs "
            "drift by discretisation error only (docs/metrics.md, 'The energy bound', gives the "
            "measured drift per scene), while a blow-up grows energy exponentially",
            minimum=0,
            exclusive_minimum=True,
        ),
        Param("max_steps", 5_000_000, int, "step limit of one run (an exceeded limit is 'unstable')", minimum=1),
        Param(
            "max_wall_seconds",
            900.0,
            float,
            "wall-time limit of one run in seconds (an exceeded limit is 'unstable')",
            minimum=0,
            exclusive_minimum=True,
        ),
    )
}

PIC = {
    p.name: p
    for p in (
        _pos("h", "cell size; must divide the domain length"),
        _pos("tau", "time step with timestep='fixed' (the paper: one step size for the whole run)", default=None),
        Param("ppc", REQUIRED, int, "particles per cell at t = 0", minimum=1),
        Param(
            "jitter",
            0.0,
            float,
            "random displacement of the initial particles, as a fraction of their spacing "
            "(0: the deterministic, evenly spaced layout)",
            minimum=0,
            maximum=1,
        ),
        Param("seed", 0, int, "seed of the jitter", minimum=0),
        Param(
            "gradient",
            "paper",
            str,
            "pressure gradient of stage one: 'paper' (the printed central difference, eq. 9) or "
            "'compatible' (the adjoint of the divergence: stage one conserves energy to round-off)",
            choices=("paper", "compatible"),
        ),
        Param(
            "transfer",
            "pic",
            str,
            "how particles take velocity and energy from the grid each step: 'pic' (Harlow, the paper: the "
            "grid's new values), 'flip' (Brackbill and Ruppel: their own values plus the grid's increments) "
            "or 'blend' (flip_fraction of FLIP, the rest PIC), or 'apic' (affine PIC, Jiang et al. 2015: PIC that "
            "also carries the grid's velocity gradient across the projection), or 'xpic' (XPIC(m), Hammerquist "
            "and Nairn 2017: the particle's own values filtered by I - (I - P)^m, m = xpic_order; m = 1 is PIC, "
            "large m FLIP without its null-space noise)",
            choices=("pic", "flip", "blend", "apic", "xpic"),
        ),
        Param(
            "xpic_order",
            2,
            int,
            "m of transfer='xpic' (m - 1 extra grid-particle sweeps a step; 1 is PIC); only with transfer='xpic'",
            minimum=1,
            maximum=32,
        ),
        Param(
            "flip_fraction",
            0.5,
            float,
            "FLIP share alpha of transfer='blend' (0: PIC, 1: FLIP); only with transfer='blend'",
            minimum=0,
            maximum=1,
        ),
        Param(
            "kernel",
            "tophat",
            str,
            "particle shape of the transfers: 'tophat' (the paper's eq. 10: a shell of width h over two "
            "cells), 'ngp' (Harlow's nearest grid point, for contrast) or 'quadratic' (the quadratic "
            "B-spline: a triangle of half-width h over three cells); each with the spherical volume "
            "weighting, clipped at r = 0 and at the wall",
            choices=("tophat", "ngp", "quadratic"),
        ),
        Param(
            "timestep",
            "fixed",
            str,
            "'fixed' (the paper: every step is tau) or 'adaptive' (tau = courant h / max(c + |v|) at every "
            "step, landing on the snapshot times)",
            choices=("fixed", "adaptive"),
        ),
        Param(
            "courant",
            0.5,
            float,
            "Courant number on max(c + |v|) of timestep='adaptive'; only with timestep='adaptive'",
            minimum=0,
            exclusive_minimum=True,
            maximum=4,
        ),
        Param(
            "energy_carrier",
            "total",
            str,
            "specific energy the particles carry: 'total' (the paper: total energy is conserved, the kinetic "
            "energy the projection smooths away becomes heat) or 'internal' (smooth flow stays adiabatic; "
            "that kinetic energy is lost), or 'entropy' (a dual-energy scheme: each particle keeps its adiabat "
            "K = P / rho^gamma, the grid's pressure is built from the particles' adiabats and masses, and only "
            "where the shock detector flags a cell does the total-energy scheme raise the entropy of its "
            "particles: pictune.kernels.entropy)",
            choices=("total", "internal", "entropy"),
        ),
        Param(
            "shock_threshold",
            0.1,
            float,
            "shock detector of energy_carrier='entropy': a compressing cell is flagged where the pressure "
            "jumps across its neighbours by more than this fraction of the smaller one; only with "
            "energy_carrier='entropy'",
            minimum=0,
        ),
        Param(
            "shock_width",
            1,
            int,
            "cells each side of a detected cell that are flagged too (the smeared shock); only with "
            "energy_carrier='entropy'",
            minimum=0,
            maximum=8,
        ),
        Param(
            "shock_detector",
            "compression",
            str,
            "which cells the entropy carrier's shock detector flags (pictune.kernels.entropy.shock_flags): "
            "'compression', the compressing cells where the pressure jumps across their neighbours by more than "
            "shock_threshold; 'jump', every cell where it jumps so, compressing or expanding (the point blast's "
            "core, whose expansion from a few cells no grid resolves: the kinetic energy the velocity transfer "
            "smooths away there becomes heat instead of being lost); only with energy_carrier='entropy'",
            choices=("compression", "jump"),
        ),
        Param(
            "drift_correction",
            0.0,
            float,
            "coefficient c of the entropy carrier's drift correction: each particle moves with "
            "I[v] - c tau (G_p - I[G]) / I[rho], G_p the gradient at the particle of the kernel's interpolant of "
            "the grid pressure and G the cells' central difference, which pushes the particles out of the cells "
            "of an odd-even pressure mode that stage one's central gradient does not see (0: none, the paper's "
            "push; 1: the full difference); only with energy_carrier='entropy' (pictune.kernels.entropy)",
            minimum=0,
            maximum=4,
        ),
        Param(
            "grid",
            "1d",
            str,
            "the grid the method runs on: '1d' (the scene's own geometry, spherical or planar), 'rz' (the "
            "axisymmetric (r, z) grid on [0, L]^2: axis and mirror plane z = 0, walls at r = L and z = L) or "
            "'xyz' (the 3-D Cartesian octant [0, L]^3 with three mirror planes): pictune.multid",
            choices=GRIDS,
        ),
        Param(
            "threads",
            1,
            int,
            "threads of one run on grid='rz' or 'xyz' (numba's parallel loops; sweeps run one thread per "
            "run, side by side); only with a multi-D grid",
            minimum=1,
        ),
        Param(
            "resampling",
            "none",
            str,
            "'none' (the paper: the particles made at t = 0 are all there is) or 'split_merge' (every "
            "resample_every steps, the particles of a cell with fewer than ppc/2 are split in two and those of "
            "a cell with more than 2 ppc merged in pairs; mass, momentum and energy exact)",
            choices=("none", "split_merge"),
        ),
        Param(
            "resample_every",
            10,
            int,
            "steps between two resamplings of resampling='split_merge'; only with resampling='split_merge'",
            minimum=1,
        ),
    )
}
PIC.update(LIMITS)

LAGRANGIAN = {
    p.name: p
    for p in (
        Param("cells", REQUIRED, int, "number of zones of the Lagrangian mesh", minimum=2),
        Param(
            "viscosity",
            "vnr",
            str,
            "'vnr': von Neumann-Richtmyer artificial viscosity (the reference default); "
            "'none': the paper's dissipationless scheme",
            choices=("vnr", "none"),
        ),
        Param("c_quad", 1.0, float, "quadratic viscosity coefficient (spreads a shock over about 3 zones)", minimum=0),
        Param(
            "c_lin",
            0.1,
            float,
            "linear viscosity coefficient (damps the post-shock ringing the quadratic term leaves)",
            minimum=0,
        ),
        Param("cfl", 0.4, float, "Courant number of the adaptive step", minimum=0, exclusive_minimum=True, maximum=1),
    )
}
LAGRANGIAN.update(LIMITS)

METHODS = {"pic": PIC, "lagrangian": LAGRANGIAN}


def _check_timestep(given: dict, out: dict) -> None:
    """tau goes with a fixed step, courant with an adaptive one; each is refused with the other."""
    if out["timestep"] == "fixed":
        if out["tau"] is None:
            why = f"missing parameter 'tau' for method 'pic' ({PIC['tau'].description}); valid: {PIC['tau'].valid()}"
            raise ParameterError("tau", why)
        if given.get("courant") is not None:
            why = f"courant = {given['courant']!r} is given with timestep = 'fixed'; valid: courant only with "
            raise ParameterError("courant", why + "timestep = 'adaptive' (a fixed step is tau)")
        out["courant"] = None
    elif out["tau"] is not None:
        why = f"tau = {given['tau']!r} is given with timestep = 'adaptive'; valid: tau only with timestep = "
        raise ParameterError("tau", why + "'fixed' (an adaptive step is set by courant)")


def _check_resampling(given: dict, out: dict) -> None:
    """resample_every goes with resampling = 'split_merge' and is recorded as None without it."""
    if out["resampling"] == "none":
        if given.get("resample_every") is not None:
            why = f"resample_every = {given['resample_every']!r} is given with resampling = 'none'; valid: "
            raise ParameterError("resample_every", why + "resample_every only with resampling = 'split_merge'")
        out["resample_every"] = None


def _only_with(given: dict, out: dict, names, key: str, values, what: str) -> None:
    """Options ``names`` go with ``out[key]`` in ``values``; given otherwise they are refused, and
    recorded as None (a run file then says they played no part)."""
    if out[key] in values:
        return
    for name in names:
        if given.get(name) is not None:
            why = f"{name} = {given[name]!r} is given with {key} = {out[key]!r}; valid: {name} only with {what}"
            raise ParameterError(name, why)
        out[name] = None


# What the multi-D grids (pictune.multid) extend: every other value of these keys is refused there.
MULTID = {
    "kernel": ("tophat", "quadratic"),
    "transfer": ("pic", "flip", "blend"),
    "energy_carrier": ("total", "internal", "entropy"),
    "resampling": ("none",),
}


def _check_multid(out: dict) -> None:
    """Refuse, by name, what the multi-D solver does not extend."""
    if out.get("shock_detector") not in (None, "compression"):
        raise ParameterError(
            "shock_detector",
            f"shock_detector = {out['shock_detector']!r} is not extended to grid = {out['grid']!r}; valid there: "
            "'compression' (the multi-D entropy carrier's detector flags compressing cells only)",
        )
    for key, valid in MULTID.items():
        if out[key] not in valid:
            raise ParameterError(
                key,
                f"{key} = {out[key]!r} is not extended to grid = {out['grid']!r}; valid there: "
                + ", ".join(repr(v) for v in valid),
            )


def resolve(method: str, params: dict) -> dict:
    """Complete and check the parameters of ``method``; unknown and missing keys are refused by name."""
    if method not in METHODS:
        raise ParameterError("method", f"unknown method {method!r}; valid methods: {', '.join(METHODS)}")
    table = METHODS[method]
    unknown = sorted(set(params) - set(table))
    if unknown:
        raise ParameterError(
            unknown[0], f"unknown parameter {unknown[0]!r} for method {method!r}; valid: {', '.join(table)}"
        )
    out = {}
    for name, p in table.items():
        if name in params and params[name] is not None:
            out[name] = p.check(params[name])
        elif p.default is REQUIRED:
            raise ParameterError(
                name, f"missing parameter {name!r} for method {method!r} ({p.description}); valid: {p.valid()}"
            )
        else:
            out[name] = p.default
    if method == "lagrangian" and out["viscosity"] == "none":
        out["c_quad"] = out["c_lin"] = 0.0
    if method == "pic":
        _check_timestep(params, out)
        if out["transfer"] == "apic" and out["kernel"] == "ngp":
            raise ParameterError("kernel", "kernel = 'ngp' has no velocity gradient within a particle for "
                                 "transfer = 'apic'; valid: 'tophat' or 'quadratic' with 'apic'")  # fmt: skip
    if method == "pic":
        _check_resampling(params, out)
        _only_with(params, out, ("xpic_order",), "transfer", ("xpic",), "transfer = 'xpic'")
        own = ("shock_threshold", "shock_width", "shock_detector", "drift_correction")  # the entropy carrier's
        _only_with(params, out, own, "energy_carrier", ("entropy",), "energy_carrier = 'entropy'")
        if out["energy_carrier"] == "entropy" and out["transfer"] == "apic":
            raise ParameterError(
                "transfer",
                "transfer = 'apic' does not combine with energy_carrier = 'entropy' (the entropy carrier's "
                "stage two, pictune.kernels.entropy, has no affine velocity deposit); valid: 'pic', 'flip', "
                "'blend' or 'xpic' with 'entropy'",
            )
    if method == "pic":
        _only_with(params, out, ("threads",), "grid", tuple(AXES), "grid = 'rz' or 'xyz'")
        if out["grid"] != "1d":
            _check_multid(out)
    if method == "pic" and out["transfer"] != "blend":
        alpha = {"pic": 0.0, "apic": 0.0, "xpic": 0.0, "flip": 1.0}[out["transfer"]]
        # A run file records the alpha in use, so a recorded (pic, 0) or (flip, 1) resolves again.
        if params.get("flip_fraction") is not None and out["flip_fraction"] != alpha:
            raise ParameterError(
                "flip_fraction",
                f"flip_fraction = {params['flip_fraction']!r} is given with transfer = {out['transfer']!r}; "
                f"valid: flip_fraction only with transfer = 'blend' ({out['transfer']} is {alpha:g})",
            )
        out["flip_fraction"] = alpha  # the alpha the run uses, recorded
    return out
