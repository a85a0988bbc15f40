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
up to the time-discretisation error, and with q = 0 it is the paper's dissipationless scheme.

Artificial viscosity (von Neumann-Richtmyer, in compressing zones only):
q_i = rho_i (c_quad du^2 + c_lin c_i |du|), du = u_{i+1} - u_i < 0.

Time integrator: kick-drift-kick (velocity Verlet) with a variable step, second order; the energy
equation is solved implicitly in the time-centred pressure (P^n + P^{n+1}) / 2, which keeps the
dissipationless mode adiabatic to second order. Velocities are synchronous with positions at
every step, so a snapshot needs no averaging.
"""
import numpy as np
from numba import njit

OK = 0
NONFINITE = 1
ENERGY_GROWTH = 2
NEGATIVE_ENERGY = 3
TANGLED = 5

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


@njit(cache=True)
def viscosity(u, rho, eps, gamma, c_quad, c_lin, q):
    """von Neumann-Richtmyer viscosity of every zone (zero where the zone expands)."""
    for i in range(q.shape[0]):
        du = u[i + 1] - u[i]
        if du < 0.0:
            c = np.sqrt(gamma * (gamma - 1.0) * max(eps[i], 0.0))
            q[i] = rho[i] * (c_quad * du * du - c_lin * c * du)
        else:
            q[i] = 0.0


@njit(cache=True)
def acceleration(rho, eps, q, area, node_mass, gamma, acc):
    """Node accelerations from zone pressure plus viscosity; the end nodes are fixed."""
    n = rho.shape[0]
    g1 = gamma - 1.0
    acc[0] = 0.0
    acc[n] = 0.0
    for k in range(1, n):
        pr = g1 * rho[k] * eps[k] + q[k]
        pl = g1 * rho[k - 1] * eps[k - 1] + q[k - 1]
        acc[k] = -area[k] * (pr - pl) / node_mass[k]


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
def step(R, u, m, node_mass, rho, eps, q, acc, area, vol, vol_old, dt, gamma, sph, c_quad, c_lin):
    """One kick-drift-kick step of size dt; ``acc`` holds the acceleration at the start of the step
    on entry and at its end on exit.

    Returns
    -------
    (code, zone)
        OK, TANGLED (a zone's outer node overtook its inner node), NEGATIVE_ENERGY or NONFINITE,
        with the index of the offending zone (-1 if none).
    """
    n = rho.shape[0]
    g1 = gamma - 1.0
    for k in range(1, n):
        u[k] += 0.5 * dt * acc[k]
    for k in range(1, n):
        R[k] += dt * u[k]
    for i in range(n):
        if not R[i + 1] > R[i]:
            return TANGLED, i
    for i in range(n):
        vol_old[i] = vol[i]
    geometry(R, sph, area, vol)
    # Viscosity from the half-step velocities and the mid-step density.
    for i in range(n):
        rho[i] = 0.5 * m[i] * (1.0 / vol_old[i] + 1.0 / vol[i])
    viscosity(u, rho, eps, gamma, c_quad, c_lin, q)
    for i in range(n):
        rho_new = m[i] / vol[i]
        dv = vol[i] - vol_old[i]
        p_old = g1 * (m[i] / vol_old[i]) * eps[i]
        # eps1 = eps0 - ((p_old + p_new) / 2 + q) dv / m with p_new = g1 rho_new eps1: linear in eps1.
        eps[i] = (eps[i] - (0.5 * p_old + q[i]) * dv / m[i]) / (1.0 + 0.5 * g1 * rho_new * dv / m[i])
        rho[i] = rho_new
        if not np.isfinite(eps[i]):
            return NONFINITE, i
        if eps[i] < 0.0:
            return NEGATIVE_ENERGY, i
    acceleration(rho, eps, q, area, node_mass, gamma, acc)
    for k in range(1, n):
        u[k] += 0.5 * dt * acc[k]
        if not np.isfinite(u[k]):
            return NONFINITE, k
    return OK, -1


@njit(cache=True)
def advance_to(t, t_target, R, u, m, node_mass, rho, eps, q, acc, area, vol, vol_old, gamma, sph,
               c_quad, c_lin, cfl, max_steps, e_ref, energy_tol):
    """Step from t to exactly t_target (the last step is shortened to land on it), at most
    ``max_steps`` steps.

    Returns
    -------
    (code, zone, t, steps)
        Return code, offending zone, time reached and steps taken. ENERGY_GROWTH when total energy
        moves more than ``energy_tol`` relative to ``e_ref``.
    """
    steps = 0
    while t < t_target and steps < max_steps:
        dt = stable_dt(R, u, rho, eps, gamma, c_quad, cfl)
        if t + dt >= t_target or t + 1.5 * dt > t_target:
            # Land on the target, halving the remainder when it is only a little above one step.
            dt = t_target - t if t + dt >= t_target else 0.5 * (t_target - t)
        code, zone = step(R, u, m, node_mass, rho, eps, q, acc, area, vol, vol_old, dt, gamma, sph,
                          c_quad, c_lin)
        steps += 1
        if code != OK:
            return code, zone, t, steps
        t = t_target if dt == t_target - t else t + dt
        e = total_energy(u, m, node_mass, eps)
        if abs(e - e_ref) > energy_tol * abs(e_ref):
            return ENERGY_GROWTH, -1, t, steps
    return OK, -1, t, steps
