"""An independent check of the solvers: a MUSCL-Hancock finite-volume scheme with the HLL flux for
the Euler equations in spherical symmetry, written apart from pictune's solvers (it shares only the
scene's initial state and the metrics' detectors) and kept with the tests.

Conservative form on the shells r_{i-1/2} < r < r_{i+1/2}: volumes (r_{i+1/2}^3 - r_{i-1/2}^3) / 3,
face areas r^2, the geometric pressure source P (A_{i+1/2} - A_{i-1/2}) / V_i in the momentum (which
makes a gas at rest with uniform pressure stay at rest exactly), minmod slopes of the primitive
variables, Hancock's half-step predictor (with the spherical divergence terms 2 rho v / r and
2 gamma P v / r), reflection at r = 0 and at the wall. Second order in smooth flow, first at shocks;
the time step is 0.4 h / max(|v| + c), the last one shortened to land on each requested time.
"""

import numpy as np


def _prim(U, gamma):
    rho = U[0]
    v = U[1] / rho
    return rho, v, (gamma - 1.0) * (U[2] - 0.5 * rho * v * v)


def _hll(left, right, gamma):
    (rl, vl, pl), (rr, vr, pr) = left, right
    cl, cr = np.sqrt(gamma * pl / rl), np.sqrt(gamma * pr / rr)
    sl, sr = np.minimum(vl - cl, vr - cr), np.maximum(vl + cl, vr + cr)
    el, er = pl / (gamma - 1.0) + 0.5 * rl * vl * vl, pr / (gamma - 1.0) + 0.5 * rr * vr * vr
    ul, ur = np.array([rl, rl * vl, el]), np.array([rr, rr * vr, er])
    fl = np.array([rl * vl, rl * vl * vl + pl, (el + pl) * vl])
    fr = np.array([rr * vr, rr * vr * vr + pr, (er + pr) * vr])
    mid = (sr * fl - sl * fr + sl * sr * (ur - ul)) / (sr - sl)
    return np.where(sl >= 0.0, fl, np.where(sr <= 0.0, fr, mid))


def _minmod(a, b):
    return np.where(a * b > 0.0, np.sign(a) * np.minimum(np.abs(a), np.abs(b)), 0.0)


def solve(scene, cells: int, times, cfl: float = 0.4):
    """The spherical ``scene`` on ``cells`` uniform shells; returns, for each of ``times``, the cell
    centres and the density, velocity and pressure there."""
    gamma = scene.gamma
    edges = np.linspace(0.0, scene.length, cells + 1)
    h = edges[1] - edges[0]
    rc = 0.5 * (edges[1:] + edges[:-1])
    vol = (edges[1:] ** 3 - edges[:-1] ** 3) / 3.0
    area = edges**2
    s = scene.initial_state(edges)
    rho, v = s.density, s.velocity
    U = np.array([rho, rho * v, rho * (s.specific_internal_energy + 0.5 * v * v)])
    t, out = 0.0, []
    for t_out in times:
        while t < t_out - 1e-14:
            rho, v, p = _prim(U, gamma)
            dt = min(cfl * h / np.max(np.abs(v) + np.sqrt(gamma * p / rho)), t_out - t)
            slopes = []
            for w, odd in ((rho, False), (v, True), (p, False)):
                g = np.concatenate([[-w[0] if odd else w[0]], w, [-w[-1] if odd else w[-1]]])  # mirror cells
                slopes.append(_minmod(g[1:-1] - g[:-2], g[2:] - g[1:-1]))
            dr, dv, dp = slopes
            a = 0.5 * dt
            rh = rho - a * ((v * dr + rho * dv) / h + 2.0 * rho * v / rc)
            vh = v - a * (v * dv + dp / rho) / h
            ph = p - a * ((v * dp + gamma * p * dv) / h + 2.0 * gamma * p * v / rc)
            at_right = (rh + 0.5 * dr, vh + 0.5 * dv, ph + 0.5 * dp)
            at_left = (rh - 0.5 * dr, vh - 0.5 * dv, ph - 0.5 * dp)
            flux = np.zeros((3, cells + 1))
            flux[:, 1:-1] = _hll([q[:-1] for q in at_right], [q[1:] for q in at_left], gamma)
            flux[1, 0], flux[1, -1] = at_left[2][0], at_right[2][-1]  # reflecting: pressure only
            dU = -(area[1:] * flux[:, 1:] - area[:-1] * flux[:, :-1]) / vol
            dU[1] += ph * (area[1:] - area[:-1]) / vol
            U = U + dt * dU
            t += dt
        rho, v, p = _prim(U, gamma)
        out.append((rc, rho.copy(), v.copy(), p.copy()))
    return out
