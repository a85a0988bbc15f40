"""Driver of the particle-in-cell solver on a grid of two or three dimensions.

Grids (``grid`` parameter, :mod:`pictune.params`):

rz
    The axisymmetric (r, z) grid on r in [0, L], z in [0, L]: the axis r = 0 reflects, z = 0 is a
    mirror plane and the planes r = L and z = L are walls. Cell volumes pi (r_{i+1}^2 - r_i^2) h.
    Fields are stored (z, r).
xyz
    The 3-D Cartesian octant [0, L]^3 with three mirror planes (x, y, z = 0) and three walls.
    Fields are stored (x, y, z).

A spherical scene (its state a function of the radius R from the origin) is centred on the origin,
so the 1-D spherical Lagrangian reference is the reference for both. A planar scene (Sod) varies
along the first stored axis: z on the (r, z) grid, x in the octant.

The scheme is the 1-D one, axis by axis (:mod:`pictune.kernels.multid`): stage one's explicit
Eulerian scheme with the divergence consistent with the cells' volumes and face areas (and the
compatible gradient, with which it keeps energy to round-off), particles that carry mass, momentum
and energy, and the tensor product of the 1-D kernels: the top-hat (bilinear, trilinear) or the
quadratic B-spline (:mod:`pictune.kernels.multid_quadratic`). The members that extend are the
paper's PIC, FLIP and their blends with either kernel and the total or internal energy carrier,
and the adiabat carrier (``energy_carrier: entropy``, :mod:`pictune.kernels.entropy`'s scheme on
the grid: each particle keeps its A = P^(1/gamma) / rho but for the shock increment of its cells, the
grid's pressure is built from the particles' A, and the particles move with the new velocity); the
others are refused by name (:func:`pictune.params.resolve`).

The particles start ``ppc`` to a cell (ppc = s^D: s per axis), each at the centre of its 1/s^D
sub-cell, with its cell's average density times its sub-cell's volume as its mass and its cell's
velocity and energy (as in 1-D); the adiabat carrier's A is the scene's state at the particle's own
point (its own sub-interval's average for a planar scene).
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass

import numba
import numpy as np

from . import status as st
from .gas import pressure, temperature
from .grid import AXES, CYLINDRICAL, cell_count, dims
from .kernels import multid as k
from .kernels import multid_quadratic as kq
from .marching import march
from .params import ParameterError
from .scenes import Scene

# Particle-steps per call of the kernel (about 0.1 to 0.3 s), so the wall-time limit is checked often.
_CHUNK_PARTICLE_STEPS = 10_000_000


# Gauss-Legendre points per axis of the cell averages of a spherical scene's state: 4 points give
# the hot spot's averages to better than 1e-9 relative at h = r_h / 5 (the coarsest grid studied),
# where 8 points change them by less (the 1-D scenes use 8 along one axis).
_GAUSS_POINTS = 4


def per_axis(ppc: int, grid: str) -> int:
    """Particles per cell along each axis: ppc must be a square on the (r, z) grid, a cube in 3-D."""
    d = dims(grid)
    s = int(round(ppc ** (1.0 / d)))
    if s**d != ppc:
        valid = ", ".join(str(j**d) for j in range(1, 6))
        raise ParameterError("ppc", f"ppc = {ppc!r} is invalid for grid = {grid!r}; valid: s^{d} (s particles "
                             f"along each axis): {valid}, ...")  # fmt: skip
    return s


@dataclass
class Mesh:
    """The fixed grid: per axis the cell edges, centres, effective measures and face factors."""

    grid: str
    n: int
    h: float
    length: float
    edges: np.ndarray  # (n + 1,)
    centres: np.ndarray  # (n,)
    cyl_axis: int  # the cylindrical axis, -1 for none
    mu: np.ndarray  # (D, n) effective measures
    phi: np.ndarray  # (D, n + 1) face factors
    vol: np.ndarray  # (N,) effective cell volumes, flat in C order
    strides: np.ndarray  # (D,)

    @property
    def dims(self) -> int:
        return self.mu.shape[0]

    @property
    def shape(self) -> tuple:
        return (self.n,) * self.dims


def _sub_edges(edges, s):
    n, h = len(edges) - 1, edges[1] - edges[0]
    sub = edges[0] + np.arange(n * s + 1) * (h / s)
    sub[-1] = edges[-1]
    return sub


def _measure(edges, cyl):
    """Geometric measures of the intervals between ``edges``: pi (b^2 - a^2) on r, b - a otherwise."""
    return np.pi * (edges[1:] - edges[:-1]) * (edges[1:] + edges[:-1]) if cyl else np.diff(edges)


def effective_measures(edges, s: int, cyl: bool, quadratic: bool = False) -> np.ndarray:
    """The measure of each cell along one axis as the deposit of the even layout (s particles a cell)
    of a uniform unit density with the axis's kernel (the top-hat, or with ``quadratic`` the
    quadratic B-spline): Verboncoeur's correction (J. Comput. Phys. 174 (2001) 421), as in 1-D
    (:func:`pictune.pic.effective_volumes`). On the r axis the kernel's area weighting makes the
    geometric measure wrong by O(h^2 / r^2) near the axis (and the clipped kernels at the walls
    differ from it too); with these measures a uniform gas reads uniform in every cell, and their
    sum is the axis's total measure."""
    n, h, length = len(edges) - 1, edges[1] - edges[0], edges[-1]
    sub = _sub_edges(edges, s)
    out = np.empty(n)
    (kq if quadratic else k).axis_deposit(0.5 * (sub[1:] + sub[:-1]), _measure(sub, cyl), h, length, n, cyl, out)
    return out


def mesh(scene: Scene, h: float, grid: str, ppc: int, kernel: str = "tophat") -> Mesh:
    """The grid of spacing h for ``grid`` on the scene's [0, L]^D (h must divide L: :func:`pictune.grid.cell_count`),
    its effective measures those of ``kernel`` ('tophat' or 'quadratic')."""
    n = cell_count(scene.length, h)
    edges = np.linspace(0.0, scene.length, n + 1)
    axes = AXES[grid]
    cyl = axes.index(CYLINDRICAL[grid]) if CYLINDRICAL[grid] else -1
    s = per_axis(ppc, grid)
    quadratic = kernel == "quadratic"
    mu = np.array([effective_measures(edges, s, d == cyl, quadratic) for d in range(len(axes))])
    phi = np.array([2.0 * np.pi * edges if d == cyl else np.ones(n + 1) for d in range(len(axes))])
    vol = mu[0]
    for d in range(1, len(axes)):
        vol = np.multiply.outer(vol, mu[d])
    strides = np.array([n ** (len(axes) - 1 - d) for d in range(len(axes))], np.int64)
    centres = 0.5 * (edges[1:] + edges[:-1])
    return Mesh(grid, n, float(edges[1] - edges[0]), scene.length, edges, centres, cyl, mu, phi, vol.ravel(), strides)


def cell_state(scene: Scene, g: Mesh):
    """The scene's initial state as cell averages on the grid, arrays of the grid's shape: density,
    velocity (D components) and specific internal energy (mass-weighted).

    A planar scene's averages are its 1-D ones along the first axis (exact at the diaphragm); a
    spherical scene's are Gauss-Legendre averages in the cells' volume measure (r dr dz on the (r, z)
    grid) of its point state at R (:meth:`pictune.scenes.Scene.point_state`), its velocity radial."""
    d = g.dims
    if scene.geometry == "planar":
        one = scene.initial_state(g.edges)
        shape = (g.n,) + (1,) * (d - 1)
        full = lambda a: np.broadcast_to(a.reshape(shape), g.shape).copy()  # noqa: E731
        u = np.zeros((d, *g.shape))
        u[0] = full(one.velocity)
        return full(one.density), u, full(one.specific_internal_energy)
    xg, wg = np.polynomial.legendre.leggauss(_GAUSS_POINTS)
    pts = 0.5 * (g.edges[:-1, None] + g.edges[1:, None]) + 0.5 * g.h * xg[None, :]  # (n, q) per axis
    coords, weights = [], []
    for a in range(d):
        w = wg[None, :] * (pts if a == g.cyl_axis else 1.0)
        shape = [1] * (2 * d)
        shape[a], shape[d + a] = g.n, _GAUSS_POINTS
        coords.append(pts.reshape(shape))
        weights.append((w * np.ones_like(pts)).reshape(shape))
    radius = np.sqrt(sum(c * c for c in coords))
    w = np.prod(np.broadcast_arrays(*weights), axis=0)
    state = scene.point_state(radius.ravel())
    red = tuple(range(d, 2 * d))
    shape = np.broadcast_shapes(radius.shape, w.shape)
    rho_pts = np.broadcast_to(state.density.reshape(radius.shape), shape)
    mass = (rho_pts * w).sum(axis=red)
    rho = mass / w.sum(axis=red)
    eps = (rho_pts * w * state.specific_internal_energy.reshape(radius.shape)).sum(axis=red) / mass
    u = np.zeros((d, *g.shape))
    vr = state.velocity.reshape(radius.shape)
    with np.errstate(invalid="ignore", divide="ignore"):
        for a in range(d):
            unit = np.where(radius > 0, coords[a] / radius, 0.0)
            u[a] = (rho_pts * w * vr * unit).sum(axis=red) / mass
    return rho, u, eps


def particles(g: Mesh, ppc: int, rho_cells):
    """The even layout: s^D particles a cell at the centres of its sub-cells, ordered cell by cell
    (C order of the cells, then of the sub-cells), with their sub-cells' masses.

    Returns xs (D, np), m (np,), cell (np,): the flat index of each particle's starting cell."""
    d, n = g.dims, g.n
    s = per_axis(ppc, g.grid)
    sub = _sub_edges(g.edges, s)
    centre = (0.5 * (sub[1:] + sub[:-1])).reshape(n, s)
    meas = [_measure(sub, a == g.cyl_axis).reshape(n, s) for a in range(d)]
    # index arrays over (cells..., subs...) then reordered to (cells, subs) flat
    xs = np.empty((d, n**d * s**d))
    vol = np.ones((n,) * d + (s,) * d)
    for a in range(d):
        shape = [1] * (2 * d)
        shape[a], shape[d + a] = n, s
        xs[a] = np.broadcast_to(centre.reshape(shape), (n,) * d + (s,) * d).ravel()
        vol = vol * meas[a].reshape(shape)
    cell = np.repeat(np.arange(n**d), s**d)
    m = rho_cells.ravel()[cell] * vol.ravel()
    return xs, m, cell


@dataclass
class State:
    """Particles, grid and the work arrays of a multi-D PIC run."""

    g: Mesh
    xs: np.ndarray  # (D, np) positions
    m: np.ndarray  # (np,) masses
    us: np.ndarray  # (D, np) velocities
    qp: np.ndarray  # (np,) carried specific energies
    rho: np.ndarray  # (N,)
    u: np.ndarray  # (D, N)
    eps: np.ndarray  # (N,)
    keys: np.ndarray  # (np,) int64 each particle's kernel's first cell (kernels.multid.sort_particles)
    spare: np.ndarray  # (2 + 2D, np) the sort's copy of the particles
    counts: np.ndarray  # (threads, N + 1) int64 the sort's counts, a row a thread
    cells: np.ndarray  # (2, np) int32 on the (r, z) grid: each particle's top-hat's left cells (z, r); (D, 0) else
    fracs: np.ndarray  # (2, np) their fractions (kernels.multid.weigh_rz); (D, 0) in the octant and when quadratic
    take: np.ndarray  # (N, columns) stage one's values for stage two (kernels.multid.columns)
    planes: np.ndarray  # (2 + 2D, N) stage one's work: pressure, divergence, new and time-centred velocities
    acc: np.ndarray  # (threads, N, 3 + D) the threads' deposits
    aux: np.ndarray  # (AUX_ROWS, N) the entropy carrier's grid arrays (kernels.multid.A_OLD, ...)
    stats: np.ndarray  # (2,) the entropy carrier's shock heat and flagged cell-steps, accumulated
    kernel: str = "tophat"  # 'tophat' or 'quadratic'

    def advance_args(self):
        """The particle and grid arguments of :func:`pictune.kernels.multid.advance`, in order."""
        g = self.g
        return (self.xs, self.m, self.us, self.qp, self.rho, self.u, self.eps, g.mu, g.phi, g.vol, g.strides, g.n,
                g.h, g.length)  # fmt: skip

    @property
    def quadratic(self) -> bool:
        """The kernel is the quadratic B-spline's (no kept top-hat weights: ``cells`` has no columns)."""
        return self.kernel == "quadratic"

    def work(self, entropy: bool = False, threshold: float = np.inf, width: int = 0, drift: float = 0.0):
        """The work arguments of :func:`pictune.kernels.multid.advance` after ``energy_tol``: the sort's
        arrays, the kept kernel weights, take, stage one's planes, acc, the entropy carrier's switch (``entropy``, the
        detector's ``threshold`` and ``width``, the drift correction's coefficient ``drift``; off by
        default), the kernel (:attr:`quadratic`), aux and stats."""
        return (self.keys, self.spare, self.counts, self.cells, self.fracs, self.take, self.planes, self.acc, entropy,
                threshold, width, float(drift), self.quadratic, self.aux, self.stats)  # fmt: skip


def initial_state(scene: Scene, h: float, ppc: int, grid: str, energy_carrier: str = "total", threads: int = 1,
                  kernel: str = "tophat"):  # fmt: skip
    """Particles laid out on the scene's initial state and the grid as their projection (so grid and
    particles agree from t = 0) by ``kernel`` ('tophat' or 'quadratic'), with every work array
    allocated once."""
    g = mesh(scene, h, grid, ppc, kernel)
    quadratic = kernel == "quadratic"
    d, cells = g.dims, g.n**g.dims
    rho_c, u_c, eps_c = cell_state(scene, g)
    xs, m, start = particles(g, ppc, rho_c)
    # ordered by their kernel's first cell, the order the kernels keep (kernels.multid.sort_particles)
    first = np.minimum((np.maximum(xs - (g.h if quadratic else 0.5 * g.h), 0.0) / g.h).astype(np.int64), g.n - 1)
    order = np.argsort((first * g.strides[:, None]).sum(axis=0), kind="stable")
    xs, m, start = np.ascontiguousarray(xs[:, order]), m[order], start[order]
    us = u_c.reshape(d, -1)[:, start].copy()
    internal = energy_carrier == "internal"
    entropy = energy_carrier == "entropy"
    if entropy:
        rho_p, eps_p = _particle_state(scene, g, ppc, xs)
        qp = ((scene.gamma - 1.0) * rho_p * eps_p) ** (1.0 / scene.gamma) / rho_p
    else:
        qp = eps_c.ravel()[start] + (0.0 if internal else 0.5 * (us * us).sum(axis=0))
    acc = np.zeros((threads, cells, 3 + d))
    (kq if quadratic else k).deposit(xs, m, us, qp, g.n, g.h, g.length, g.cyl_axis >= 0, acc)
    rho, u, eps = np.empty(cells), np.empty((d, cells)), np.empty(cells)
    aux = np.zeros((k.AUX_ROWS, cells))
    if entropy:  # no shock at t = 0: an infinite threshold flags no cell
        k.grid_from_entropy(acc, g.vol, g.mu, g.phi, g.strides, g.n, scene.gamma, np.inf, 0, rho, u, eps, aux)
    else:
        k.grid_from_totals(acc, g.vol, rho, u, eps, internal)
    take = np.empty((cells, k.columns(d)[-1]))
    keys = (first[:, order] * g.strides[:, None]).sum(axis=0)
    spare, counts = np.empty((2 + 2 * d, m.size)), np.empty((threads, cells + 1), np.int64)
    rz = g.cyl_axis >= 0 and not quadratic  # the (r, z) top-hat keeps each particle's weights
    kept, fracs = np.empty((d, m.size if rz else 0), np.int32), np.empty((d, m.size if rz else 0))
    if rz:
        k.weigh_rz(xs, g.h, g.length, g.n, True, kept, fracs)
    planes = np.empty((2 + 2 * d, cells))
    return State(g, xs, m, us, qp, rho, u, eps, keys, spare, counts, kept, fracs, take, planes, acc, aux, np.zeros(2),
                 kernel)  # fmt: skip


def _particle_state(scene: Scene, g: Mesh, ppc: int, xs):
    """The density and specific internal energy each particle of the entropy carrier starts with:
    its own sub-interval's 1-D average along the first axis for a planar scene (as the 1-D carrier,
    :meth:`pictune.scenes.Scene.particle_state`), the scene's point state at its radius for a
    spherical one."""
    if scene.geometry == "planar":
        s = per_axis(ppc, g.grid)
        sub = _sub_edges(g.edges, s)
        own = scene.particle_state(g.edges, sub)
        j = np.minimum((xs[0] / (g.h / s)).astype(np.int64), g.n * s - 1)
        return own.density[j], own.specific_internal_energy[j]
    own = scene.point_state(np.sqrt((xs * xs).sum(axis=0)))
    return own.density, own.specific_internal_energy


def check(scene: Scene, p: dict) -> None:
    """Refuse, before any work, what this grid cannot run: a ppc that is not s^D, a spherical scene
    without a point-wise state (:meth:`pictune.scenes.Scene.point_state` raises), too many threads."""
    per_axis(p["ppc"], p["grid"])
    if scene.geometry == "spherical":
        scene.point_state(np.zeros(1))
    _threads(p["threads"])


def _threads(wanted: int) -> int:
    """Set numba's thread count for this run; more than NUMBA_NUM_THREADS allows is refused."""
    most = numba.config.NUMBA_NUM_THREADS
    if wanted > most:
        raise ParameterError("threads", f"threads = {wanted!r} is invalid here; valid: at most {most} (the "
                             "environment's NUMBA_NUM_THREADS, read when numba starts)")  # fmt: skip
    numba.set_num_threads(wanted)
    return wanted


def solve(scene: Scene, p: dict) -> dict:
    """Run the PIC method on ``scene`` on the grid ``p['grid']`` with resolved parameters ``p``;
    returns the raw arrays of a result (:func:`pictune.results.make_dataset_multid`) and its verdict.
    Time steps and limits as in 1-D (:func:`pictune.pic.solve`)."""
    t_start = _time.perf_counter()
    grid = p["grid"]
    threads = _threads(p["threads"])
    internal = p["energy_carrier"] == "internal"
    s = initial_state(scene, p["h"], p["ppc"], grid, p["energy_carrier"], threads, p["kernel"])
    g = s.g
    d = g.dims
    args = s.advance_args()
    scheme = (scene.gamma, p["gradient"] == "paper", p["flip_fraction"], internal, g.cyl_axis >= 0)
    entropy = p["energy_carrier"] == "entropy"
    work = s.work(entropy, p["shock_threshold"], p["shock_width"], p["drift_correction"]) if entropy else s.work()
    snaps = np.asarray(scene.snapshots)
    names = ["density", "specific_internal_energy"] + [f"velocity_{a}" for a in AXES[grid]]
    out = {name: np.full((snaps.size, *g.shape), np.nan) for name in names}
    total_mass = np.full(snaps.size, np.nan)
    total_energy = np.full(snaps.size, np.nan)
    e0 = k.total_energy(s.rho, s.u, s.eps, g.vol)
    chunk = max(1, _CHUNK_PARTICLE_STEPS // s.m.size)

    def advance(nstep):
        return k.advance(*args, p["tau"], *scheme, nstep, e0, p["energy_tol"], *work)

    def advance_to(t, target, limit):
        return k.advance_to(*args, t, target, p["courant"], *scheme, limit, e0, p["energy_tol"], *work)

    def record(j):
        out["density"][j] = s.rho.reshape(g.shape)
        out["specific_internal_energy"][j] = s.eps.reshape(g.shape)
        for a, axis in enumerate(AXES[grid]):
            out[f"velocity_{axis}"][j] = s.u[a].reshape(g.shape)
        total_mass[j] = float(np.sum(s.rho * g.vol))  # not np.dot: see pictune.pic.solve
        total_energy[j] = e0 if snaps[j] == 0 else k.total_energy(s.rho, s.u, s.eps, g.vol)

    code, steps, time_actual, fail_time = march(snaps, p, t_start, chunk, advance, advance_to, record)
    verdict = st.verdict(code, fail_time)
    out["pressure"] = pressure(out["density"], out["specific_internal_energy"], scene.gamma)
    out["temperature"] = temperature(out["density"], out["pressure"])
    counts = np.bincount((np.minimum((s.xs / g.h).astype(np.int64), g.n - 1) * g.strides[:, None]).sum(axis=0),
                         minlength=g.n**d)  # fmt: skip
    return dict(
        grid=grid,
        axes=AXES[grid],
        centres=g.centres,
        cell_volume=g.vol.reshape(g.shape),
        fields=out,
        total_mass=total_mass,
        total_energy=total_energy,
        time_actual=time_actual,
        verdict=verdict,
        steps=steps,
        particles=int(s.m.size),
        cells=int(g.n**d),
        particles_per_cell_min=int(counts[s.rho > 0].min()) if (s.rho > 0).any() else 0,
        threads=threads,
        # the entropy carrier's shock switch, as in 1-D (pictune.pic.solve)
        shock_heat=float(s.stats[0] / e0) if e0 else 0.0,
        shock_cell_steps=int(s.stats[1]),
        wall_seconds=_time.perf_counter() - t_start,
    )
