"""Exact and reference solutions for verifying the gas-dynamics solvers.

Every function works in any consistent unit system: lengths [L], times [T], densities [M L^-3],
velocities [L T^-1], pressures [M L^-1 T^-2] and specific internal energies [L^2 T^-2]. The gas
is ideal, P = (gamma - 1) rho eps, and the returned fields use the names the solvers use:
``density``, ``velocity``, ``pressure`` and ``specific_internal_energy``.

Contents
--------
riemann, riemann_star
    Exact solution of the planar Riemann problem (Toro, *Riemann Solvers and Numerical Methods
    for Fluid Dynamics*, 3rd ed., 2009, chapter 4).
SOD_LEFT, SOD_RIGHT, SOD_GAMMA
    Sod's shock tube (Toro's test 1).
sedov_shock_radius, sedov_density_jump
    Spherical point blast in a uniform cold gas.
spherical_acoustic_pressure
    Linear acoustics of a spherically symmetric pulse released from rest.
"""

from collections.abc import Callable, Mapping

import numpy as np

SOD_GAMMA = 1.4
SOD_LEFT = {"density": 1.0, "velocity": 0.0, "pressure": 1.0}
SOD_RIGHT = {"density": 0.125, "velocity": 0.0, "pressure": 0.1}

# Newton on the star pressure converges quadratically, so once successive iterates agree to 1e-12
# the next one is accurate to round-off; a tighter test could stall on round-off noise instead.
_NEWTON_RTOL = 1e-12
# f(p) is increasing and concave, so Newton converges from any positive start in a handful of
# steps; hitting this cap means the input was not a well-posed Riemann problem.
_NEWTON_MAX_ITER = 50
# Toro's switch (his Q_user = 2): the linearised PVRS guess is trusted only when the two initial
# pressures are within this factor of each other.
_PVRS_MAX_PRESSURE_RATIO = 2.0

# Dimensionless Sedov constant xi0 in R = xi0 (E t^2 / rho0)^(1/5), spherical geometry, E the total
# blast energy. Kamm & Timmes (2007), "On efficient generation of numerically robust Sedov
# solutions", LA-UR-07-2849, tabulate the energy integral alpha = 0.851072 for gamma = 1.4, and
# xi0 = alpha^(-1/5) = 1.032777 (the 1.03275 also in circulation disagrees with alpha in the fifth
# figure). The same energy integral for gamma = 5/3 gives alpha = 0.49359, xi0 = 1.151666. Both
# are rounded to six figures here and re-derived from the similarity equations in
# tests/test_exact.py.
_SEDOV_XI0 = {5.0 / 3.0: 1.15167, 1.4: 1.03278}
# Callers pass gamma as a float expression (5/3, 1.4); accept round-off, not a different gas.
_SEDOV_GAMMA_RTOL = 1e-9

# r -> 0 turns the d'Alembert form into 0/0. The pressure is even and smooth in r, so evaluating
# it at r = delta c0 t instead of r costs a relative error O(delta^2) (in units of the pulse
# length), while the cancellation in the formula costs O(eps / delta); delta = eps^(1/3) makes
# both about 4e-11.
_CENTRE_OFFSET = np.finfo(float).eps ** (1.0 / 3.0)


# --------------------------------------------------------------------------------------------
# Riemann problem
# --------------------------------------------------------------------------------------------
def _primitive(state, side, gamma):
    """Return (rho, u, p, c) of one initial state after checking it is physical."""
    try:
        rho, u, p = (float(state[key]) for key in ("density", "velocity", "pressure"))
    except KeyError as missing:
        raise ValueError(f"{side} state has no {missing} entry; it needs density, velocity and pressure") from None
    if not (rho > 0.0 and p > 0.0):
        raise ValueError(f"{side} state must have positive density and pressure, got density={rho}, pressure={p}")
    return rho, u, p, np.sqrt(gamma * p / rho)


def _check_gamma(gamma):
    if not gamma > 1.0:
        raise ValueError(f"gamma must exceed 1 for an ideal gas, got {gamma}")


def _wave_curve(p, rho_k, p_k, c_k, gamma):
    """Toro's f_K(p) and its derivative: the velocity change across the K wave (section 4.2)."""
    if p > p_k:  # shock: Rankine-Hugoniot
        a_k = 2.0 / ((gamma + 1.0) * rho_k)
        b_k = (gamma - 1.0) / (gamma + 1.0) * p_k
        root = np.sqrt(a_k / (p + b_k))
        return (p - p_k) * root, root * (1.0 - 0.5 * (p - p_k) / (p + b_k))
    # rarefaction: isentropic, Riemann invariant constant across the fan
    ratio = p / p_k
    value = 2.0 * c_k / (gamma - 1.0) * (ratio ** ((gamma - 1.0) / (2.0 * gamma)) - 1.0)
    return value, ratio ** (-(gamma + 1.0) / (2.0 * gamma)) / (rho_k * c_k)


def _initial_guess(left, right, gamma):
    """Toro's adaptive starting pressure (section 4.3.2 and his routine GUESSP)."""
    rho_l, u_l, p_l, c_l = left
    rho_r, u_r, p_r, c_r = right
    p_min, p_max = min(p_l, p_r), max(p_l, p_r)
    p_pvrs = max(0.0, 0.5 * (p_l + p_r) - 0.125 * (u_r - u_l) * (rho_l + rho_r) * (c_l + c_r))
    if p_max / p_min <= _PVRS_MAX_PRESSURE_RATIO and p_min <= p_pvrs <= p_max:
        return p_pvrs
    if p_pvrs < p_min:
        # Both waves are likely rarefactions, for which the two-rarefaction formula is exact.
        z = (gamma - 1.0) / (2.0 * gamma)
        numerator = c_l + c_r - 0.5 * (gamma - 1.0) * (u_r - u_l)
        return (numerator / (c_l / p_l**z + c_r / p_r**z)) ** (1.0 / z)
    # Both waves are likely shocks: the two-shock approximation linearised about the PVRS value.
    g_l = np.sqrt(2.0 / ((gamma + 1.0) * rho_l) / (p_pvrs + (gamma - 1.0) / (gamma + 1.0) * p_l))
    g_r = np.sqrt(2.0 / ((gamma + 1.0) * rho_r) / (p_pvrs + (gamma - 1.0) / (gamma + 1.0) * p_r))
    return (g_l * p_l + g_r * p_r - (u_r - u_l)) / (g_l + g_r)


def _solve_star(left, right, gamma):
    """Newton iteration on f_L(p) + f_R(p) + u_R - u_L = 0 (Toro section 4.3)."""
    rho_l, u_l, p_l, c_l = left
    rho_r, u_r, p_r, c_r = right
    du = u_r - u_l
    # Pressure positivity condition (Toro section 4.6): beyond this separation speed the two
    # rarefactions cannot meet and a vacuum opens between them.
    du_crit = 2.0 * (c_l + c_r) / (gamma - 1.0)
    if du >= du_crit:
        raise ValueError(
            f"the initial states generate a vacuum: u_R - u_L = {du:.6g} is not below "
            f"the pressure-positivity limit 2 (c_L + c_R) / (gamma - 1) = "
            f"{du_crit:.6g}; this solver does not treat vacuum"
        )
    p = _initial_guess(left, right, gamma)
    for _ in range(_NEWTON_MAX_ITER):
        f_l, df_l = _wave_curve(p, rho_l, p_l, c_l, gamma)
        f_r, df_r = _wave_curve(p, rho_r, p_r, c_r, gamma)
        p_new = p - (f_l + f_r + du) / (df_l + df_r)
        if p_new <= 0.0:
            # f is increasing and concave, so a step from below the root stays between that point
            # and the root, while a step from above lands below the root and may overshoot past
            # zero. Halving keeps p positive, and from any positive p below p* Newton converges
            # monotonically.
            p_new = 0.5 * p
        if abs(p_new - p) <= _NEWTON_RTOL * 0.5 * (p_new + p):
            p = p_new
            break
        p = p_new
    else:
        raise RuntimeError(
            f"star-pressure Newton iteration did not converge in {_NEWTON_MAX_ITER} steps (last p = {p:.17g})"
        )
    u = 0.5 * (u_l + u_r) + 0.5 * (
        _wave_curve(p, rho_r, p_r, c_r, gamma)[0] - _wave_curve(p, rho_l, p_l, c_l, gamma)[0]
    )
    return float(p), float(u)


def riemann_star(left: Mapping[str, float], right: Mapping[str, float], gamma: float) -> tuple[float, float]:
    """Pressure and velocity of the star region between the left and right waves.

    Parameters
    ----------
    left, right : Mapping[str, float]
        Initial states with keys ``density`` [M L^-3], ``velocity`` [L T^-1] and ``pressure``
        [M L^-1 T^-2]; density and pressure must be positive.
    gamma : float
        Ratio of specific heats (> 1), dimensionless.

    Returns
    -------
    p_star : float
        Star-region pressure [M L^-1 T^-2], converged to round-off.
    u_star : float
        Star-region (contact) velocity [L T^-1].

    Raises
    ------
    ValueError
        If a state is unphysical, gamma <= 1, or the states generate a vacuum (the pressure
        positivity condition u_R - u_L < 2 (c_L + c_R) / (gamma - 1) fails).
    """
    _check_gamma(gamma)
    return _solve_star(_primitive(left, "left", gamma), _primitive(right, "right", gamma), gamma)


def _sample_left(xi, state, p_star, u_star, gamma):
    """Density, velocity, pressure at similarity coordinates xi left of the contact (xi <= u*).

    Toro section 4.5, the left half of the sampling procedure; the right half is
    obtained from this one by mirror symmetry in :func:`riemann`.
    """
    rho_k, u_k, p_k, c_k = state
    rho = np.full(xi.shape, rho_k)
    u = np.full(xi.shape, u_k)
    p = np.full(xi.shape, p_k)
    ratio = p_star / p_k
    if p_star > p_k:  # shock
        speed = u_k - c_k * np.sqrt((gamma + 1.0) / (2.0 * gamma) * ratio + (gamma - 1.0) / (2.0 * gamma))
        star = xi > speed
        g = (gamma - 1.0) / (gamma + 1.0)
        rho_star = rho_k * (ratio + g) / (g * ratio + 1.0)
    else:  # rarefaction: head and tail characteristics bound the fan
        head = u_k - c_k
        tail = u_star - c_k * ratio ** ((gamma - 1.0) / (2.0 * gamma))
        star = xi > tail
        fan = (xi > head) & ~star
        # Inside the fan the left Riemann invariant u + 2c/(gamma-1) is that of the left state
        # and the characteristic through the point is u - c = xi (Toro section 4.4).
        c_fan = 2.0 / (gamma + 1.0) * c_k + (gamma - 1.0) / (gamma + 1.0) * (u_k - xi[fan])
        u[fan] = 2.0 / (gamma + 1.0) * (c_k + 0.5 * (gamma - 1.0) * u_k + xi[fan])
        rho[fan] = rho_k * (c_fan / c_k) ** (2.0 / (gamma - 1.0))
        p[fan] = p_k * (c_fan / c_k) ** (2.0 * gamma / (gamma - 1.0))
        rho_star = rho_k * ratio ** (1.0 / gamma)
    rho[star] = rho_star
    u[star] = u_star
    p[star] = p_star
    return rho, u, p


def riemann(
    x, t: float, left: Mapping[str, float], right: Mapping[str, float], gamma: float, x0: float = 0.5
) -> dict[str, np.ndarray]:
    """Exact solution of the planar Riemann problem for an ideal gas.

    The initial data are ``left`` for x < x0 and ``right`` for x >= x0. Each side develops a
    shock or a rarefaction fan; the star pressure is found by Newton iteration (Toro ch. 4) and
    the self-similar solution is sampled at xi = (x - x0) / t.

    Parameters
    ----------
    x : array_like
        Positions [L], any shape.
    t : float
        Time [T], >= 0. At t = 0 the initial states are returned.
    left, right : Mapping[str, float]
        Initial states with keys ``density`` [M L^-3], ``velocity`` [L T^-1] and ``pressure``
        [M L^-1 T^-2]; density and pressure must be positive.
    gamma : float
        Ratio of specific heats (> 1), dimensionless.
    x0 : float, optional
        Position of the initial discontinuity [L].

    Returns
    -------
    dict[str, numpy.ndarray]
        ``density`` [M L^-3], ``velocity`` [L T^-1], ``pressure`` [M L^-1 T^-2] and
        ``specific_internal_energy`` [L^2 T^-2], each of the shape of ``x``. A point exactly on a
        discontinuity takes the state on its left (at t = 0, x = x0 takes the right state).

    Raises
    ------
    ValueError
        If t < 0, a state is unphysical, gamma <= 1, or the states generate a vacuum.
    """
    _check_gamma(gamma)
    if t < 0.0:
        raise ValueError(f"t must be >= 0, got {t}")
    state_l = _primitive(left, "left", gamma)
    state_r = _primitive(right, "right", gamma)
    p_star, u_star = _solve_star(state_l, state_r, gamma)
    x = np.asarray(x, dtype=float)
    if t == 0.0:
        on_left = x < x0
        rho = np.where(on_left, state_l[0], state_r[0])
        u = np.where(on_left, state_l[1], state_r[1])
        p = np.where(on_left, state_l[2], state_r[2])
    else:
        xi = (x - x0) / t
        on_left = xi <= u_star
        rho, u, p = (np.empty(x.shape) for _ in range(3))
        rho[on_left], u[on_left], p[on_left] = _sample_left(xi[on_left], state_l, p_star, u_star, gamma)
        # Mirror x -> -x, u -> -u turns the right wave into a left one with the same p*.
        rho_k, u_k, p_k, c_k = state_r
        on_right = ~on_left
        rho[on_right], u_mirror, p[on_right] = _sample_left(
            -xi[on_right], (rho_k, -u_k, p_k, c_k), p_star, -u_star, gamma
        )
        u[on_right] = -u_mirror
    return {
        "density": rho,
        "velocity": u,
        "pressure": p,
        "specific_internal_energy": np.asarray(p / ((gamma - 1.0) * rho)),
    }


# --------------------------------------------------------------------------------------------
# Sedov point blast
# --------------------------------------------------------------------------------------------
def _sedov_xi0(gamma):
    for tabulated, xi0 in _SEDOV_XI0.items():
        if abs(gamma - tabulated) <= _SEDOV_GAMMA_RTOL * tabulated:
            return xi0
    valid = ", ".join(f"{g:.6g}" for g in _SEDOV_XI0)
    raise ValueError(f"no Sedov constant tabulated for gamma = {gamma}; valid values are {valid} (5/3 and 1.4)")


def sedov_shock_radius(t, energy: float, rho0: float, gamma: float = 5.0 / 3.0) -> np.ndarray | float:
    """Shock radius of a spherical point blast, R(t) = xi0 (E t^2 / rho0)^(1/5).

    Strong-shock (Sedov-Taylor) similarity solution: the ambient gas is uniform and its pressure
    negligible compared with the post-shock pressure.

    Parameters
    ----------
    t : float or array_like
        Time since the explosion [T], >= 0.
    energy : float
        Total blast energy E [M L^2 T^-2] (the whole sphere, not per steradian).
    rho0 : float
        Ambient density [M L^-3].
    gamma : float, optional
        Ratio of specific heats; only 5/3 (xi0 = 1.15167) and 1.4 (xi0 = 1.03278) are tabulated.

    Returns
    -------
    float or numpy.ndarray
        Shock radius [L], of the shape of ``t``.

    Raises
    ------
    ValueError
        If gamma is not tabulated, t < 0, or energy or rho0 is not positive.
    """
    xi0 = _sedov_xi0(gamma)
    if not (energy > 0.0 and rho0 > 0.0):
        raise ValueError(f"energy and rho0 must be positive, got energy={energy}, rho0={rho0}")
    t = np.asarray(t, dtype=float)
    if np.any(t < 0.0):
        raise ValueError("t must be >= 0")
    return xi0 * (energy * t**2 / rho0) ** 0.2


def sedov_density_jump(gamma: float) -> float:
    """Density ratio rho_shocked / rho0 = (gamma + 1) / (gamma - 1) across a strong shock.

    Parameters
    ----------
    gamma : float
        Ratio of specific heats (> 1), dimensionless.

    Returns
    -------
    float
        Post-shock to ambient density ratio, dimensionless (4 for gamma = 5/3).
    """
    _check_gamma(gamma)
    return (gamma + 1.0) / (gamma - 1.0)


# --------------------------------------------------------------------------------------------
# Spherical linear acoustics
# --------------------------------------------------------------------------------------------
def spherical_acoustic_pressure(r, t: float, p1: Callable[[np.ndarray], np.ndarray], c0: float) -> np.ndarray:
    """Pressure perturbation of a spherically symmetric acoustic pulse released from rest.

    In linear acoustics r p obeys the 1-D wave equation, so with p(r, 0) = p1(r) and zero initial
    velocity d'Alembert's formula applied to the odd extension of r p1 gives

        r p(r, t) = [(r - c0 t) p1(|r - c0 t|) + (r + c0 t) p1(r + c0 t)] / 2.

    The domain is unbounded: the result is valid for a bounded solver domain only until the
    outgoing front reaches its outer wall (no reflection is modelled).

    Parameters
    ----------
    r : array_like
        Radii [L], >= 0, any shape. Points with r < delta c0 t (delta = eps^(1/3) ~ 6e-6),
        including r = 0, are evaluated at r = delta c0 t: the pressure is even in r, so this is
        the symmetric limit to a relative error of about 4e-11.
    t : float
        Time [T], >= 0.
    p1 : callable
        Initial pressure perturbation [M L^-1 T^-2], called with an array of radii >= 0 and
        returning an array of the same shape. It must be smooth and even in r (p1'(0) = 0),
        as a regular spherically symmetric field is.
    c0 : float
        Sound speed of the background gas [L T^-1], > 0.

    Returns
    -------
    numpy.ndarray
        Pressure perturbation p(r, t) [M L^-1 T^-2], of the shape of ``r``.

    Raises
    ------
    ValueError
        If t < 0, c0 <= 0 or any r < 0.
    """
    if t < 0.0:
        raise ValueError(f"t must be >= 0, got {t}")
    if not c0 > 0.0:
        raise ValueError(f"c0 must be positive, got {c0}")
    r = np.asarray(r, dtype=float)
    if np.any(r < 0.0):
        raise ValueError("radii must be >= 0")
    if t == 0.0:
        return np.asarray(p1(r), dtype=float)
    ct = c0 * t
    r_eval = np.maximum(r, _CENTRE_OFFSET * ct)
    rp = 0.5 * ((r_eval - ct) * p1(np.abs(r_eval - ct)) + (r_eval + ct) * p1(r_eval + ct))
    return rp / r_eval
