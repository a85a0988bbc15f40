"""The PIC step in plain, vectorised numpy (no numba).

A second, independent implementation of :func:`pictune.kernels.pic.advance` (one step, the paper's
gradient), used as the baseline of ``make bench`` and by the tests as a cross-check of the numba
kernels: both must agree to round-off.
"""

from __future__ import annotations

import numpy as np


def _weights(x, h, length, n, sph):
    """Top-hat volume fractions of every particle: left cell index, left and right fractions."""
    a = np.maximum(x - 0.5 * h, 0.0)
    b = np.minimum(x + 0.5 * h, length)
    left = np.minimum((a * (1.0 / h)).astype(np.int64), n - 1)
    face = (left + 1) * h
    if sph:
        vol = lambda lo, hi: (4.0 * np.pi / 3.0) * (hi - lo) * (hi * hi + lo * hi + lo * lo)
    else:
        vol = lambda lo, hi: hi - lo
    split = (left < n - 1) & (b > face)
    wl = np.where(split, vol(a, np.minimum(face, b)) / vol(a, b), 1.0)
    return left, wl, 1.0 - wl


def _deposit(left, wl, wr, values, n):
    right = np.minimum(left + 1, n - 1)
    return np.bincount(left, wl * values, minlength=n) + np.bincount(right, wr * values, minlength=n)


def eulerian(rho, v, eps, area, vol, h, tau, gamma):
    """Stage one with the paper's gradient: the new velocity, the time-centred velocity and the new
    specific internal energy of every cell (empty cells vacuum)."""
    g1 = gamma - 1.0
    p = g1 * rho * eps
    pl = np.concatenate(([p[0]], p[:-1]))
    pr = np.concatenate((p[1:], [p[-1]]))
    full = rho > 0
    safe = np.where(full, rho, 1.0)
    v_new = np.where(full, v - tau * (pr - pl) / (2.0 * h) / safe, 0.0)
    theta = 0.5 * (v + v_new)
    w = np.concatenate(([0.0], 0.5 * (theta[1:] + theta[:-1]), [0.0]))
    div = (area[1:] * w[1:] - area[:-1] * w[:-1]) / vol
    eps_new = np.where(full, eps * (1.0 - tau * g1 * div), 0.0)
    return v_new, theta, eps_new


def step(x, m, rho, v, eps, area, vol, h, length, tau, gamma, sph):
    """One full PIC step; returns the new (x, rho, v, eps) (inputs are not modified)."""
    n = rho.size
    v_new, theta, eps_new = eulerian(rho, v, eps, area, vol, h, tau, gamma)
    left, wl, wr = _weights(x, h, length, n, sph)
    right = np.minimum(left + 1, n - 1)
    u = wl * theta[left] + wr * theta[right]
    vp = wl * v_new[left] + wr * v_new[right]
    etot = eps_new + 0.5 * v_new * v_new
    ep = wl * etot[left] + wr * etot[right]
    xn = x + tau * u
    xn = np.where(xn < 0.0, -xn, xn)
    xn = np.where(xn > length, 2.0 * length - xn, xn)
    left, wl, wr = _weights(xn, h, length, n, sph)
    mass = _deposit(left, wl, wr, m, n)
    mom = _deposit(left, wl, wr, m * vp, n)
    en = _deposit(left, wl, wr, m * ep, n)
    with np.errstate(invalid="ignore", divide="ignore"):
        rho_out = mass / vol
        v_out = np.where(mass > 0, mom / mass, 0.0)
        eps_out = np.where(mass > 0, en / mass - 0.5 * v_out * v_out, 0.0)
    return xn, rho_out, v_out, eps_out
