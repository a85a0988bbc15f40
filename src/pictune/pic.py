"""Driver of the particle-in-cell solver: set-up, the loop over snapshots, the verdict.

The two-stage step itself is in :mod:`pictune.kernels.pic`. This module allocates every array once
and calls :func:`pictune.kernels.pic.advance` in chunks between snapshots, so that a wall-time limit
can stop a run that would take too long.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass

import numpy as np

from . import status as st
from .gas import pressure, temperature
from .grid import cell_count
from .kernels import entropy as entropy_kernels
from .kernels import pic as k
from .kernels import resample as resample_kernels
from .kernels.transfer import BLOCK
from .marching import march
from .scenes import Scene, cell_volumes

# Particle-steps per call of the kernel: about 0.1 s, so the wall-time limit is checked often
# while the call overhead stays negligible.
_CHUNK_PARTICLE_STEPS = 20_000_000


def mesh(scene: Scene, h: float):
    """Cell edges, centres, face areas and volumes of the fixed grid of spacing h.

    Raises :class:`pictune.grid.GridError` (a ValueError) when h does not divide the domain length
    (:func:`pictune.grid.cell_count`: h is a study parameter and is never rounded behind the user's
    back).
    """
    n = cell_count(scene.length, h)
    edges = np.linspace(0.0, scene.length, n + 1)
    centres = 0.5 * (edges[1:] + edges[:-1])
    area = 4.0 * np.pi * edges**2 if scene.geometry == "spherical" else np.ones(n + 1)
    return edges, centres, area, cell_volumes(edges, scene.geometry)


def _sub_edges(edges, ppc: int):
    """Edges of the ppc equal sub-intervals of every cell (the even particle layout)."""
    n, h = len(edges) - 1, edges[1] - edges[0]
    sub = edges[0] + np.arange(n * ppc + 1) * (h / ppc)
    sub[-1] = edges[-1]
    return sub


def particles(scene: Scene, edges, ppc: int, jitter: float = 0.0, seed: int = 0):
    """Initial particles: ``ppc`` per cell, each at the centre of its 1/ppc sub-interval (moved by at
    most ``jitter`` of the spacing with a seeded generator), with the mass of its sub-interval.

    Returns
    -------
    x, m : (cells * ppc,) positions and masses.
    init : the scene's (cells,) initial state.
    cell : (cells * ppc,) the cell each particle starts in.
    """
    n = len(edges) - 1
    init = scene.initial_state(edges)
    h = edges[1] - edges[0]
    sub = _sub_edges(edges, ppc)
    x = 0.5 * (sub[1:] + sub[:-1])
    if jitter > 0:
        rng = np.random.default_rng(seed)
        x = x + jitter * (h / ppc) * (rng.random(x.size) - 0.5)
    cell = np.repeat(np.arange(n), ppc)
    m = init.density[cell] * cell_volumes(sub, scene.geometry)
    return x, m, init, cell


KERNELS = {"tophat": 0, "ngp": 1, "quadratic": 2}  # the kernels' codes in pictune.kernels.pic
CARRIERS = {"total": 0, "internal": 1, "entropy": 2}  # the energy carriers' codes in pictune.kernels.resample


def effective_volumes(scene: Scene, edges, ppc: int, kernel: str = "tophat"):
    """Volumes that turn deposited mass into density on this grid (Verboncoeur's correction).

    With spherical volume weighting, the top-hat kernel of a shell near the centre spreads its mass
    over a volume that differs from the cells' by O(h^2 / r^2): uniform particles would deposit a
    density 20% low in the first cell and 4% low in the second. Dividing the deposited mass by the
    mass that a uniform unit density of evenly laid-out particles deposits (instead of the geometric
    volume) makes the density estimate exact for uniform density, at every r, and leaves the mass
    untouched. Stage one uses the same volumes, so that with the compatible gradient it still
    conserves energy to round-off; the sum of the effective volumes is the domain's volume.
    (J. P. Verboncoeur, J. Comput. Phys. 174 (2001) 421.)
    """
    n, h = len(edges) - 1, edges[1] - edges[0]
    sub = _sub_edges(edges, ppc)
    x = 0.5 * (sub[1:] + sub[:-1])
    vol_eff, dummy = np.empty(n), np.empty(n)
    k.deposit(
        x,
        cell_volumes(sub, scene.geometry),
        np.zeros(x.size),
        h,
        scene.length,
        n,
        scene.geometry == "spherical",
        vol_eff,
        dummy,
        KERNELS[kernel],
    )
    return vol_eff


@dataclass
class State:
    """Everything a PIC run advances: particles, grid and the fixed geometry (arrays allocated once)."""

    x: np.ndarray  # (np,) particle positions
    m: np.ndarray  # (np,) particle masses
    up: np.ndarray  # (np,) particle velocities (carried between steps when the transfer is FLIP-like)
    qp: np.ndarray  # (np,) particle specific energies: total or internal, by the energy carrier
    cell: np.ndarray  # (np,) work: left cell of each particle's kernel
    frac: np.ndarray  # (np,) work: fraction of the kernel in that cell
    frac2: np.ndarray  # (np,) work: fraction in the next cell (three-cell kernels only)
    grad: np.ndarray  # (np,) work: APIC's velocity gradient at each particle
    push: np.ndarray  # (np,) work: the velocities that move a block of particles (kernels.transfer)
    rho: np.ndarray  # (n,) cell density
    v: np.ndarray  # (n,) cell velocity
    eps: np.ndarray  # (n,) cell specific internal energy
    area: np.ndarray  # (n+1,) face areas
    vol: np.ndarray  # (n,) effective cell volumes
    centres: np.ndarray  # (n,) cell centres
    h: float
    length: float
    sph: bool
    # (AUX_ROWS, n) the entropy carrier's and XPIC's grid arrays (kernels.pic.AUX_ROWS): rows A_OLD
    # and A_NEW hold the entropy carrier's grid A before and after the shock increment
    aux: np.ndarray
    es: np.ndarray  # (BLOCK,) work of the entropy carrier
    stats: np.ndarray  # (2,) the entropy carrier's shock heat and flagged cell-steps, accumulated

    def particles(self):
        """The particle arrays of the kernels: x, m, up, qp, cell, frac, frac2, grad, push."""
        return (self.x, self.m, self.up, self.qp, self.cell, self.frac, self.frac2, self.grad, self.push)

    def work(self, entropy=False, shock_threshold=np.inf, shock_width=0, xpic_order=1, drift_correction=0.0,
             expansions=False):  # fmt: skip
        """The arguments of :func:`pictune.kernels.pic.advance` after ``energy_tol``: its seven (n,)
        work arrays, then the entropy carrier's and XPIC's work and options (by default neither)."""
        grid = [np.empty(self.rho.size) for _ in range(7)]
        return (*grid, self.es, self.aux, entropy, float(shock_threshold), int(shock_width), int(xpic_order),
                float(drift_correction), bool(expansions), self.stats)  # fmt: skip


def initial_state(
    scene: Scene,
    h: float,
    ppc: int,
    jitter: float = 0.0,
    seed: int = 0,
    energy_carrier: str = "total",
    kernel: str = "tophat",
) -> State:
    """Particles laid out on the scene's initial state, and the grid as their projection (so grid
    and particles agree from t = 0). Each particle starts with the velocity and energy of its cell;
    with the entropy carrier, with the entropic function A = P^(1/gamma) / rho of its own
    sub-interval's state (:meth:`pictune.scenes.Scene.particle_state`), and the grid's pressure is
    the particles' (:func:`pictune.kernels.entropy.grid_from_entropy`)."""
    sph = scene.geometry == "spherical"
    internal = energy_carrier == "internal"
    edges, centres, area, _ = mesh(scene, h)
    n = centres.size
    x, m, init, cell = particles(scene, edges, ppc, jitter, seed)
    vol_eff = effective_volumes(scene, edges, ppc, kernel)
    rho, v, eps = np.empty(n), np.empty(n), np.empty(n)
    mass, mom, etot = np.empty(n), np.empty(n), np.empty(n)
    aux = np.zeros((k.AUX_ROWS, n))
    up = init.velocity[cell].copy()
    k.deposit(x, m, up, h, scene.length, n, sph, mass, mom, KERNELS[kernel])
    if energy_carrier == "entropy":
        own = scene.particle_state(edges, _sub_edges(edges, ppc))
        p_own = (scene.gamma - 1.0) * own.density * own.specific_internal_energy
        qp = p_own ** (1.0 / scene.gamma) / own.density
        k.deposit(x, m, qp, h, scene.length, n, sph, mass, etot, KERNELS[kernel])
        # no shock at t = 0: an infinite detector threshold flags no cell
        entropy_kernels.grid_from_entropy(
            mass, mom, etot, np.zeros(n), vol_eff, area, scene.gamma, np.inf, 0, rho, v, eps, aux[k.A_OLD],
            aux[k.A_NEW], aux[k.PRESS], aux[k.RAW], aux[k.FLAGS],
        )  # fmt: skip
    else:
        qp = init.specific_internal_energy[cell] + (0.0 if internal else 0.5 * up**2)
        k.deposit(x, m, qp, h, scene.length, n, sph, mass, etot, KERNELS[kernel])
        k.grid_from_totals(mass, mom, etot, vol_eff, rho, v, eps, internal)
    return State(
        x, m, up, qp, np.empty(x.size, np.int64), *(np.zeros(x.size) for _ in range(4)), rho, v, eps, area, vol_eff,
        centres, h, scene.length, sph, aux, np.empty(BLOCK), np.zeros(2),
    )  # fmt: skip


class Resampler:
    """Conservative split/merge of the particles (:mod:`pictune.kernels.resample`) every ``every``
    steps, keeping the particles per cell in [ppc/2, 2 ppc] where the flow allows.

    Owns the particle arrays at a capacity of 2 ppc per cell plus one cell's worth (a cell above
    2 ppc is merged, one below ppc/2 split to less than ppc, so the count stays below that in all but
    transients; a split that would not fit is skipped), and hands the solver views of the particles
    in use.
    """

    def __init__(self, s: State, ppc: int, every: int, kernel: int, carrier: int, gamma: float):
        self.count = s.x.size
        self.capacity = 2 * ppc * (s.rho.size + 1)
        self.arrays = []
        for a in s.particles():
            full = np.zeros(self.capacity, a.dtype)
            full[: self.count] = a
            self.arrays.append(full)
        self.work = [np.empty(self.capacity) for _ in range(4)] + [np.empty(s.rho.size) for _ in range(3)]
        self.touched = np.zeros(s.rho.size, np.bool_)
        self.lo, self.hi = max(1, ppc // 2), 2 * ppc
        self.every, self.kernel, self.carrier, self.gamma = every, kernel, carrier, gamma
        self.splits = self.merges = 0

    def particles(self):
        """Views of the particles in use: x, m, up, qp, cell, frac, frac2, grad, push."""
        return tuple(a[: self.count] for a in self.arrays)

    def __call__(self, s: State) -> int:
        """Resample (particles sorted first) and update the grid state of ``s``; returns a code."""
        x, m, up, qp, cell, frac, frac2 = self.arrays[:7]
        c = self.count
        if not k.sort_particles(x[:c], m[:c], up[:c], qp[:c], 64 * c, cell[:c], frac[:c], frac2[:c]):
            return k.OK  # particles scrambled: the run is blowing up, order only matters for speed
        code, self.count, splits, merges = resample_kernels.resample(
            x, m, up, qp, c, s.h, s.length, s.sph, self.kernel, self.lo, self.hi, self.carrier, self.gamma,
            s.rho, s.v, s.eps, s.vol, s.aux[k.A_OLD], s.aux[k.A_NEW], *self.work, self.touched,
        )  # fmt: skip
        self.splits += splits
        self.merges += merges
        return code


def solve(scene: Scene, p: dict) -> dict:
    """Run the PIC method on ``scene`` with resolved parameters ``p``; returns the raw arrays of a
    result (see :func:`pictune.results.make_dataset`) and its verdict.

    Time step: ``timestep='fixed'`` takes steps of ``tau`` (the paper; a snapshot is the step nearest
    its time, recorded in ``time_actual``); ``'adaptive'`` takes tau = courant h / max(c + |v|) at
    every step and lands on each snapshot time exactly. With ``resampling='split_merge'`` the
    particles are resampled every ``resample_every`` steps (:class:`Resampler`)."""
    t_start = _time.perf_counter()
    h = p["h"]
    s = initial_state(scene, h, p["ppc"], p["jitter"], p["seed"], p["energy_carrier"], p["kernel"])
    # alpha: 0 for PIC (and XPIC), 1 for FLIP, flip_fraction for a blend (resolve() records the one in use)
    alpha, internal = p["flip_fraction"], p["energy_carrier"] == "internal"
    entropy = p["energy_carrier"] == "entropy"
    rho, v, eps, vol_eff, centres = s.rho, s.v, s.eps, s.vol, s.centres
    n = centres.size
    work = s.work(
        entropy,
        p["shock_threshold"] if entropy else np.inf,
        p["shock_width"] if entropy else 0,
        p["xpic_order"] if p["transfer"] == "xpic" else 1,
        p["drift_correction"] if entropy else 0.0,
        entropy and p["shock_detector"] == "jump",
    )
    resampler = None
    if p["resampling"] == "split_merge":
        carrier = CARRIERS[p["energy_carrier"]]
        resampler = Resampler(s, p["ppc"], p["resample_every"], KERNELS[p["kernel"]], carrier, scene.gamma)

    def state():
        """The arguments every kernel call shares: particles and grid first (then the scheme's options)."""
        particles = resampler.particles() if resampler else s.particles()
        return (*particles, rho, v, eps, s.area, vol_eff, h, scene.length)

    args = state()
    scheme = (
        scene.gamma,
        s.sph,
        p["gradient"] == "paper",
        alpha,
        internal,
        KERNELS[p["kernel"]],
        p["transfer"] == "apic",
    )

    snaps = np.asarray(scene.snapshots)
    out = {name: np.full((snaps.size, n), np.nan) for name in ("density", "velocity", "specific_internal_energy")}
    total_mass = np.full(snaps.size, np.nan)
    total_energy = np.full(snaps.size, np.nan)
    e0 = k.total_energy(rho, v, eps, vol_eff)
    chunk = max(1, _CHUNK_PARTICLE_STEPS // s.x.size)

    def advance(nstep):
        return k.advance(*args, p["tau"], *scheme, nstep, e0, p["energy_tol"], *work)

    def advance_to(t, target, limit):
        return k.advance_to(*args, t, target, p["courant"], *scheme, limit, e0, p["energy_tol"], *work)

    def record(j):
        out["density"][j], out["velocity"][j], out["specific_internal_energy"][j] = rho, v, eps
        # a sum, not np.dot: np.dot calls BLAS, whose threads (OpenBLAS: one a core unless
        # OMP_NUM_THREADS or OPENBLAS_NUM_THREADS says otherwise) then spin for a while and take the
        # cores from numba's threads (a multi-D run with 2 threads took 8.2 s instead of 5.4 s)
        total_mass[j] = float(np.sum(rho * vol_eff))
        total_energy[j] = e0 if snaps[j] == 0 else k.total_energy(rho, v, eps, vol_eff)

    def resample():
        nonlocal args
        code = resampler(s)
        args = state()  # the resampled particles' arrays
        return code

    code, steps, time_actual, fail_time = march(
        snaps, p, t_start, chunk, advance, advance_to, record, resampler.every if resampler else None, resample
    )
    verdict = st.verdict(code, fail_time)
    out["pressure"] = pressure(out["density"], out["specific_internal_energy"], scene.gamma)
    out["temperature"] = temperature(out["density"], out["pressure"])
    counts = np.zeros(n, np.int64)
    resample_kernels.cell_counts(args[0], h, n, counts)
    return dict(
        r=centres,
        fields=out,
        total_mass=total_mass,
        total_energy=total_energy,
        time_actual=time_actual,
        verdict=verdict,
        steps=steps,
        particles=int(s.x.size),
        particles_final=int(args[0].size),
        # fewest particles in a cell that holds mass at the end (the rarefied cavity's count)
        particles_per_cell_min=int(counts[rho > 0].min()) if (rho > 0).any() else 0,
        splits=resampler.splits if resampler else 0,
        merges=resampler.merges if resampler else 0,
        # the entropy carrier's shock switch: the internal energy it added, relative to the initial
        # total energy, and the cell-steps it flagged (0 for the other carriers)
        shock_heat=float(s.stats[0] / e0) if e0 else 0.0,
        shock_cell_steps=int(s.stats[1]),
        wall_seconds=_time.perf_counter() - t_start,
    )
