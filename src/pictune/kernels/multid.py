"""numba kernels of the particle-in-cell method on a grid of two or three dimensions: the
axisymmetric (r, z) grid and the 3-D Cartesian octant (driver: :mod:`pictune.multid`).

Grid
----
``n`` cells of width ``h`` along each of the ``D`` axes (D = 2 or 3) on [0, L]^D. Grid fields are
stored flat, in C order of the axes: (z, r) for the (r, z) grid (r fastest), (x, y, z) for the
octant (z fastest); axis d has stride ``strides[d]`` and cell c has index i_d = (c // s_d) % n on it.
Vectors (velocity) are (D, N) arrays whose row d is the component along axis d.

Each axis has a *measure* per cell, ``mu[d, i]``, and a *face factor* per face, ``phi[d, f]``:

- planar axis (z of (r, z), and x, y, z of the octant): mu = h, phi = 1;
- cylindrical axis (r of (r, z)): mu = pi (r_{i+1}^2 - r_i^2), phi = 2 pi r_f.

A cell's volume is the product of its axes' measures, and the face normal to axis d has the area
phi_d times the other axes' measures. The driver passes the *effective* measures (the mass that the
even particle layout of a uniform unit density deposits, axis by axis: Verboncoeur's correction,
exact for a uniform gas in every cell, the axis cells included; :func:`pictune.multid.effective_measures`),
and both stages use them, so the compatible gradient keeps energy to round-off as in 1-D.

Particles carry a mass, D coordinates, D velocity components and a specific energy (total or
internal: the energy carrier). Their kernel is the tensor product of the 1-D top-hat kernels of
width h (bilinear in 2-D, trilinear in 3-D; along r with the cylindrical area weighting, the
fraction of the annulus [a, b] below the face f being (f^2 - a^2) / (b^2 - a^2)), each clipped to
[0, L] and renormalised as in 1-D, so a particle's 2^D weights sum to one.

Boundaries: every boundary plane reflects (the axis r = 0, the mirror planes, the outer walls):
mirror ghosts for the pressure, zero face velocity, particles reflected.

Parallel loops: stage one's row loops, stage two's particle loop, the grid's conversion
(:func:`grid_from_totals`), the order check and the sort run over ``prange``; stage two, whose
particles share cells, sums each thread's particles into its own copy of the grid totals
(``acc[t]``) and then adds the copies (no races), and the sort gives each thread a chunk of the
particles and its own row of counts. Serial: the entropy carrier's grid (:func:`grid_from_entropy`,
its detector) and the adaptive step's signal speed. With one thread (the sweeps: one run per core)
the step calls copies of stage one, the order check and the sort compiled without parallel loops.
"""

import numpy as np
from numba import njit, prange, uint64

from . import multid_quadratic
from .codes import ENERGY_GROWTH, ESCAPED, NEGATIVE_ENERGY, NONFINITE, OK
from .multid_common import (  # the shared layout, reflection and blend
    A_NEW,
    A_OLD,
    AUX_ROWS,  # noqa: F401 (re-exported: the driver allocates ``aux`` by it)
    DRIFT_G,
    DRIFT_P,
    FLAGS,
    PRESS,
    RAW,
    _blend,
    _reflect,
    columns,
)
from .timestep import adaptive_tau, time_after

_PAR = {"cache": True, "error_model": "numpy", "parallel": True}
_FAST = {"cache": True, "error_model": "numpy"}
# Segment sums may be reassociated (vectorised): their round-off differs from a sequential sum's,
# the deposit's conservation does not (as pictune.kernels.transfer._SUMS).
_SUMS = {**_FAST, "fastmath": {"reassoc", "contract"}}


@njit(cache=True, inline="always")
def axis_weight(x, h, inv_h, length, n, cyl):
    """The 1-D top-hat kernel of width h centred on x along one axis: the index of its left cell
    and the fraction in that cell (the right cell, min(left + 1, n - 1), gets the rest; 1 when the
    clipped support lies in one cell). ``cyl``: the cylindrical area weighting of the r axis."""
    a = max(x - 0.5 * h, 0.0)
    b = min(x + 0.5 * h, length)
    left = min(np.int32(a * inv_h), np.int32(n - 1))  # 32 bits: the conversion vectorises (AVX2)
    face = (left + 1) * h
    if cyl:
        wl = (face - a) * (face + a) / ((b - a) * (b + a))
    else:
        wl = (face - a) / (b - a)
    return left, 1.0 if (left == n - 1) | (b <= face) else wl


@njit(**_PAR)
def stage_one(rho, u, eps, mu, phi, strides, n, h, tau, gamma, paper_gradient, internal, take, planes, kick=False):
    """:func:`_stage_one` with its cell loops in parallel (a run with more than one thread)."""
    return _stage_one(rho, u, eps, mu, phi, strides, n, h, tau, gamma, paper_gradient, internal, take, planes, kick)


@njit(**_FAST)
def stage_one_serial(rho, u, eps, mu, phi, strides, n, h, tau, gamma, paper_gradient, internal, take, planes,
                     kick=False):  # fmt: skip
    """:func:`_stage_one` compiled without parallel loops, for a run with one thread (the sweeps):
    numba's parallel loops run on one thread took 1.3 times as long (24 against 19 ns a cell on the
    (r, z) grid at n = 200, a /tmp script)."""
    return _stage_one(rho, u, eps, mu, phi, strides, n, h, tau, gamma, paper_gradient, internal, take, planes, kick)


@njit(**_FAST, inline="always")
def _stage_one(rho, u, eps, mu, phi, strides, n, h, tau, gamma, paper_gradient, internal, take, planes, kick):
    """Stage one on the grid: the explicit Eulerian scheme for the pressure forces and their work,
    axis by axis as in 1-D (:func:`pictune.kernels.pic.eulerian_stage`):

    u_d^{n+1} = u_d^n - tau (phi_{i+1} (P_{i+1} - P_i) + phi_i (P_i - P_{i-1})) / (2 mu_i rho)
    (``paper_gradient``: (P_{i+1} - P_{i-1}) / (2 h) instead), theta = (u^n + u^{n+1}) / 2, and
    eps^{n+1} = eps^n - tau P div(theta) / rho with div = sum_d (phi_{i+1} w_{i+1} - phi_i w_i) / mu_i,
    w the face velocity (theta_{i-1} + theta_i) / 2 along d, zero on the boundary planes; mirror
    ghosts P_{-1} = P_0, P_n = P_{n-1}. Empty (vacuum) cells keep u = 0 and eps = 0.

    Writes the rows of ``take`` (:func:`columns`): u^{n+1}, theta, the carried energy after and before
    (q = eps + |u|^2 / 2, or eps with ``internal``) and u^n. With ``kick`` (the entropy carrier:
    particles move with the new velocity, kick then drift) the THETA columns hold u^{n+1}.

    Row by row (the cells that differ in the last, fastest axis only), and in a row axis by axis,
    on contiguous planes of the pressure, the new and the time-centred velocity and the divergence
    (the rows of ``planes``, (2 + 2 D, N) work allocated once a run: allocated per call, planes
    above glibc's 32 MB mmap threshold were mapped and their pages faulted in at every step, about
    47,000 faults a step at 4 million cells), so that the loops over a row vectorise: along the last axis the first
    and last cells are peeled off, across it the row's index on the axis is one number and the
    mirror ghost is an offset of 0. The take's rows are written at the end, a cell's columns
    together. Before, the same sums read the pressure and theta from the take's columns (a stride
    of a take row apart) with the boundary tests in every cell: 14.2 against 11.3 ns a cell now, on
    the (r, z) grid at n = 200 with one thread (a /tmp script timing both in one process, which
    also found the takes of both the same bit for bit in both geometries, with either gradient and
    carrier; ``tests/test_multid.py`` checks them against the scheme in numpy). At that size the
    stage is bound by the traffic of its planes and the take (about 160 bytes a cell, read or
    written more than once) from the third-level cache. Four parallel loops (the pressure, the
    velocities, the energy, the take), each one synchronisation of the threads.

    Returns OK, NEGATIVE_ENERGY or NONFINITE.
    """
    cells = rho.shape[0]
    dims = u.shape[0]
    rows = cells // n
    U_NEW, THETA, Q_NEW, U_OLD, Q_OLD, SHADOW, _ = columns(dims)
    g1 = gamma - 1.0
    inv_2h = 1.0 / (2.0 * h)
    press = planes[0]
    div = planes[1]
    un = planes[2 : 2 + dims]
    th = planes[2 + dims : 2 + 2 * dims]
    for c in prange(cells):
        press[c] = g1 * rho[c] * eps[c]
    for row in prange(rows):
        i0, i1 = _row_indices(row, n, dims)
        base = np.int64(row) * n  # prange's index may be unsigned (see _row_indices)
        for d in range(dims):
            if d == dims - 1:
                _velocities_along(press, rho, u[d], un[d], th[d], phi[d], mu[d], base, n, tau, inv_2h,
                                  paper_gradient, kick)  # fmt: skip
            else:
                i = i0 if d == 0 else i1
                s = strides[d]
                _velocities_across(press, rho, u[d], un[d], th[d], phi[d, i], phi[d, i + 1], mu[d, i], base, n,
                                   s if i > 0 else 0, s if i < n - 1 else 0, tau, inv_2h, paper_gradient,
                                   kick)  # fmt: skip
    negative = 0
    nonfinite = 0
    for row in prange(rows):
        i0, i1 = _row_indices(row, n, dims)
        base = np.int64(row) * n  # prange's index may be unsigned (see _row_indices)
        for j in range(n):
            div[base + j] = 0.0  # the divergence's sum over the axes
        for d in range(dims):
            if d == dims - 1:
                _divergence_along(th[d], phi[d], mu[d], div, base, n)
            else:
                i = i0 if d == 0 else i1
                s = strides[d]
                _divergence_across(th[d], phi[d, i], phi[d, i + 1], mu[d, i], div, base, n, s if i > 0 else 0,
                                   s if i < n - 1 else 0)  # fmt: skip
        for j in range(n):
            c = base + j
            k_old = 0.0
            k_new = 0.0
            for d in range(dims):
                k_old += u[d, c] * u[d, c]
                k_new += un[d, c] * un[d, c]
            e = eps[c] * (1.0 - tau * g1 * div[c])
            e = e if rho[c] > 0.0 else 0.0
            finite = np.isfinite(e) & np.isfinite(k_new)
            nonfinite += 0 if finite else 1
            negative += 1 if finite & (e < 0.0) else 0
            div[c] = e if internal else e + 0.5 * k_new  # the carried energy after the stage
            press[c] = eps[c] if internal else eps[c] + 0.5 * k_old  # and before it
    for c in prange(cells):
        for d in range(dims):
            take[c, U_NEW + d] = un[d, c]
            take[c, THETA + d] = th[d, c]
            take[c, U_OLD + d] = u[d, c]
        take[c, Q_NEW] = div[c]
        take[c, Q_OLD] = press[c]
    if nonfinite:
        return NONFINITE
    return NEGATIVE_ENERGY if negative else OK


@njit(cache=True, error_model="numpy", inline="always")
def _new_velocity(pm, pc, pp, phl, phr, mui, inv_2h, rho_c, ud, tau, paper_gradient, kick):
    """Stage one's new and time-centred velocity along one axis in a cell, from the pressures of its
    neighbours (pm, pp; the mirror ghost is the cell's own) and its own (pc), the axis's face
    factors and measure (an empty, vacuum cell keeps u = 0)."""
    if paper_gradient:
        grad = (pp - pm) * inv_2h
    else:
        grad = (phr * (pp - pc) + phl * (pc - pm)) / (2.0 * mui)
    vn = ud - tau * grad / rho_c
    full = rho_c > 0.0
    return (vn if full else 0.0), ((vn if kick else 0.5 * (ud + vn)) if full else 0.0)


@njit(**_FAST, inline="always")
def _velocities_along(press, rho, ud, un, th, ph, mud, base, n, tau, inv_2h, paper_gradient, kick):
    """:func:`_new_velocity` along the last axis for the cells base to base + n - 1 of one row (the
    first and last peeled off, the interior a loop without branches)."""
    c = base
    pc = press[c]
    un[c], th[c] = _new_velocity(pc, pc, press[c + 1] if n > 1 else pc, ph[0], ph[1], mud[0], inv_2h, rho[c], ud[c],
                                 tau, paper_gradient, kick)  # fmt: skip
    for j in range(uint64(1), uint64(n - 1)):
        c = uint64(base) + j
        un[c], th[c] = _new_velocity(press[c - uint64(1)], press[c], press[c + uint64(1)], ph[j], ph[j + uint64(1)],
                                     mud[j], inv_2h, rho[c], ud[c], tau, paper_gradient, kick)  # fmt: skip
    if n > 1:
        c = base + n - 1
        pc = press[c]
        un[c], th[c] = _new_velocity(press[c - 1], pc, pc, ph[n - 1], ph[n], mud[n - 1], inv_2h, rho[c], ud[c], tau,
                                     paper_gradient, kick)  # fmt: skip


@njit(**_FAST, inline="always")
def _velocities_across(press, rho, ud, un, th, phl, phr, mui, base, n, om, op, tau, inv_2h, paper_gradient, kick):
    """:func:`_new_velocity` along an axis across the row (the row's index on it one number, so its
    face factors and measure are too) for the cells base to base + n - 1: the neighbours at
    offsets -om and +op (0 on a boundary plane: the mirror ghost)."""
    for j in range(uint64(n)):
        c = uint64(base) + j
        un[c], th[c] = _new_velocity(press[c - uint64(om)], press[c], press[c + uint64(op)], phl, phr, mui, inv_2h,
                                     rho[c], ud[c], tau, paper_gradient, kick)  # fmt: skip


@njit(**_FAST, inline="always")
def _divergence_along(th, ph, mud, div, base, n):
    """The last axis's term of the divergence of theta in the cells base to base + n - 1 (face
    velocity zero on the boundary planes), added to ``div``."""
    c = base
    wr = 0.5 * (th[c] + th[c + 1]) if n > 1 else 0.0
    div[c] += (ph[1] * wr - ph[0] * 0.0) / mud[0]
    for j in range(uint64(1), uint64(n - 1)):
        c = uint64(base) + j
        wl = 0.5 * (th[c - uint64(1)] + th[c])
        wr = 0.5 * (th[c] + th[c + uint64(1)])
        div[c] += (ph[j + uint64(1)] * wr - ph[j] * wl) / mud[j]
    if n > 1:
        c = base + n - 1
        wl = 0.5 * (th[c - 1] + th[c])
        div[c] += (ph[n] * 0.0 - ph[n - 1] * wl) / mud[n - 1]


@njit(**_FAST, inline="always")
def _divergence_across(th, phl, phr, mui, div, base, n, om, op):
    """An axis's term across the row (as :func:`_velocities_across`; the face velocity zero on a
    boundary plane, where the offset is 0)."""
    for j in range(uint64(n)):
        c = uint64(base) + j
        wl = 0.5 * (th[c - uint64(om)] + th[c]) if om > 0 else 0.0
        wr = 0.5 * (th[c] + th[c + uint64(op)]) if op > 0 else 0.0
        div[c] += (phr * wr - phl * wl) / mui


@njit(**_FAST, inline="always")
def _row_indices(row, n, dims):
    """The indices on the leading axes of the cells of grid row ``row`` (the cells that differ in
    the last, fastest axis only): (row, 0) in 2-D, (row // n, row % n) in 3-D: one integer division
    a row, where a cell's indices from its flat index took two an axis."""
    r = np.int64(row)  # prange's index may be unsigned; mixed with the signed n its quotient is a float
    return (r // n, r % n) if dims == 3 else (r, np.int64(0))


@njit(**_PAR)
def stage_two_rz(xs, m, us, qp, keys, take, alpha, entropy, n, h, length, tau, cyl, acc, cells, fracs, aux, drift,
                 rho):  # fmt: skip
    """Stage two on the (r, z) grid (axes (z, r); ``cyl``: the r axis's area weighting), one pass
    over the particles: each takes its velocity and carried energy from the grid at its kernel's
    four cells (PIC: the new values; a blend with FLIP fraction alpha: alpha (own + new - old) +
    (1 - alpha) new), moves by tau times theta there (as in 1-D), reflected at the axis and at every
    plane, and deposits its mass, momentum and carried energy at its new position into its thread's
    totals ``acc[t]`` ((threads, N, 3 + D): mass, momentum, carried energy, shadow energy).

    With ``entropy`` (the entropy carrier) a particle keeps its A plus I[dA] (the Q_NEW column holds
    the grid's shock increment dA = a_new - a_old, exactly 0 outside flagged cells, so A is kept bit
    for bit there) and also deposits m I[|u^{n+1}|^2 / 2] (the SHADOW column: :func:`grid_from_entropy`).

    ``cells`` ((2, np) int32) and ``fracs`` ((2, np)): each particle's kernel's left cell and
    fraction along z and r at its position (:func:`weigh_rz`), read for the take and written for
    the new positions.

    Returns the count of particles that left the domain even after reflection.
    """
    threads = acc.shape[0]
    count = m.shape[0]
    escaped = 0
    for t in prange(threads):
        escaped += _rz_chunk(xs, m, us, qp, keys, take, alpha, entropy, n, h, length, tau, cyl, acc[t],
                             count * t // threads, count * (t + 1) // threads, cells, fracs, aux, drift,
                             rho)  # fmt: skip
    return escaped


@njit(**_FAST)
def weigh_rz(xs, h, length, n, cyl, cells, fracs):
    """Every particle's kernel's left cell and fraction along z and r (:func:`axis_weight`) at its
    position, into ``cells`` and ``fracs`` ((2, np)): at the start, and after a sort."""
    count = xs.shape[1]
    _weigh(xs[0], 0, count, h, length, n, False, cells[0], fracs[0])
    _weigh(xs[1], 0, count, h, length, n, cyl, cells[1], fracs[1])


# Particles per block of stage two's passes on the (r, z) grid: a block's positions, velocities,
# weights and moving velocities (about 100 bytes a particle) stay in the first-level cache from one
# pass to the next, as in 1-D (:data:`pictune.kernels.transfer.BLOCK`).
BLOCK = 512


@njit(**_FAST)
def _weigh(x, lo, hi, h, length, n, cyl, k, f):
    """The kernel's left cell and fraction along one axis (:func:`axis_weight`) of particles lo to
    hi - 1 at their coordinates ``x`` into the block arrays ``k`` and ``f`` (particle p at p - lo):
    a loop the compiler vectorises."""
    inv_h = 1.0 / h
    o = uint64(lo)  # unsigned offsets: a signed p - lo is an index numba checks for wraparound
    for p in range(o, uint64(hi)):
        k[p - o], f[p - o] = axis_weight(x[p], h, inv_h, length, n, cyl)


@njit(**_FAST)
def _move(x, push, lo, hi, tau, length):
    """Move the coordinates ``x`` of particles lo to hi - 1 by tau push (particle p's at push[p - lo]),
    reflected (:func:`_reflect`); returns the count of escapes."""
    escaped = 0
    o = uint64(lo)
    for p in range(o, uint64(hi)):
        xn, e = _reflect(x[p], push[p - o], tau, length)
        x[p] = xn
        escaped += e
    return escaped


@njit(**_FAST, inline="always")
def _bilinear(f0, f1):
    """A particle's (r, z) kernel weights from its left cells' fractions f0 (z) and f1 (r): 1 - f0,
    1 - f1 and the weights of its four cells (left cells k0, k1; c0..c3 as in :func:`_take_rz`)."""
    g0 = 1.0 - f0
    g1 = 1.0 - f1
    return g0, g1, f0 * f1, f0 * g1, g0 * f1, g0 * g1


@njit(**_FAST)
def _take_rz(us, qp, take, lo, hi, k0s, f0s, k1s, f1s, pz, pr, es, alpha, entropy, n):
    """The transfer of particles lo to hi - 1 on the (r, z) grid at their kernels (left cells ``k0s``,
    ``k1s`` and fractions along z and r, block arrays): velocity and carried energy (PIC: the new
    values; a blend with FLIP fraction alpha: alpha (own + new - old) + (1 - alpha) new; the entropy
    carrier: its A plus the shock increment, and the shadow energy into ``es``), and the moving
    velocity theta into ``pz``, ``pr``. Consecutive particles whose kernels cover the same four cells
    (a run: the particles are kept sorted by their kernel's first cell, :func:`sort_particles`) share
    those cells' grid values, read once into registers (correct in any order)."""
    U_NEW, THETA, Q_NEW, U_OLD, Q_OLD, SHADOW, _ = columns(2)
    g = take
    beta = 1.0 - alpha
    flip = alpha != 0.0
    last = -1
    sh0 = sh1 = sh2 = sh3 = 0.0
    vz0 = vz1 = vz2 = vz3 = vr0 = vr1 = vr2 = vr3 = tz0 = tz1 = tz2 = tz3 = tr0 = tr1 = tr2 = tr3 = 0.0
    qn0 = qn1 = qn2 = qn3 = oz0 = oz1 = oz2 = oz3 = or0 = or1 = or2 = or3 = oq0 = oq1 = oq2 = oq3 = 0.0
    o = uint64(lo)
    for p in range(o, uint64(hi)):
        b = p - o
        k0 = k0s[b]
        k1 = k1s[b]
        key = k0 * n + k1
        if key != last:
            j0 = min(k0 + 1, n - 1)
            j1 = min(k1 + 1, n - 1)
            c0, c1, c2, c3 = key, k0 * n + j1, j0 * n + k1, j0 * n + j1
            vz0, vz1, vz2, vz3 = g[c0, U_NEW], g[c1, U_NEW], g[c2, U_NEW], g[c3, U_NEW]
            vr0, vr1, vr2, vr3 = g[c0, U_NEW + 1], g[c1, U_NEW + 1], g[c2, U_NEW + 1], g[c3, U_NEW + 1]
            tz0, tz1, tz2, tz3 = g[c0, THETA], g[c1, THETA], g[c2, THETA], g[c3, THETA]
            tr0, tr1, tr2, tr3 = g[c0, THETA + 1], g[c1, THETA + 1], g[c2, THETA + 1], g[c3, THETA + 1]
            qn0, qn1, qn2, qn3 = g[c0, Q_NEW], g[c1, Q_NEW], g[c2, Q_NEW], g[c3, Q_NEW]
            if flip:
                oz0, oz1, oz2, oz3 = g[c0, U_OLD], g[c1, U_OLD], g[c2, U_OLD], g[c3, U_OLD]
                or0, or1, or2, or3 = g[c0, U_OLD + 1], g[c1, U_OLD + 1], g[c2, U_OLD + 1], g[c3, U_OLD + 1]
                oq0, oq1, oq2, oq3 = g[c0, Q_OLD], g[c1, Q_OLD], g[c2, Q_OLD], g[c3, Q_OLD]
            if entropy:
                sh0, sh1, sh2, sh3 = g[c0, SHADOW], g[c1, SHADOW], g[c2, SHADOW], g[c3, SHADOW]
            last = key
        f0 = f0s[b]
        f1 = f1s[b]
        g0, g1, w0, w1, w2, w3 = _bilinear(f0, f1)
        vz = w0 * vz0 + w1 * vz1 + w2 * vz2 + w3 * vz3
        vr = w0 * vr0 + w1 * vr1 + w2 * vr2 + w3 * vr3
        q = w0 * qn0 + w1 * qn1 + w2 * qn2 + w3 * qn3
        if flip:
            vz = alpha * (us[0, p] + vz - (w0 * oz0 + w1 * oz1 + w2 * oz2 + w3 * oz3)) + beta * vz
            vr = alpha * (us[1, p] + vr - (w0 * or0 + w1 * or1 + w2 * or2 + w3 * or3)) + beta * vr
        if entropy:
            q = qp[p] + q
            es[b] = w0 * sh0 + w1 * sh1 + w2 * sh2 + w3 * sh3
        elif flip:
            q = alpha * (qp[p] + q - (w0 * oq0 + w1 * oq1 + w2 * oq2 + w3 * oq3)) + beta * q
        us[0, p] = vz
        us[1, p] = vr
        qp[p] = q
        pz[b] = w0 * tz0 + w1 * tz1 + w2 * tz2 + w3 * tz3
        pr[b] = w0 * tr0 + w1 * tr1 + w2 * tr2 + w3 * tr3


@njit(**_FAST)
def _drift_rz(aux, rho, lo, hi, k0s, f0s, k1s, f1s, pz, pr, n, h, tau, drift):
    """The drift correction of particles lo to hi - 1 on the (r, z) grid (as in 1-D,
    :func:`pictune.kernels.entropy._block2`): along z and along r, the moving velocity less
    ``drift`` tau (G_p - I[G]) / I[rho], G_p the gradient at the particle of the bilinear
    interpolant of the cells' pressure at t^n, (P_right - P_left) / h along the axis averaged with
    the other axis's weights, and I[G], I[rho] the kernel's interpolation of the cells' central
    differences (:func:`drift_fields`) and of the densities ``rho`` at t^n. Along an axis it is not applied where the
    kernel reaches the last plane (the wall's clipped weights), as in 1-D; momentum, mass and the
    particles' A are untouched."""
    last = -1
    p0 = p1 = p2 = p3 = r0 = r1 = r2 = r3 = gz0 = gz1 = gz2 = gz3 = gr0 = gr1 = gr2 = gr3 = 0.0
    on_z = on_r = False
    press, dens, grad_z, grad_r = aux[DRIFT_P], rho, aux[DRIFT_G], aux[DRIFT_G + 1]
    c = drift * tau
    inv_h = 1.0 / h
    for b in range(hi - lo):
        k0 = k0s[b]
        k1 = k1s[b]
        key = k0 * n + k1
        if key != last:
            on_z = k0 + 1 < n
            on_r = k1 + 1 < n
            j0 = min(k0 + 1, n - 1)
            j1 = min(k1 + 1, n - 1)
            c0, c1, c2, c3 = key, k0 * n + j1, j0 * n + k1, j0 * n + j1
            p0, p1, p2, p3 = press[c0], press[c1], press[c2], press[c3]
            r0, r1, r2, r3 = dens[c0], dens[c1], dens[c2], dens[c3]
            gz0, gz1, gz2, gz3 = grad_z[c0], grad_z[c1], grad_z[c2], grad_z[c3]
            gr0, gr1, gr2, gr3 = grad_r[c0], grad_r[c1], grad_r[c2], grad_r[c3]
            last = key
        f0 = f0s[b]
        f1 = f1s[b]
        g0, g1, w0, w1, w2, w3 = _bilinear(f0, f1)
        rp = w0 * r0 + w1 * r1 + w2 * r2 + w3 * r3
        if rp > 0.0:
            if on_z:
                gp = (f1 * (p2 - p0) + g1 * (p3 - p1)) * inv_h
                pz[b] -= c * (gp - (w0 * gz0 + w1 * gz1 + w2 * gz2 + w3 * gz3)) / rp
            if on_r:
                gp = (f0 * (p1 - p0) + g0 * (p3 - p2)) * inv_h
                pr[b] -= c * (gp - (w0 * gr0 + w1 * gr1 + w2 * gr2 + w3 * gr3)) / rp


@njit(**_SUMS)
def _sums_rz(m, u0, u1, qp, f0s, f1s, lo, hi, off):
    """The deposit of one segment (particles lo to hi - 1 whose kernels cover the same four cells;
    block arrays at p - off): mass, both momenta and carried energy of each cell, sixteen scalar
    sums, so that the loop vectorises."""
    m0 = m1 = m2 = m3 = pz0 = pz1 = pz2 = pz3 = pr0 = pr1 = pr2 = pr3 = e0 = e1 = e2 = e3 = 0.0
    for p in range(uint64(lo), uint64(hi)):
        b = p - uint64(off)
        mp = m[p]
        a0 = mp * f0s[b]
        b0 = mp - a0
        f1 = f1s[b]
        x0 = a0 * f1
        x1 = a0 - x0
        x2 = b0 * f1
        x3 = b0 - x2
        vz = u0[p]
        vr = u1[p]
        q = qp[p]
        m0 += x0
        m1 += x1
        m2 += x2
        m3 += x3
        pz0 += x0 * vz
        pz1 += x1 * vz
        pz2 += x2 * vz
        pz3 += x3 * vz
        pr0 += x0 * vr
        pr1 += x1 * vr
        pr2 += x2 * vr
        pr3 += x3 * vr
        e0 += x0 * q
        e1 += x1 * q
        e2 += x2 * q
        e3 += x3 * q
    return m0, m1, m2, m3, pz0, pz1, pz2, pz3, pr0, pr1, pr2, pr3, e0, e1, e2, e3


@njit(**_SUMS)
def _shadow_sums_rz(m, f0s, f1s, es, lo, hi, off):
    """:func:`_sums_rz`'s shadow energy (the entropy carrier's) of each of the four cells."""
    s0 = s1 = s2 = s3 = 0.0
    for p in range(uint64(lo), uint64(hi)):
        b = p - uint64(off)
        a0 = m[p] * f0s[b]
        b0 = m[p] - a0
        x0 = a0 * f1s[b]
        x2 = b0 * f1s[b]
        e = es[b]
        s0 += x0 * e
        s1 += (a0 - x0) * e
        s2 += x2 * e
        s3 += (b0 - x2) * e
    return s0, s1, s2, s3


@njit(**_FAST)
def _deposit_segments_rz(m, us, qp, keys, a, lo, hi, k0s, f0s, k1s, f1s, es, entropy, n):
    """The deposit of a block's particles lo to hi - 1 (kernels at their new positions in the block
    arrays) segment by segment of particles whose kernels cover the same four cells
    (:func:`_sums_rz`), their keys into ``keys``."""
    o = uint64(lo)
    for j in range(o, uint64(hi)):
        keys[j] = k0s[j - o] * n + k1s[j - o]
    u0 = us[0]
    u1 = us[1]
    p = lo
    while p < hi:
        key = keys[p]
        q = p + 1
        while q < hi and keys[q] == key:
            q += 1
        k0 = k0s[p - lo]
        k1 = k1s[p - lo]
        s = _sums_rz(m, u0, u1, qp, f0s, f1s, p, q, lo)
        _flush2(a, k0, k1, n, s[0], s[1], s[2], s[3], s[4], s[5], s[6], s[7], s[8], s[9], s[10], s[11], s[12],
                s[13], s[14], s[15])  # fmt: skip
        if entropy:
            t = _shadow_sums_rz(m, f0s, f1s, es, p, q, lo)
            _flush_shadow(a, k0, k1, n, 4, t[0], t[1], t[2], t[3])
        p = q


# Mean particles per cell from which the (r, z) deposit sums segment by segment (vectorised): a
# /tmp script timing both ways of stage two at 160,000 particles in one process, 28.5 against 29.3
# ns a particle at ppc 4 (by runs faster), 26.1 against 23.8 at ppc 9, 24.0 against 21.0 at 16,
# 23.4 against 20.4 at 36 (by segments faster).
SEGMENT_MIN_PPC_RZ = 8


@njit(**_FAST)
def _rz_chunk(xs, m, us, qp, keys, take, alpha, entropy, n, h, length, tau, cyl, a, lo, hi, cells, fracs, aux,
              drift, rho):  # fmt: skip
    """:func:`stage_two_rz` for particles lo to hi - 1, deposited into ``a`` (one thread's totals,
    zeroed first), each particle's new kernel's first cell into ``keys``; returns their count of
    escapes. (The body of a parallel loop in a function of its own: numba's parallel analysis of the
    loop then sees one call.)

    Block by block (:data:`BLOCK`) as in 1-D (:mod:`pictune.kernels.transfer`): take at the
    particles' kernels (``cells``, ``fracs``, kept from the step before: weighing them again took 3
    of 19 ns a particle at n = 100, ppc 16), move, weigh at the new positions, and deposit, the
    move and the weighing vectorised loops over contiguous arrays. The deposit sums a run
    of particles that share a kernel's four cells in registers and adds them to the grid when the
    run ends, or with many particles per cell (:data:`SEGMENT_MIN_PPC_RZ`) segment by segment in
    vectorised sums (:func:`_deposit_segments_rz`). One loop doing all of it per particle, before
    the segments, took 1.75 times as long (46-50 against 26-29 ns a particle at 160,000 particles,
    n = 200 ppc 4 and n = 100 ppc 16, a /tmp script timing both in one process; the same results bit
    for bit).
    """
    pz = np.empty(BLOCK)
    pr = np.empty(BLOCK)
    es = np.zeros(BLOCK)
    a[:] = 0.0
    segments = m.shape[0] >= SEGMENT_MIN_PPC_RZ * a.shape[0]
    escaped = 0
    dlast = -1
    dk0 = dk1 = 0
    s0 = s1 = s2 = s3 = 0.0
    m0 = m1 = m2 = m3 = pz0 = pz1 = pz2 = pz3 = pr0 = pr1 = pr2 = pr3 = e0 = e1 = e2 = e3 = 0.0
    for blo in range(lo, hi, BLOCK):
        bhi = min(blo + BLOCK, hi)
        k0s = cells[0, blo:bhi]
        k1s = cells[1, blo:bhi]
        f0s = fracs[0, blo:bhi]
        f1s = fracs[1, blo:bhi]
        _take_rz(us, qp, take, blo, bhi, k0s, f0s, k1s, f1s, pz, pr, es, alpha, entropy, n)
        if drift > 0.0:
            _drift_rz(aux, rho, blo, bhi, k0s, f0s, k1s, f1s, pz, pr, n, h, tau, drift)
        escaped += _move(xs[0], pz, blo, bhi, tau, length)
        escaped += _move(xs[1], pr, blo, bhi, tau, length)
        _weigh(xs[0], blo, bhi, h, length, n, False, k0s, f0s)
        _weigh(xs[1], blo, bhi, h, length, n, cyl, k1s, f1s)
        if segments:
            _deposit_segments_rz(m, us, qp, keys, a, blo, bhi, k0s, f0s, k1s, f1s, es, entropy, n)
            continue
        bo = uint64(blo)
        for p in range(bo, uint64(bhi)):
            b = p - bo
            k0 = k0s[b]
            k1 = k1s[b]
            key = k0 * n + k1
            keys[p] = key
            if key != dlast:
                if dlast >= 0:
                    _flush2(a, dk0, dk1, n, m0, m1, m2, m3, pz0, pz1, pz2, pz3, pr0, pr1, pr2, pr3, e0, e1, e2, e3)
                    if entropy:
                        _flush_shadow(a, dk0, dk1, n, 4, s0, s1, s2, s3)
                m0 = m1 = m2 = m3 = pz0 = pz1 = pz2 = pz3 = pr0 = pr1 = pr2 = pr3 = e0 = e1 = e2 = e3 = 0.0
                s0 = s1 = s2 = s3 = 0.0
                dlast = key
                dk0 = k0
                dk1 = k1
            vz = us[0, p]
            vr = us[1, p]
            q = qp[p]
            mp = m[p]
            a0 = mp * f0s[b]
            b0 = mp - a0
            f1 = f1s[b]
            x0 = a0 * f1
            x1 = a0 - x0
            x2 = b0 * f1
            x3 = b0 - x2
            m0 += x0
            m1 += x1
            m2 += x2
            m3 += x3
            pz0 += x0 * vz
            pz1 += x1 * vz
            pz2 += x2 * vz
            pz3 += x3 * vz
            pr0 += x0 * vr
            pr1 += x1 * vr
            pr2 += x2 * vr
            pr3 += x3 * vr
            e0 += x0 * q
            e1 += x1 * q
            e2 += x2 * q
            e3 += x3 * q
            if entropy:
                sb = es[b]
                s0 += x0 * sb
                s1 += x1 * sb
                s2 += x2 * sb
                s3 += x3 * sb
    if dlast >= 0:
        _flush2(a, dk0, dk1, n, m0, m1, m2, m3, pz0, pz1, pz2, pz3, pr0, pr1, pr2, pr3, e0, e1, e2, e3)
        if entropy:
            _flush_shadow(a, dk0, dk1, n, 4, s0, s1, s2, s3)
    return escaped


@njit(**_FAST, inline="always")
def _flush_shadow(a, k0, k1, n, col, s0, s1, s2, s3):
    """Add a run's shadow-energy sums to column ``col`` of its kernel's four cells (left cells k0
    along z, k1 along r)."""
    j0 = min(k0 + 1, n - 1)
    j1 = min(k1 + 1, n - 1)
    a[k0 * n + k1, col] += s0
    a[k0 * n + j1, col] += s1
    a[j0 * n + k1, col] += s2
    a[j0 * n + j1, col] += s3


@njit(**_FAST, inline="always")
def _flush2(a, k0, k1, n, m0, m1, m2, m3, pz0, pz1, pz2, pz3, pr0, pr1, pr2, pr3, e0, e1, e2, e3):
    """Add a run's deposit sums to the four cells of its kernel (left cells k0 along z, k1 along r)."""
    j0 = min(k0 + 1, n - 1)
    j1 = min(k1 + 1, n - 1)
    _scatter2(a, k0 * n + k1, m0, pz0, pr0, e0)
    _scatter2(a, k0 * n + j1, m1, pz1, pr1, e1)
    _scatter2(a, j0 * n + k1, m2, pz2, pr2, e2)
    _scatter2(a, j0 * n + j1, m3, pz3, pr3, e3)


# The particles are sorted again when more than this fraction of them lie below the particle
# before them (descents of ``keys``). Stage two is right in any order; the order is its speed (the
# runs of particles that share a kernel's cells, :func:`_take_rz`). A counting sort costs about as
# much as a step's stage two (15 ns a particle at 640,000 particles, n = 200, ppc 16), and a step
# there puts some 2,300 particles (0.35%) out of order: sorted at every step the run at n = 200,
# ppc 16 spent two thirds of its time in the sort (insertion sort: 48 ns a particle, each
# particle that crosses a cell along z moved past a row of particles); at 1/32 it sorts every
# ninth step or so.
SORT_DESCENTS = 1.0 / 32.0


@njit(**_FAST)
def descents(keys):
    """How many particles lie below the particle before them in ``keys``."""
    return _descents(keys)


@njit(**_PAR)
def descents_parallel(keys):
    """:func:`descents` with its loop in parallel (a run with more than one thread)."""
    return _descents(keys)


@njit(**_FAST, inline="always")
def _descents(keys):
    down = 0
    for p in prange(1, keys.shape[0]):
        down += 1 if keys[p] < keys[p - 1] else 0
    return down


@njit(**_FAST)
def sort_particles(xs, m, us, qp, keys, spare, counts):
    """Order the particles by ``keys`` (their kernel's first cell, written by stage two), stably,
    by a counting sort: each of ``counts.shape[0]`` chunks of the particles (in order) counts its
    particles of each key (``counts``, (chunks, N + 1) int64 work), every chunk's particles of a key
    go after those of the chunks before it, the particles are copied in that order into ``spare``
    ((2 + 2D, np) work: mass, energy, positions, velocities) and back, and the keys are written out
    from the counts. O(np + N) whatever the disorder; the chunks are the threads of
    :func:`sort_particles_parallel`, and the order is the same whatever their number."""
    _sort(xs, m, us, qp, keys, spare, counts)


@njit(**_PAR)
def sort_particles_parallel(xs, m, us, qp, keys, spare, counts):
    """:func:`sort_particles` with its chunks, its copies and its keys in parallel loops."""
    _sort(xs, m, us, qp, keys, spare, counts)


@njit(**_FAST, inline="always")
def _sort(xs, m, us, qp, keys, spare, counts):
    count = m.shape[0]
    dims = xs.shape[0]
    chunks = counts.shape[0]
    cells = counts.shape[1] - 1
    for t in prange(chunks):
        c = counts[t]
        c[:] = 0
        for p in range(count * t // chunks, count * (t + 1) // chunks):
            c[keys[p]] += 1
    start = 0  # each chunk's first place for each key: key by key, chunk by chunk
    for k in range(cells):
        for t in range(chunks):
            here = counts[t, k]
            counts[t, k] = start
            start += here
    for t in prange(chunks):
        c = counts[t]
        for p in range(count * t // chunks, count * (t + 1) // chunks):
            key = keys[p]
            j = c[key]
            c[key] = j + 1
            spare[0, j] = m[p]
            spare[1, j] = qp[p]
            for d in range(dims):
                spare[2 + d, j] = xs[d, p]
                spare[2 + dims + d, j] = us[d, p]
    for p in prange(count):
        m[p] = spare[0, p]
        qp[p] = spare[1, p]
        for d in range(dims):
            xs[d, p] = spare[2 + d, p]
            us[d, p] = spare[2 + dims + d, p]
    last = counts[chunks - 1]  # now the end of each key's particles
    for k in prange(cells):
        lo = last[k - 1] if k > 0 else 0
        for p in range(lo, last[k]):
            keys[p] = k


@njit(**_FAST, inline="always")
def _scatter2(a, c, mass, mom0, mom1, energy):
    """Add sums of mass, momentum and carried energy to cell c of the totals ``a``."""
    a[c, 0] += mass
    a[c, 1] += mom0
    a[c, 2] += mom1
    a[c, 3] += energy


@njit(**_FAST, inline="always")
def _scatter3(a, c, mass, mom0, mom1, mom2, energy):
    """Add sums of mass, momentum and carried energy to cell c of the totals ``a`` (octant)."""
    a[c, 0] += mass
    a[c, 1] += mom0
    a[c, 2] += mom1
    a[c, 3] += mom2
    a[c, 4] += energy


@njit(**_FAST, inline="always")
def _gather8(g, col, c, w):
    """The weighted sum of column ``col`` of ``g`` over the eight cells ``c`` with weights ``w``."""
    return (w[0] * g[c[0], col] + w[1] * g[c[1], col] + w[2] * g[c[2], col] + w[3] * g[c[3], col]
            + w[4] * g[c[4], col] + w[5] * g[c[5], col] + w[6] * g[c[6], col] + w[7] * g[c[7], col])  # fmt: skip


@njit(**_FAST, inline="always")
def _corners3(x, y, z, h, inv_h, length, n):
    """The trilinear kernel's eight cells and weights at (x, y, z), corner bits (x, y, z) = (4, 2, 1)."""
    kx, fx = axis_weight(x, h, inv_h, length, n, False)
    ky, fy = axis_weight(y, h, inv_h, length, n, False)
    kz, fz = axis_weight(z, h, inv_h, length, n, False)
    jx, jy, jz = min(kx + 1, n - 1), min(ky + 1, n - 1), min(kz + 1, n - 1)
    gx, gy, gz = 1.0 - fx, 1.0 - fy, 1.0 - fz
    nn = n * n
    bx, by = kx * nn, ky * n
    cx, cy = jx * nn, jy * n
    cells = (bx + by + kz, bx + by + jz, bx + cy + kz, bx + cy + jz, cx + by + kz, cx + by + jz, cx + cy + kz,
             cx + cy + jz)  # fmt: skip
    weights = (fx * fy * fz, fx * fy * gz, fx * gy * fz, fx * gy * gz, gx * fy * fz, gx * fy * gz, gx * gy * fz,
               gx * gy * gz)  # fmt: skip
    return cells, weights


@njit(**_FAST, inline="always")
def _drift_xyz(aux, rho, x, y, z, c, w, h, inv_h, length, n, ct):
    """The drift correction's change of a particle's moving velocity in the octant (as
    :func:`_drift_rz`, axis by axis): ct (G_p - I[G]) / I[rho] along x, y and z, G_p the gradient of
    the trilinear interpolant of the cells' pressure at t^n (the difference across the kernel's two
    planes along the axis over h, averaged with the other two axes' weights), 0 along an axis where
    the kernel reaches its last plane. ``c``, ``w``: the kernel's eight cells and weights, corner
    bits (x, y, z) = (4, 2, 1) (:func:`_corners3`)."""
    rp = _interpolate8(rho, c, w)
    if rp <= 0.0:
        return 0.0, 0.0, 0.0
    kx, fx = axis_weight(x, h, inv_h, length, n, False)
    ky, fy = axis_weight(y, h, inv_h, length, n, False)
    kz, fz = axis_weight(z, h, inv_h, length, n, False)
    gx, gy, gz = 1.0 - fx, 1.0 - fy, 1.0 - fz
    p = aux[DRIFT_P]
    dx = dy = dz = 0.0
    if kx + 1 < n:  # left corners 0-3, right corners 4-7
        gp = (fy * fz * (p[c[4]] - p[c[0]]) + fy * gz * (p[c[5]] - p[c[1]]) + gy * fz * (p[c[6]] - p[c[2]])
              + gy * gz * (p[c[7]] - p[c[3]])) * inv_h  # fmt: skip
        dx = ct * (gp - _interpolate8(aux[DRIFT_G], c, w)) / rp
    if ky + 1 < n:  # left corners 0, 1, 4, 5; right 2, 3, 6, 7
        gp = (fx * fz * (p[c[2]] - p[c[0]]) + fx * gz * (p[c[3]] - p[c[1]]) + gx * fz * (p[c[6]] - p[c[4]])
              + gx * gz * (p[c[7]] - p[c[5]])) * inv_h  # fmt: skip
        dy = ct * (gp - _interpolate8(aux[DRIFT_G + 1], c, w)) / rp
    if kz + 1 < n:  # left corners 0, 2, 4, 6; right 1, 3, 5, 7
        gp = (fx * fy * (p[c[1]] - p[c[0]]) + fx * gy * (p[c[3]] - p[c[2]]) + gx * fy * (p[c[5]] - p[c[4]])
              + gx * gy * (p[c[7]] - p[c[6]])) * inv_h  # fmt: skip
        dz = ct * (gp - _interpolate8(aux[DRIFT_G + 2], c, w)) / rp
    return dx, dy, dz


@njit(**_FAST, inline="always")
def _interpolate8(a, c, w):
    """The weighted sum of the cell values ``a`` over the eight cells ``c`` with weights ``w``."""
    return (w[0] * a[c[0]] + w[1] * a[c[1]] + w[2] * a[c[2]] + w[3] * a[c[3]] + w[4] * a[c[4]] + w[5] * a[c[5]]
            + w[6] * a[c[6]] + w[7] * a[c[7]])  # fmt: skip


@njit(**_PAR)
def stage_two_xyz(xs, m, us, qp, keys, take, alpha, entropy, n, h, length, tau, cyl, acc, aux, drift, rho):
    """:func:`stage_two_rz` in the octant (axes (x, y, z), trilinear kernel over eight cells; ``cyl``
    unused, the signature kept alike)."""
    threads = acc.shape[0]
    count = m.shape[0]
    escaped = 0
    for t in prange(threads):
        escaped += _xyz_chunk(xs, m, us, qp, keys, take, alpha, entropy, n, h, length, tau, acc[t],
                              count * t // threads, count * (t + 1) // threads, aux, drift, rho)  # fmt: skip
    return escaped


@njit(**_FAST)
def _xyz_chunk(xs, m, us, qp, keys, take, alpha, entropy, n, h, length, tau, a, lo, hi, aux, drift, rho):
    """:func:`stage_two_xyz` for particles lo to hi - 1, deposited into ``a`` and their new kernels'
    first cells into ``keys`` (as :func:`_rz_chunk`, but gathering and depositing each particle's
    eight cells directly: no run cache)."""
    U_NEW, THETA, Q_NEW, U_OLD, Q_OLD, SHADOW, _ = columns(3)
    inv_h = 1.0 / h
    beta = 1.0 - alpha
    flip = alpha != 0.0
    escaped = 0
    a[:] = 0.0
    for p in range(lo, hi):
        x, y, z = xs[0, p], xs[1, p], xs[2, p]
        c, w = _corners3(x, y, z, h, inv_h, length, n)
        v0 = _blend(flip, alpha, beta, us[0, p], _gather8(take, U_NEW, c, w),
                    _gather8(take, U_OLD, c, w) if flip else 0.0)  # fmt: skip
        v1 = _blend(flip, alpha, beta, us[1, p], _gather8(take, U_NEW + 1, c, w),
                    _gather8(take, U_OLD + 1, c, w) if flip else 0.0)  # fmt: skip
        v2 = _blend(flip, alpha, beta, us[2, p], _gather8(take, U_NEW + 2, c, w),
                    _gather8(take, U_OLD + 2, c, w) if flip else 0.0)  # fmt: skip
        q = _gather8(take, Q_NEW, c, w)
        if entropy:
            q = qp[p] + q
        elif flip:
            q = _blend(flip, alpha, beta, qp[p], q, _gather8(take, Q_OLD, c, w))
        es = _gather8(take, SHADOW, c, w) if entropy else 0.0
        us[0, p], us[1, p], us[2, p], qp[p] = v0, v1, v2, q
        tx, ty, tz = _gather8(take, THETA, c, w), _gather8(take, THETA + 1, c, w), _gather8(take, THETA + 2, c, w)
        if drift > 0.0:
            dx, dy, dz = _drift_xyz(aux, rho, x, y, z, c, w, h, inv_h, length, n, drift * tau)
            tx, ty, tz = tx - dx, ty - dy, tz - dz
        x, e0 = _reflect(x, tx, tau, length)
        y, e1 = _reflect(y, ty, tau, length)
        z, e2 = _reflect(z, tz, tau, length)
        escaped += e0 + e1 + e2
        xs[0, p], xs[1, p], xs[2, p] = x, y, z
        c, w = _corners3(x, y, z, h, inv_h, length, n)
        keys[p] = c[0]
        mp = m[p]
        for j in range(8):
            mw = mp * w[j]
            _scatter3(a, c[j], mw, mw * v0, mw * v1, mw * v2, mw * q)
            if entropy:
                a[c[j], 5] += mw * es
    return escaped


@njit(**_PAR)
def grid_from_totals(acc, vol, rho, u, eps, internal):
    """Cell density, velocity and specific internal energy from the threads' projected totals
    ``acc`` ((threads, N, 2 + D): mass, momentum, carried energy; the energy total, or internal with
    ``internal``), as :func:`pictune.kernels.pic.grid_from_totals`: empty cells are vacuum, a
    negative eps of round-off size (|eps| < 1e-12 of the specific total energy) is set to zero, a
    larger one reported.

    Returns (OK or NEGATIVE_ENERGY, the total energy of the new grid state).
    """
    dims = u.shape[0]
    threads = acc.shape[0]
    bad = 0
    energy = 0.0
    for c in prange(vol.shape[0]):
        mc = acc[0, c, 0]
        qc = acc[0, c, dims + 1]
        for t in range(1, threads):
            mc += acc[t, c, 0]
            qc += acc[t, c, dims + 1]
        full = mc > 0.0
        r = 1.0 / mc
        q = qc * r
        kin = 0.0
        for d in range(dims):
            pd = acc[0, c, 1 + d]
            for t in range(1, threads):
                pd += acc[t, c, 1 + d]
            vv = pd * r
            u[d, c] = vv if full else 0.0
            kin += vv * vv if full else 0.0
        e = q if internal else q - 0.5 * kin
        small = (e < 0.0) & (e > -1e-12 * abs(q))
        bad += 1 if full & (e < 0.0) & (e <= -1e-12 * abs(q)) else 0
        rho_c = mc / vol[c] if full else 0.0
        eps_c = (0.0 if small else e) if full else 0.0
        rho[c] = rho_c
        eps[c] = eps_c
        energy += rho_c * vol[c] * (0.5 * kin + eps_c)
    return (NEGATIVE_ENERGY if bad else OK), energy


@njit(**_FAST)
def deposit(xs, m, us, qp, n, h, length, cyl, acc):
    """The particles' mass, momentum and carried energy at their positions into ``acc[0]`` (the
    initial projection; ``acc`` as for :func:`grid_from_totals`, the other threads' totals zeroed)."""
    acc[:] = 0.0
    a = acc[0]
    inv_h = 1.0 / h
    dims = xs.shape[0]
    for p in range(m.shape[0]):
        if dims == 2:
            k0, f0 = axis_weight(xs[0, p], h, inv_h, length, n, False)
            k1, f1 = axis_weight(xs[1, p], h, inv_h, length, n, cyl)
            j0, j1 = min(k0 + 1, n - 1), min(k1 + 1, n - 1)
            for c, w in ((k0 * n + k1, f0 * f1), (k0 * n + j1, f0 * (1.0 - f1)), (j0 * n + k1, (1.0 - f0) * f1),
                         (j0 * n + j1, (1.0 - f0) * (1.0 - f1))):  # fmt: skip
                mw = m[p] * w
                _scatter2(a, c, mw, mw * us[0, p], mw * us[1, p], mw * qp[p])
        else:
            c, w = _corners3(xs[0, p], xs[1, p], xs[2, p], h, inv_h, length, n)
            for j in range(8):
                mw = m[p] * w[j]
                _scatter3(a, c[j], mw, mw * us[0, p], mw * us[1, p], mw * us[2, p], mw * qp[p])


@njit(**_PAR)
def total_energy(rho, u, eps, vol):
    """Total (kinetic + internal) energy on the grid."""
    s = 0.0
    for c in prange(rho.shape[0]):
        kin = 0.0
        for d in range(u.shape[0]):
            kin += u[d, c] * u[d, c]
        s += rho[c] * vol[c] * (0.5 * kin + eps[c])
    return s


@njit(**_FAST)
def max_signal_speed(rho, u, eps, gamma):
    """max over the non-empty cells of c + |u|, with c^2 = gamma (gamma - 1) eps (a serial loop: a
    max is not one of numba's parallel reductions)."""
    g = gamma * (gamma - 1.0)
    s = 0.0
    for c in range(rho.shape[0]):
        kin = 0.0
        for d in range(u.shape[0]):
            kin += u[d, c] * u[d, c]
        speed = np.sqrt(max(g * eps[c], 0.0)) + np.sqrt(kin) if rho[c] > 0.0 else 0.0
        s = max(s, speed)
    return s


@njit(**_FAST)
def drift_fields(rho, eps, gamma, strides, n, h, aux):
    """The grid fields of the entropy carrier's drift correction (as in 1-D,
    :func:`pictune.kernels.entropy.entropy_stage_two`) into ``aux``: the pressure P = (gamma - 1) rho
    eps at t^n (stage one's state), and along each axis d the central difference
    (P_{i+1} - P_{i-1}) / 2h, 0 on the first and last plane of the axis (the 1-D grid's centre and
    wall, here the axis, the mirror planes and the walls). Serial, as the adiabat carrier's grid
    (a pass over the cells, against stage two's over the particles)."""
    cells = rho.shape[0]
    dims = strides.shape[0]
    press = aux[DRIFT_P]
    for c in range(cells):
        press[c] = (gamma - 1.0) * rho[c] * eps[c]
    inv_2h = 1.0 / (2.0 * h)
    for c in range(cells):
        for d in range(dims):
            st = strides[d]
            i = (c // st) % n
            aux[DRIFT_G + d, c] = (press[c + st] - press[c - st]) * inv_2h if (i > 0) & (i < n - 1) else 0.0


@njit(**_FAST)
def shock_flags(rho, u, press, mu, phi, strides, n, threshold, width, raw, flags):
    """The entropy carrier's shock detector on the grid, as in 1-D
    (:func:`pictune.kernels.entropy.shock_flags`): a cell is flagged where the flow compresses (stage
    one's divergence of the cell velocity, face velocities the mean of two cells', zero on the
    boundary planes, is negative) and the pressure jumps across its neighbours along some axis by more
    than ``threshold`` of the smaller one (mirror values on the boundary planes); the flags are then
    widened to every cell within ``width`` cells along every axis. Returns the flagged count.

    The cells are in C order (``strides`` n^(D-1), ..., 1); their indices along the axes are kept by
    counting, and the widening over the box of (2 width + 1)^D cells is done axis by axis (a box's
    maximum is the maximum along each axis in turn), with ``flags`` and then ``raw`` as each pass's
    output: ``raw`` is work. (With two integer divisions per axis for each cell and each cell of its
    box, the detector was 38% of the agreement member's (r, z) step at n = 200, ppc 4: perf.)"""
    cells = rho.shape[0]
    dims = u.shape[0]
    at = np.zeros(3, np.int64)  # the cell's index along each axis
    for c in range(cells):
        div = 0.0
        jump = False
        for d in range(dims):
            s = strides[d]
            i = at[d]
            wl = 0.5 * (u[d, c - s] + u[d, c]) if i > 0 else 0.0
            wr = 0.5 * (u[d, c] + u[d, c + s]) if i < n - 1 else 0.0
            div += (phi[d, i + 1] * wr - phi[d, i] * wl) / mu[d, i]
            pl = press[c - s] if i > 0 else press[c]
            pr = press[c + s] if i < n - 1 else press[c]
            jump |= abs(pr - pl) > threshold * min(pl, pr)
        raw[c] = 1.0 if (div < 0.0) and jump and rho[c] > 0.0 else 0.0
        d = dims - 1
        at[d] += 1
        while d > 0 and at[d] == n:
            at[d] = 0
            d -= 1
            at[d] += 1
    if width > 0:
        src, dst = raw, flags
        for d in range(dims):
            _widen(src, dst, strides[d], n, width)
            src, dst = dst, src
        if dims % 2 == 0:  # the last pass wrote raw
            flags[:] = raw
    else:
        flags[:] = raw
    flagged = 0
    for c in range(cells):
        flagged += 1 if flags[c] > 0.0 else 0
    return flagged


@njit(**_FAST)
def _widen(src, dst, s, n, width):
    """dst = the maximum of src over the cells within ``width`` along the axis of stride ``s`` (n
    cells along it, C order)."""
    cells = src.shape[0]
    for c in range(cells):
        i = (c // s) % n
        f = src[c]
        for off in range(1, width + 1):
            if i - off >= 0:
                f = max(f, src[c - off * s])
            if i + off < n:
                f = max(f, src[c + off * s])
        dst[c] = f


@njit(**_FAST)
def grid_from_entropy(acc, vol, mu, phi, strides, n, gamma, threshold, width, rho, u, eps, aux):
    """The entropy carrier's grid from the threads' deposits (``acc`` columns: mass, momentum, m A,
    m I[|u^{n+1}|^2 / 2]), as in 1-D (:func:`pictune.kernels.entropy.grid_from_entropy`): rho, u, the
    pressure from the particles' adiabats P = (sum m A w / V)^gamma, and in the flagged cells where
    the shadow energy's internal part exceeds the adiabats' the cell takes it and the grid's A rises
    to match (``aux[A_NEW]``; ``aux[A_OLD]`` the particles' mean), never falls.

    Returns (code, the grid's total energy, the internal energy the shock switch added, the flagged
    cell count)."""
    dims = u.shape[0]
    threads = acc.shape[0]
    cells = rho.shape[0]
    g1 = gamma - 1.0
    inv_gamma = 1.0 / gamma
    a_old, a_new, press = aux[A_OLD], aux[A_NEW], aux[PRESS]
    for c in range(cells):
        mc = 0.0
        at = 0.0
        for t in range(threads):
            mc += acc[t, c, 0]
            at += acc[t, c, dims + 1]
        full = mc > 0.0
        r = 1.0 / mc if full else 0.0
        rho[c] = mc / vol[c] if full else 0.0
        for d in range(dims):
            pd = 0.0
            for t in range(threads):
                pd += acc[t, c, 1 + d]
            u[d, c] = pd * r
        a_old[c] = at * r
        press[c] = (rho[c] * a_old[c]) ** gamma
    flagged = shock_flags(rho, u, press, mu, phi, strides, n, threshold, width, aux[RAW], aux[FLAGS])
    flags = aux[FLAGS]
    energy = 0.0
    heat = 0.0
    bad = False
    for c in range(cells):
        mc = rho[c] * vol[c]
        kin = 0.0
        for d in range(dims):
            kin += u[d, c] * u[d, c]
        e_k = press[c] / (g1 * rho[c]) if mc > 0.0 else 0.0
        e = e_k
        a = a_old[c]
        if flags[c] > 0.0 and mc > 0.0:
            shadow = 0.0
            for t in range(threads):
                shadow += acc[t, c, dims + 2]
            e_e = e_k + shadow / mc - 0.5 * kin
            if e_e > e_k:
                e = e_e
                a = (g1 * rho[c] * e_e) ** inv_gamma / rho[c]
                heat += mc * (e_e - e_k)
        eps[c] = e
        a_new[c] = a
        bad |= a_old[c] < 0.0
        energy += mc * (0.5 * kin + e)
    if not np.isfinite(energy):
        return NONFINITE, energy, heat, flagged
    return (NEGATIVE_ENERGY if bad else OK), energy, heat, flagged


@njit(**_PAR)
def _entropy_take(take, aux, dims):
    """The entropy carrier's columns for stage two: the grid's shock increment a_new - a_old (so a
    particle takes A_p + I[a_new - a_old]) and the shadow |u^{n+1}|^2 / 2."""
    U_NEW, THETA, Q_NEW, U_OLD, Q_OLD, SHADOW, _ = columns(dims)
    for c in prange(take.shape[0]):
        take[c, Q_NEW] = aux[A_NEW, c] - aux[A_OLD, c]
        kin = 0.0
        for d in range(dims):
            kin += take[c, U_NEW + d] * take[c, U_NEW + d]
        take[c, SHADOW] = 0.5 * kin


@njit(**_FAST)
def step(xs, m, us, qp, rho, u, eps, mu, phi, vol, strides, n, h, length, tau, gamma, paper_gradient, alpha, internal,
         cyl, e_ref, energy_tol, keys, spare, counts, cells, fracs, take, planes, acc, entropy, threshold, width,
         drift, quadratic, aux, stats):  # fmt: skip
    """One step of the two-stage PIC scheme on the grid (arguments as for :func:`advance`).

    Returns (code, completed): an energy-bound failure completes its step, the others stop in it.
    """
    if entropy and drift > 0.0:  # P, rho and the central gradients at t^n, before stage one
        drift_fields(rho, eps, gamma, strides, n, h, aux)
    if acc.shape[0] > 1:  # the run's threads: one copy of the deposit's totals each
        code = stage_one(rho, u, eps, mu, phi, strides, n, h, tau, gamma, paper_gradient, internal, take, planes,
                         entropy)  # fmt: skip
    else:
        code = stage_one_serial(rho, u, eps, mu, phi, strides, n, h, tau, gamma, paper_gradient, internal, take,
                                planes, entropy)  # fmt: skip
    if code != OK:
        return code, False
    if entropy:
        _entropy_take(take, aux, xs.shape[0])
    if quadratic:
        escaped = multid_quadratic.stage_two(xs, m, us, qp, keys, take, alpha, entropy, n, h, length, tau, cyl, acc,
                                             aux, drift, rho)  # fmt: skip
    elif xs.shape[0] == 2:
        escaped = stage_two_rz(xs, m, us, qp, keys, take, alpha, entropy, n, h, length, tau, cyl, acc, cells, fracs,
                               aux, drift, rho)  # fmt: skip
    else:
        escaped = stage_two_xyz(xs, m, us, qp, keys, take, alpha, entropy, n, h, length, tau, cyl, acc, aux, drift,
                                rho)  # fmt: skip
    if escaped:
        return ESCAPED, False
    down = descents_parallel(keys) if acc.shape[0] > 1 else descents(keys)
    if down > SORT_DESCENTS * m.shape[0]:
        if acc.shape[0] > 1:
            sort_particles_parallel(xs, m, us, qp, keys, spare, counts)
        else:
            sort_particles(xs, m, us, qp, keys, spare, counts)
        if xs.shape[0] == 2 and not quadratic:
            weigh_rz(xs, h, length, n, cyl, cells, fracs)
    if entropy:
        code, e, heat, flagged = grid_from_entropy(acc, vol, mu, phi, strides, n, gamma, threshold, width, rho, u,
                                                   eps, aux)  # fmt: skip
        stats[0] += heat
        stats[1] += flagged
    else:
        code, e = grid_from_totals(acc, vol, rho, u, eps, internal)
    if code != OK:
        return code, False
    if not np.isfinite(e):
        return NONFINITE, False
    if abs(e - e_ref) > energy_tol * abs(e_ref):
        return ENERGY_GROWTH, True
    return OK, True


@njit(**_FAST)
def advance(xs, m, us, qp, rho, u, eps, mu, phi, vol, strides, n, h, length, tau, gamma, paper_gradient, alpha,
            internal, cyl, nsteps, e_ref, energy_tol, keys, spare, counts, cells, fracs, take, planes, acc, entropy,
            threshold, width, drift, quadratic, aux, stats):  # fmt: skip
    """Advance by ``nsteps`` steps of fixed size ``tau``, stopping at the first failure (as
    :func:`pictune.kernels.pic.advance`: a non-finite value, a negative internal energy, an escaped
    particle, a total energy off ``e_ref`` by more than ``energy_tol`` of it).

    Parameters
    ----------
    xs, us : (D, np) particle positions and velocities; m, qp : (np,) masses and carried energies.
    rho, u, eps : (N,), (D, N), (N,) the grid state, in place.
    mu, phi : (D, n), (D, n + 1) effective axis measures and face factors; vol : (N,) their products.
    strides : (D,) the axes' strides in the flat grid; n : cells per axis.
    alpha : FLIP fraction; internal : the particles carry eps (else eps + |u|^2 / 2).
    cyl : the r axis of the (r, z) grid has the cylindrical weighting (False in the octant).
    keys : (np,) int64 the particles' kernels' first cells, in ascending order but for at most
        :data:`SORT_DESCENTS` of them (work: :func:`sort_particles`, with spare and counts, whose
        rows are the sort's chunks: one a thread).
    cells, fracs : (2, np) int32 and float: on the (r, z) grid each particle's kernel's left cell and
        fraction along z and r at its position (kept from step to step; :func:`weigh_rz`); (D, 0)
        in the octant, unused.
    take : (N, :func:`columns` width), planes : (2 + 2 D, N) and acc : (threads, N, 3 + D) work.
    entropy : the particles carry their entropic function A (``qp``; then ``internal`` is false):
        stage two takes A + I[a_new - a_old], the particles move with the new velocity, and the grid
        comes from :func:`grid_from_entropy` with the detector's ``threshold`` and ``width``.
    drift : the entropy carrier's drift correction coefficient c (0: none): a particle moves with
        I[theta] - c tau (G_p - I[G]) / I[rho] along each axis, G_p the gradient of the bilinear
        (trilinear) interpolant of the cells' pressure at t^n at the particle and G the cells'
        central difference (:func:`drift_fields`, :func:`_drift_rz`, :func:`_drift_xyz`), as in 1-D.
    quadratic : the kernel is the quadratic B-spline's tensor product (stage two by
        :func:`pictune.kernels.multid_quadratic.stage_two`; ``cells`` and ``fracs`` then (D, 0),
        unused), else the top-hat's.
    aux : (AUX_ROWS, N) the entropy carrier's grid arrays (rows A_OLD, A_NEW carried between steps).
    stats : (2,) accumulated: the internal energy the shock switch added, the flagged cell-steps.

    Returns (code, completed steps).
    """
    for k in range(nsteps):
        code, completed = step(xs, m, us, qp, rho, u, eps, mu, phi, vol, strides, n, h, length, tau, gamma,
                               paper_gradient, alpha, internal, cyl, e_ref, energy_tol, keys, spare, counts,
                               cells, fracs, take, planes, acc, entropy, threshold, width, drift, quadratic,
                               aux, stats)  # fmt: skip
        if code != OK:
            return code, k + completed
    return OK, nsteps


@njit(**_FAST)
def advance_to(xs, m, us, qp, rho, u, eps, mu, phi, vol, strides, n, h, length, t, t_target, courant, gamma,
               paper_gradient, alpha, internal, cyl, max_steps, e_ref, energy_tol, keys, spare, counts, cells, fracs,
               take, planes, acc, entropy, threshold, width, drift, quadratic, aux, stats):  # fmt: skip
    """Advance from ``t`` to ``t_target`` with adaptive steps tau = courant h / max(c + |u|) (the
    last step shortened to land on ``t_target``), at most ``max_steps``; as
    :func:`pictune.kernels.pic.advance_to`. Returns (code, steps, t, the last step tried)."""
    tau = 0.0
    for k in range(max_steps):
        if t >= t_target:
            return OK, k, t, tau
        speed = max_signal_speed(rho, u, eps, gamma)
        tau = adaptive_tau(t, t_target, courant, h, speed)
        code, completed = step(xs, m, us, qp, rho, u, eps, mu, phi, vol, strides, n, h, length, tau, gamma,
                               paper_gradient, alpha, internal, cyl, e_ref, energy_tol, keys, spare, counts,
                               cells, fracs, take, planes, acc, entropy, threshold, width, drift, quadratic,
                               aux, stats)  # fmt: skip
        if completed:
            t = time_after(t, tau, t_target)
        if code != OK:
            return code, k + completed, t, tau
    return OK, max_steps, t, tau


@njit(**_FAST)
def axis_deposit(x, vol, h, length, n, cyl, out):
    """The 1-D deposit of particle 'volumes' ``vol`` at positions ``x`` along one axis with the
    axis's top-hat kernel: the effective measures of :func:`pictune.multid.effective_measures`."""
    out[:] = 0.0
    inv_h = 1.0 / h
    for p in range(x.shape[0]):
        k, wl = axis_weight(x[p], h, inv_h, length, n, cyl)
        out[k] += vol[p] * wl
        if wl < 1.0:
            out[min(k + 1, n - 1)] += vol[p] * (1.0 - wl)
