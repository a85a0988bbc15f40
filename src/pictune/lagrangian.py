"""Driver of the Lagrangian reference solver: set-up, the loop over snapshots, the verdict.

The scheme is in :mod:`pictune.kernels.lagrangian`: paper eq. 11 in mass coordinates, advanced by
the compatible predictor-corrector of Caramana et al. (1998) with an adaptive CFL step and optional
von Neumann-Richtmyer viscosity, conserving total energy to round-off. This module sets up the mesh
and the node masses, calls :func:`pictune.kernels.lagrangian.advance_to` in chunks so that the
step and wall-time limits can stop a run, and records each snapshot (why the scheme is built so:
docs/methods.md).
"""

from __future__ import annotations

import time as _time

import numpy as np

from . import status as st
from .gas import pressure, temperature
from .kernels import lagrangian as k
from .marching import limit_reached
from .scenes import Scene

# Steps per kernel call between wall-time checks (a step of 1e5 zones takes about a millisecond).
_CHUNK_ZONE_STEPS = 20_000_000


def solve(scene: Scene, p: dict) -> dict:
    """Run the Lagrangian scheme on ``scene`` with resolved parameters ``p``; returns the raw arrays
    of a result (see :func:`pictune.results.make_dataset`) and its verdict."""
    t_start = _time.perf_counter()
    n, sph, gamma = p["cells"], scene.geometry == "spherical", scene.gamma
    R = np.linspace(0.0, scene.length, n + 1)
    init = scene.initial_state(R)
    r0 = 0.5 * (R[1:] + R[:-1])
    area, vol = np.empty(n + 1), np.empty(n)
    r_half, area_half, vol_half, pi_half, acc = (np.empty(s) for s in (n + 1, n + 1, n, n, n + 1))
    k.geometry(R, sph, area, vol)
    m = init.density * vol
    node_mass = np.empty(n + 1)
    node_mass[1:-1] = 0.5 * (m[1:] + m[:-1])
    node_mass[0], node_mass[-1] = 0.5 * m[0], 0.5 * m[-1]
    # Node velocities from the zone averages: the mean of the two neighbouring zones, zero at the
    # fixed end nodes (symmetry centre and walls).
    u = np.zeros(n + 1)
    u[1:-1] = 0.5 * (init.velocity[1:] + init.velocity[:-1])
    rho, eps = init.density.copy(), init.specific_internal_energy.copy()
    e0 = k.total_energy(u, m, node_mass, eps)

    snaps = np.asarray(scene.snapshots)
    fields = {name: np.full((snaps.size, n), np.nan) for name in ("density", "velocity", "specific_internal_energy")}
    position = np.full((snaps.size, n), np.nan)
    total_mass = np.full(snaps.size, np.nan)
    total_energy = np.full(snaps.size, np.nan)
    t, steps, code, zone = 0.0, 0, k.OK, -1
    chunk = max(1, _CHUNK_ZONE_STEPS // n)
    for j, target in enumerate(snaps):
        while t < target and code == k.OK:
            code = limit_reached(steps, p, t_start)
            if code != k.OK:
                break
            code, zone, t, done = k.advance_to(
                t,
                target,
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
                p["c_quad"],
                p["c_lin"],
                p["cfl"],
                min(chunk, p["max_steps"] - steps),
                e0,
                p["energy_tol"],
            )
            steps += done
        if code != k.OK:
            break
        fields["density"][j] = rho
        fields["velocity"][j] = 0.5 * (u[1:] + u[:-1])
        fields["specific_internal_energy"][j] = eps
        position[j] = 0.5 * (R[1:] + R[:-1])
        total_mass[j] = m.sum()
        total_energy[j] = k.total_energy(u, m, node_mass, eps)
    detail = f"zone {zone} at r = {0.5 * (R[zone] + R[zone + 1]):.4g}" if zone >= 0 and code != k.OK else ""
    verdict = st.verdict(code, t, detail)
    fields["pressure"] = pressure(fields["density"], fields["specific_internal_energy"], gamma)
    fields["temperature"] = temperature(fields["density"], fields["pressure"])
    return dict(
        r=r0,
        fields=fields,
        total_mass=total_mass,
        total_energy=total_energy,
        time_actual=np.where(np.isnan(total_mass), np.nan, snaps),
        position=position,
        verdict=verdict,
        steps=steps,
        particles=0,
        wall_seconds=_time.perf_counter() - t_start,
    )
