"""The data model of a planned study: a sweep point, a bisected (variant, h, ppc), and a scene's plan.

A :class:`ScenePlan` is made by :func:`pictune.study.plan.plan`; everything a rule or a job asks of
it is a lookup (the batches and bisection jobs by id, each variant's options, the number of
points), so that no question walks the whole sweep.
"""

from __future__ import annotations

import functools
import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass, field

from ..grid import dims
from ..scenes import get_scene
from .columns import error_columns
from .ids import exact_id, short


@dataclass(frozen=True)
class Point:
    """One PIC run of a sweep: its variant (a named set of PIC options), h, tau, ppc, and every PIC
    option other than h, tau and ppc (``extra``: the variant's and the sweep's fixed ones)."""

    h: float
    tau: float
    sigma: float
    ppc: int
    extra: tuple = ()  # other PIC parameters, as sorted (key, value) pairs
    variant: str = "pic"

    @functools.cached_property
    def id(self) -> str:
        """Readable prefix (variant, h, tau, ppc, rounded) and a hash of the exact parameters."""
        return exact_id(f"{self.variant}_h{short(self.h)}_tau{short(self.tau)}_ppc{self.ppc}", self.params())

    @property
    def grid(self) -> str:
        """The grid the run is solved on ('1d', 'rz' or 'xyz'): its scene's, among its options."""
        return dict(self.extra).get("grid", "1d")

    @property
    def dims(self) -> int:
        """Spatial dimensions of the run's grid: cells (L / h)^dims, particles ppc (L / h)^dims."""
        return dims(self.grid)

    @property
    def adaptive(self) -> bool:
        """An adaptive time step: sigma is then its Courant number on max(c + |v|), and tau only the
        nominal step sigma h / c0 that places the run in the (h, tau) maps."""
        return dict(self.extra).get("timestep") == "adaptive"

    def params(self) -> dict:
        if self.adaptive:
            return {"h": self.h, "courant": self.sigma, "ppc": self.ppc, **dict(self.extra)}
        return {"h": self.h, "tau": self.tau, "ppc": self.ppc, **dict(self.extra)}


@dataclass(frozen=True, order=True)
class Pair:
    """A (variant, h, ppc) whose stability boundary is located (in tau, or in the Courant number of an
    adaptive step)."""

    variant: str
    h: float
    ppc: int

    @property
    def id(self) -> str:
        """Exact (:func:`~pictune.study.ids.exact_id`): a file name for any h."""
        return exact_id(f"{self.variant}-h{short(self.h)}-ppc{self.ppc}", self.variant, self.h, self.ppc)


@dataclass
class ScenePlan:
    """One scene of a study: its settings, its sweep cut into batches, and its bisection jobs."""

    name: str
    problem: str
    overrides: dict
    reference: dict
    metrics: list
    options: dict
    snapshots: tuple
    limits: dict
    batches: Mapping = field(default_factory=dict)  # batch id -> list of Points (possibly read on demand)
    variants: dict = field(default_factory=lambda: {"pic": ()})  # name -> sorted (key, value) PIC options
    extras: dict = field(default_factory=dict)  # variant -> the options of its points (the variant's and the sweep's)
    n_points: int | None = None  # points of the sweep (None: count the batches')
    boundary: dict | None = None  # bisection settings, or None when the scene does not locate tau_max
    boundary_pairs: dict = field(default_factory=dict)  # pair id -> Pair, by variant, ppc, h
    boundary_batches: dict = field(default_factory=dict)  # bisection job id -> list of boundary_pairs ids
    tuning: dict | None = None  # tuning settings, or None
    paper_figures: bool = False
    step_axis: str = "sigma"  # the sweep's step axis: 'tau' (steps given) or 'sigma' (Courant numbers given)
    grid: str = "1d"  # the grid of every run of the scene: '1d', 'rz' or 'xyz' (config key scenes.<name>.grid)
    carry_over: dict | None = None  # a multi-D scene's carry-over settings (pictune.study.carry_over), or None

    @property
    def multid(self) -> bool:
        """Runs on a grid of two or three dimensions, judged through :mod:`pictune.views`."""
        return self.grid != "1d"

    @property
    def has_reference_run(self) -> bool:
        """A Lagrangian reference: run by the workflow, or given as a file."""
        return self.reference["method"] in ("lagrangian", "file")

    def scene(self):
        """The package scene with the overrides and only the snapshots this plan needs."""
        return get_scene(self.problem, **self.overrides, snapshots=list(self.snapshots))

    @functools.cached_property
    def speeds(self) -> tuple:
        """(max(c + |v|) of the initial state, domain length, end time, number of snapshots) of the
        scene: what a run's planned cost is computed from (:mod:`pictune.study.resources`)."""
        scene = self.scene()
        return scene.max_signal_speed(), scene.length, scene.t_end, len(self.snapshots)

    @property
    def points(self) -> list:
        """Every point of the sweep, batch by batch (reads every batch: for tests and small plans)."""
        return [p for batch in self.batches.values() for p in batch]

    @property
    def point_count(self) -> int:
        return self.n_points if self.n_points is not None else len(self.points)

    def extra_of(self, variant: str) -> tuple:
        """The PIC options of ``variant``'s points in this scene (the variant's and the sweep's)."""
        if variant in self.extras:
            return self.extras[variant]
        return next(p.extra for p in self.points if p.variant == variant)

    @property
    def error_columns(self) -> list:
        """The error columns of this scene that get an accuracy map and enter the tuning's combined
        error by default: :func:`pictune.study.columns.error_columns` of its metrics; on a multi-D
        grid those of the angle average (under the same names) and the anisotropies, without the
        rays' (which are in the tables and the cube: :attr:`table_error_columns`)."""
        base = error_columns(self.metrics, self.problem, self.reference["method"])
        if not self.multid:
            return base
        return base + [c for c in self.table_error_columns if c.startswith("anisotropy_")]

    @property
    def table_error_columns(self) -> list:
        """Every error column of the scene's metrics table: :attr:`error_columns` in 1-D; on a
        multi-D grid also each ray's (:func:`pictune.study.multid_metrics.error_columns`)."""
        if not self.multid:
            return error_columns(self.metrics, self.problem, self.reference["method"])
        from .multid_metrics import error_columns as view_columns

        return view_columns(self.metrics, self.problem, self.reference["method"], self.grid, self.symmetry)

    @functools.cached_property
    def symmetry(self) -> str:
        """The scene's own 1-D geometry (spherical or planar): what its state is a function of."""
        return get_scene(self.problem, **self.overrides).geometry

    def fingerprint(self) -> str:
        """Hash of everything but the sweep that a batch's numbers depend on."""
        parts = [self.problem, self.overrides, self.reference, self.metrics, self.options, self.snapshots, self.limits]
        if self.multid:  # a 1-D scene's fingerprint stays what it was before scenes had a grid
            parts.append(self.grid)
        blob = json.dumps(parts, sort_keys=True, default=str)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


__all__ = ["Point", "Pair", "ScenePlan"]
