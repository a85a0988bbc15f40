"""numba kernels of the Lagrangian reference scheme (paper eq. 11) on a moving mesh.

Mesh: nodes k = 0..n at radii R_k moving with velocities u_k; zone i between nodes i and i+1 has a
fixed mass m_i, density rho_i = m_i / V_i and specific internal energy eps_i. Node 0 is the centre
(spherical) or a wall (planar), node n a wall: both stay fixed.

The paper writes eq. 11 in terms of rho_{j+1/2} (r_{j+1} - r_{j-1}) / 2, which is the mass per
unit area of the node's control volume. Here the same equations are written in mass coordinates:

    du_k/dt   = -A_k (P_k + q_k - P_{k-1} - q_{k-1}) / M_k,     M_k = (m_{k-1} + m_k) / 2,
    rho_i     = m_i / V_i                 (the continuity equation, integrated exactly),
    deps_i/dt = -(P_i + q_i) (dV_i/dt) / m_i,

with A_k the face area. The pressure equation of eq. 11, dP/dt = -gamma P div v, is this energy
equation with q = 0. Force and work use the same areas, so with q the scheme conserves total energy
exactly (see :func:`step`), and with q = 0 it is the paper's dissipationless scheme.

Artificial viscosity (von Neumann-Richtmyer, in compressing zones only):
q_i = rho_i (c_quad du^2 + c_lin c_i |du|), du = u_{i+1} - u_i < 0.

Time integrator: the compatible predictor-corrector of Caramana et al. (1998), second order, with a
variable CFL step (see :func:`step`): total energy is conserved to round-off, and the dissipationless
mode keeps each zone's entropy to second order. Velocities are synchronous with positions at every
step, so a snapshot needs no averaging.
"""

import numpy as np
from numba import njit

from .codes import ENERGY_GROWTH, NEGATIVE_ENERGY, NONFINITE, OK, TANGLED  # noqa: F401 (re-exported)

FOUR_PI = 4.0 * np.pi


@njit(cache=True)
def geometry(R, sph, area, vol):
    """Face areas (n+1,) and zone volumes (n,) of the mesh with node radii R."""
    n = vol.shape[0]
    for k in range(n + 1):
        area[k] = FOUR_PI * R[k] * R[k] if sph else 1.0
    for i in range(n):
        a = R[i]
        b = R[i + 1]
        vol[i] = (FOUR_PI / 3.0) * (b - a) * (b * b + a * b + a * a) if sph else b - a


@njit(cache=True, inline="always")
def _viscosity(du, rho, eps, gamma, c_quad, c_lin):
    """von Neumann-Richtmyer viscosity of a zone whose nodes separate at rate du (zero if du >= 0)."""
    if du >= 0.0:
        return 0.0
    c = np.sqrt(gamma * (gamma - 1.0) * max(eps, 0.0))
    return rho * (c_quad * du * du - c_lin * c * du)


@njit(cache=True)
def stable_dt(R, u, rho, eps, gamma, c_quad, cfl):
    """CFL step: cfl * min over zones of dR / (c + 2 c_quad |du|).

    The viscous term makes the step see the strong shock: inside a shock zone the effective signal
    speed is dominated by the velocity jump, not by the (possibly cold) sound speed.
    """
    dt = np.inf
    for i in range(rho.shape[0]):
        dr = R[i + 1] - R[i]
        c = np.sqrt(gamma * (gamma - 1.0) * max(eps[i], 0.0))
        du = u[i + 1] - u[i]
        s = c + (2.0 * c_quad * -du if du < 0.0 else 0.0) + 1e-300
        dt = min(dt, cfl * dr / s)
    return dt


@njit(cache=True)
def total_energy(u, m, node_mass, eps):
    """Kinetic (nodes) plus internal (zones) energy."""
    e = 0.0
    for k in range(u.shape[0]):
        e += 0.5 * node_mass[k] * u[k] * u[k]
    for i in range(m.shape[0]):
        e += m[i] * eps[i]
    return e


@njit(cache=True)
def step(
    R, u, m, node_mass, rho, eps, area, vol, r_half, area_half, vol_half, pi_half, acc, dt, gamma, sph, c_quad, c_lin
):
    """One predictor-corrector step of size dt (Caramana et al., J. Comput. Phys. 146 (1998) 227).

    Predictor: the mesh at t^{n+1/2} (nodes moved by dt/2 u^n), the zones' eps there from the work
    (P^n + q) dV, and from them the half-step pressure pi_half = P^{n+1/2} + q and node forces.
    Corrector: u^{n+1} = u^n + dt F / M; nodes move with the mean velocity (u^n + u^{n+1}) / 2; each
    zone's internal energy changes by exactly the work of the same forces on that mean velocity, so
    total energy is conserved to round-off (a compatible discretisation), with or without
    viscosity. Second order in time.

    ``R``, ``u``, ``rho``, ``eps``, ``area``, ``vol`` hold t^n on entry and t^{n+1} on exit; the other
    arrays are work space.

    Returns
    -------
    (code, zone)
        OK, TANGLED (a zone's outer node overtook its inner node), NEGATIVE_ENERGY or NONFINITE,
        with the index of the offending zone (-1 if none).
    """
    n = rho.shape[0]
    g1 = gamma - 1.0
    for k in range(n + 1):
        r_half[k] = R[k] + 0.5 * dt * u[k]
    for i in range(n):
        if not r_half[i + 1] > r_half[i]:
            return TANGLED, i
    geometry(r_half, sph, area_half, vol_half)
    for i in range(n):
        rho_half = m[i] / vol_half[i]
        q = _viscosity(u[i + 1] - u[i], rho_half, eps[i], gamma, c_quad, c_lin)
        eps_half = eps[i] - (g1 * rho[i] * eps[i] + q) * (vol_half[i] - vol[i]) / m[i]
        if eps_half < 0.0:
            return NEGATIVE_ENERGY, i
        pi_half[i] = g1 * rho_half * eps_half + q
    acc[0] = 0.0
    acc[n] = 0.0
    for k in range(1, n):
        acc[k] = -area_half[k] * (pi_half[k] - pi_half[k - 1]) / node_mass[k]
    # r_half now holds the mean velocity of the step.
    for k in range(n + 1):
        r_half[k] = u[k] + 0.5 * dt * acc[k]
        R[k] += dt * r_half[k]
        u[k] += dt * acc[k]
    for i in range(n):
        if not R[i + 1] > R[i]:
            return TANGLED, i
    for i in range(n):
        eps[i] -= dt * pi_half[i] * (area_half[i + 1] * r_half[i + 1] - area_half[i] * r_half[i]) / m[i]
    geometry(R, sph, area, vol)
    for i in range(n):
        rho[i] = m[i] / vol[i]
        if not np.isfinite(eps[i]):
            return NONFINITE, i
        if eps[i] < 0.0:
            return NEGATIVE_ENERGY, i
    return OK, -1


@njit(cache=True)
def advance_to(
    t,
    t_target,
    R,
    u,
    m,
    node_mass,
    rho,
    eps,
    area,
    vol,
    r_half,
    area_half,
    vol_half,
    pi_half,
    acc,
    gamma,
    sph,
    c_quad,
    c_lin,
    cfl,
    max_steps,
    e_ref,
    energy_tol,
):
    """Step from t to exactly t_target (the last step is shortened to land on it), at most
    ``max_steps`` steps.

    Returns
    -------
    (code, zone, t, steps)
        Return code, offending zone, time reached (on failure: the end of the failing step) and
        steps taken. ENERGY_GROWTH when total energy moves more than ``energy_tol`` relative to
        ``e_ref``.
    """
    steps = 0
    while t < t_target and steps < max_steps:
        dt = stable_dt(R, u, rho, eps, gamma, c_quad, cfl)
        if t + dt >= t_target or t + 1.5 * dt > t_target:
            # Land on the target, halving the remainder when it is only a little above one step.
            dt = t_target - t if t + dt >= t_target else 0.5 * (t_target - t)
        code, zone = step(
            R,
            u,
            m,
            node_mass,
            rho,
            eps,
            area,
            vol,
            r_half,
            area_half,
            vol_half,
            pi_half,
            acc,
            dt,
            gamma,
            sph,
            c_quad,
            c_lin,
        )
        steps += 1
        if code != OK:
            return code, zone, t + dt, steps
        t = t_target if dt == t_target - t else t + dt
        e = total_energy(u, m, node_mass, eps)
        if abs(e - e_ref) > energy_tol * abs(e_ref):
            return ENERGY_GROWTH, -1, t, steps
    return OK, -1, t, steps
