"""numba kernels of the PIC method's particle shapes: each particle's weights in the cells it
overlaps, for the paper's top-hat kernel (two cells) and the three-cell kernels (NGP, quadratic
B-spline), in planar and spherical geometry. Mesh and geometry as in :mod:`pictune.kernels.pic`.
"""

from numba import njit, uint64


@njit(cache=True, inline="always")
def _weights(x, h, inv_h, length, n, sph):
    """Top-hat kernel (paper eq. 10) of width h centred on x, as volume fractions of two cells.

    The support [x - h/2, x + h/2] is clipped to the domain [0, L] and renormalised, so the two
    fractions always sum to one (mass is conserved to round-off) and nothing leaks through the
    centre or the wall. In spherical geometry the fractions are shell-volume fractions (the spherical
    volume weighting): a particle is a shell of uniform density, and the fraction of [a, b] below the
    face f is (f^3 - a^3) / (b^3 - a^3), written as products of differences so that thin shells far
    from the centre keep their digits.

    Returns
    -------
    left : int
        Index of the left cell; the right cell is min(left + 1, n - 1).
    wl : float
        Fraction of the particle in the left cell (the right cell gets 1 - wl; wl = 1 when the
        support lies in one cell).
    """
    a = max(x - 0.5 * h, 0.0)
    b = min(x + 0.5 * h, length)
    left = min(int(a * inv_h), n - 1)
    face = (left + 1) * h
    if sph:
        wl = (face - a) * (face * face + a * face + a * a) / ((b - a) * (b * b + a * b + a * a))
    else:
        wl = (face - a) / (b - a)
    # a select, not a branch, so that loops over particles vectorise
    return left, 1.0 if (left == n - 1) | (b <= face) else wl


@njit(cache=True, inline="always")
def _tri_cumulative(s, x, h, inv_h, sph):
    """Mass of the triangle particle centred at x between r = x and r = x + s (negative for s < 0):
    the integral of its shape (1 - |t|/h)/h times the volume element, (x + t)^2 in spherical
    geometry (4 pi dropped), 1 in planar, written out in the small offset t (no cancellation)."""
    u = min(abs(s), h)
    u2 = u * u
    i0 = (u - 0.5 * u2 * inv_h) * inv_h
    if not sph:
        return i0 if s >= 0.0 else -i0
    u3 = u2 * u
    i1 = (0.5 * u2 - u3 * inv_h / 3.0) * inv_h
    i2 = (u3 / 3.0 - 0.25 * u3 * u * inv_h) * inv_h
    if s >= 0.0:
        return x * x * i0 + 2.0 * x * i1 + i2
    return -(x * x * i0 - 2.0 * x * i1 + i2)


@njit(cache=True, inline="always")
def quadratic_interior(x, h, inv_h, sph):
    """Quadratic B-spline weights (k, w0, w1) of a particle whose support [x - h, x + h] lies inside
    the domain (every particle but those within h of r = 0 or the wall): the two tails in cells k
    and k + 2 have lengths d0 and d2 = h - d0, and their masses in closed form, int_0^d t/h^2
    (e -+ t)^2 dt from the support's ends e = x - h, x + h, over the total x^2 + h^2/6 (spherical;
    planar: d^2 / 2h^2, the TSC weights), no branch and one division. (Outside the interior k is
    that of the clipped support's start, and the weights are not the particle's.)"""
    y = x - h
    z = x + h
    k = int(max(y, 0.0) * inv_h)
    d0 = (k + 1) * h - y
    d2 = h - d0
    if sph:
        scale = inv_h * inv_h / (x * x + h * h / 6.0)
        w0 = d0 * d0 * (0.5 * y * y + (2.0 / 3.0) * y * d0 + 0.25 * d0 * d0) * scale
        w2 = d2 * d2 * (0.5 * z * z - (2.0 / 3.0) * z * d2 + 0.25 * d2 * d2) * scale
    else:
        w0 = 0.5 * d0 * d0 * inv_h * inv_h
        w2 = 0.5 * d2 * d2 * inv_h * inv_h
    return k, w0, 1.0 - w0 - w2


@njit(cache=True, inline="always")
def _weights3(x, h, inv_h, length, n, sph, kernel):
    """Weights of the kernels that are not the paper's top-hat, as fractions of three cells
    (k, k+1, k+2), the third 1 minus the other two.

    kernel 1, NGP (Harlow's original nearest-grid-point weighting): the cell holding x takes all.
    kernel 2, quadratic B-spline: the particle is a triangle of half-width h (two top-hats
    convolved), its fraction in a cell the integral of that shape times the volume element over the
    cell (the spherical volume weighting); the support is clipped to [0, L] and renormalised, so the
    fractions sum to one and nothing leaks through the centre or the wall.

    Returns
    -------
    (k, w0, w1)
    """
    if kernel == 1:
        return min(int(x * inv_h), n - 1), 1.0, 0.0
    y = x - h  # the support [y, z] of the triangle
    z = x + h
    if y > 0.0 and z < length:
        return quadratic_interior(x, h, inv_h, sph)
    a = max(y, 0.0)
    b = min(z, length)
    k = min(int(a * inv_h), n - 1)
    # cumulative masses at the support's ends and the two faces inside it (clipped to the support)
    ca = _tri_cumulative(a - x, x, h, inv_h, sph)
    c1 = _tri_cumulative(min((k + 1) * h, b) - x, x, h, inv_h, sph)
    c2 = _tri_cumulative(min((k + 2) * h, b) - x, x, h, inv_h, sph)
    cb = _tri_cumulative(b - x, x, h, inv_h, sph)
    inv_total = 1.0 / (cb - ca)
    return k, (c1 - ca) * inv_total, (c2 - c1) * inv_total


@njit(cache=True, error_model="numpy")
def quadratic_weights(x, cell, frac, frac2, lo, hi, h, length, n, sph):
    """Quadratic B-spline weights of particles lo to hi - 1 by the branch-free interior form
    (:func:`quadratic_interior`); returns how many particles lie within h
    of r = 0 or the wall, where that form does not hold."""
    inv_h = 1.0 / h
    clipped = 0
    for p in range(uint64(lo), uint64(hi)):
        xp = x[p]
        clipped += 0 if (xp - h > 0.0) & (xp + h < length) else 1
        k, frac[p], frac2[p] = quadratic_interior(xp, h, inv_h, sph)
        cell[p] = min(k, n - 1)
    return clipped


@njit(cache=True, error_model="numpy")
def weights3_near_walls(x, cell, frac, frac2, lo, hi, h, length, n, sph, kernel, clipped):
    """The exact three-cell weights of the particles of lo to hi - 1 within h of r = 0 or the wall,
    ``clipped`` of them (the count :func:`quadratic_weights` returns): the scan stops at the last.
    (The early exit also keeps the loop scalar. Compiled with a literal 0 as ``lo``, or written so
    that it may vectorise, the loop without it took 2.7 to 3.1 ns a particle against 0.66, a /tmp
    script at 640,000 particles: likely a vectorised loop with masked stores that computes the exact
    weights of every particle, not checked in the assembly. The quadratic kernel's PIC step, which
    then weighed every particle after each sort, went from 4.6 to 8.3 ns a particle-step once its
    particles near r = 0 swapped every step: docs/performance.md.)"""
    inv_h = 1.0 / h
    found = 0
    for p in range(lo, hi):
        xp = x[p]
        if not (xp - h > 0.0 and xp + h < length):
            cell[p], frac[p], frac2[p] = _weights3(xp, h, inv_h, length, n, sph, kernel)
            found += 1
            if found >= clipped:
                break


@njit(cache=True, error_model="numpy")
def particle_weights3(x, h, length, n, sph, kernel, cell, frac, frac2):
    """Three-cell kernel weights of every particle (see :func:`_weights3`): NGP's, or the quadratic
    B-spline's by the vectorised interior pass and the exact routine near the walls."""
    count = x.shape[0]
    if kernel == 1:
        inv_h = 1.0 / h
        for p in range(uint64(count)):
            cell[p] = min(int(x[p] * inv_h), n - 1)
            frac[p] = 1.0
            frac2[p] = 0.0
    else:
        clipped = quadratic_weights(x, cell, frac, frac2, 0, count, h, length, n, sph)
        if clipped:
            weights3_near_walls(x, cell, frac, frac2, 0, count, h, length, n, sph, kernel, clipped)


@njit(cache=True, error_model="numpy")
def particle_weights(x, h, length, n, sph, cell, frac):
    """Kernel weights of every particle at its position: left cell and fraction in it."""
    inv_h = 1.0 / h
    for p in range(uint64(x.shape[0])):  # unsigned: no wraparound check, so the loop vectorises
        cell[p], frac[p] = _weights(x[p], h, inv_h, length, n, sph)


@njit(cache=True)
def all_weights(x, h, length, n, sph, kernel, cell, frac, frac2):
    """Every particle's kernel weights, for the kernel in use (0: the top-hat)."""
    if kernel == 0:
        particle_weights(x, h, length, n, sph, cell, frac)
    else:
        particle_weights3(x, h, length, n, sph, kernel, cell, frac, frac2)
