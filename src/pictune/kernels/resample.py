"""numba kernel of conservative particle resampling (split and merge) for the PIC method.

Between steps, the particles of a cell that holds fewer than ``lo`` of them are each split in two,
and those of a cell that holds more than ``hi`` are merged in neighbouring pairs, so the count per
cell stays in a band around ppc (the driver uses [ppc/2, 2 ppc]: a split doubles a sparse cell, a
merge halves a crowded one, and neither overshoots the band's other end). The rarefied hot cavity
of an explosion then keeps enough particles to carry a smooth state.

What is conserved, exactly (to round-off):

- split: a particle (x, m, u, q) becomes two, (x - d, m/2, u, q) and (x + d, m/2, u, q), with d a
  quarter of the distance to the nearer neighbour (or wall) and at most half the distance to the
  nearer face of its cell, so the order by position is kept and both stay in the cell.
  The particles' mass, momentum and energy sums are unchanged, for either energy carrier.
- merge: two particles become one with the summed mass, at their centre of mass, with the
  momentum-weighted velocity; with the total-energy carrier the energy-weighted specific total
  energy (the kinetic energy of the pair's relative motion, m1 m2 (u1 - u2)^2 / (2 M), becomes
  heat, as in a projection); with the internal-energy carrier that kinetic energy is added to the
  specific internal energy, so the particles' total energy is still exact; with the entropy carrier
  the mass-weighted entropic function A (so the sum of m A, from which the grid's pressure comes, is
  exact), and the pair's relative kinetic energy is lost, as the velocity transfer's is in smooth
  flow (it is in the run's recorded energy drift).

The grid is updated where the deposit changed (the old particles' shares removed, the new ones'
added, cell by cell with the kernel in use), so its mass, momentum and carried energy totals are
unchanged to round-off and cells far from any resampled particle are untouched. A particle
deposits its carried velocity here (APIC's affine part, which adds no momentum, is not redone).
"""

from numba import njit

from .codes import NEGATIVE_ENERGY, OK
from .weights import _weights, _weights3


@njit(cache=True, inline="always")
def _scatter(xp, mp, u, q, h, inv_h, length, n, sph, kernel, dm, dp, de, touched):
    """Add the deposit of one particle (mass mp, which may be negative to remove it) to the grid
    increments dm, dp, de and mark the cells it reaches."""
    if kernel == 0:
        k, w0 = _weights(xp, h, inv_h, length, n, sph)
        w1, w2 = 1.0 - w0, 0.0
    else:
        k, w0, w1 = _weights3(xp, h, inv_h, length, n, sph, kernel)
        w2 = 1.0 - w0 - w1
    for j, w in ((k, w0), (k + 1, w1), (k + 2, w2)):
        if w != 0.0:
            c = min(j, n - 1)
            dm[c] += mp * w
            dp[c] += mp * u * w
            de[c] += mp * q * w
            touched[c] = True


@njit(cache=True)
def resample(
    x, m, up, qp, count, h, length, sph, kernel, lo, hi, carrier, gamma, rho, v, eps, vol, a_old, a_new,
    xo, mo, uo, qo, dm, dp, de, touched,
):  # fmt: skip
    """Split the particles of sparse cells and merge those of crowded ones (see the module
    docstring), and update the grid state (rho, v, eps) where the deposit changed.

    Parameters
    ----------
    x, m, up, qp : (capacity,) particle arrays; the first ``count`` are in use, sorted by position.
        On return the first ``new_count`` are the resampled particles, still sorted.
    count : number of particles in use.
    h, length, sph, kernel : the grid and the kernel in use (0 top-hat, 1 NGP, 2 quadratic).
    lo, hi : the band: cells with fewer than lo particles are split, more than hi merged.
    carrier : what the particles' qp is: 0 specific total energy, 1 specific internal energy, 2 the
        entropic function A (pictune.kernels.entropy), with gamma the ratio of specific heats.
    rho, v, eps, vol : (n,) grid state (updated in place where touched) and effective volumes.
    a_old, a_new : (n,) the entropy carrier's grid A before and after the shock increment (updated
        where touched, the increment kept; unused by the other carriers).
    xo, mo, uo, qo : (capacity,) work arrays; dm, dp, de : (n,) work; touched : (n,) bool work.

    Returns
    -------
    (code, new_count, splits, merges)
        OK or NEGATIVE_ENERGY (a touched cell's internal energy fell below zero), the new number of
        particles, and how many particles were split and how many pairs merged. Splits that would
        exceed the arrays' capacity are skipped.
    """
    n = rho.shape[0]
    internal = carrier == 1
    entropy = carrier == 2
    capacity = x.shape[0]
    inv_h = 1.0 / h
    dm[:] = 0.0
    dp[:] = 0.0
    de[:] = 0.0
    touched[:] = False
    out = 0
    splits = 0
    merges = 0
    p = 0
    while p < count:
        cell = min(int(x[p] * inv_h), n - 1)
        q = p + 1
        while q < count and min(int(x[q] * inv_h), n - 1) == cell:
            q += 1
        c = q - p
        if c < lo and out + 2 * c + (count - q) <= capacity:
            for j in range(p, q):
                left = x[j - 1] if j > 0 else 0.0
                right = x[j + 1] if j + 1 < count else length
                # a quarter of the way to the nearer neighbour, and half way to the nearer face at most
                d = min(0.25 * min(x[j] - left, right - x[j]), 0.5 * (x[j] - cell * h), 0.5 * ((cell + 1) * h - x[j]))
                d = max(d, 0.0)
                half = 0.5 * m[j]
                _scatter(x[j], -m[j], up[j], qp[j], h, inv_h, length, n, sph, kernel, dm, dp, de, touched)
                for xc in (x[j] - d, x[j] + d):
                    xo[out], mo[out], uo[out], qo[out] = xc, half, up[j], qp[j]
                    _scatter(xc, half, up[j], qp[j], h, inv_h, length, n, sph, kernel, dm, dp, de, touched)
                    out += 1
            splits += c
        elif c > hi:
            j = p
            while j < q:
                if j + 1 == q:  # the odd one out stays
                    xo[out], mo[out], uo[out], qo[out] = x[j], m[j], up[j], qp[j]
                    out += 1
                    break
                m1, m2 = m[j], m[j + 1]
                mt = m1 + m2
                xm = (m1 * x[j] + m2 * x[j + 1]) / mt
                um = (m1 * up[j] + m2 * up[j + 1]) / mt
                qm = (m1 * qp[j] + m2 * qp[j + 1]) / mt
                if internal:  # the pair's relative kinetic energy becomes heat
                    du = up[j] - up[j + 1]
                    qm += 0.5 * m1 * m2 * du * du / (mt * mt)
                for k in (j, j + 1):
                    _scatter(x[k], -m[k], up[k], qp[k], h, inv_h, length, n, sph, kernel, dm, dp, de, touched)
                _scatter(xm, mt, um, qm, h, inv_h, length, n, sph, kernel, dm, dp, de, touched)
                xo[out], mo[out], uo[out], qo[out] = xm, mt, um, qm
                out += 1
                merges += 1
                j += 2
        else:
            for j in range(p, q):
                xo[out], mo[out], uo[out], qo[out] = x[j], m[j], up[j], qp[j]
                out += 1
        p = q
    if splits == 0 and merges == 0:
        return OK, count, 0, 0
    x[:out] = xo[:out]
    m[:out] = mo[:out]
    up[:out] = uo[:out]
    qp[:out] = qo[:out]
    code = OK
    for i in range(n):
        if not touched[i]:
            continue
        mass_old = rho[i] * vol[i]
        mass = mass_old + dm[i]
        if mass <= 1e-14 * abs(mass_old) or mass <= 0.0:  # emptied (to round-off): vacuum
            rho[i] = v[i] = eps[i] = 0.0
            if entropy:
                a_old[i] = a_new[i] = 0.0
            continue
        if entropy:  # the grid's pressure from the particles' A, the shock increment kept
            increment = a_new[i] - a_old[i]
            a_old[i] = (mass_old * a_old[i] + de[i]) / mass
            a_new[i] = a_old[i] + increment
            v[i] = (mass_old * v[i] + dp[i]) / mass
            rho[i] = mass / vol[i]
            eps[i] = (rho[i] * a_new[i]) ** gamma / ((gamma - 1.0) * rho[i])
            continue
        q_old = eps[i] if internal else eps[i] + 0.5 * v[i] * v[i]
        mom = mass_old * v[i] + dp[i]
        etot = mass_old * q_old + de[i]
        rho[i] = mass / vol[i]
        v[i] = mom / mass
        e = etot / mass if internal else etot / mass - 0.5 * v[i] * v[i]
        if e < 0.0:
            if e > -1e-12 * abs(etot / mass):
                e = 0.0
            elif code == OK:
                code = NEGATIVE_ENERGY
        eps[i] = e
    return code, out, splits, merges


@njit(cache=True)
def cell_counts(x, h, n, counts):
    """Particles per cell (by the cell that holds each particle's position)."""
    counts[:] = 0
    inv_h = 1.0 / h
    for p in range(x.shape[0]):
        counts[min(int(x[p] * inv_h), n - 1)] += 1
