"""numba kernels of the particle-in-cell (PIC) method.

Mesh: ``n`` cells of width ``h`` on [0, L]; cell i spans [e_i, e_{i+1}] (edges e_k = k h) and holds
density, velocity and specific internal energy at its centre. Particles carry a fixed mass, a
position, a velocity and a specific energy (total or internal: the *energy carrier*). How the
particles take velocity and energy from the grid each step is the *transfer*, set by the FLIP
fraction alpha: alpha = 0 is Harlow's PIC (the paper: particles take the grid's new values, so only
mass is a Lagrangian invariant of a particle), alpha = 1 is Brackbill and Ruppel's FLIP (particles
keep their own values and receive the grid's increments), values between blend the two.

Geometry flag ``sph``: 1 for spherical (volumes 4 pi r^2 dr), 0 for planar.

Every kernel works on preallocated arrays and allocates nothing, so the time loop in
:func:`advance` allocates nothing per step.
"""

import numpy as np
from numba import njit, uint64

from .codes import ENERGY_GROWTH, ESCAPED, NEGATIVE_ENERGY, NONFINITE, OK  # noqa: F401 (re-exported)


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
        # Unclipped (every particle but those within h of r = 0 or the wall): the two tails in cells
        # k and k + 2 have lengths d0 and d2 = h - d0, and their masses in closed form,
        # int_0^d t/h^2 (e -+ t)^2 dt from the support's ends e = y, z, over the total x^2 + h^2/6
        # (spherical; planar: d^2 / 2h^2, the TSC weights), no branch and one division.
        k = int(y * inv_h)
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


@njit(cache=True)
def particle_weights3(x, h, length, n, sph, kernel, cell, frac, frac2):
    """Three-cell kernel weights of every particle (see :func:`_weights3`)."""
    inv_h = 1.0 / h
    for p in range(x.shape[0]):
        cell[p], frac[p], frac2[p] = _weights3(x[p], h, inv_h, length, n, sph, kernel)


@njit(cache=True)
def eulerian_stage(rho, v, eps, area, vol, h, tau, gamma, paper_gradient, v_new, theta, eps_new):
    """Stage one: the explicit Eulerian scheme (paper eq. 9) for pressure forces and their work.

    v^{n+1} = v^n - tau * grad(P) / rho and eps^{n+1} = eps^n - tau * P * div(theta) / rho, with
    theta = (v^n + v^{n+1}) / 2 and the consistent finite-volume divergence

        div_i = (A_{i+1} w_{i+1} - A_i w_i) / V_i,   w_k = (theta_{k-1} + theta_k) / 2,

    where A are face areas and V the cell volumes the caller passes (the driver passes the effective
    volumes of :func:`pictune.pic.effective_volumes`, which are the exact cell volumes except in the
    first few cells). The printed eq. 9 differs in two ways: its face velocities
    (theta_i + theta_{i+1}) lack the factor 1/2 of an average (so it doubles the pressure work), and
    it divides by h r_{i-1/2}^2 instead of the exact volume h (r_{i-1/2}^2 + h^2/12) (an O(h^2/r^2)
    difference that matters only in the first few cells).

    Gradient: ``paper_gradient`` true uses the printed (P_{i+1} - P_{i-1}) / 2h; false uses the
    form compatible with the divergence, (A_{i+1}(P_{i+1} - P_i) + A_i(P_i - P_{i-1})) / 2V_i, with
    which the stage conserves total energy to round-off. Both vanish for uniform pressure.

    Boundaries: mirror ghosts (P_{-1} = P_0, P_n = P_{n-1}) and zero face velocity at r = 0 and at
    the wall. Empty (vacuum) cells keep v = 0 and eps = 0.

    Parameters
    ----------
    rho, v, eps : (n,) arrays, the state at t^n.
    area : (n+1,) face areas; vol : (n,) cell volumes.
    h, tau, gamma : float.
    paper_gradient : bool.
    v_new, theta, eps_new : (n,) output arrays.

    Returns
    -------
    int
        OK, or NEGATIVE_ENERGY if some eps^{n+1} < 0, or NONFINITE.
    """
    n = rho.shape[0]
    g1 = gamma - 1.0
    for i in range(n):
        if rho[i] <= 0.0:
            v_new[i] = 0.0
            theta[i] = 0.0
            continue
        pl = g1 * rho[i - 1] * eps[i - 1] if i > 0 else g1 * rho[i] * eps[i]
        pr = g1 * rho[i + 1] * eps[i + 1] if i < n - 1 else g1 * rho[i] * eps[i]
        if paper_gradient:
            grad = (pr - pl) / (2.0 * h)
        else:
            pc = g1 * rho[i] * eps[i]
            grad = (area[i + 1] * (pr - pc) + area[i] * (pc - pl)) / (2.0 * vol[i])
        v_new[i] = v[i] - tau * grad / rho[i]
        theta[i] = 0.5 * (v[i] + v_new[i])
    code = OK
    for i in range(n):
        if rho[i] <= 0.0:
            eps_new[i] = 0.0
            continue
        wl = 0.5 * (theta[i - 1] + theta[i]) if i > 0 else 0.0
        wr = 0.5 * (theta[i] + theta[i + 1]) if i < n - 1 else 0.0
        div = (area[i + 1] * wr - area[i] * wl) / vol[i]
        # P / rho = (gamma - 1) eps
        eps_new[i] = eps[i] * (1.0 - tau * g1 * div)
        if not np.isfinite(eps_new[i]) or not np.isfinite(v_new[i]):
            code = NONFINITE
        elif eps_new[i] < 0.0 and code == OK:
            code = NEGATIVE_ENERGY
    return code


@njit(cache=True, inline="always")
def _blend(alpha, beta, own, new, old):
    """The transfer of one particle value: alpha (own + new - old) + (1 - alpha) new, with new and old
    the grid's values at t^{n+1} and t^n interpolated to the particle (beta = 1 - alpha)."""
    return alpha * (own + new - old) + beta * new


@njit(cache=True, error_model="numpy")
def particle_weights(x, h, length, n, sph, cell, frac):
    """Kernel weights of every particle at its position: left cell and fraction in it."""
    inv_h = 1.0 / h
    for p in range(uint64(x.shape[0])):  # unsigned: no wraparound check, so the loop vectorises
        cell[p], frac[p] = _weights(x[p], h, inv_h, length, n, sph)


# Stage two runs over *segments*: runs of consecutive particles that share a kernel cell (with the
# particles ordered by position, a cell's particles). Within a segment the grid values a particle
# interpolates are the same few numbers, so each loop below reads and writes only contiguous
# particle arrays, with no gather and no scatter, and the compiler vectorises it. Loops index
# with unsigned integers (numba adds no negative-index wraparound, which would stop the
# vectoriser), and the module's kernels use numpy's error model (a division by zero gives inf, not
# an exception check in the loop; the stages test for non-finite values themselves).
_NUMPY_ERRORS = {"cache": True, "error_model": "numpy"}
# The segment sums may be reassociated (SIMD partial sums): round-off differs from a sequential sum,
# the conservation of the deposit does not (every particle's shares are added exactly once).
_SUMS = {**_NUMPY_ERRORS, "fastmath": {"reassoc", "contract"}}


@njit(**_NUMPY_ERRORS)
def _segment_end(cell, p, count):
    """One past the last particle of the segment that starts at particle p."""
    k = cell[p]
    q = p + 1
    while q < count and cell[q] == k:
        q += 1
    return q


@njit(**_NUMPY_ERRORS)
def _ascending(x):
    """Whether the particle positions are in ascending order."""
    down = 0
    for p in range(uint64(1), uint64(x.shape[0])):
        down += 1 if x[p] < x[p - uint64(1)] else 0
    return down == 0


@njit(**_NUMPY_ERRORS)
def _move(x, lo, hi, u0, u1, u2, w_a, w_b, three, tau, length):
    """Push the particles of one segment by tau times the interpolated velocity (weights w_a, w_b of
    the cells whose velocities are u0, u1, and for three-cell kernels 1 - w_a - w_b of u2),
    reflected at r = 0 (x -> -x) and at the wall (x -> 2L - x). A move that leaves the domain even so
    (a blow-up) is clipped into it (a non-finite one keeps its old position) and counted."""
    escaped = 0
    for p in range(uint64(lo), uint64(hi)):
        wa = w_a[p]
        if three:
            wb = w_b[p]
            u = wa * u0 + wb * u1 + (1.0 - wa - wb) * u2
        else:
            u = wa * u0 + (1.0 - wa) * u1
        x0 = x[p]
        xn = x0 + tau * u
        xn = -xn if xn < 0.0 else xn
        xn = 2.0 * length - xn if xn > length else xn
        inside = (xn >= 0.0) & (xn <= length)
        escaped += 0 if inside else 1
        clipped = min(max(xn, 0.0), length) if np.isfinite(xn) else x0
        x[p] = xn if inside else clipped
    return escaped


@njit(**_NUMPY_ERRORS)
def _take2(up, qp, frac, lo, hi, flip, alpha, beta, vn0, vn1, vo0, vo1, qn0, qn1, qo0, qo1):
    """Two-cell transfer for one segment: each particle's velocity and carried energy from the grid's
    new values (vn, qn) and, for FLIP-like transfers, its own plus the grid's increments (vo, qo:
    the old values), with the left weights ``frac``."""
    for p in range(uint64(lo), uint64(hi)):
        wl = frac[p]
        wr = 1.0 - wl
        vp = wl * vn0 + wr * vn1
        ep = wl * qn0 + wr * qn1
        if flip:
            vp = _blend(alpha, beta, up[p], vp, wl * vo0 + wr * vo1)
            ep = _blend(alpha, beta, qp[p], ep, wl * qo0 + wr * qo1)
        up[p] = vp
        qp[p] = ep


@njit(**_NUMPY_ERRORS)
def _weigh2(x, cell, frac, lo, hi, h, inv_h, length, n, sph):
    """Top-hat weights of one segment's particles at their (new) positions."""
    for p in range(uint64(lo), uint64(hi)):
        cell[p], frac[p] = _weights(x[p], h, inv_h, length, n, sph)


@njit(**_SUMS)
def _sums2(m, up, qp, frac, grad, lo, hi, affine, h):
    """The segment's deposit to its cell pair: mass, momentum and carried energy, left and right.

    APIC's affine velocity u_p + c_p d_i at the two centres, with d_i measured from the weights' own
    centre (d_left = -w_r h, d_right = w_l h), adds -/+ m w_l w_r h c_p: no momentum in all."""
    ml = mr = pl = pr = el = er = 0.0
    for p in range(uint64(lo), uint64(hi)):
        wl = frac[p]
        a = m[p] * wl
        b = m[p] * (1.0 - wl)
        ml += a
        mr += b
        pl += a * up[p]
        pr += b * up[p]
        el += a * qp[p]
        er += b * qp[p]
        if affine:
            c = a * (1.0 - wl) * h * grad[p]
            pl -= c
            pr += c
    return ml, mr, pl, pr, el, er


@njit(**_NUMPY_ERRORS)
def _fill(a, lo, hi, value):
    for p in range(uint64(lo), uint64(hi)):
        a[p] = value


@njit(**_NUMPY_ERRORS)
def lagrangian_stage(
    x, m, up, qp, cell, frac, grad, v_old, v_new, theta, q_old, q_new, alpha, h, length, tau, sph, mass, mom, qtot,
    affine=False,
):  # fmt: skip
    """Stage two: particles take velocity and specific energy from the grid with the top-hat
    kernel, move with the interpolated time-centred grid velocity (paper eq. 8, one explicit step
    x += tau U(x), reflected at r = 0 and at the wall), and are projected back with the same
    kernel, carrying mass, momentum and energy.

    Transfer (``alpha``, the FLIP fraction): each particle's velocity becomes

        u_p <- alpha (u_p + I[v^{n+1} - v^n]) + (1 - alpha) I[v^{n+1}],

    with I the kernel interpolation at the particle's position, and likewise its specific energy q
    with the grid's q^n, q^{n+1}. alpha = 0 (PIC) takes the new grid values; nothing of a particle
    but its mass survives a step. alpha = 1 (FLIP) keeps the particle's own values and adds the
    grid's increments, so the smoothing of a projection is not repeated every step.

    The energy carried is either the specific total energy E = eps + v^2/2 (``q`` = E: the
    transport conserves total energy exactly, and the kinetic energy that the velocity projection
    smooths away reappears as heat, the scheme viscosity) or the specific internal energy
    (``q`` = eps: heat is only what the Eulerian stage's pressure work makes, so smooth flow stays
    adiabatic, and the kinetic energy the projection smooths away is lost). The caller passes q^n and
    q^{n+1} of its carrier and turns the projected totals back into a grid state accordingly
    (:func:`grid_from_totals`).

    ``cell`` and ``frac`` hold each particle's kernel weights at its position (from the previous
    step's projection, or :func:`particle_weights`) and are updated for the new position, so the
    weights are computed once per particle and step. The work runs segment by segment (see above):
    correct in any particle order, and fast when the particles are ordered by position (see
    :func:`sort_particles`), when a segment is a cell's particles.

    Parameters
    ----------
    x, m : (np,) particle positions (updated in place) and masses.
    up, qp : (np,) particle velocity and specific energy: read if alpha > 0, and set to the values
        the particle deposits (so resampling, :mod:`pictune.kernels.resample`, knows them for PIC too).
    cell, frac : (np,) left cell and left fraction of each particle's kernel (updated in place).
    grad : (np,) work (APIC's velocity gradient of each particle).
    v_old, v_new, theta : (n,) grid velocity at t^n and t^{n+1}, and the time-centred velocity.
    q_old, q_new : (n,) the carried specific energy on the grid at t^n and t^{n+1}.
    alpha : float in [0, 1], the FLIP fraction.
    mass, mom, qtot : (n,) output: cell mass, momentum and carried energy after projection.
    affine : APIC (Jiang et al. 2015, in 1-D): the particle also takes the grid's velocity gradient
        c_p (between its two cells) and deposits the affine velocity u_p + c_p (x_i - x_p) to each
        cell centre x_i, so the projection does not average the velocity's slope away.

    Returns
    -------
    (code, ordered)
        OK, or ESCAPED if a particle moved more than the domain length in one step; and whether
        the moved particles are still in ascending order.
    """
    n = v_new.shape[0]
    count = x.shape[0]
    inv_h = 1.0 / h
    flip = alpha > 0.0
    beta = 1.0 - alpha
    escaped = 0
    p = 0
    while p < count:  # take and move, segment by segment of the old weights
        q = _segment_end(cell, p, count)
        k = cell[p]
        k2 = min(k + 1, n - 1)
        _take2(up, qp, frac, p, q, flip, alpha, beta, v_new[k], v_new[k2], v_old[k], v_old[k2], q_new[k],
               q_new[k2], q_old[k], q_old[k2])  # fmt: skip
        if affine:  # APIC's gradient of the grid velocity between the particle's cells
            _fill(grad, p, q, (v_new[k2] - v_new[k]) * inv_h if k2 != k else 0.0)
        escaped += _move(x, p, q, theta[k], theta[k2], 0.0, frac, frac, False, tau, length)
        _weigh2(x, cell, frac, p, q, h, inv_h, length, n, sph)
        p = q
    mass[:] = 0.0
    mom[:] = 0.0
    qtot[:] = 0.0
    p = 0
    while p < count:  # deposit, segment by segment of the new weights
        q = _segment_end(cell, p, count)
        k = cell[p]
        ml, mr, pl, pr, el, er = _sums2(m, up, qp, frac, grad, p, q, affine, h)
        mass[k] += ml
        mom[k] += pl
        qtot[k] += el
        if k + 1 < n:
            mass[k + 1] += mr
            mom[k + 1] += pr
            qtot[k + 1] += er
        p = q
    return (ESCAPED if escaped else OK), _ascending(x)


@njit(**_NUMPY_ERRORS)
def _take3(x, up, qp, frac, frac2, grad, lo, hi, flip, alpha, beta, affine, k, h, vn, vo, qn, qo):
    """Three-cell transfer for one segment (cells k, k + 1, k + 2 clipped to the last; ``vn`` etc.
    their values as 3-tuples), and APIC's gradient c_p = sum_i w_i v_i d_i / sum_i w_i d_i^2, with
    d_i = x_i - sum_j w_j x_j measured from the weights' centre (d_0 = -h (w_1 + 2 w_2)), so a
    uniform velocity has no gradient."""
    for p in range(uint64(lo), uint64(hi)):
        w0 = frac[p]
        w1 = frac2[p]
        w2 = 1.0 - w0 - w1
        vp = w0 * vn[0] + w1 * vn[1] + w2 * vn[2]
        ep = w0 * qn[0] + w1 * qn[1] + w2 * qn[2]
        if flip:
            vp = _blend(alpha, beta, up[p], vp, w0 * vo[0] + w1 * vo[1] + w2 * vo[2])
            ep = _blend(alpha, beta, qp[p], ep, w0 * qo[0] + w1 * qo[1] + w2 * qo[2])
        up[p] = vp
        qp[p] = ep
        if affine:
            d0 = (k + 0.5) * h - x[p]
            d0 -= w0 * d0 + w1 * (d0 + h) + w2 * (d0 + 2.0 * h)
            d1 = d0 + h
            d2 = d0 + 2.0 * h
            spread = w0 * d0 * d0 + w1 * d1 * d1 + w2 * d2 * d2
            slope = (w0 * vn[0] * d0 + w1 * vn[1] * d1 + w2 * vn[2] * d2) / spread
            grad[p] = slope if spread > 0.0 else 0.0


@njit(**_NUMPY_ERRORS)
def _weigh3(x, cell, frac, frac2, lo, hi, h, inv_h, length, n, sph, kernel):
    """Three-cell weights of one segment's particles at their (new) positions: the branch-free
    interior forms of :func:`_weights3` in a vectorised loop, then the exact routine for the
    particles within h of r = 0 or the wall (if there are any in the segment)."""
    if kernel == 1:  # NGP
        for p in range(uint64(lo), uint64(hi)):
            cell[p] = min(int(x[p] * inv_h), n - 1)
            frac[p] = 1.0
            frac2[p] = 0.0
        return
    clipped = 0
    for p in range(uint64(lo), uint64(hi)):
        xp = x[p]
        y = xp - h
        z = xp + h
        clipped += 0 if (y > 0.0) & (z < length) else 1
        k = int(max(y, 0.0) * inv_h)
        d0 = (k + 1) * h - y
        d2 = h - d0
        if sph:
            scale = inv_h * inv_h / (xp * xp + h * h / 6.0)
            w0 = d0 * d0 * (0.5 * y * y + (2.0 / 3.0) * y * d0 + 0.25 * d0 * d0) * scale
            w2 = d2 * d2 * (0.5 * z * z - (2.0 / 3.0) * z * d2 + 0.25 * d2 * d2) * scale
        else:
            w0 = 0.5 * d0 * d0 * inv_h * inv_h
            w2 = 0.5 * d2 * d2 * inv_h * inv_h
        cell[p] = min(k, n - 1)
        frac[p] = w0
        frac2[p] = 1.0 - w0 - w2
    if clipped:
        for p in range(lo, hi):
            cell[p], frac[p], frac2[p] = _weights3(x[p], h, inv_h, length, n, sph, kernel)


@njit(**_SUMS)
def _sums3(m, up, qp, frac, frac2, grad, lo, hi, affine, h):
    """The segment's deposit to its cell triple (mass, momentum, carried energy of each). APIC's
    affine velocity u_p + c_p d_i, d_i from the weights' centre as in :func:`_take3`: sum_i w_i d_i = 0,
    no momentum added."""
    m0 = m1 = m2 = p0 = p1 = p2 = e0 = e1 = e2 = 0.0
    for p in range(uint64(lo), uint64(hi)):
        w0 = frac[p]
        w1 = frac2[p]
        w2 = 1.0 - w0 - w1
        mp = m[p]
        mv = mp * up[p]
        me = mp * qp[p]
        m0 += mp * w0
        m1 += mp * w1
        m2 += mp * w2
        if affine:
            d0 = -h * (w1 + 2.0 * w2)
            mg = mp * grad[p]
            p0 += (mv + mg * d0) * w0
            p1 += (mv + mg * (d0 + h)) * w1
            p2 += (mv + mg * (d0 + 2.0 * h)) * w2
        else:
            p0 += mv * w0
            p1 += mv * w1
            p2 += mv * w2
        e0 += me * w0
        e1 += me * w1
        e2 += me * w2
    return m0, m1, m2, p0, p1, p2, e0, e1, e2


@njit(**_NUMPY_ERRORS)
def lagrangian_stage3(
    x, m, up, qp, cell, frac, frac2, grad, v_old, v_new, theta, q_old, q_new, alpha, h, length, tau, sph, kernel,
    mass, mom, qtot, affine=False,
):  # fmt: skip
    """Stage two with a three-cell kernel (NGP or the quadratic B-spline, :func:`_weights3`): the
    same transfer, push and projection as :func:`lagrangian_stage`, whose docstring states them.
    Indices beyond the last cell are clipped to it, as in the gather (the clipped kernel gives those
    cells nothing but round-off, which stays in the domain so that mass is conserved exactly)."""
    n = v_new.shape[0]
    count = x.shape[0]
    inv_h = 1.0 / h
    flip = alpha > 0.0
    beta = 1.0 - alpha
    escaped = 0
    p = 0
    while p < count:
        q = _segment_end(cell, p, count)
        k = cell[p]
        k1 = min(k + 1, n - 1)
        k2 = min(k + 2, n - 1)
        _take3(x, up, qp, frac, frac2, grad, p, q, flip, alpha, beta, affine, k, h,
               (v_new[k], v_new[k1], v_new[k2]), (v_old[k], v_old[k1], v_old[k2]),
               (q_new[k], q_new[k1], q_new[k2]), (q_old[k], q_old[k1], q_old[k2]))  # fmt: skip
        escaped += _move(x, p, q, theta[k], theta[k1], theta[k2], frac, frac2, True, tau, length)
        _weigh3(x, cell, frac, frac2, p, q, h, inv_h, length, n, sph, kernel)
        p = q
    mass[:] = 0.0
    mom[:] = 0.0
    qtot[:] = 0.0
    p = 0
    while p < count:
        q = _segment_end(cell, p, count)
        k = cell[p]
        m0, m1, m2, p0, p1, p2, e0, e1, e2 = _sums3(m, up, qp, frac, frac2, grad, p, q, affine, h)
        c1 = min(k + 1, n - 1)
        c2 = min(k + 2, n - 1)
        mass[k] += m0
        mom[k] += p0
        qtot[k] += e0
        mass[c1] += m1
        mom[c1] += p1
        qtot[c1] += e1
        mass[c2] += m2
        mom[c2] += p2
        qtot[c2] += e2
        p = q
    return (ESCAPED if escaped else OK), _ascending(x)


@njit(cache=True)
def sort_particles(x, m, up, qp, budget):
    """Restore ascending order of the particles (x, m, up, qp) by insertion sort, O(np + inversions);
    particles move by less than a cell per stable step, so there are few. Stops after ``budget``
    moves (a run whose particles are scrambled is blowing up, and order only affects speed, not
    results).

    Returns
    -------
    bool
        True if the particles are sorted on return.
    """
    moves = 0
    for p in range(1, x.shape[0]):
        xp = x[p]
        if xp >= x[p - 1]:
            continue
        mp, upp, qpp = m[p], up[p], qp[p]
        q = p - 1
        while q >= 0 and x[q] > xp:
            x[q + 1] = x[q]
            m[q + 1] = m[q]
            up[q + 1] = up[q]
            qp[q + 1] = qp[q]
            q -= 1
            moves += 1
        x[q + 1] = xp
        m[q + 1] = mp
        up[q + 1] = upp
        qp[q + 1] = qpp
        if moves > budget:
            return False
    return True


@njit(cache=True)
def grid_from_totals(mass, mom, etot, vol, rho, v, eps, internal=False):
    """Cell density, velocity and specific internal energy from projected totals: ``etot`` holds
    the projected total energy, or the projected internal energy when ``internal`` (the particles
    carry specific internal energy).

    Empty cells are vacuum (rho = v = eps = 0). A negative eps of round-off size relative to the
    specific total energy (|eps| < 1e-12 E/m: cancellation when kinetic energy dominates) is set to
    zero; a larger one is reported.

    Returns
    -------
    int
        OK or NEGATIVE_ENERGY.
    """
    code = OK
    for i in range(mass.shape[0]):
        mi = mass[i]
        if mi <= 0.0:
            rho[i] = 0.0
            v[i] = 0.0
            eps[i] = 0.0
            continue
        rho[i] = mi / vol[i]
        v[i] = mom[i] / mi
        e = etot[i] / mi if internal else etot[i] / mi - 0.5 * v[i] * v[i]
        if e < 0.0:
            if e > -1e-12 * abs(etot[i] / mi):
                e = 0.0
            else:
                code = NEGATIVE_ENERGY
        eps[i] = e
    return code


@njit(cache=True)
def deposit(x, m, q, h, length, n, sph, mass, total, kernel=0):
    """Project particles to the grid: cell mass and cell total of a per-particle specific quantity q,
    with the top-hat kernel (``kernel`` 0) or a three-cell one (:func:`_weights3`).

    Used at start-up (particles carry the scene's initial values) and by tests.
    """
    mass[:] = 0.0
    total[:] = 0.0
    inv_h = 1.0 / h
    if kernel != 0:
        for p in range(x.shape[0]):
            k, w0, w1 = _weights3(x[p], h, inv_h, length, n, sph, kernel)
            for j, w in ((k, w0), (k + 1, w1), (k + 2, 1.0 - w0 - w1)):
                if w != 0.0:
                    mass[min(j, n - 1)] += m[p] * w
                    total[min(j, n - 1)] += m[p] * q[p] * w
        return
    for p in range(x.shape[0]):
        k, wl = _weights(x[p], h, inv_h, length, n, sph)
        mass[k] += m[p] * wl
        total[k] += m[p] * q[p] * wl
        if wl < 1.0:
            mass[k + 1] += m[p] * (1.0 - wl)
            total[k + 1] += m[p] * q[p] * (1.0 - wl)


@njit(cache=True)
def total_energy(rho, v, eps, vol):
    """Total (kinetic + internal) energy on the grid."""
    s = 0.0
    for i in range(rho.shape[0]):
        s += rho[i] * vol[i] * (0.5 * v[i] * v[i] + eps[i])
    return s


@njit(cache=True)
def step(
    x, m, up, qp, cell, frac, frac2, grad, rho, v, eps, area, vol, h, length, tau, gamma, sph, paper_gradient, alpha,
    internal, kernel, affine, e_ref, energy_tol, v_new, theta, eps_new, mass, mom, etot, q_old, q_new,
):  # fmt: skip
    """One step of the two-stage PIC scheme of size ``tau`` (arguments as for :func:`advance`).

    Returns
    -------
    (code, completed)
        The return code, and whether the step completed (an energy-bound failure completes its
        step; the other failures stop inside it).
    """
    n = rho.shape[0]
    code = eulerian_stage(rho, v, eps, area, vol, h, tau, gamma, paper_gradient, v_new, theta, eps_new)
    if code != OK:
        return code, False
    for i in range(n):  # the carried energy on the grid, before and after stage one
        if internal:
            q_old[i] = eps[i]
            q_new[i] = eps_new[i]
        else:
            q_old[i] = eps[i] + 0.5 * v[i] * v[i]
            q_new[i] = eps_new[i] + 0.5 * v_new[i] * v_new[i]
    if kernel == 0:
        code, ordered = lagrangian_stage(
            x, m, up, qp, cell, frac, grad, v, v_new, theta, q_old, q_new, alpha, h, length, tau, sph, mass, mom,
            etot, affine,
        )  # fmt: skip
    else:
        code, ordered = lagrangian_stage3(
            x, m, up, qp, cell, frac, frac2, grad, v, v_new, theta, q_old, q_new, alpha, h, length, tau, sph, kernel,
            mass, mom, etot, affine,
        )  # fmt: skip
    if code != OK:
        return code, False
    if not ordered:
        sort_particles(x, m, up, qp, 64 * x.shape[0])
        all_weights(x, h, length, n, sph, kernel, cell, frac, frac2)
    code = grid_from_totals(mass, mom, etot, vol, rho, v, eps, internal)
    if code != OK:
        return code, False
    e = total_energy(rho, v, eps, vol)
    if not np.isfinite(e):
        return NONFINITE, False
    if abs(e - e_ref) > energy_tol * abs(e_ref):
        return ENERGY_GROWTH, True
    return OK, True


@njit(cache=True)
def all_weights(x, h, length, n, sph, kernel, cell, frac, frac2):
    """Every particle's kernel weights, for the kernel in use (0: the top-hat)."""
    if kernel == 0:
        particle_weights(x, h, length, n, sph, cell, frac)
    else:
        particle_weights3(x, h, length, n, sph, kernel, cell, frac, frac2)


@njit(cache=True)
def max_signal_speed(rho, v, eps, gamma):
    """max over the non-empty cells of c + |v|, with c^2 = gamma (gamma - 1) eps = gamma P / rho."""
    s = 0.0
    g = gamma * (gamma - 1.0)
    for i in range(rho.shape[0]):
        if rho[i] > 0.0:
            c = np.sqrt(max(g * eps[i], 0.0)) + abs(v[i])
            if c > s:
                s = c
    return s


@njit(cache=True)
def advance(
    x, m, up, qp, cell, frac, frac2, grad, rho, v, eps, area, vol, h, length, tau, gamma, sph, paper_gradient, alpha,
    internal, kernel, affine, nsteps, e_ref, energy_tol, v_new, theta, eps_new, mass, mom, etot, q_old, q_new,
):  # fmt: skip
    """Advance the full two-stage PIC scheme by ``nsteps`` steps of fixed size ``tau``.

    Stops at the first step that produces a non-finite value, a negative internal energy, a particle
    escaping the domain, or a total energy that differs from ``e_ref`` by more than
    ``energy_tol * e_ref`` (the instability criterion; how far stable runs drift, measured per
    scene: docs/metrics.md, "The energy bound").

    Parameters
    ----------
    x, m : particle positions (in place) and masses.
    up, qp : particle velocities and carried specific energies (in place; see
        :func:`lagrangian_stage`).
    cell, frac, frac2, grad : (np,) work arrays: the particles' kernel weights (frac2 for the
        three-cell kernels) and APIC's velocity gradients.
    rho, v, eps : (n,) grid state, updated in place.
    area, vol : face areas (n+1,) and cell volumes (n,): the effective volumes that turn
        projected mass into density (see pictune.pic.effective_volumes), used by both stages.
    alpha : the FLIP fraction (0: PIC, 1: FLIP).
    internal : the particles carry specific internal energy (else specific total energy).
    kernel : 0 the top-hat, 1 NGP, 2 the quadratic B-spline (pictune.pic.KERNELS).
    affine : APIC's affine velocity transfer (see :func:`lagrangian_stage`).
    nsteps : int
    e_ref, energy_tol : initial total energy and the relative bound on its change.
    v_new, theta, eps_new, mass, mom, etot, q_old, q_new : (n,) work arrays.

    Returns
    -------
    (code, steps)
        The return code and the number of completed steps.
    """
    all_weights(x, h, length, rho.shape[0], sph, kernel, cell, frac, frac2)
    for k in range(nsteps):
        code, completed = step(
            x, m, up, qp, cell, frac, frac2, grad, rho, v, eps, area, vol, h, length, tau, gamma, sph, paper_gradient,
            alpha, internal, kernel, affine, e_ref, energy_tol, v_new, theta, eps_new, mass, mom, etot, q_old, q_new,
        )  # fmt: skip
        if code != OK:
            return code, k + completed
    return OK, nsteps


@njit(cache=True)
def advance_to(
    x, m, up, qp, cell, frac, frac2, grad, rho, v, eps, area, vol, h, length, t, t_target, courant, gamma, sph,
    paper_gradient, alpha, internal, kernel, affine, max_steps, e_ref, energy_tol, v_new, theta, eps_new, mass, mom,
    etot, q_old, q_new,
):  # fmt: skip
    """Advance from time ``t`` to ``t_target`` with adaptive steps tau = courant h / max(c + |v|)
    (the local Courant number fixed; the last step shortened to land on ``t_target``), at most
    ``max_steps`` steps. Other arguments and the stopping rules as for :func:`advance`.

    Returns
    -------
    (code, steps, t, tau)
        The return code, the completed steps, the time reached and the size of the last step tried.
    """
    all_weights(x, h, length, rho.shape[0], sph, kernel, cell, frac, frac2)
    tau = 0.0
    for k in range(max_steps):
        if t >= t_target:
            return OK, k, t, tau
        speed = max_signal_speed(rho, v, eps, gamma)
        tau = courant * h / speed if speed > 0.0 else t_target - t
        if t + tau >= t_target * (1.0 - 1e-14):
            tau = t_target - t
        code, completed = step(
            x, m, up, qp, cell, frac, frac2, grad, rho, v, eps, area, vol, h, length, tau, gamma, sph, paper_gradient,
            alpha, internal, kernel, affine, e_ref, energy_tol, v_new, theta, eps_new, mass, mom, etot, q_old, q_new,
        )  # fmt: skip
        if completed:
            t = t_target if tau == t_target - t else t + tau
        if code != OK:
            return code, k + completed, t, tau
    return OK, max_steps, t, tau
