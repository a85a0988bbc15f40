"""numba kernels of the adiabat (entropy) carrier, ``energy_carrier = 'entropy'``: a dual-energy
PIC in which each particle carries its entropic function A = P^(1/gamma) / rho = K^(1/gamma)
(K = P / rho^gamma, the adiabat) instead of taking an energy back from the grid every step.

Why: every other carrier remaps a particle's energy through the grid at every step, so a hot
particle keeps exchanging heat with its cooler neighbours even where the flow is smooth and
adiabatic (the scheme's heat conduction, which drains the paper's hot cavity). In smooth flow the
entropy of a fluid element is constant; only shocks raise it. So here nothing but a shock changes a
particle's A.

The step (:func:`pictune.kernels.pic.step` with the entropy carrier):

1. stage one as for the total-energy carrier (the grid's pressure is the particles', below): the
   grid's new velocity v^{n+1};
2. stage two (:func:`entropy_stage_two`): each particle takes its velocity as the transfer says
   (PIC, a blend, XPIC's filtered PIC), keeps its A but for the shock increment dA of its cells
   (A_p += I[dA], exactly 0 where dA = 0), moves (with I[v^{n+1}]: kick, then drift), and deposits
   its mass, momentum and m_p A_p; it also deposits m_p I[v^{n+1}^2 / 2]_p, the grid's kinetic
   energy at the particle (the *shadow* energy, which no particle keeps: what of it the deposited
   momentum does not carry, >= 0 for PIC by Jensen's inequality, is the kinetic energy the velocity
   transfer removed);
3. the grid (:func:`grid_from_entropy`): rho = mass / V, v = mom / mass, and the pressure from the
   particles' adiabats and masses, P_i = (sum_p m_p A_p w_ip / V_i)^gamma (Hopkins 2013's
   pressure-entropy form: a cell that holds several adiabats at one pressure reads that pressure).
   Where the shock detector (:func:`shock_flags`) flags a cell and the transfer removed kinetic
   energy there (e_E = e_K + E_shadow / mass - v^2 / 2 exceeds the adiabats' e_K = P_i / ((gamma - 1)
   rho_i)), the cell takes e_E (the removed kinetic energy becomes heat, so the cell's total energy is
   conserved through the transfer) and the particles in it receive, at the next step's take, the
   entropy increment dA_i = A(rho_i, e_E) - A_i >= 0: the kinetic energy the transfer removed
   decides how much entropy the shock makes, and it is never taken away (dA < 0 is never applied).

What it conserves: mass to round-off (the deposit); the sum of m_p A_p through the transfer where
no cell is flagged; total energy in the flagged cells where the shock heats (there the removed
kinetic energy becomes heat). Elsewhere it is not conservative: the kinetic energy that the
velocity transfer smooths away is lost (no heat where the flow is adiabatic), and stage one's
pressure work and the particles' compression differ by truncation error. The driver records the
drift of the total energy and the energy the shock switch added in every run file.

Ryu, Ostriker, Kang and Cen, ApJ 414 (1993) 1; Bryan et al., Comput. Phys. Commun. 89 (1995) 149;
Springel and Hernquist, MNRAS 333 (2002) 649; Hopkins, MNRAS 428 (2013) 2840.
"""

import numpy as np
from numba import njit, uint64

from .codes import ESCAPED, NEGATIVE_ENERGY, NONFINITE, OK
from .transfer import BLOCK, DEPOSIT3_MIN_PPC, _descents, _move, _segment_end, _weigh2, _weigh3, _weigh_ngp

_FAST = {"cache": True, "error_model": "numpy"}
# Mean particles per cell from which the two-cell kernels' stage two runs by segments (below it,
# block by block with the deposit fused in). The stage at 640,000 particles, both ways called in
# turn 9 times from one state in one process (a /tmp script; median of the per-call ratios), time
# by segments over time by blocks, for the carrier with PIC's transfer and with the half blend and
# the drift correction: 1.24 at ppc 4, 1.33 and 1.41 at 8, 1.23 and 1.25 at 12, 0.87 and 0.92 at 16,
# 0.81 and 0.80 at 24, 0.73 at 32 (PIC's own crossover, SEGMENT_MIN_PPC of transfer, is higher).
SEGMENT_MIN_PPC = 16
# Segment sums may be reassociated (vectorised): their round-off differs from a sequential sum's,
# the deposit's conservation does not (as pictune.kernels.transfer._SUMS).
_SUMS = {**_FAST, "fastmath": {"reassoc", "contract"}}


@njit(**_FAST)
def _block2(x, m, up, ap, cell, frac, push, es, lo, hi, v_old, v_new, theta, a_old, a_new, e_new, alpha,
            flip, press, pgrad, rho, drift, h, tau):  # fmt: skip
    """Take and deposit of the two-cell kernels for particles lo to hi - 1 (the take before their
    move, the deposit after it: the caller moves and weighs them in between, see
    :func:`entropy_stage_two`). Take: the velocity (PIC, or a blend with the FLIP fraction alpha),
    the adiabat's increment I[a_new - a_old] and the shadow energy I[e_new] (to es[p - lo]), the
    moving velocity to push[p - lo]; cell values read once per run of particles sharing a cell.
    (A take segment by segment, a vector loop per run of particles sharing a cell as PIC's, made
    the step at 20,000 cells and ppc 32 1.1 times as long: a /tmp script timing the kernels
    before and after in one process.)"""
    n = v_new.shape[0]
    beta = 1.0 - alpha
    last = -1
    vn0 = vn1 = vo0 = vo1 = da0 = da1 = en0 = en1 = t0 = t1 = 0.0
    gc = g0 = g1 = r0 = r1 = 0.0
    on = False
    shocked = False
    o = uint64(lo)
    for p in range(o, uint64(hi)):
        k = cell[p]
        if k != last:
            k2 = min(k + 1, n - 1)
            vn0, vn1, vo0, vo1 = v_new[k], v_new[k2], v_old[k], v_old[k2]
            da0, da1 = a_new[k] - a_old[k], a_new[k2] - a_old[k2]
            shocked = (da0 != 0.0) | (da1 != 0.0)
            en0, en1 = e_new[k], e_new[k2]
            t0, t1 = theta[k], theta[k2]
            on = drift > 0.0 and k + 1 < n
            if on:  # the linear interpolant's slope, and the central gradient and density to interpolate
                gc = (press[k + 1] - press[k]) / h
                g0, g1, r0, r1 = pgrad[k], pgrad[k + 1], rho[k], rho[k + 1]
            last = k
        wl = frac[p]
        wr = 1.0 - wl
        vp = wl * vn0 + wr * vn1
        if flip:
            vp = alpha * (up[p] + vp - (wl * vo0 + wr * vo1)) + beta * vp
        up[p] = vp
        if shocked:  # dA is exactly 0 outside the flagged cells: A kept bit for bit without the add
            ap[p] += wl * da0 + wr * da1
        es[p - o] = wl * en0 + wr * en1
        push[p - o] = wl * t0 + wr * t1
        if on:
            rp = wl * r0 + wr * r1
            if rp > 0.0:
                push[p - o] -= drift * tau * (gc - (wl * g0 + wr * g1)) / rp


@njit(**_SUMS)
def _sums2(m, up, ap, frac, es, lo, hi, off):
    """The deposit of one segment (particles lo to hi - 1, sharing a cell pair) with two-cell
    weights: mass, momentum, m A and the shadow energy, left and right (eight scalar sums, so that
    the loop vectorises; es of particle p at es[p - off])."""
    # an unsigned offset: with es[p - off] (p unsigned, off signed, so a signed index that numba
    # wraps if negative) the deposit took 4.1 against 2.6 ns a particle (a /tmp script, 20000
    # cells, ppc 32)
    o = uint64(off)
    ml = mr = pl = pr = al = ar = el = er = 0.0
    for p in range(uint64(lo), uint64(hi)):
        a = m[p] * frac[p]
        b = m[p] - a
        u = up[p]
        w = ap[p]
        e = es[p - o]
        ml += a
        mr += b
        pl += a * u
        pr += b * u
        al += a * w
        ar += b * w
        el += a * e
        er += b * e
    return ml, mr, pl, pr, al, ar, el, er


@njit(**_FAST)
def _deposit2(m, up, ap, cell, frac, es, lo, hi, off, mass, mom, atot, etot):
    """The deposit of particles lo to hi - 1 with two-cell weights: mass, momentum, m A and the
    shadow energy (of particle p at es[p - off]), segment by segment of particles that share a cell
    (:func:`_sums2`). Summed in registers particle by particle instead, the deposit at 20,000 cells
    and ppc 32 took about twice as long (a /tmp script: 4.6 against 2.1 ns a particle with the
    three-cell weights). The sums are added to the grid here, not by a helper: arrays passed to an
    inlined helper cost two reference counts each per call, which were 14% of the step's time
    (perf, the variants' case at ppc 32)."""
    n = mass.shape[0]
    p = lo
    while p < hi:
        q = _segment_end(cell, p, hi)
        ml, mr, pl, pr, al, ar, el, er = _sums2(m, up, ap, frac, es, p, q, off)
        k = cell[p]
        mass[k] += ml
        mom[k] += pl
        atot[k] += al
        etot[k] += el
        if k + 1 < n:
            mass[k + 1] += mr
            mom[k + 1] += pr
            atot[k + 1] += ar
            etot[k + 1] += er
        p = q


@njit(**_FAST)
def _deposit2_runs(m, up, ap, cell, frac, es, lo, hi, off, mass, mom, atot, etot):
    """:func:`_deposit2` in one pass, a run of particles that share a cell summed in registers and
    added to the grid when the cell changes (correct in any order), for few particles a cell, where a
    call of :func:`_sums2` per segment costs more than its sums: at 20,000 cells and ppc 4 the
    deposit by segments was 30% of the carrier's step (perf), as in PIC's
    :func:`pictune.kernels.transfer._deposit2`."""
    n = mass.shape[0]
    if hi <= lo:
        return
    o = uint64(off)
    last = cell[lo]
    ml = mr = pl = pr = al = ar = el = er = 0.0
    for p in range(uint64(lo), uint64(hi)):
        k = cell[p]
        if k != last:
            mass[last] += ml
            mom[last] += pl
            atot[last] += al
            etot[last] += el
            if last + 1 < n:
                mass[last + 1] += mr
                mom[last + 1] += pr
                atot[last + 1] += ar
                etot[last + 1] += er
            ml = mr = pl = pr = al = ar = el = er = 0.0
            last = k
        a = m[p] * frac[p]
        b = m[p] - a
        u = up[p]
        w = ap[p]
        e = es[p - o]
        ml += a
        mr += b
        pl += a * u
        pr += b * u
        al += a * w
        ar += b * w
        el += a * e
        er += b * e
    mass[last] += ml
    mom[last] += pl
    atot[last] += al
    etot[last] += el
    if last + 1 < n:
        mass[last + 1] += mr
        mom[last + 1] += pr
        atot[last + 1] += ar
        etot[last + 1] += er


@njit(**_FAST)
def _take2_segment(up, ap, es, push, frac, lo, hi, flip, alpha, beta, vn0, vn1, vo0, vo1, da0, da1, en0, en1, t0, t1,
                   on, gc, g0, g1, r0, r1, drift, tau):  # fmt: skip
    """:func:`_block2`'s take for the particles of one segment (lo to hi - 1, sharing a cell pair
    whose values are the scalars), as vector loops: the velocity, the shadow energy (to es[p]) and
    the moving velocity (to push[p - lo]); then the adiabat's increment where the cells have one, and
    the drift correction where it applies. The same operations in the same order as :func:`_block2`,
    so the two give the same take bit for bit."""
    o = uint64(lo)
    for p in range(o, uint64(hi)):
        wl = frac[p]
        wr = 1.0 - wl
        vp = wl * vn0 + wr * vn1
        if flip:
            vp = alpha * (up[p] + vp - (wl * vo0 + wr * vo1)) + beta * vp
        up[p] = vp
        es[p] = wl * en0 + wr * en1
        push[p - o] = wl * t0 + wr * t1
    if (da0 != 0.0) | (da1 != 0.0):  # exactly 0 outside the flagged cells: A kept bit for bit
        for p in range(o, uint64(hi)):
            wl = frac[p]
            ap[p] += wl * da0 + (1.0 - wl) * da1
    if on:
        for p in range(o, uint64(hi)):
            wl = frac[p]
            wr = 1.0 - wl
            rp = wl * r0 + wr * r1
            if rp > 0.0:
                push[p - o] -= drift * tau * (gc - (wl * g0 + wr * g1)) / rp


@njit(**_FAST, inline="always")
def _segments2(x, up, ap, cell, frac, es, push, v_old, v_new, theta, a_old, a_new, e_new, alpha, flip, press, pgrad,
               rho, drift, h, tau, length, sph, ngp):  # fmt: skip
    """Take, move and weigh of the two-cell kernels segment by segment (each segment's particles
    share a cell pair: its cells' values are read once, its loops vectorise, and it is moved and
    weighed while in cache), as PIC's :func:`pictune.kernels.transfer.lagrangian_stage` at its
    segment_min_ppc; the shadow energies to the full-length ``es``. Returns (escaped, descents)."""
    n = v_new.shape[0]
    count = x.shape[0]
    beta = 1.0 - alpha
    escaped = 0
    down = 0
    gc = g0 = g1 = r0 = r1 = 0.0
    p = 0
    while p < count:
        q = _segment_end(cell, p, count)
        k = cell[p]
        k2 = min(k + 1, n - 1)
        on = drift > 0.0 and k + 1 < n
        if on:
            gc = (press[k + 1] - press[k]) / h
            g0, g1, r0, r1 = pgrad[k], pgrad[k + 1], rho[k], rho[k + 1]
        _take2_segment(up, ap, es, push, frac, p, q, flip, alpha, beta, v_new[k], v_new[k2], v_old[k], v_old[k2],
                       a_new[k] - a_old[k], a_new[k2] - a_old[k2], e_new[k], e_new[k2], theta[k], theta[k2], on, gc,
                       g0, g1, r0, r1, drift, tau)  # fmt: skip
        escaped += _move(x, push, p, q, tau, length)
        if ngp:
            _weigh_ngp(x, cell, frac, p, q, h, n)
        else:
            _weigh2(x, cell, frac, p, q, h, length, n, sph)
        down += _descents(x, p, q)
        p = q
    return escaped, down


@njit(**_FAST)
def _block3(x, m, up, ap, cell, frac, frac2, push, es, lo, hi, v_old, v_new, theta, a_old, a_new, e_new, alpha,
            flip, press, pgrad, rho, drift, h, tau):  # fmt: skip
    """:func:`_block2`'s take with the three-cell weights (w0, w1, 1 - w0 - w1) at cells k, k + 1,
    k + 2 (clipped to the last cell), the cells' values read once per run of particles sharing k;
    the shadow energy of particle p to es[p] (a full-length array: the deposit is a pass of its own).
    The drift correction uses the planar quadratic B-spline's slopes -(1/2 - xi), -2 xi, 1/2 + xi (over
    h) at the particle's offset xi = w2 - w0 from the middle cell's centre (exact for the planar
    weights; where the spherical weights differ, near r = 0, the same form of them: it acts on the
    grid-scale mode, where both agree in sign)."""
    n = v_new.shape[0]
    beta = 1.0 - alpha
    last = -1
    vn = vo = da = en = th = gw = ro = (0.0, 0.0, 0.0)
    ga = gb = 0.0
    on = False
    shocked = False
    o = uint64(lo)
    for p in range(o, uint64(hi)):
        k = cell[p]
        if k != last:
            k1 = min(k + 1, n - 1)
            k2 = min(k + 2, n - 1)
            vn = (v_new[k], v_new[k1], v_new[k2])
            vo = (v_old[k], v_old[k1], v_old[k2])
            da = (a_new[k] - a_old[k], a_new[k1] - a_old[k1], a_new[k2] - a_old[k2])
            shocked = (da[0] != 0.0) | (da[1] != 0.0) | (da[2] != 0.0)
            en = (e_new[k], e_new[k1], e_new[k2])
            th = (theta[k], theta[k1], theta[k2])
            on = drift > 0.0 and k + 2 < n
            if on:
                # the interpolant's slope at offset xi: (P2 - P0) / 2h + xi (P0 - 2 P1 + P2) / h
                ga = 0.5 * (press[k2] - press[k]) / h
                gb = (press[k] - 2.0 * press[k1] + press[k2]) / h
                gw = (pgrad[k], pgrad[k1], pgrad[k2])
                ro = (rho[k], rho[k1], rho[k2])
            last = k
        w0 = frac[p]
        w1 = frac2[p]
        w2 = 1.0 - w0 - w1
        vp = w0 * vn[0] + w1 * vn[1] + w2 * vn[2]
        if flip:
            vp = alpha * (up[p] + vp - (w0 * vo[0] + w1 * vo[1] + w2 * vo[2])) + beta * vp
        up[p] = vp
        if shocked:
            ap[p] += w0 * da[0] + w1 * da[1] + w2 * da[2]
        es[p] = w0 * en[0] + w1 * en[1] + w2 * en[2]
        push[p - o] = w0 * th[0] + w1 * th[1] + w2 * th[2]
        if on:
            rp = w0 * ro[0] + w1 * ro[1] + w2 * ro[2]
            if rp > 0.0:
                # xi = w2 - w0, the planar B-spline's offset from the middle cell's centre
                gc = ga + (w2 - w0) * gb
                push[p - o] -= drift * tau * (gc - (w0 * gw[0] + w1 * gw[1] + w2 * gw[2])) / rp


@njit(cache=True, inline="always")
def _add3(k, n, s, mass, mom, atot, etot):
    """Add a cell triple's twelve sums to the grid, indices clipped to the last cell."""
    for j in range(3):
        c = min(k + j, n - 1)
        mass[c] += s[j]
        mom[c] += s[3 + j]
        atot[c] += s[6 + j]
        etot[c] += s[9 + j]


@njit(**_SUMS)
def _sums3(m, up, ap, frac, frac2, es, lo, hi):
    """:func:`_sums2` with three-cell weights: twelve scalar sums (the cell triple's mass,
    momentum, m A and shadow energy; es of particle p at es[p])."""
    m0 = m1 = m2 = p0 = p1 = p2 = a0 = a1 = a2 = e0 = e1 = e2 = 0.0
    for p in range(uint64(lo), uint64(hi)):
        w0 = m[p] * frac[p]
        w1 = m[p] * frac2[p]
        w2 = m[p] - w0 - w1
        u = up[p]
        a = ap[p]
        e = es[p]
        m0 += w0
        m1 += w1
        m2 += w2
        p0 += w0 * u
        p1 += w1 * u
        p2 += w2 * u
        a0 += w0 * a
        a1 += w1 * a
        a2 += w2 * a
        e0 += w0 * e
        e1 += w1 * e
        e2 += w2 * e
    return (m0, m1, m2, p0, p1, p2, a0, a1, a2, e0, e1, e2)


@njit(**_FAST)
def _deposit3(m, up, ap, cell, frac, frac2, es, mass, mom, atot, etot):
    """The deposit of all particles with three-cell weights, segment by segment (:func:`_sums3`; the
    shadow energy of particle p at es[p])."""
    n = mass.shape[0]
    count = m.shape[0]
    p = 0
    while p < count:
        q = _segment_end(cell, p, count)
        _add3(cell[p], n, _sums3(m, up, ap, frac, frac2, es, p, q), mass, mom, atot, etot)
        p = q


@njit(**_FAST)
def _deposit3_runs(m, up, ap, cell, frac, frac2, es, mass, mom, atot, etot):
    """:func:`_deposit3` in one pass, a run of particles that share a cell triple summed in registers
    and added to the grid when the triple changes (correct in any order), for few particles a cell
    (:data:`pictune.kernels.transfer.DEPOSIT3_MIN_PPC`, measured on PIC's three-cell deposit, the
    same loop with nine sums)."""
    n = mass.shape[0]
    count = m.shape[0]
    if count == 0:
        return
    last = cell[0]
    m0 = m1 = m2 = p0 = p1 = p2 = a0 = a1 = a2 = e0 = e1 = e2 = 0.0
    for p in range(uint64(0), uint64(count)):
        k = cell[p]
        if k != last:
            c1 = min(last + 1, n - 1)
            c2 = min(last + 2, n - 1)
            mass[last] += m0
            mom[last] += p0
            atot[last] += a0
            etot[last] += e0
            mass[c1] += m1
            mom[c1] += p1
            atot[c1] += a1
            etot[c1] += e1
            mass[c2] += m2
            mom[c2] += p2
            atot[c2] += a2
            etot[c2] += e2
            m0 = m1 = m2 = p0 = p1 = p2 = a0 = a1 = a2 = e0 = e1 = e2 = 0.0
            last = k
        w0 = m[p] * frac[p]
        w1 = m[p] * frac2[p]
        w2 = m[p] - w0 - w1
        u = up[p]
        a = ap[p]
        e = es[p]
        m0 += w0
        m1 += w1
        m2 += w2
        p0 += w0 * u
        p1 += w1 * u
        p2 += w2 * u
        a0 += w0 * a
        a1 += w1 * a
        a2 += w2 * a
        e0 += w0 * e
        e1 += w1 * e
        e2 += w2 * e
    c1 = min(last + 1, n - 1)
    c2 = min(last + 2, n - 1)
    mass[last] += m0
    mom[last] += p0
    atot[last] += a0
    etot[last] += e0
    mass[c1] += m1
    mom[c1] += p1
    atot[c1] += a1
    etot[c1] += e1
    mass[c2] += m2
    mom[c2] += p2
    atot[c2] += a2
    etot[c2] += e2


@njit(**_FAST)
def entropy_stage_two(
    x, m, up, ap, cell, frac, frac2, push, es, es_all, v_old, v_new, theta, a_old, a_new, e_new, alpha, h, length,
    tau, sph, kernel, mass, mom, atot, etot, rho, eps, gamma, drift, press, pgrad, segment_min_ppc=SEGMENT_MIN_PPC,
    deposit_min_ppc=DEPOSIT3_MIN_PPC,
):  # fmt: skip
    """Stage two of the entropy carrier, block by block (:data:`pictune.kernels.transfer.BLOCK`
    particles: take, move, weigh and deposit while the block is in cache).

    Parameters
    ----------
    x, m, up : (np,) positions (in place), masses and velocities (set to the deposited ones).
    ap : (np,) the particles' entropic functions A = P^(1/gamma) / rho (in place: + I[a_new - a_old]).
    cell, frac, frac2 : (np,) kernel weights at the positions (updated for the new positions).
    push, es : work: the moving velocities of a block or segment (np,), and a block's shadow energies
        (BLOCK,).
    es_all : (np,) work: every particle's shadow energy (the two-cell kernels by segments).
    v_old, v_new, theta : (n,) grid velocity at t^n, the velocity the particles take (t^{n+1}, or
        XPIC's), and the time-centred velocity that moves them.
    a_old, a_new : (n,) the grid's A before and after the shock increment (equal where no shock).
    e_new : (n,) the full scheme's specific total energy after stage one.
    alpha : the FLIP fraction of the velocity transfer (0: PIC).
    kernel : 0 the top-hat, 1 NGP, 2 the quadratic B-spline.
    mass, mom, atot, etot : (n,) output: the deposited mass, momentum, m A and shadow energy.
    rho, eps, gamma : the grid's density and specific internal energy at t^n (stage one's state).
    drift : the drift correction's coefficient c (0: none, the paper's push). With c > 0 a particle
        moves with I[theta] - c tau (G_p - I[G]) / I[rho], where G_p is the gradient at the
        particle of the kernel's interpolant of the grid pressure P = (gamma - 1) rho eps and G the
        central difference (P_{i+1} - P_{i-1}) / 2h of the cells. For a smooth P the two agree to
        O(h^2); for the odd-even mode P_i = (-1)^i d, which the central gradient of stage one does
        not see, G = 0 and G_p moves the particles out of the high-pressure cells (the mode's
        restoring force). Only positions change: momentum, mass and the particles' A are
        untouched. Not applied where the kernel reaches the last cell (the wall's clipped weights).
    press, pgrad : (n,) work: P and G (filled when drift > 0).
    segment_min_ppc : mean particles per cell from which the two-cell kernels take and deposit by
        segments (:data:`SEGMENT_MIN_PPC`; a parameter so that the tests can compare the two ways),
        below it block by block.
    deposit_min_ppc : likewise the three-cell kernel's deposit, by segments from it, below it in one
        pass (:func:`_deposit3_runs`).

    Returns
    -------
    (code, ordered) as :func:`pictune.kernels.transfer.lagrangian_stage`.
    """
    count = x.shape[0]
    n = v_new.shape[0]
    flip = alpha > 0.0
    mass[:] = 0.0
    mom[:] = 0.0
    atot[:] = 0.0
    etot[:] = 0.0
    escaped = 0
    down = 0
    if drift > 0.0:
        for i in range(n):
            press[i] = (gamma - 1.0) * rho[i] * eps[i]
        pgrad[0] = 0.0
        pgrad[n - 1] = 0.0
        for i in range(1, n - 1):
            pgrad[i] = (press[i + 1] - press[i - 1]) / (2.0 * h)
    if kernel == 2:
        # take, move and weigh block by block, then the deposit segment by segment in a pass of its
        # own, as PIC's three-cell stage (the deposit fused into the block loop instead took 0.96 to
        # 0.97 times as long at ppc 4, 1.02 to 1.07 at 16 and 1.04 to 1.05 at 32: docs/performance.md)
        for lo in range(0, count, BLOCK):
            hi = min(lo + BLOCK, count)
            _block3(x, m, up, ap, cell, frac, frac2, push, es_all, lo, hi, v_old, v_new, theta, a_old, a_new, e_new,
                    alpha, flip, press, pgrad, rho, drift, h, tau)  # fmt: skip
            escaped += _move(x, push, lo, hi, tau, length)
            _weigh3(x, cell, frac, frac2, lo, hi, h, length, n, sph, kernel)
            down += _descents(x, lo, hi)
        if count >= deposit_min_ppc * n:
            _deposit3(m, up, ap, cell, frac, frac2, es_all, mass, mom, atot, etot)
        else:
            _deposit3_runs(m, up, ap, cell, frac, frac2, es_all, mass, mom, atot, etot)
    elif count >= segment_min_ppc * n:
        # by segments, as PIC's: the take's loops vectorise, and the deposit is a pass of its own
        # (the flags as constants in the common case, so that its compiled loops carry no test of them)
        if flip or drift > 0.0:
            escaped, down = _segments2(x, up, ap, cell, frac, es_all, push, v_old, v_new, theta, a_old, a_new,
                                       e_new, alpha, flip, press, pgrad, rho, drift, h, tau, length, sph,
                                       kernel == 1)  # fmt: skip
        else:
            escaped, down = _segments2(x, up, ap, cell, frac, es_all, push, v_old, v_new, theta, a_old, a_new,
                                       e_new, 0.0, False, press, pgrad, rho, 0.0, h, tau, length, sph,
                                       kernel == 1)  # fmt: skip
        _deposit2(m, up, ap, cell, frac, es_all, 0, count, 0, mass, mom, atot, etot)
    else:
        # fewer particles a cell: block by block, the deposit while the block is in cache
        for lo in range(0, count, BLOCK):
            hi = min(lo + BLOCK, count)
            _block2(x, m, up, ap, cell, frac, push, es, lo, hi, v_old, v_new, theta, a_old, a_new, e_new, alpha,
                    flip, press, pgrad, rho, drift, h, tau)  # fmt: skip
            escaped += _move(x, push, lo, hi, tau, length)
            if kernel == 1:
                _weigh_ngp(x, cell, frac, lo, hi, h, n)
            else:
                _weigh2(x, cell, frac, lo, hi, h, length, n, sph)
            _deposit2_runs(m, up, ap, cell, frac, es, lo, hi, lo, mass, mom, atot, etot)
            down += _descents(x, lo, hi)  # from the block's first against the one before it
    return (ESCAPED if escaped else OK), down == 0


@njit(**_FAST)
def shock_flags(rho, v, p, area, vol, threshold, width, raw, flags, expansions=False):
    """The shock detector: cell i is flagged where the flow compresses (the divergence of the cell
    velocity, with face velocities the mean of the two cells' and 0 at r = 0 and at the wall, is
    negative; with ``expansions``, whatever its sign) and the pressure jumps across its neighbours,
    |P_{i+1} - P_{i-1}| > threshold * min(P_{i+1}, P_{i-1}) (mirror values at the ends); the flags
    are then widened by ``width`` cells each side, so that the whole smeared shock is flagged. A
    threshold of 0 flags every compressing cell; an infinite one flags none. Returns the number of
    flagged cells."""
    n = rho.shape[0]
    # the interior cells in a loop without the ends' tests, so that it vectorises (with the ends'
    # tests in the loop, and the widening as a loop over each cell's neighbours, the detector took
    # a tenth of the adiabat carrier's step at ppc 4: perf, 160,000 cells)
    _raw_flag(0, rho, v, p, area, threshold, raw, expansions)
    for i in range(uint64(1), uint64(max(n - 1, 1))):
        div = area[i + 1] * (0.5 * (v[i] + v[i + 1])) - area[i] * (0.5 * (v[i - 1] + v[i]))
        pl = p[i - 1]
        pr = p[i + 1]
        jump = abs(pr - pl) > threshold * min(pl, pr)
        raw[i] = 1.0 if ((div < 0.0) | expansions) & jump & (rho[i] > 0.0) else 0.0
    if n > 1:
        _raw_flag(n - 1, rho, v, p, area, threshold, raw, expansions)
    flags[:] = raw
    for d in range(1, width + 1):  # widened by up to width cells each side
        for i in range(uint64(d), uint64(max(n, d))):
            flags[i] = max(flags[i], raw[i - d])
        for i in range(uint64(max(n - d, 0))):
            flags[i] = max(flags[i], raw[i + d])
    flagged = 0
    for i in range(uint64(n)):
        flagged += 1 if flags[i] > 0.0 else 0
    return flagged


@njit(cache=True, inline="always")
def _raw_flag(i, rho, v, p, area, threshold, raw, expansions):
    """:func:`shock_flags`' raw flag of cell i with the ends' face velocities (0 at r = 0 and at the
    wall) and mirror pressures: for the first and the last cell."""
    n = rho.shape[0]
    vl = 0.5 * (v[i - 1] + v[i]) if i > 0 else 0.0
    vr = 0.5 * (v[i] + v[i + 1]) if i + 1 < n else 0.0
    div = area[i + 1] * vr - area[i] * vl
    pl = p[i - 1] if i > 0 else p[i]
    pr = p[i + 1] if i + 1 < n else p[i]
    jump = abs(pr - pl) > threshold * min(pl, pr)
    raw[i] = 1.0 if (div < 0.0 or expansions) and jump and rho[i] > 0.0 else 0.0


@njit(**_FAST)
def grid_from_entropy(mass, mom, atot, etot, vol, area, gamma, threshold, width, rho, v, eps, a_old, a_new, press,
                      raw, flags, expansions=False):  # fmt: skip
    """The grid state of the entropy carrier from the deposited totals (see the module docstring):
    rho, v, eps, and the grid's entropic function before (a_old, the particles' mass-weighted mean)
    and after (a_new) the shock increment; ``press``, ``raw`` and ``flags`` are (n,) work (flags:
    1.0 in the flagged cells on return); ``expansions``: the detector flags expanding cells too
    (:func:`shock_flags`; the option ``shock_detector = 'jump'``).

    Returns
    -------
    (code, energy, heat, flagged)
        OK (or NONFINITE, NEGATIVE_ENERGY); the grid's total energy; the internal energy the shock
        switch added (sum over the heated cells of mass (e_E - e_K)); the number of flagged cells.
    """
    n = mass.shape[0]
    g1 = gamma - 1.0
    inv_gamma = 1.0 / gamma
    for i in range(n):
        mi = mass[i]
        full = mi > 0.0
        r = 1.0 / mi if full else 0.0
        rho[i] = mi / vol[i] if full else 0.0
        v[i] = mom[i] * r
        a_old[i] = atot[i] * r
        press[i] = (rho[i] * a_old[i]) ** gamma
    flagged = shock_flags(rho, v, press, area, vol, threshold, width, raw, flags, expansions)
    energy = 0.0
    heat = 0.0
    bad = False
    for i in range(n):
        mi = mass[i]
        e_k = press[i] / (g1 * rho[i]) if mi > 0.0 else 0.0
        e = e_k
        a = a_old[i]
        if flags[i] > 0.0 and mi > 0.0:
            e_e = e_k + etot[i] / mi - 0.5 * v[i] * v[i]
            if e_e > e_k:
                e = e_e
                a = (g1 * rho[i] * e_e) ** inv_gamma / rho[i]
                heat += mi * (e_e - e_k)
        eps[i] = e
        a_new[i] = a
        bad |= a_old[i] < 0.0
        energy += mi * (0.5 * v[i] * v[i] + e)
    if not np.isfinite(energy):
        return NONFINITE, energy, heat, flagged
    return (NEGATIVE_ENERGY if bad else OK), energy, heat, flagged
