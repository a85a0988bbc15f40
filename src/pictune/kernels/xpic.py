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
grid-particle sweeps (S+ S, at the particles' positions of t^n); the particles then take the grid
value g* + dg = g^{n+1} + (g* - g^n) by PIC's own transfer (:func:`take_values`). The mass-weighted
sums are conserved as by PIC: sum_p m_p S g = sum_i M_i g_i for any grid field g, and S+ S keeps
sum_i M_i g_i.
"""

from math import comb

from numba import njit, uint64

_FAST = {"cache": True, "error_model": "numpy"}


def coefficients(order: int) -> tuple:
    """The weights (-1)^(k+1) C(m, k), k = 1..m, of g* (m = ``order``)."""
    return tuple(float((-1) ** (k + 1) * comb(order, k)) for k in range(1, order + 1))


@njit(cache=True, inline="always")
def _add2(k, n, ml, mr, vl, vr, ql, qr, mass, nv, nq):
    """Add a cell pair's sums to the sweep's totals (the right cell only inside the grid)."""
    mass[k] += ml
    nv[k] += vl
    nq[k] += ql
    if k + 1 < n:
        mass[k + 1] += mr
        nv[k + 1] += vr
        nq[k + 1] += qr


@njit(**_FAST)
def _sweep2(m, cell, frac, gv, gq, mass, nv, nq):
    """:func:`sweep` with two-cell weights, the cells' values read and the sums accumulated once per
    run of particles that share a cell pair."""
    n = gv.shape[0]
    count = m.shape[0]
    if count == 0:
        return
    last = cell[0]
    k2 = min(last + 1, n - 1)
    v0, v1, q0, q1 = gv[last], gv[k2], gq[last], gq[k2]
    ml = mr = vl = vr = ql = qr = 0.0
    for p in range(uint64(count)):
        k = cell[p]
        if k != last:
            _add2(last, n, ml, mr, vl, vr, ql, qr, mass, nv, nq)
            ml = mr = vl = vr = ql = qr = 0.0
            last = k
            k2 = min(k + 1, n - 1)
            v0, v1, q0, q1 = gv[k], gv[k2], gq[k], gq[k2]
        wl = frac[p]
        pv = wl * v0 + (1.0 - wl) * v1
        pq = wl * q0 + (1.0 - wl) * q1
        a = m[p] * wl
        b = m[p] - a
        ml += a
        mr += b
        vl += a * pv
        vr += b * pv
        ql += a * pq
        qr += b * pq
    _add2(last, n, ml, mr, vl, vr, ql, qr, mass, nv, nq)


@njit(**_FAST)
def _sweep3(m, cell, frac, frac2, gv, gq, mass, nv, nq):
    """:func:`sweep` with three-cell weights (k, k + 1, k + 2 clipped to the last cell)."""
    n = gv.shape[0]
    for p in range(uint64(m.shape[0])):
        k = cell[p]
        w0 = frac[p]
        w1 = frac2[p]
        w2 = 1.0 - w0 - w1
        k1 = min(k + 1, n - 1)
        k2 = min(k + 2, n - 1)
        pv = w0 * gv[k] + w1 * gv[k1] + w2 * gv[k2]
        pq = w0 * gq[k] + w1 * gq[k1] + w2 * gq[k2]
        a0 = m[p] * w0
        a1 = m[p] * w1
        a2 = m[p] * w2
        mass[k] += a0
        mass[k1] += a1
        mass[k2] += a2
        nv[k] += a0 * pv
        nv[k1] += a1 * pv
        nv[k2] += a2 * pv
        nq[k] += a0 * pq
        nq[k1] += a1 * pq
        nq[k2] += a2 * pq


@njit(**_FAST)
def sweep(m, cell, frac, frac2, kernel, gv, gq, mass, nv, nq):
    """One round trip S+ S of two grid fields gv, gq at the particles' current weights: each
    particle interpolates them and deposits them mass-weighted; nv, nq (n,) the results (0 in
    empty cells), mass (n,) work. (kernel 2 the three-cell quadratic weights; 0 and 1 the two-cell
    ones, NGP's right weight 0.)"""
    mass[:] = 0.0
    nv[:] = 0.0
    nq[:] = 0.0
    if kernel == 2:
        _sweep3(m, cell, frac, frac2, gv, gq, mass, nv, nq)
    else:
        _sweep2(m, cell, frac, gv, gq, mass, nv, nq)
    for i in range(gv.shape[0]):
        r = 1.0 / mass[i] if mass[i] > 0.0 else 0.0
        nv[i] *= r
        nq[i] *= r


@njit(**_FAST)
def take_values(order, m, cell, frac, frac2, kernel, v_old, v_new, q_old, q_new, v_take, q_take, gv, gq, mass, nv,
                nq):  # fmt: skip
    """The grid values the particles take by PIC's transfer under XPIC(``order``): v_take =
    v_new + (v* - v_old) and likewise q_take (see the module docstring); gv, gq, mass, nv, nq (n,)
    work. ``order`` 1 gives v_take = v_new exactly (PIC)."""
    n = v_old.shape[0]
    for i in range(n):
        v_take[i] = v_new[i]
        q_take[i] = q_new[i]
        gv[i] = v_old[i]
        gq[i] = q_old[i]
    sign = -1.0
    c = float(order)  # C(m, 1)
    # v* - v_old = (m - 1) g0 + sum_{k=2..m} c_k (S+ S)^(k-1) g0, added to v_new term by term
    for i in range(n):
        v_take[i] += (c - 1.0) * gv[i]
        q_take[i] += (c - 1.0) * gq[i]
    for k in range(2, order + 1):
        c = c * (order - k + 1) / k  # C(m, k)
        sweep(m, cell, frac, frac2, kernel, gv, gq, mass, nv, nq)
        for i in range(n):
            gv[i] = nv[i]
            gq[i] = nq[i]
            v_take[i] += sign * c * gv[i]
            q_take[i] += sign * c * gq[i]
        sign = -sign
