"""Linear (von Neumann) stability estimate of the full two-stage PIC scheme.

Derivation (docs/stability.md): for small disturbances of a uniform gas at rest in planar
geometry, with sigma = c tau / h the Courant number on the local sound speed c and a Fourier mode
of phase angle theta per cell,

- stage one (eq. 9 with the time-centred theta) has the amplification matrix
  [[1, -i sigma s], [-i sigma s, 1 - sigma^2 s^2 / 2]], s = sin theta, whose determinant is
  1 + sigma^2 s^2 / 2 > 1: alone it is unconditionally unstable;
- stage two, with particles at rest to first order, is the composition of the grid-to-particle and
  particle-to-grid interpolations with the top-hat kernel: a smoothing with symbol
  S(theta) = 1 - beta (1 - cos theta), beta = (4 / ppc) sum over the particles of one half-cell
  of a (1 - a), a the particle's offset from the cell centre in cell widths;
- the full step multiplies both by S, so the eigenvalues' modulus squared is
  S^2 (1 + sigma^2 s^2 / 2), and the scheme is stable when, for every theta,
  sigma^2 <= 2 (S^-2 - 1) / sin^2 theta.

The long waves set the limit: sigma_max -> sqrt(2 beta), 0.83 for ppc = 4 and sqrt(2/3) = 0.816
for many particles per cell. With one particle per cell at the cell centre (beta = 0) nothing
damps stage one's growth. The estimate ignores the particles' motion (which adds smoothing), the
spherical terms and the nonlinearity; it is a local criterion to be applied with the largest
sound speed of the flow.
"""

from __future__ import annotations

import numpy as np


def smoothing_beta(ppc: int, offsets=None) -> float:
    """beta of the remap smoothing S(theta) = 1 - beta (1 - cos theta) for the even layout of
    ``ppc`` particles per cell (or the given offsets from the cell centre, in cell widths)."""
    a = np.abs(np.asarray(offsets, float)) if offsets is not None else np.abs((np.arange(ppc) + 0.5) / ppc - 0.5)
    return float(2.0 / a.size * np.sum(a * (1.0 - a)))


def sigma_max(ppc: int, samples: int = 4000) -> float:
    """Largest Courant number c tau / h for which every Fourier mode is damped (see module doc)."""
    beta = smoothing_beta(ppc)
    if beta <= 0:
        return 0.0
    theta = np.linspace(1e-4, np.pi - 1e-4, samples)
    s = 1.0 - beta * (1.0 - np.cos(theta))
    bound = 2.0 * (1.0 / s**2 - 1.0) / np.sin(theta) ** 2
    return float(np.sqrt(bound.min()))


def tau_max_estimate(h: float, ppc: int, max_signal_speed: float) -> float:
    """Von Neumann estimate of the largest stable time step: sigma_max h / max(c + |v|)."""
    return sigma_max(ppc) * h / max_signal_speed
