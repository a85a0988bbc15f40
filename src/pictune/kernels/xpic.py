"""numba kernels of XPIC(m), the extended PIC transfer of Hammerquist and Nairn, "A new method for
material point method particle updates that reduces noise and enhances stability", Comput. Methods
Appl. Mech. Engrg. 318 (2017) 724.

Write S for the interpolation from the grid to the particles (the kernel weights w_ip), S+ for the
mass-weighted projection back (g_i = sum_p m_p w_ip a_p / sum_p m_p w_ip), and P = S S+ for the
particle-to-particle smoothing of one PIC round trip. PIC's update of a particle value a is
a^{n+1} = P a^n + S dg (dg the grid's increment in stage one), FLIP's a^{n+1} = a^n + S dg.
XPIC(m) filters the particle's own field by I - (I - P)^m instead of by P:

    a^{n+1} = [I - (I - P)^m] a^n + S dg = S (g* + dg),
    g* = sum_{k=1..m} (-1)^(k+1) C(m, k) (S+ S)^(k-1) g^n,

with g^n = S+ a^n the grid's value at t^n. So m = 1 is PIC, and as m grows the filter tends to the
projection onto what the grid can represent: FLIP with its null-space noise (the particle
fluctuations that average out on the grid) removed at every step. g* takes m - 1 extra
grid-particle round trips (S+ S, at the particles' positions of t^n: one pass over the particles
assembles it as a band matrix, :func:`bands`); the particles then take the grid
value g* + dg = g^{n+1} + (g* - g^n) by PIC's own transfer (:func:`take_values`). The mass-weighted
sums are conserved as by PIC: sum_p m_p S g = sum_i M_i g_i for any grid field g, and S+ S keeps
sum_i M_i g_i.
"""

from math import comb

from numba import njit, uint64

from .transfer import SEGMENT_MIN_PPC, _segment_end

_FAST = {"cache": True, "error_model": "numpy"}
# A segment's sums may be reassociated (vectorised), as the deposit's (pictune.kernels.transfer._SUMS)
_SUMS = {**_FAST, "fastmath": {"reassoc", "contract"}}


def coefficients(order: int) -> tuple:
    """The weights (-1)^(k+1) C(m, k), k = 1..m, of g* (m = ``order``)."""
    return tuple(float((-1) ** (k + 1) * comb(order, k)) for k in range(1, order + 1))


@njit(**_SUMS)
def _pair_sums(m, frac, lo, hi):
    """The sums of particles lo to hi - 1 (sharing a cell pair) with two-cell weights: masses, and
    the products of the weights (left-left, left-right, right-right)."""
    ml = mr = ll = lr = rr = 0.0
    for p in range(uint64(lo), uint64(hi)):
        wl = frac[p]
        a = m[p] * wl
        b = m[p] - a
        ml += a
        mr += b
        ll += a * wl
        lr += a * (1.0 - wl)
        rr += b * (1.0 - wl)
    return ml, mr, ll, lr, rr


@njit(**_FAST)
def _bands2(m, cell, frac, n, mass, d0, d1, segment_min_ppc=SEGMENT_MIN_PPC):
    """:func:`bands` with two-cell weights (the right cell only inside the grid: at the last cell
    wl = 1), segment by segment of particles that share a cell pair (:func:`_pair_sums`), or, below
    ``segment_min_ppc`` particles a cell, a run's sums in registers in one pass (correct in any order,
    as PIC's deposit, :mod:`pictune.kernels.transfer`). The sums are added to the bands here, not by
    a helper taking the arrays: an inlined helper's array arguments cost two reference counts each
    per call, 13% of XPIC(2)'s step (perf, the variants' case at ppc 32)."""
    count = m.shape[0]
    if count == 0:
        return
    if count >= segment_min_ppc * n:
        p = 0
        while p < count:
            q = _segment_end(cell, p, count)
            k = cell[p]
            ml, mr, ll, lr, rr = _pair_sums(m, frac, p, q)
            mass[k] += ml
            d0[k] += ll
            if k + 1 < n:
                mass[k + 1] += mr
                d0[k + 1] += rr
                d1[k] += lr
            p = q
        return
    last = cell[0]
    ml = mr = ll = lr = rr = 0.0
    for p in range(uint64(count)):
        k = cell[p]
        if k != last:
            mass[last] += ml
            d0[last] += ll
            if last + 1 < n:
                mass[last + 1] += mr
                d0[last + 1] += rr
                d1[last] += lr
            ml = mr = ll = lr = rr = 0.0
            last = k
        wl = frac[p]
        a = m[p] * wl
        b = m[p] - a
        ml += a
        mr += b
        ll += a * wl
        lr += a * (1.0 - wl)
        rr += b * (1.0 - wl)
    mass[last] += ml
    d0[last] += ll
    if last + 1 < n:
        mass[last + 1] += mr
        d0[last + 1] += rr
        d1[last] += lr


@njit(**_FAST)
def _bands3(m, cell, frac, frac2, n, mass, d0, d1, d2):
    """:func:`bands` with three-cell weights (k, k + 1, k + 2 clipped to the last cell). Each
    unordered pair of a particle's cells (ca <= cb) adds m w_a w_b to the symmetric band matrix:
    twice to the diagonal when clipping puts both in one cell (written out here, not by a helper
    taking the arrays, for the reason :func:`_bands2` gives)."""
    for p in range(uint64(m.shape[0])):
        k = cell[p]
        w0 = frac[p]
        w1 = frac2[p]
        w2 = 1.0 - w0 - w1
        k1 = min(k + 1, n - 1)
        k2 = min(k + 2, n - 1)
        mp = m[p]
        mass[k] += mp * w0
        mass[k1] += mp * w1
        mass[k2] += mp * w2
        d0[k] += mp * w0 * w0
        d0[k1] += mp * w1 * w1
        d0[k2] += mp * w2 * w2
        for j in range(3):
            if j == 0:
                ca, cb, value = k, k1, mp * w0 * w1
            elif j == 1:
                ca, cb, value = k1, k2, mp * w1 * w2
            else:
                ca, cb, value = k, k2, mp * w0 * w2
            off = cb - ca
            if off == 0:
                d0[ca] += 2.0 * value
            elif off == 1:
                d1[ca] += value
            else:
                d2[ca] += value


@njit(**_FAST)
def bands(m, cell, frac, frac2, kernel, mass, d0, d1, d2, segment_min_ppc=SEGMENT_MIN_PPC):
    """The round trip S+ S at the particles' current weights as a band matrix, in one pass over the
    particles: M_i = sum_p m_p w_ip (``mass``) and the symmetric B_ij = sum_p m_p w_ip w_jp by its
    bands d0_i = B_ii, d1_i = B_i,i+1, d2_i = B_i,i+2 (the two-cell weights' B is tridiagonal: d2
    stays 0), so that (S+ S g)_i = sum_j B_ij g_j / M_i (:func:`apply`) for any grid field g.
    (kernel 2 the three-cell quadratic weights; 0 and 1 the two-cell ones, NGP's right weight 0;
    ``segment_min_ppc``: :func:`_bands2`'s, a parameter so that the tests can compare its two ways.)"""
    n = mass.shape[0]
    mass[:] = 0.0
    d0[:] = 0.0
    d1[:] = 0.0
    d2[:] = 0.0
    if kernel == 2:
        _bands3(m, cell, frac, frac2, n, mass, d0, d1, d2)
    else:
        _bands2(m, cell, frac, n, mass, d0, d1, segment_min_ppc)


@njit(**_FAST)
def apply(g, mass, d0, d1, d2, wide):
    """g <- S+ S g in place from the bands of :func:`bands` (0 in empty cells; ``wide``: the band d2
    is used, the three-cell weights), the old values of the two cells before i kept as it goes."""
    n = g.shape[0]
    o1 = o2 = 0.0  # the old g_{i-1}, g_{i-2}
    for i in range(n):
        gi = g[i]
        s = d0[i] * gi
        if i + 1 < n:
            s += d1[i] * g[i + 1]
        if i >= 1:
            s += d1[i - 1] * o1
        if wide:
            if i + 2 < n:
                s += d2[i] * g[i + 2]
            if i >= 2:
                s += d2[i - 2] * o2
        g[i] = s / mass[i] if mass[i] > 0.0 else 0.0
        o2 = o1
        o1 = gi


@njit(**_FAST)
def take_values(order, m, cell, frac, frac2, kernel, v_old, v_new, q_old, q_new, v_take, q_take, gv, gq, mass, d0,
                d1, d2):  # fmt: skip
    """The grid values the particles take by PIC's transfer under XPIC(``order``): v_take =
    v_new + (v* - v_old) and likewise q_take (see the module docstring); gv, gq, mass, d0, d1, d2
    (n,) work. ``order`` 1 gives v_take = v_new exactly (PIC).

    The m - 1 round trips S+ S are one pass over the particles, which assembles S+ S as a band
    matrix (:func:`bands`), and m - 1 products on the grid (:func:`apply`): the particles are read
    once whatever m, where a round trip particle by particle read them at every one (XPIC(3) at
    20,000 cells and ppc 32 cost 1.88 times PIC's step that way, make bench at 9475965)."""
    n = v_old.shape[0]
    for i in range(n):
        v_take[i] = v_new[i]
        q_take[i] = q_new[i]
        gv[i] = v_old[i]
        gq[i] = q_old[i]
    if order < 2:
        return
    sign = -1.0
    c = float(order)  # C(m, 1)
    # v* - v_old = (m - 1) g0 + sum_{k=2..m} c_k (S+ S)^(k-1) g0, added to v_new term by term
    for i in range(n):
        v_take[i] += (c - 1.0) * gv[i]
        q_take[i] += (c - 1.0) * gq[i]
    bands(m, cell, frac, frac2, kernel, mass, d0, d1, d2)
    for k in range(2, order + 1):
        c = c * (order - k + 1) / k  # C(m, k)
        apply(gv, mass, d0, d1, d2, kernel == 2)
        apply(gq, mass, d0, d1, d2, kernel == 2)
        for i in range(n):
            v_take[i] += sign * c * gv[i]
            q_take[i] += sign * c * gq[i]
        sign = -sign
