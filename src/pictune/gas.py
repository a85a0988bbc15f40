"""Ideal-gas equation of state shared by every solver.

P = (gamma - 1) rho eps, so for the paper's monatomic gas (gamma = 5/3) P = (2/3) rho eps.
Temperature is measured in pressure per density units: T = P / rho (the paper's convention, which
makes the isothermal sound speed sqrt(T) and the adiabatic one c = sqrt(gamma T)).
"""

import numpy as np
from numpy.typing import ArrayLike

MONATOMIC_GAMMA = 5.0 / 3.0


def pressure(density: ArrayLike, specific_internal_energy: ArrayLike, gamma: float) -> np.ndarray:
    """Pressure P = (gamma - 1) rho eps (same shape as the inputs)."""
    return (gamma - 1.0) * np.asarray(density) * np.asarray(specific_internal_energy)


def sound_speed(density: ArrayLike, pressure: ArrayLike, gamma: float) -> np.ndarray:
    """Adiabatic sound speed c = sqrt(gamma P / rho)."""
    return np.sqrt(gamma * np.asarray(pressure) / np.asarray(density))


def temperature(density: ArrayLike, pressure: ArrayLike) -> np.ndarray:
    """T = P / rho with vacuum (rho = 0) at T = 0; NaN (a snapshot after a failure) stays NaN."""
    density = np.asarray(density, float)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.asarray(pressure, float) / density
    t[density == 0] = 0.0
    return t
