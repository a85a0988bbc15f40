"""Scenes: the test problems, as data shared by every solver.

A scene fixes the geometry, the domain [0, length], the boundaries, the gas (gamma), the initial
profiles, the end time and the snapshot times. Solvers ask a scene for the initial state as cell
averages on their own mesh (:meth:`Scene.initial_state`), so PIC, the Lagrangian reference and the
exact solutions all start from the same data.

Boundaries are the same for every scene: in spherical geometry r = 0 is the symmetry centre and
r = length a reflecting wall; in planar geometry both ends are reflecting walls.

Temperatures are in units of pressure per density (T = P / rho), so the ambient sound speed is
c0 = sqrt(gamma T0).

Scenes
------
paper
    The paper's explosion: rho = 1, v = 0, T(r) = T0 (1 + A exp(-(r / r_h)^2)) with T0 = 5/3
    (ambient sound speed 5/3, the caption of the paper's Fig. 2), A = 9, r_h = 0.1, t in [0, 0.35].
    The paper's Fig. 1 (the initial profiles) is not in its text: this Gaussian hot spot is the
    project's stated reading of it, and A and r_h are parameters.
acoustic
    The same with A = 1e-3: a linear sound pulse whose front travels at c0 = 5/3.
stiff
    The same with a strong contrast (A = 1e3 by default; the study also runs 1e2 and 1e4): a strong
    explosion whose cavity approaches vacuum.
sod
    Planar Sod shock tube, gamma = 1.4, (rho, v, P) = (1, 0, 1) left and (0.125, 0, 0.1) right of
    the diaphragm at x = 0.5, t = 0.2.
sedov
    Spherical point blast: energy E (default 1) put into the first ``blast_cells`` cells of the
    solver's own mesh, ambient rho0 = 1 and P0 = 1e-6 (at least six orders below the blast pressure
    on any mesh up to 1e5 cells). Shock radius R(t) = xi0 (E t^2 / rho0)^(1/5).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .gas import MONATOMIC_GAMMA, sound_speed

# 8-point Gauss-Legendre rule on [-1, 1]: cell averages of the smooth profiles are exact to
# round-off for the Gaussian hot spot at any cell size used here (the profile is resolved by
# r_h / h >= 1 cells at the coarsest grid in the studies).
_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(8)


class SceneError(ValueError):
    """An unknown scene or an invalid scene parameter."""


def volume_weights(x, geometry: str) -> np.ndarray:
    """Volume element per unit x: r^2 in spherical geometry (4 pi dropped), 1 in planar."""
    return x * x if geometry == "spherical" else np.ones_like(x)


def cell_volumes(edges, geometry: str) -> np.ndarray:
    """Cell volumes between consecutive edges (4 pi r^2 dr in spherical, dx in planar)."""
    edges = np.asarray(edges, dtype=float)
    if geometry == "spherical":
        return (4.0 * np.pi / 3.0) * (edges[1:] ** 3 - edges[:-1] ** 3)
    return np.diff(edges)


def cell_average(func: Callable, edges, geometry: str) -> np.ndarray:
    """Volume average of ``func(x)`` over each cell, by Gauss-Legendre quadrature in the volume measure."""
    edges = np.asarray(edges, dtype=float)
    lo, hi = edges[:-1, None], edges[1:, None]
    x = 0.5 * (lo + hi) + 0.5 * (hi - lo) * _GAUSS_X[None, :]
    w = _GAUSS_W[None, :] * volume_weights(x, geometry)
    return (func(x) * w).sum(axis=1) / w.sum(axis=1)


@dataclass(frozen=True)
class InitialState:
    """Cell averages of the initial state on a mesh: density (mass / volume), velocity and specific
    internal energy (mass-weighted). Arrays of shape (cells,)."""

    density: np.ndarray
    velocity: np.ndarray
    specific_internal_energy: np.ndarray


def _hot_spot_temperature(x, p):
    """T(r) = T0 (1 + A exp(-(r / r_h)^2)) of the hot-spot scenes."""
    return p["T0"] * (1.0 + p["A"] * np.exp(-((x / p["r_h"]) ** 2)))


def _hot_spot(edges, geometry, gamma, p):
    """Uniform density at rest with T(r) = T0 (1 + A exp(-(r / r_h)^2))."""
    n = len(edges) - 1
    rho = np.full(n, p["rho0"])
    # eps = T / (gamma - 1); density is uniform, so the mass-weighted average is the volume average.
    eps = cell_average(lambda x: _hot_spot_temperature(x, p), edges, geometry) / (gamma - 1.0)
    return InitialState(rho, np.zeros(n), eps)


def _hot_spot_point(x, gamma, p):
    """The hot spot's state at the points x (density, velocity, specific internal energy)."""
    x = np.asarray(x, dtype=float)
    return InitialState(np.full(x.shape, p["rho0"]), np.zeros(x.shape), _hot_spot_temperature(x, p) / (gamma - 1.0))


def _riemann(edges, geometry, gamma, p):
    """Two constant states separated at x0; cells cut by x0 get the exact mass and energy averages."""
    lo, hi = edges[:-1], edges[1:]
    frac_left = np.clip((p["x0"] - lo) / (hi - lo), 0.0, 1.0)
    rho = frac_left * p["rho_left"] + (1 - frac_left) * p["rho_right"]
    mom = frac_left * p["rho_left"] * p["v_left"] + (1 - frac_left) * p["rho_right"] * p["v_right"]
    e_left = p["p_left"] / (gamma - 1) + 0.5 * p["rho_left"] * p["v_left"] ** 2
    e_right = p["p_right"] / (gamma - 1) + 0.5 * p["rho_right"] * p["v_right"] ** 2
    etot = frac_left * e_left + (1 - frac_left) * e_right
    v = mom / rho
    return InitialState(rho, v, etot / rho - 0.5 * v * v)


def _riemann_point(x, gamma, p):
    """The two constant states at the points x (the left one up to and including x0)."""
    x = np.asarray(x, dtype=float)
    left = x <= p["x0"]
    pick = lambda a, b: np.where(left, p[a], p[b])  # noqa: E731
    rho, v = pick("rho_left", "rho_right"), pick("v_left", "v_right")
    return InitialState(rho, v, pick("p_left", "p_right") / ((gamma - 1.0) * rho))


def _point_blast(edges, geometry, gamma, p):
    """Energy E spread uniformly over the first ``blast_cells`` cells, cold uniform gas elsewhere."""
    n = len(edges) - 1
    k = int(min(max(p["blast_cells"], 1), n))
    vol = cell_volumes(edges, geometry)
    rho = np.full(n, p["rho0"])
    eps = np.full(n, p["p0"] / ((gamma - 1.0) * p["rho0"]))
    eps[:k] = p["energy"] / (p["rho0"] * vol[:k].sum())
    return InitialState(rho, np.zeros(n), eps)


@dataclass(frozen=True)
class Scene:
    """A test problem, as data.

    Attributes
    ----------
    name : str
    description : str
        One line for ``pictune scenes``.
    geometry : {"spherical", "planar"}
    length : float
        Domain [0, length].
    t_end : float
        End time.
    snapshots : tuple of float
        Output times, ascending, within [0, t_end]; always include t_end.
    gamma : float
        Ratio of specific heats.
    params : dict
        Problem parameters used by ``init`` (documented per scene in :data:`SCENES`).
    ambient : dict
        Undisturbed ``density`` and ``pressure`` ahead of the leading wave (what metrics compare with).
    """

    name: str
    description: str
    geometry: str
    length: float
    t_end: float
    snapshots: tuple
    gamma: float
    params: dict
    ambient: dict
    init: Callable = field(repr=False, compare=False)
    # the state at a point of the scene's coordinate (None where the state depends on the mesh)
    point: Callable | None = field(default=None, repr=False, compare=False)

    def initial_state(self, edges) -> InitialState:
        """Cell averages of the initial state on the mesh with the given cell edges."""
        return self.init(np.asarray(edges, dtype=float), self.geometry, self.gamma, self.params)

    def particle_state(self, edges, sub_edges) -> InitialState:
        """The initial state each particle carries, particles laid out one per sub-interval of
        ``sub_edges`` (ppc per cell of ``edges``): its own sub-interval's average where the problem's
        state is a function of position, its cell's where the state depends on the mesh (the point
        blast puts its energy into whole cells)."""
        if self.init is _point_blast:
            cells = self.initial_state(edges)
            per_cell = (len(sub_edges) - 1) // (len(edges) - 1)
            take = lambda a: np.repeat(a, per_cell)  # noqa: E731
            return InitialState(take(cells.density), take(cells.velocity), take(cells.specific_internal_energy))
        return self.initial_state(sub_edges)

    def point_state(self, x) -> InitialState:
        """The initial state at the points ``x`` of the scene's own coordinate (the radius R in
        spherical geometry, x in planar): what a multi-D grid averages over its cells
        (:mod:`pictune.multid`). Raises :class:`SceneError` for a scene whose state depends on the
        solver's mesh (the point blast's energy fills whole cells)."""
        if self.point is None:
            raise SceneError(
                f"scene {self.name!r} has no point-wise initial state (it depends on the solver's mesh); "
                "valid on a multi-D grid: " + ", ".join(k for k, v in SCENES.items() if v["point"] is not None)
            )
        return self.point(x, self.gamma, self.params)

    @property
    def ambient_sound_speed(self) -> float:
        return float(np.sqrt(self.gamma * self.ambient["pressure"] / self.ambient["density"]))

    def max_signal_speed(self, cells: int = 4000) -> float:
        """max(c + |v|) of the initial state, sampled as cell averages on a fine uniform mesh."""
        edges = np.linspace(0.0, self.length, cells + 1)
        init = self.initial_state(edges)
        p = (self.gamma - 1.0) * init.density * init.specific_internal_energy
        return float(np.max(sound_speed(init.density, p, self.gamma) + np.abs(init.velocity)))

    def resolved(self) -> dict:
        """Every parameter of the scene, flat, for output attributes."""
        out = {
            "scene": self.name,
            "geometry": self.geometry,
            "length": self.length,
            "t_end": self.t_end,
            "gamma": self.gamma,
        }
        out.update({f"scene_{k}": v for k, v in self.params.items()})
        return out


def _snapshots(t_end, dt):
    n = int(round(t_end / dt))
    times = np.round(np.arange(n + 1) * dt, 12)
    times = times[times <= t_end + 1e-12]
    if times[-1] < t_end - 1e-12:
        times = np.append(times, t_end)
    return tuple(float(t) for t in times)


def _hot_spot_scene(name, description, amplitude, snapshot_dt=0.01):
    t0 = 5.0 / 3.0
    return dict(
        name=name,
        description=description,
        geometry="spherical",
        length=1.0,
        t_end=0.35,
        snapshot_dt=snapshot_dt,
        gamma=MONATOMIC_GAMMA,
        params={"A": amplitude, "r_h": 0.1, "T0": t0, "rho0": 1.0},
        init=_hot_spot,
        point=_hot_spot_point,
        ambient=lambda p: {"density": p["rho0"], "pressure": p["rho0"] * p["T0"]},
    )


# Each entry: the scene's defaults. ``snapshot_dt`` generates the snapshot times unless a scene is
# built with an explicit ``snapshots`` list; ``ambient`` gives the undisturbed state ahead of the
# leading wave from the problem parameters.
SCENES = {
    "paper": _hot_spot_scene(
        "paper", "the paper's explosion: Gaussian hot spot T0 (1 + 9 exp(-(r/0.1)^2)), t = 0.35", 9.0
    ),
    "acoustic": _hot_spot_scene(
        "acoustic", "linear sound pulse: the paper's hot spot with A = 1e-3, front speed c0 = 5/3", 1e-3
    ),
    "stiff": _hot_spot_scene("stiff", "strong explosion: the paper's hot spot with A = 1e3 (cavity near vacuum)", 1e3),
    "sod": dict(
        name="sod",
        description="planar Sod shock tube, gamma = 1.4, diaphragm at 0.5, t = 0.2",
        geometry="planar",
        length=1.0,
        t_end=0.2,
        snapshot_dt=0.05,
        gamma=1.4,
        params={
            "x0": 0.5,
            "rho_left": 1.0,
            "v_left": 0.0,
            "p_left": 1.0,
            "rho_right": 0.125,
            "v_right": 0.0,
            "p_right": 0.1,
        },
        init=_riemann,
        point=_riemann_point,
        # The leading wave (the shock) runs into the right state.
        ambient=lambda p: {"density": p["rho_right"], "pressure": p["p_right"]},
    ),
    "sedov": dict(
        name="sedov",
        description="spherical point blast E = 1 in 3 central cells, P0 = 1e-6, t = 0.3",
        geometry="spherical",
        length=1.0,
        t_end=0.3,
        snapshot_dt=0.05,
        gamma=MONATOMIC_GAMMA,
        params={"energy": 1.0, "rho0": 1.0, "p0": 1e-6, "blast_cells": 3},
        init=_point_blast,
        point=None,
        ambient=lambda p: {"density": p["rho0"], "pressure": p["p0"]},
    ),
}

_TOP_LEVEL = ("gamma", "t_end", "length", "snapshots", "snapshot_dt")


def scene_names() -> tuple[str, ...]:
    return tuple(SCENES)


def valid_overrides(name: str) -> tuple[str, ...]:
    """Keys that :func:`get_scene` accepts for scene ``name``."""
    return _TOP_LEVEL + tuple(SCENES[name]["params"])


def get_scene(name: str, **overrides) -> Scene:
    """Build scene ``name`` with its defaults, changed by ``overrides``.

    Overrides may be any problem parameter of the scene (e.g. ``A``, ``r_h`` for ``paper``) or one of
    ``gamma``, ``t_end``, ``length``, ``snapshot_dt`` and ``snapshots`` (an explicit list of times;
    t_end is always added). Unknown names or invalid values raise :class:`SceneError` naming the key.
    """
    if name not in SCENES:
        raise SceneError(f"unknown scene {name!r}; valid scenes: {', '.join(SCENES)}")
    spec = dict(SCENES[name])
    params = dict(spec["params"])
    for key, value in overrides.items():
        if key in params:
            params[key] = _positive_or_finite(name, key, value, params[key])
        elif key in _TOP_LEVEL:
            spec[key] = value
        else:
            raise SceneError(f"scene {name!r}: unknown parameter {key!r}; valid: {', '.join(valid_overrides(name))}")
    for key in ("gamma", "t_end", "length", "snapshot_dt"):
        val = spec[key]
        if not isinstance(val, (int, float)) or isinstance(val, bool) or not np.isfinite(val) or val <= 0:
            raise SceneError(f"scene {name!r}: {key} = {val!r} is invalid; it must be a positive number")
    if spec["gamma"] <= 1:
        raise SceneError(f"scene {name!r}: gamma = {spec['gamma']!r} is invalid; it must be > 1")
    t_end = float(spec["t_end"])
    if spec.get("snapshots") is not None:
        snaps = sorted(float(t) for t in spec["snapshots"])
        bad = [t for t in snaps if not (0 <= t <= t_end + 1e-12)]
        if bad:
            raise SceneError(f"scene {name!r}: snapshots {bad} lie outside [0, t_end = {t_end}]")
        if not snaps or snaps[-1] < t_end - 1e-12:
            snaps.append(t_end)
        snapshots = tuple(sorted(set(snaps)))
    else:
        snapshots = _snapshots(t_end, float(spec["snapshot_dt"]))
    ambient = spec["ambient"](params)
    return Scene(
        name=name,
        description=spec["description"],
        geometry=spec["geometry"],
        length=float(spec["length"]),
        t_end=t_end,
        snapshots=snapshots,
        gamma=float(spec["gamma"]),
        params=params,
        ambient=ambient,
        init=spec["init"],
        point=spec["point"],
    )


def _positive_or_finite(scene, key, value, default):
    """Problem parameters are numbers of the default's kind; all but x0 and velocities are positive."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
        raise SceneError(f"scene {scene!r}: {key} = {value!r} is invalid; it must be a finite number")
    if not key.startswith("v_") and key != "x0" and value <= 0:
        raise SceneError(f"scene {scene!r}: {key} = {value!r} is invalid; it must be positive")
    if isinstance(default, int) and not isinstance(default, bool):
        if int(value) != value:
            raise SceneError(f"scene {scene!r}: {key} = {value!r} is invalid; it must be an integer")
        return int(value)
    return float(value)


__all__ = [
    "Scene",
    "SceneError",
    "InitialState",
    "SCENES",
    "get_scene",
    "scene_names",
    "valid_overrides",
    "cell_volumes",
    "cell_average",
]
