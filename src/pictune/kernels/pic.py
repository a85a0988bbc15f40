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
from .entropy import entropy_stage_two, grid_from_entropy
from .timestep import adaptive_tau, time_after
from .transfer import lagrangian_stage, lagrangian_stage3, stage_two  # noqa: F401 (the stages, also for callers)
from .weights import _weights, _weights3, all_weights, particle_weights, particle_weights3  # noqa: F401 (re-exported)
from .xpic import take_values


@njit(cache=True, error_model="numpy")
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
    return stage_one(rho, v, eps, area, vol, h, tau, gamma, paper_gradient, True, v_new, theta, eps_new, eps_new)


# Cells per block of stage one: its velocity loop and its energy loop run block by block, so that
# the energy loop reads the block's values from cache (one pass over the grid's arrays, not two).
GRID_BLOCK = 1024


@njit(cache=True, error_model="numpy")
def stage_one(rho, v, eps, area, vol, h, tau, gamma, paper_gradient, internal, v_new, theta, q_old, q_new):
    """:func:`eulerian_stage`, writing instead of eps^{n+1} the specific energy the particles carry
    before and after it: q_new = eps^{n+1}, q_old untouched (``internal``: the caller passes eps as
    q_old), or q = eps + v^2 / 2 at both times. Returns as :func:`eulerian_stage`."""
    n = rho.shape[0]
    g1 = gamma - 1.0
    # The first and last cells (their ghosts), then the interior in loops without branches, which
    # the compiler vectorises; the same operations in the same order in every cell. (The helpers
    # take scalars: an array passed to an inlined function costs a reference count per call.)
    last = n - 1
    p_first = g1 * rho[0] * eps[0]
    p_last = g1 * rho[last] * eps[last]
    v_new[0], theta[0] = _new_velocity(rho[0], v[0], area[0], area[1], vol[0], h, tau, paper_gradient, p_first,
                                       p_first, g1 * rho[1] * eps[1] if n > 1 else p_first)  # fmt: skip
    bad = 0
    for lo in range(1, last, GRID_BLOCK):
        hi = min(lo + GRID_BLOCK, last)
        _velocities(rho, v, eps, area, vol, h, tau, g1, paper_gradient, v_new, theta, lo, hi)
        # the energies whose face velocities are known: up to the cell before the block's last
        bad |= _energies(rho, v, eps, area, vol, tau, g1, theta, v_new, internal, q_old, q_new, max(lo - 1, 1), hi - 1)
    if n > 1:
        v_new[last], theta[last] = _new_velocity(rho[last], v[last], area[last], area[n], vol[last], h, tau,
                                                 paper_gradient, g1 * rho[last - 1] * eps[last - 1], p_last,
                                                 p_last)  # fmt: skip
    if last > 1:
        bad |= _energies(rho, v, eps, area, vol, tau, g1, theta, v_new, internal, q_old, q_new, last - 1, last)
    # face velocities: zero at r = 0 and at the wall
    e, flag = _new_energy(rho[0], eps[0], area[0], area[1], vol[0], tau, g1, 0.0,
                          0.5 * (theta[0] + theta[1]) if n > 1 else 0.0, v_new[0])  # fmt: skip
    bad |= flag
    _carry(q_old, q_new, 0, e, eps[0], v[0], v_new[0], internal)
    if n > 1:
        e, flag = _new_energy(rho[last], eps[last], area[last], area[n], vol[last], tau, g1,
                              0.5 * (theta[last - 1] + theta[last]), 0.0, v_new[last])  # fmt: skip
        bad |= flag
        _carry(q_old, q_new, last, e, eps[last], v[last], v_new[last], internal)
    if bad & _NONFINITE_BIT:
        return NONFINITE
    return NEGATIVE_ENERGY if bad else OK


@njit(cache=True, error_model="numpy")
def _velocities(rho, v, eps, area, vol, h, tau, g1, paper_gradient, v_new, theta, lo, hi):
    """Stage one's velocities of the interior cells lo to hi - 1."""
    one = uint64(1)
    for i in range(uint64(lo), uint64(hi)):
        v_new[i], theta[i] = _new_velocity(rho[i], v[i], area[i], area[i + one], vol[i], h, tau, paper_gradient,
                                           g1 * rho[i - one] * eps[i - one], g1 * rho[i] * eps[i],
                                           g1 * rho[i + one] * eps[i + one])  # fmt: skip


@njit(cache=True, error_model="numpy")
def _energies(rho, v, eps, area, vol, tau, g1, theta, v_new, internal, q_old, q_new, lo, hi):
    """Stage one's energies of the interior cells lo to hi - 1, as carried energies (see
    :func:`stage_one`); returns their flags or-ed together (:func:`_new_energy`)."""
    one = uint64(1)
    bad = 0
    for i in range(uint64(lo), uint64(hi)):
        e, flag = _new_energy(rho[i], eps[i], area[i], area[i + one], vol[i], tau, g1,
                              0.5 * (theta[i - one] + theta[i]), 0.5 * (theta[i] + theta[i + one]),
                              v_new[i])  # fmt: skip
        bad |= flag
        _carry(q_old, q_new, i, e, eps[i], v[i], v_new[i], internal)
    return bad


@njit(cache=True, inline="always")
def _carry(q_old, q_new, i, e, eps_i, v_i, vnew_i, internal):
    """The carried energies of cell i from its new specific internal energy e."""
    if internal:
        q_new[i] = e
    else:
        q_old[i] = eps_i + 0.5 * v_i * v_i
        q_new[i] = e + 0.5 * vnew_i * vnew_i


# _new_energy flags a negative energy with bit 0 and a non-finite value with this bit; the cells'
# flags are or-ed together, so one reduction says both (a sum of a large mark per cell, as before,
# wrapped to 0 at 2^24 non-finite cells and reported such a grid as OK)
_NONFINITE_BIT = 2


@njit(cache=True, error_model="numpy", inline="always")
def _new_velocity(rho_i, v_i, a_l, a_r, vol_i, h, tau, paper_gradient, pl, pc, pr):
    """Stage one's velocity in a cell and its time-centred velocity, from the pressures of its
    neighbours and its own (an empty, vacuum cell keeps v = 0)."""
    if paper_gradient:
        grad = (pr - pl) / (2.0 * h)
    else:
        grad = (a_r * (pr - pc) + a_l * (pc - pl)) / (2.0 * vol_i)
    full = rho_i > 0.0
    vn = v_i - tau * grad / rho_i
    return (vn if full else 0.0), (0.5 * (v_i + vn) if full else 0.0)


@njit(cache=True, error_model="numpy", inline="always")
def _new_energy(rho_i, eps_i, a_l, a_r, vol_i, tau, g1, wl, wr, vnew_i):
    """Stage one's specific internal energy in a cell from its face velocities wl, wr (P / rho =
    (gamma - 1) eps), and a flag: 1 for a negative energy, _NONFINITE_BIT for a non-finite value."""
    div = (a_r * wr - a_l * wl) / vol_i
    e = eps_i * (1.0 - tau * g1 * div)
    e = e if rho_i > 0.0 else 0.0
    finite = np.isfinite(e) & np.isfinite(vnew_i)
    return e, (0 if finite else _NONFINITE_BIT) | (1 if finite & (e < 0.0) else 0)


@njit(cache=True)
def sort_particles(x, m, up, qp, budget, cell, frac, frac2):
    """Restore ascending order of the particles (x, m, up, qp and their kernel weights cell, frac,
    frac2) by insertion sort, O(np + inversions); particles move by less than a cell per stable
    step, so there are few. Stops after ``budget`` moves (a run whose particles are scrambled is
    blowing up, and order only affects speed, not results). The weights move with their particles,
    so they need not be computed again (which took 1.1 ns a particle with the quadratic kernel, a
    quarter of its step where a pair of particles near r = 0 swapped at every step).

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
        kp, fp, f2p = cell[p], frac[p], frac2[p]
        q = p - 1
        while q >= 0 and x[q] > xp:
            x[q + 1] = x[q]
            m[q + 1] = m[q]
            up[q + 1] = up[q]
            qp[q + 1] = qp[q]
            cell[q + 1] = cell[q]
            frac[q + 1] = frac[q]
            frac2[q + 1] = frac2[q]
            q -= 1
            moves += 1
        x[q + 1] = xp
        m[q + 1] = mp
        up[q + 1] = upp
        qp[q + 1] = qpp
        cell[q + 1] = kp
        frac[q + 1] = fp
        frac2[q + 1] = f2p
        if moves > budget:
            return False
    return True


# reassoc: the energy sum may be reassociated, so that the loop vectorises with it (its round-off
# differs from total_energy's sequential sum, tests/test_pic.py)
@njit(cache=True, error_model="numpy", fastmath={"reassoc"})
def grid_from_totals(mass, mom, etot, vol, rho, v, eps, internal=False):
    """Cell density, velocity and specific internal energy from projected totals: ``etot`` holds
    the projected total energy, or the projected internal energy when ``internal`` (the particles
    carry specific internal energy).

    Empty cells are vacuum (rho = v = eps = 0). A negative eps of round-off size relative to the
    specific total energy (|eps| < 1e-12 E/m: cancellation when kinetic energy dominates) is set to
    zero; a larger one is reported.

    Returns
    -------
    (int, float)
        OK or NEGATIVE_ENERGY; and the total energy of the new grid state (as :func:`total_energy`,
        summed in another order).
    """
    bad = 0
    energy = 0.0
    for i in range(uint64(mass.shape[0])):  # no branches: the loop vectorises
        mi = mass[i]
        full = mi > 0.0
        r = 1.0 / mi
        vv = mom[i] * r
        q = etot[i] * r
        e = q if internal else q - 0.5 * vv * vv
        small = (e < 0.0) & (e > -1e-12 * abs(q))
        bad += 1 if full & (e < 0.0) & (e <= -1e-12 * abs(q)) else 0
        rho_i = mi / vol[i] if full else 0.0
        v_i = vv if full else 0.0
        eps_i = (0.0 if small else e) if full else 0.0
        rho[i] = rho_i
        v[i] = v_i
        eps[i] = eps_i
        energy += rho_i * vol[i] * (0.5 * v_i * v_i + eps_i)
    return (NEGATIVE_ENERGY if bad else OK), energy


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


# Rows of the (AUX_ROWS, n) work array ``aux`` of :func:`step`: the entropy carrier's grid values
# (pictune.kernels.entropy) and XPIC's (pictune.kernels.xpic). Rows 0 and 1 carry state from one
# step to the next with the entropy carrier (the grid's A before and after the shock increment).
(A_OLD, A_NEW, E_OLD, E_NEW, SHADOW, PRESS, RAW, FLAGS, V_TAKE, Q_TAKE, GV, GQ, XMASS, XD0, XD1, XD2, DRIFT_P,
 DRIFT_G) = range(18)  # fmt: skip
AUX_ROWS = 18


@njit(cache=True)
def step(
    x, m, up, qp, cell, frac, frac2, grad, push, rho, v, eps, area, vol, h, length, tau, gamma, sph, paper_gradient,
    alpha, internal, kernel, affine, e_ref, energy_tol, v_new, theta, mass, mom, etot, q_old, q_new, es, aux, entropy,
    shock_threshold, shock_width, xpic_order, drift, expansions, stats,
):  # fmt: skip
    """One step of the two-stage PIC scheme of size ``tau`` (arguments as for :func:`advance`).

    Returns
    -------
    (code, completed)
        The return code, and whether the step completed (an energy-bound failure completes its
        step; the other failures stop inside it).
    """
    n = rho.shape[0]
    # the particles carry eps (then q_old is eps itself) or eps + v^2 / 2; with the entropy carrier
    # they carry A, and the full scheme's E = eps + v^2 / 2 is the shadow energy's (aux rows)
    q_before = eps if internal else q_old
    if entropy:
        q_before = aux[E_OLD]
        q_new = aux[E_NEW]
    code = stage_one(rho, v, eps, area, vol, h, tau, gamma, paper_gradient, internal, v_new, theta, q_before, q_new)
    if code != OK:
        return code, False
    v_take = v_new
    q_take = q_new
    if xpic_order > 1:  # XPIC(m): the grid values that PIC's transfer hands the particles
        take_values(xpic_order, m, cell, frac, frac2, kernel, v, v_new, q_before, q_new, aux[V_TAKE], aux[Q_TAKE],
                    aux[GV], aux[GQ], aux[XMASS], aux[XD0], aux[XD1], aux[XD2])  # fmt: skip
        v_take = aux[V_TAKE]
        q_take = aux[Q_TAKE]
    if entropy:
        # the shadow the particles deposit: the grid's kinetic energy after stage one (what the
        # velocity transfer does not return is the heat the shock switch may give)
        shadow = aux[E_NEW]
        for i in range(n):
            shadow[i] = 0.5 * v_new[i] * v_new[i]
        code, ordered = entropy_stage_two(
            x, m, up, qp, cell, frac, frac2, push, es, grad, v, v_take, v_new, aux[A_OLD], aux[A_NEW], shadow, alpha, h,
            length, tau, sph, kernel, mass, mom, etot, aux[SHADOW], rho, eps, gamma, drift, aux[DRIFT_P],
            aux[DRIFT_G],
        )  # fmt: skip
    else:
        code, ordered = stage_two(
            x, m, up, qp, cell, frac, frac2, grad, push, v, v_take, theta, q_before, q_take, alpha, h, length, tau,
            sph, kernel, mass, mom, etot, affine,
        )  # fmt: skip
    if code != OK:
        return code, False
    if not ordered:
        sort_particles(x, m, up, qp, 64 * x.shape[0], cell, frac, frac2)
    if entropy:
        code, e, heat, flagged = grid_from_entropy(
            mass, mom, etot, aux[SHADOW], vol, area, gamma, shock_threshold, shock_width, rho, v, eps, aux[A_OLD],
            aux[A_NEW], aux[PRESS], aux[RAW], aux[FLAGS], expansions,
        )  # fmt: skip
        stats[0] += heat
        stats[1] += flagged
    else:
        code, e = grid_from_totals(mass, mom, etot, vol, rho, v, eps, internal)
    if code != OK:
        return code, False
    if not np.isfinite(e):
        return NONFINITE, False
    if abs(e - e_ref) > energy_tol * abs(e_ref):
        return ENERGY_GROWTH, True
    return OK, True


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
    x, m, up, qp, cell, frac, frac2, grad, push, rho, v, eps, area, vol, h, length, tau, gamma, sph, paper_gradient,
    alpha, internal, kernel, affine, nsteps, e_ref, energy_tol, v_new, theta, mass, mom, etot, q_old, q_new, es, aux,
    entropy, shock_threshold, shock_width, xpic_order, drift, expansions, stats,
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
    cell, frac, frac2, grad, push : (np,) work arrays: the particles' kernel weights (frac2 for the
        three-cell kernels), APIC's velocity gradients and the velocities that move them.
    rho, v, eps : (n,) grid state, updated in place.
    area, vol : face areas (n+1,) and cell volumes (n,): the effective volumes that turn
        projected mass into density (see pictune.pic.effective_volumes), used by both stages.
    alpha : the FLIP fraction (0: PIC, 1: FLIP).
    internal : the particles carry specific internal energy (else specific total energy).
    kernel : 0 the top-hat, 1 NGP, 2 the quadratic B-spline (pictune.pic.KERNELS).
    affine : APIC's affine velocity transfer (see :func:`lagrangian_stage`).
    nsteps : int
    e_ref, energy_tol : initial total energy and the relative bound on its change.
    v_new, theta, mass, mom, etot, q_old, q_new : (n,) work arrays.
    es : (BLOCK,) work of the entropy carrier (a block's shadow energies).
    aux : (AUX_ROWS, n) the grid arrays of the entropy carrier and of XPIC (rows A_OLD, A_NEW carry
        the entropy carrier's grid A from one step to the next).
    entropy : the particles carry their entropic function A (:mod:`pictune.kernels.entropy`; then
        ``internal`` is false and q_old, q_new are unused).
    shock_threshold, shock_width : the entropy carrier's shock detector
        (:func:`pictune.kernels.entropy.shock_flags`).
    xpic_order : m of XPIC(m) (:mod:`pictune.kernels.xpic`; 1 for every other transfer).
    drift : the entropy carrier's drift correction (:func:`pictune.kernels.entropy.entropy_stage_two`;
        0 none).
    expansions : whether the entropy carrier's shock detector flags expanding cells too
        (``shock_detector = 'jump'``; :func:`pictune.kernels.entropy.shock_flags`).
    stats : (2,) accumulated by the entropy carrier: the internal energy its shock switch added and
        the number of flagged cell-steps.

    Returns
    -------
    (code, steps)
        The return code and the number of completed steps.
    """
    all_weights(x, h, length, rho.shape[0], sph, kernel, cell, frac, frac2)
    for k in range(nsteps):
        code, completed = step(
            x, m, up, qp, cell, frac, frac2, grad, push, rho, v, eps, area, vol, h, length, tau, gamma, sph,
            paper_gradient, alpha, internal, kernel, affine, e_ref, energy_tol, v_new, theta, mass, mom, etot,
            q_old, q_new, es, aux, entropy, shock_threshold, shock_width, xpic_order, drift, expansions, stats,
        )  # fmt: skip
        if code != OK:
            return code, k + completed
    return OK, nsteps


@njit(cache=True)
def advance_to(
    x, m, up, qp, cell, frac, frac2, grad, push, rho, v, eps, area, vol, h, length, t, t_target, courant, gamma, sph,
    paper_gradient, alpha, internal, kernel, affine, max_steps, e_ref, energy_tol, v_new, theta, mass, mom,
    etot, q_old, q_new, es, aux, entropy, shock_threshold, shock_width, xpic_order, drift, expansions, stats,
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
        tau = adaptive_tau(t, t_target, courant, h, speed)
        code, completed = step(
            x, m, up, qp, cell, frac, frac2, grad, push, rho, v, eps, area, vol, h, length, tau, gamma, sph,
            paper_gradient, alpha, internal, kernel, affine, e_ref, energy_tol, v_new, theta, mass, mom, etot,
            q_old, q_new, es, aux, entropy, shock_threshold, shock_width, xpic_order, drift, expansions, stats,
        )  # fmt: skip
        if completed:
            t = time_after(t, tau, t_target)
        if code != OK:
            return code, k + completed, t, tau
    return OK, max_steps, t, tau
