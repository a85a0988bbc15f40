"""numba kernels of the PIC method's stage two: the particles take velocity and energy from the grid
(the *transfer*), move, and are projected back onto the grid (the *deposit*).

A stage is four passes over the particles, each a loop the compiler can vectorise:

1. take: each particle's new velocity and carried energy and the velocity that moves it, from the
   grid at its old kernel weights;
2. move: every particle by tau times that velocity, reflected at r = 0 and at the wall;
3. weigh: the kernel weights at the new positions (and whether the moved particles are still in
   order: :func:`_descents`);
4. deposit: mass, momentum and carried energy onto the grid.

Take and deposit read grid values at each particle's cells. The particles are ordered by position,
so consecutive particles share their cells in runs (a cell's particles). With many particles per
cell (:data:`SEGMENT_MIN_PPC`) take and deposit run over these runs as *segments*: within a segment
the grid values are a few numbers, so the loops read and write only contiguous particle arrays,
with no gather and no scatter, and are vectorised, and a segment's deposit sums are reassociated
(SIMD partial sums). With few particles per cell a segment is too short for a vector loop to pay
its set-up: take, move and weigh run block by block (:data:`BLOCK`), so that a block stays in
cache through them, take reading a run's grid values once into registers (no gather), and the
deposit accumulates a run's sums in registers in one pass over all particles. The three-cell
deposit sums by segments from :data:`DEPOSIT3_MIN_PPC`, and the three-cell kernel's PIC takes by
runs at any count (measured faster: :data:`SEGMENT_MIN_PPC`). The
ways give the same results to round-off (``tests/test_variants.py``).

Loops index with unsigned integers (numba then adds no negative-index wraparound, which would stop
the vectoriser), and the kernels use numpy's error model (a division by zero gives inf rather than
an exception check in the loop; the stages test for non-finite values themselves). The stages call
their passes (:func:`_passes2`, :func:`_passes3`, inlined) in two branches: PIC's (not FLIP-like,
not affine) with the flags as constants, so that its compiled loops carry no test of them (at 4
particles per cell the step measured 0.93 times as long), and the other transfers' with the flags
as values (a branch for every combination of the flags compiled 7 s longer). The velocity that
moves a particle is needed only from its take to its move, within one block or segment, so
``push`` holds it at the particle's place in the block (``push[p - lo]``): the first entries of
the array are a scratch that stays in cache, and the step does not stream the array through memory.
"""

import numpy as np
from numba import njit, uint64

from .codes import ESCAPED, OK
from .weights import _weights, quadratic_weights, weights3_near_walls

_FAST = {"cache": True, "error_model": "numpy"}
# Segment sums may be reassociated: their round-off differs from a sequential sum's, the deposit's
# conservation does not (every particle's shares are added exactly once).
_SUMS = {**_FAST, "fastmath": {"reassoc", "contract"}}
# Mean particles per cell from which take and deposit run segment by segment: with the top-hat
# kernel for every transfer, with the three-cell kernel for FLIP and blends only. Stage two at 20000
# cells, both ways called in turn 22 times in one process (a /tmp script; median of the per-call
# ratios), time by segments over time particle by particle, the particles moving: top-hat PIC 2.14
# at 4 ppc, 1.52 at 8, 1.28 at 12, 1.06 at 16, 1.00 at 24, 0.99 at 32; top-hat blend 0.89 at 16,
# 0.83 at 32; quadratic PIC 1.99 at 8, 1.35 at 16, 1.12 at 24, 1.10 at 32, 1.05 at 48, 1.03 at 64
# (its take by runs reads three cells' values once, where the segment's vector loop pays its set-up
# for three products a particle); quadratic blend 1.05 at 16, 0.95 at 24, 0.92 at 32, 0.88 at 48.
SEGMENT_MIN_PPC = 20
# Mean particles per cell from which the three-cell deposit sums by segments (below it, a run's sums
# in registers in one pass, :func:`_deposit3_runs`). The quadratic kernel's PIC stage, both ways in
# turn 11 times from one state in one process (640,000 particles, a /tmp script; median of the
# per-call ratios), time in one pass over time by segments: 0.80 at ppc 4, 1.00 at 6, 0.87 to 1.03
# at 8, 1.01 at 12, 1.03 to 1.10 at 16, 0.97 at 32.
DEPOSIT3_MIN_PPC = 12
# Particles per block of the particle-by-particle passes: the block's arrays (about 60 bytes a
# particle) stay in the first-level cache from one pass to the next.
BLOCK = 512


@njit(cache=True, inline="always")
def _blend(alpha, beta, own, new, old):
    """The transfer of one particle value: alpha (own + new - old) + (1 - alpha) new, with new and old
    the grid's values at t^{n+1} and t^n interpolated to the particle (beta = 1 - alpha)."""
    return alpha * (own + new - old) + beta * new


@njit(**_FAST)
def _segment_end(cell, p, count):
    """One past the last particle of the segment that starts at particle p."""
    k = cell[p]
    q = p + 1
    while q < count and cell[q] == k:
        q += 1
    return q


@njit(**_FAST)
def _descents(x, lo, hi):
    """How many of particles lo to hi - 1 lie below the particle before them: the order check of
    the moved particles, counted block by block (or segment by segment) while the block is in cache,
    not in a pass of its own over all positions (which made the step at 1.3e6 particles about 1.1
    times as long: docs/performance.md)."""
    down = 0
    for p in range(uint64(max(lo, 1)), uint64(hi)):
        down += 1 if x[p] < x[p - uint64(1)] else 0
    return down


@njit(**_FAST)
def _move(x, push, lo, hi, tau, length):
    """Move particles lo to hi - 1 by tau push (particle p's velocity at push[p - lo]), reflected at
    r = 0 (x -> -x) and at the wall (x -> 2L - x). A move that leaves the domain even so (a blow-up)
    is clipped into it (a non-finite one keeps its old position) and counted; returns the count."""
    escaped = 0
    for p in range(uint64(lo), uint64(hi)):
        x0 = x[p]
        xn = x0 + tau * push[p - lo]
        xn = -xn if xn < 0.0 else xn
        xn = 2.0 * length - xn if xn > length else xn
        inside = (xn >= 0.0) & (xn <= length)
        escaped += 0 if inside else 1
        clipped = min(max(xn, 0.0), length) if np.isfinite(xn) else x0
        x[p] = xn if inside else clipped
    return escaped


@njit(**_FAST)
def _weigh2(x, cell, frac, lo, hi, h, length, n, sph):
    """Top-hat weights of particles lo to hi - 1 at their positions."""
    inv_h = 1.0 / h
    for p in range(uint64(lo), uint64(hi)):
        cell[p], frac[p] = _weights(x[p], h, inv_h, length, n, sph)


@njit(**_FAST)
def _weigh_ngp(x, cell, frac, lo, hi, h, n):
    """NGP weights of particles lo to hi - 1 as a two-cell pair: the cell holding each takes all
    (left fraction 1), its right neighbour nothing."""
    inv_h = 1.0 / h
    for p in range(uint64(lo), uint64(hi)):
        cell[p] = min(int(x[p] * inv_h), n - 1)
        frac[p] = 1.0


@njit(**_FAST, inline="always")
def _weigh3(x, cell, frac, frac2, lo, hi, h, length, n, sph, kernel):
    """Quadratic B-spline weights of particles lo to hi - 1 at their positions: a vectorised loop,
    then the exact routine where the interior form does not hold."""
    clipped = quadratic_weights(x, cell, frac, frac2, lo, hi, h, length, n, sph)
    if clipped:
        weights3_near_walls(x, cell, frac, frac2, lo, hi, h, length, n, sph, kernel, clipped)


# ---- two-cell (top-hat) transfer and deposit ------------------------------------------------


@njit(cache=True, inline="always")
def _take2_one(wl, own_v, own_q, flip, alpha, beta, vn0, vn1, vo0, vo1, qn0, qn1, qo0, qo1, t0, t1):
    """Two-cell transfer of one particle with left weight wl (its cells' values as scalars): its
    velocity and carried energy from the grid's new values (vn, qn) and, for FLIP-like transfers,
    its own plus the grid's increments (vo, qo: the old values); the velocity that moves it from
    theta (t)."""
    wr = 1.0 - wl
    vp = wl * vn0 + wr * vn1
    ep = wl * qn0 + wr * qn1
    if flip:
        vp = _blend(alpha, beta, own_v, vp, wl * vo0 + wr * vo1)
        ep = _blend(alpha, beta, own_q, ep, wl * qo0 + wr * qo1)
    return vp, ep, wl * t0 + wr * t1


@njit(**_FAST)
def _take2_segment(up, qp, push, frac, lo, hi, flip, alpha, beta, vn0, vn1, vo0, vo1, qn0, qn1, qo0, qo1, t0, t1):
    """:func:`_take2_one` for the particles of one segment, whose cells' values are scalars (the
    moving velocity of particle p to push[p - lo])."""
    for p in range(uint64(lo), uint64(hi)):
        up[p], qp[p], push[p - lo] = _take2_one(
            frac[p], up[p], qp[p], flip, alpha, beta, vn0, vn1, vo0, vo1, qn0, qn1, qo0, qo1, t0, t1
        )


@njit(**_FAST)
def _fill(a, lo, hi, value):
    for p in range(uint64(lo), uint64(hi)):
        a[p] = value


@njit(**_FAST)
def _take2(up, qp, push, grad, cell, frac, lo, hi, flip, alpha, beta, affine, inv_h, v_old, v_new, q_old, q_new,
           theta):  # fmt: skip
    """:func:`_take2_one` for particles lo to hi - 1, reading their cells' values once per run of
    consecutive particles that share a cell pair and holding them in registers (correct in any
    order; the moving velocity of particle p to push[p - lo]); and APIC's gradient of the grid
    velocity between a particle's two cells. A scalar loop: at 4 particles per cell it takes 1.5 ns
    a particle against 2.6 for the vectorised loop that gathers the ten values particle by particle
    (make bench's cases (2000, 4) and (20000, 4))."""
    n = v_new.shape[0]
    last = -1
    vn0 = vn1 = vo0 = vo1 = qn0 = qn1 = qo0 = qo1 = t0 = t1 = slope = 0.0
    for p in range(uint64(lo), uint64(hi)):
        k = cell[p]
        if k != last:
            k2 = min(k + 1, n - 1)
            vn0, vn1, vo0, vo1 = v_new[k], v_new[k2], v_old[k], v_old[k2]
            qn0, qn1, qo0, qo1 = q_new[k], q_new[k2], q_old[k], q_old[k2]
            t0, t1 = theta[k], theta[k2]
            slope = (vn1 - vn0) * inv_h if k2 != k else 0.0
            last = k
        up[p], qp[p], push[p - lo] = _take2_one(
            frac[p], up[p], qp[p], flip, alpha, beta, vn0, vn1, vo0, vo1, qn0, qn1, qo0, qo1, t0, t1
        )
        if affine:
            grad[p] = slope


@njit(**_SUMS)
def _sums2(m, up, qp, frac, grad, lo, hi, affine, h):
    """The deposit of one segment to its cell pair: mass, momentum and carried energy, left and
    right. APIC's affine velocity u_p + c_p d_i at the two centres, d_i measured from the weights'
    own centre (d_left = -w_r h, d_right = w_l h), adds -/+ m w_l w_r h c_p: no momentum in all."""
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


@njit(**_FAST)
def _deposit2(m, up, qp, cell, frac, grad, affine, h, mass, mom, qtot):
    """:func:`_sums2` over all particles in one pass, accumulated in registers while consecutive
    particles share a cell pair and added to the grid when the pair changes (correct in any order).
    The sums and their addition to the grid are written out here rather than calling helpers: at 4
    particles per cell, :func:`_sums2` called per segment made the whole step 1.2 times slower (8.5
    to 10.2 ns per particle-step), and a helper adding a pair's sums to the grid (arrays passed to a
    function cost a reference count each) twice as slow (7.3 to 14.7); finding each segment's end
    first made the deposit 1.2 times slower than this one pass (2.45 against 2.07 ns a particle)."""
    n = mass.shape[0]
    count = m.shape[0]
    if count == 0:
        return
    last = cell[0]
    ml = mr = pl = pr = el = er = 0.0
    for j in range(uint64(0), uint64(count)):
        k = cell[j]
        if k != last:
            mass[last] += ml
            mom[last] += pl
            qtot[last] += el
            if last + 1 < n:
                mass[last + 1] += mr
                mom[last + 1] += pr
                qtot[last + 1] += er
            ml = mr = pl = pr = el = er = 0.0
            last = k
        wl = frac[j]
        a = m[j] * wl
        b = m[j] * (1.0 - wl)
        ml += a
        mr += b
        pl += a * up[j]
        pr += b * up[j]
        el += a * qp[j]
        er += b * qp[j]
        if affine:
            c = a * (1.0 - wl) * h * grad[j]
            pl -= c
            pr += c
    mass[last] += ml
    mom[last] += pl
    qtot[last] += el
    if last + 1 < n:
        mass[last + 1] += mr
        mom[last + 1] += pr
        qtot[last + 1] += er


@njit(**_FAST, inline="always")
def _passes2(x, up, qp, cell, frac, grad, push, v_old, v_new, theta, q_old, q_new, alpha, beta, h, length, tau, sph,
             segments, ngp, flip, affine):  # fmt: skip
    """Take, move and weigh of :func:`lagrangian_stage` (segment by segment, or block by block);
    returns the count of escaped particles and the count of descents of the moved particles
    (:func:`_descents`)."""
    n = v_new.shape[0]
    count = x.shape[0]
    inv_h = 1.0 / h
    escaped = 0
    down = 0
    if segments:
        p = 0
        while p < count:
            q = _segment_end(cell, p, count)
            k = cell[p]
            k2 = min(k + 1, n - 1)
            _take2_segment(up, qp, push, frac, p, q, flip, alpha, beta, v_new[k], v_new[k2], v_old[k], v_old[k2],
                           q_new[k], q_new[k2], q_old[k], q_old[k2], theta[k], theta[k2])  # fmt: skip
            if affine:
                _fill(grad, p, q, (v_new[k2] - v_new[k]) * inv_h if k2 != k else 0.0)
            # move and weigh the segment while it is in cache
            escaped += _move(x, push, p, q, tau, length)
            if ngp:
                _weigh_ngp(x, cell, frac, p, q, h, n)
            else:
                _weigh2(x, cell, frac, p, q, h, length, n, sph)
            down += _descents(x, p, q)
            p = q
    else:
        for lo in range(0, count, BLOCK):  # blocks that stay in cache through the three passes
            hi = min(lo + BLOCK, count)
            _take2(up, qp, push, grad, cell, frac, lo, hi, flip, alpha, beta, affine, inv_h, v_old, v_new, q_old,
                   q_new, theta)  # fmt: skip
            escaped += _move(x, push, lo, hi, tau, length)
            if ngp:
                _weigh_ngp(x, cell, frac, lo, hi, h, n)
            else:
                _weigh2(x, cell, frac, lo, hi, h, length, n, sph)
            down += _descents(x, lo, hi)
    return escaped, down


@njit(**_FAST)
def stage_two(
    x, m, up, qp, cell, frac, frac2, grad, push, v_old, v_new, theta, q_old, q_new, alpha, h, length, tau, sph,
    kernel, mass, mom, qtot, affine=False, segment_min_ppc=SEGMENT_MIN_PPC, deposit_min_ppc=DEPOSIT3_MIN_PPC,
):  # fmt: skip
    """Stage two with the kernel in use (0 the top-hat, 1 NGP, 2 the quadratic B-spline), arguments
    as for :func:`lagrangian_stage3`. NGP's weights are a two-cell pair whose right cell takes
    nothing, so NGP runs the top-hat's two-cell loops (:func:`lagrangian_stage` with ``ngp``) and
    not the three-cell ones with two zero weights; its APIC term vanishes (a one-cell weight has no
    spread: the three-cell form's slope is 0 too), so APIC with NGP is PIC with NGP."""
    if kernel == 2:
        return lagrangian_stage3(
            x, m, up, qp, cell, frac, frac2, grad, push, v_old, v_new, theta, q_old, q_new, alpha, h, length, tau,
            sph, kernel, mass, mom, qtot, affine, segment_min_ppc, deposit_min_ppc,
        )  # fmt: skip
    return lagrangian_stage(
        x, m, up, qp, cell, frac, grad, push, v_old, v_new, theta, q_old, q_new, alpha, h, length, tau, sph, mass,
        mom, qtot, affine and kernel == 0, segment_min_ppc, kernel == 1,
    )  # fmt: skip


@njit(**_FAST)
def lagrangian_stage(
    x, m, up, qp, cell, frac, grad, push, v_old, v_new, theta, q_old, q_new, alpha, h, length, tau, sph, mass, mom,
    qtot, affine=False, segment_min_ppc=SEGMENT_MIN_PPC, ngp=False,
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
    (:func:`pictune.kernels.pic.grid_from_totals`).

    ``cell`` and ``frac`` hold each particle's kernel weights at its position (from the previous
    step's projection, or :func:`pictune.kernels.weights.particle_weights`) and are updated for the
    new position, so the weights are computed once per particle and step. Correct in any particle
    order, and fast when the particles are ordered by position (see
    :func:`pictune.kernels.pic.sort_particles`).

    Parameters
    ----------
    x, m : (np,) particle positions (updated in place) and masses.
    up, qp : (np,) particle velocity and specific energy: read if alpha > 0, and set to the values
        the particle deposits (so resampling, :mod:`pictune.kernels.resample`, knows them for PIC too).
    cell, frac : (np,) left cell and left fraction of each particle's kernel (updated in place).
    grad, push : (np,) work: APIC's velocity gradient, and the velocities that move the particles (a
        block's at the start of the array: see the module's docstring).
    v_old, v_new, theta : (n,) grid velocity at t^n and t^{n+1}, and the time-centred velocity.
    q_old, q_new : (n,) the carried specific energy on the grid at t^n and t^{n+1}.
    alpha : float in [0, 1], the FLIP fraction.
    mass, mom, qtot : (n,) output: cell mass, momentum and carried energy after projection.
    affine : APIC (Jiang et al. 2015, in 1-D): the particle also takes the grid's velocity gradient
        c_p (between its two cells) and deposits the affine velocity u_p + c_p (x_i - x_p) to each
        cell centre x_i, so the projection does not average the velocity's slope away.
    segment_min_ppc : mean particles per cell from which take and deposit run by segments (see the
        module's docstring; a parameter so that the tests can compare the two ways).
    ngp : the nearest-grid-point kernel instead of the top-hat: the same loops with one-cell weights
        (left fraction 1; see :func:`stage_two`).

    Returns
    -------
    (code, ordered)
        OK, or ESCAPED if a particle moved more than the domain length in one step; and whether
        the moved particles are still in ascending order.
    """
    n = v_new.shape[0]
    count = x.shape[0]
    flip = alpha > 0.0
    beta = 1.0 - alpha
    segments = count >= segment_min_ppc * n
    # PIC's passes with its flags as constants, so that the compiled loops carry no test of them
    if flip or affine:
        escaped, down = _passes2(x, up, qp, cell, frac, grad, push, v_old, v_new, theta, q_old, q_new, alpha, beta,
                                 h, length, tau, sph, segments, ngp, flip, affine)  # fmt: skip
    else:
        escaped, down = _passes2(x, up, qp, cell, frac, grad, push, v_old, v_new, theta, q_old, q_new, alpha, beta,
                                 h, length, tau, sph, segments, ngp, False, False)  # fmt: skip
    mass[:] = 0.0
    mom[:] = 0.0
    qtot[:] = 0.0
    if segments:
        p = 0
        while p < count:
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
    else:
        _deposit2(m, up, qp, cell, frac, grad, affine, h, mass, mom, qtot)
    return (ESCAPED if escaped else OK), down == 0


# ---- three-cell (NGP, quadratic B-spline) transfer and deposit ---------------------------------


@njit(cache=True, inline="always")
def _take3_one(x, w0, w1, k, h, flip, alpha, beta, affine, own_v, own_q, vn, vo, qn, qo, th):
    """The transfer of one particle with three-cell weights (w0, w1, 1 - w0 - w1) at cells
    k, k + 1, k + 2 (clipped to the last; vn etc. their values as 3-tuples): (velocity, carried
    energy, moving velocity, APIC's gradient). The gradient is c_p = sum_i w_i v_i d_i / sum_i w_i
    d_i^2 with d_i = x_i - sum_j w_j x_j measured from the weights' centre, so a uniform velocity
    has no gradient."""
    w2 = 1.0 - w0 - w1
    vp = w0 * vn[0] + w1 * vn[1] + w2 * vn[2]
    ep = w0 * qn[0] + w1 * qn[1] + w2 * qn[2]
    if flip:
        vp = _blend(alpha, beta, own_v, vp, w0 * vo[0] + w1 * vo[1] + w2 * vo[2])
        ep = _blend(alpha, beta, own_q, ep, w0 * qo[0] + w1 * qo[1] + w2 * qo[2])
    u = w0 * th[0] + w1 * th[1] + w2 * th[2]
    slope = 0.0
    if affine:
        d0 = (k + 0.5) * h - x
        d0 -= w0 * d0 + w1 * (d0 + h) + w2 * (d0 + 2.0 * h)
        d1 = d0 + h
        d2 = d0 + 2.0 * h
        spread = w0 * d0 * d0 + w1 * d1 * d1 + w2 * d2 * d2
        slope = (w0 * vn[0] * d0 + w1 * vn[1] * d1 + w2 * vn[2] * d2) / spread
        slope = slope if spread > 0.0 else 0.0
    return vp, ep, u, slope


@njit(**_FAST)
def _take3_segment(x, up, qp, push, grad, frac, frac2, lo, hi, k, h, flip, alpha, beta, affine, vn, vo, qn, qo, th):
    for p in range(uint64(lo), uint64(hi)):
        up[p], qp[p], push[p - lo], g = _take3_one(
            x[p], frac[p], frac2[p], k, h, flip, alpha, beta, affine, up[p], qp[p], vn, vo, qn, qo, th
        )
        if affine:
            grad[p] = g


@njit(**_FAST)
def _take3(x, up, qp, push, grad, cell, frac, frac2, lo, hi, h, flip, alpha, beta, affine, v_old, v_new, q_old,
           q_new, theta):  # fmt: skip
    """:func:`_take3_one` for particles lo to hi - 1, reading their cells' values once per run of
    consecutive particles that share a cell triple (as :func:`_take2`)."""
    n = v_new.shape[0]
    last = -1
    vn = vo = qn = qo = th = (0.0, 0.0, 0.0)
    for p in range(uint64(lo), uint64(hi)):
        k = cell[p]
        if k != last:
            k1 = min(k + 1, n - 1)
            k2 = min(k + 2, n - 1)
            vn = (v_new[k], v_new[k1], v_new[k2])
            vo = (v_old[k], v_old[k1], v_old[k2])
            qn = (q_new[k], q_new[k1], q_new[k2])
            qo = (q_old[k], q_old[k1], q_old[k2])
            th = (theta[k], theta[k1], theta[k2])
            last = k
        up[p], qp[p], push[p - lo], g = _take3_one(
            x[p], frac[p], frac2[p], k, h, flip, alpha, beta, affine, up[p], qp[p], vn, vo, qn, qo, th
        )
        if affine:
            grad[p] = g


@njit(**_SUMS)
def _sums3(m, up, qp, frac, frac2, grad, lo, hi, affine, h):
    """The deposit of one segment to its cell triple: mass, momentum and carried energy of each
    cell (nine scalar sums, so that the loop vectorises). APIC's affine velocity u_p + c_p d_i, d_i
    from the weights' centre (d_0 = -h (w_1 + 2 w_2)): sum_i w_i d_i = 0, no momentum added."""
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


@njit(**_FAST)
def _deposit3_runs(m, up, qp, cell, frac, frac2, grad, affine, h, mass, mom, qtot):
    """:func:`_sums3` over all particles in one pass, a run of particles that share a cell triple
    summed in registers and added to the grid when the triple changes (correct in any order), for
    few particles a cell, where two calls a segment (its sums and :func:`_add3`) cost more than the
    sums: at ppc 4 the deposit by segments was a fifth of the quadratic kernel's step (perf)."""
    n = mass.shape[0]
    count = m.shape[0]
    if count == 0:
        return
    last = cell[0]
    m0 = m1 = m2 = p0 = p1 = p2 = e0 = e1 = e2 = 0.0
    for j in range(uint64(0), uint64(count)):
        k = cell[j]
        if k != last:
            c1 = min(last + 1, n - 1)
            c2 = min(last + 2, n - 1)
            mass[last] += m0
            mass[c1] += m1
            mass[c2] += m2
            mom[last] += p0
            mom[c1] += p1
            mom[c2] += p2
            qtot[last] += e0
            qtot[c1] += e1
            qtot[c2] += e2
            m0 = m1 = m2 = p0 = p1 = p2 = e0 = e1 = e2 = 0.0
            last = k
        w0 = frac[j]
        w1 = frac2[j]
        w2 = 1.0 - w0 - w1
        mp = m[j]
        mv = mp * up[j]
        me = mp * qp[j]
        m0 += mp * w0
        m1 += mp * w1
        m2 += mp * w2
        if affine:
            d0 = -h * (w1 + 2.0 * w2)
            mg = mp * grad[j]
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
    c1 = min(last + 1, n - 1)
    c2 = min(last + 2, n - 1)
    mass[last] += m0
    mass[c1] += m1
    mass[c2] += m2
    mom[last] += p0
    mom[c1] += p1
    mom[c2] += p2
    qtot[last] += e0
    qtot[c1] += e1
    qtot[c2] += e2


@njit(**_FAST)
def _add3(k, n, s, mass, mom, qtot):
    """Add a cell triple's sums to the grid totals, indices clipped to the last cell as in the gather
    (the clipped kernel gives cells beyond it nothing but round-off, which stays in the domain so
    that mass is conserved exactly)."""
    c1 = min(k + 1, n - 1)
    c2 = min(k + 2, n - 1)
    mass[k] += s[0]
    mass[c1] += s[1]
    mass[c2] += s[2]
    mom[k] += s[3]
    mom[c1] += s[4]
    mom[c2] += s[5]
    qtot[k] += s[6]
    qtot[c1] += s[7]
    qtot[c2] += s[8]


@njit(**_FAST, inline="always")
def _passes3(x, up, qp, cell, frac, frac2, grad, push, v_old, v_new, theta, q_old, q_new, alpha, beta, h, length, tau,
             sph, kernel, segments, flip, affine):  # fmt: skip
    """Take, move and weigh of :func:`lagrangian_stage3` (as :func:`_passes2`)."""
    n = v_new.shape[0]
    count = x.shape[0]
    escaped = 0
    down = 0
    if segments:
        p = 0
        while p < count:
            q = _segment_end(cell, p, count)
            k = cell[p]
            k1 = min(k + 1, n - 1)
            k2 = min(k + 2, n - 1)
            _take3_segment(x, up, qp, push, grad, frac, frac2, p, q, k, h, flip, alpha, beta, affine,
                           (v_new[k], v_new[k1], v_new[k2]), (v_old[k], v_old[k1], v_old[k2]),
                           (q_new[k], q_new[k1], q_new[k2]), (q_old[k], q_old[k1], q_old[k2]),
                           (theta[k], theta[k1], theta[k2]))  # fmt: skip
            escaped += _move(x, push, p, q, tau, length)
            _weigh3(x, cell, frac, frac2, p, q, h, length, n, sph, kernel)
            down += _descents(x, p, q)
            p = q
    else:
        for lo in range(0, count, BLOCK):
            hi = min(lo + BLOCK, count)
            _take3(x, up, qp, push, grad, cell, frac, frac2, lo, hi, h, flip, alpha, beta, affine, v_old, v_new,
                   q_old, q_new, theta)  # fmt: skip
            escaped += _move(x, push, lo, hi, tau, length)
            _weigh3(x, cell, frac, frac2, lo, hi, h, length, n, sph, kernel)
            down += _descents(x, lo, hi)
    return escaped, down


@njit(**_FAST)
def lagrangian_stage3(
    x, m, up, qp, cell, frac, frac2, grad, push, v_old, v_new, theta, q_old, q_new, alpha, h, length, tau, sph,
    kernel, mass, mom, qtot, affine=False, segment_min_ppc=SEGMENT_MIN_PPC, deposit_min_ppc=DEPOSIT3_MIN_PPC,
):  # fmt: skip
    """Stage two with the three-cell quadratic B-spline (``kernel`` 2,
    :func:`pictune.kernels.weights._weights3`): the same transfer, push and projection as
    :func:`lagrangian_stage`, whose docstring states them. (NGP runs the two-cell stage:
    :func:`stage_two`.) ``deposit_min_ppc``: the mean particles per cell from which the deposit sums
    by segments (:data:`DEPOSIT3_MIN_PPC`; a parameter so that the tests can compare the two ways)."""
    n = v_new.shape[0]
    count = x.shape[0]
    flip = alpha > 0.0
    beta = 1.0 - alpha
    segments = flip and count >= segment_min_ppc * n  # PIC by runs at any count (SEGMENT_MIN_PPC)
    # PIC's passes with its flags as constants, so that the compiled loops carry no test of them
    # (and without the segment path: the three-cell PIC takes by runs at any count)
    if flip or affine:
        escaped, down = _passes3(x, up, qp, cell, frac, frac2, grad, push, v_old, v_new, theta, q_old, q_new, alpha,
                                 beta, h, length, tau, sph, kernel, segments, flip, affine)  # fmt: skip
    else:
        escaped, down = _passes3(x, up, qp, cell, frac, frac2, grad, push, v_old, v_new, theta, q_old, q_new, alpha,
                                 beta, h, length, tau, sph, kernel, False, False, False)  # fmt: skip
    mass[:] = 0.0
    mom[:] = 0.0
    qtot[:] = 0.0
    if count >= deposit_min_ppc * n:
        p = 0
        while p < count:
            q = _segment_end(cell, p, count)
            _add3(cell[p], n, _sums3(m, up, qp, frac, frac2, grad, p, q, affine, h), mass, mom, qtot)
            p = q
    else:
        _deposit3_runs(m, up, qp, cell, frac, frac2, grad, affine, h, mass, mom, qtot)
    return (ESCAPED if escaped else OK), down == 0
