"""Linear (von Neumann) stability estimate of the full two-stage PIC scheme and its variants.

Derivation (docs/stability.md): for small disturbances of a uniform gas at rest in planar
geometry, with sigma = c tau / h the Courant number on the local sound speed c and a Fourier mode
of phase angle theta per cell,

- stage one (eq. 9 with the time-centred theta) has the amplification matrix
  G1 = [[1, -i sigma s], [-i sigma s, 1 - sigma^2 s^2 / 2]], s = sin theta, whose determinant is
  1 + sigma^2 s^2 / 2 > 1: alone it is unconditionally unstable;
- stage two, with particles at rest to first order, is the composition of the grid-to-particle and
  particle-to-grid transfers: a smoothing of symbol S(theta) (:func:`remap_symbol`). For the
  paper's top-hat kernel, S = 1 - beta (1 - cos theta), beta = (2 / ppc) sum_k |a_k| (1 - |a_k|)
  over the offsets a_k of one cell's particles from its centre, in cell widths;
- with a FLIP fraction alpha the grid after the step is alpha (1 - S) g + S G1 g (the particles
  keep alpha of their own values, which project back to the grid g, and receive S of the grid's new
  values and increments; a particle's sub-cell structure is multiplied by alpha and never reaches
  the grid), so the eigenvalues are alpha (1 - S) + S lambda, lambda those of G1.

PIC (alpha = 0) is stable when S^2 (1 + sigma^2 s^2 / 2) <= 1 for every theta; the long waves set
the limit, sigma_max = sqrt(2 beta): 0.83 for ppc = 4, sqrt(2/3) = 0.816 for many particles per
cell. A FLIP fraction keeps only 1 - alpha of the remap's damping of long waves:
sigma_max = sqrt(2 beta (1 - alpha)), and FLIP itself (alpha = 1) is unstable at every sigma.
So are APIC with the top-hat (its affine transfer reproduces the grid's values exactly, S = 1),
NGP (S = 1) and one centred particle per cell (beta = 0): nothing damps stage one's growth, and
their runs are stable only for as long as that growth takes to show. The estimate ignores the
particles' motion (which adds smoothing), the spherical terms and the nonlinearity; it is a local
criterion to be applied with the largest sound speed of the flow.

XPIC(m) (pictune.kernels.xpic): on the grid, S+ (I - (I - P)^m) u^n = g^n - (I - R)^m g^n with R the
grid symbol S of one round trip (S+ P = R S+), so the step is g^{n+1} = [1 - (1 - S)^m] g^n +
S (G1 - 1) g^n: the FLIP form with alpha replaced by alpha_m(theta) = 1 - (1 - S)^(m - 1). m = 1 is
PIC; large m keeps FLIP's undamped long waves, filtered only where S is small.

The entropy carrier (pictune.kernels.entropy) remaps the velocity only, and its particles move with
the new velocity: with the pressure response p^{n+1} = p^n - i sigma s S v* (the particles' move,
interpolated and deposited, seen through the same symbol S), v* = v^n - i sigma s p^n (stage one's
kick), and the velocity transfer v^{n+1} = a v^n + S v* (a = alpha_m (1 - S), or alpha (1 - S) for a
blend), the step's matrix is [[a + S, -i sigma s S], [-i sigma s S, 1 - sigma^2 s^2 S]], with
determinant S (a + S) + ... = S for PIC: the kick-drift stage is neutral and the velocity remap damps
it. Its stable range reaches sigma ~ 1.9 for PIC with many particles per cell (stage one's time-centred
push would halve it: docs/methods.md).
"""

from __future__ import annotations

import numpy as np

_KERNEL_CODES = {"tophat": 0, "ngp": 1, "quadratic": 2}  # as pictune.pic.KERNELS


def smoothing_beta(ppc: int, offsets=None) -> float:
    """beta of the top-hat remap's symbol S(theta) = 1 - beta (1 - cos theta) for the even layout
    of ``ppc`` particles per cell (or the given offsets from the cell centre, in cell widths)."""
    a = np.abs(np.asarray(offsets, float)) if offsets is not None else np.abs((np.arange(ppc) + 0.5) / ppc - 0.5)
    return float(2.0 / a.size * np.sum(a * (1.0 - a)))


def _cell_weights(ppc: int, kernel: str):
    """Weights of the even layout's particles of one interior planar cell: for each particle its
    offsets j (cells relative to its own) and weights w_j, from the solver's own kernels (loaded
    here, not at import, so that table jobs importing this module do not load numba)."""
    from .kernels import weights as k

    n, h = 9, 1.0
    cell = 4
    rows = []
    for a in (np.arange(ppc) + 0.5) / ppc:
        x = (cell + a) * h
        if kernel == "tophat":
            left, wl = k._weights(x, h, 1.0 / h, n * h, n, False)
            cells, w = [left, left + 1], [wl, 1.0 - wl]
        else:
            left, w0, w1 = k._weights3(x, h, 1.0 / h, n * h, n, False, _KERNEL_CODES[kernel])
            cells, w = [left, left + 1, left + 2], [w0, w1, 1.0 - w0 - w1]
        rows.append((np.array(cells) - cell, np.array(w), x - (cell + 0.5) * h))
    return rows


def remap_symbol(theta, ppc: int, kernel: str = "tophat", affine: bool = False):
    """Symbol S(theta) of stage two's transfer grid -> particles -> grid for the even layout of
    ``ppc`` particles per cell at rest, planar and away from the walls: the factor by which it
    multiplies a Fourier mode exp(i theta j). ``affine`` adds APIC's affine velocity (each particle
    also takes the weighted least-squares slope of the grid values over its cells, and deposits
    u_p + c_p (x_i - x_c) with x_c the weights' centre)."""
    theta = np.asarray(theta, float)
    total = np.zeros(theta.shape, complex)
    for j, w, _ in _cell_weights(ppc, kernel):
        centre = float(np.dot(w, j))  # the weights' centre, in cells from the particle's cell centre
        d = j - centre
        mode = np.exp(1j * np.multiply.outer(theta, j))  # (theta, cells) grid values e^{i theta j}
        u = mode @ w  # the particle's gathered value
        spread = float(np.dot(w, d * d))
        c = (mode @ (w * d)) / spread if affine and spread > 0 else 0.0 * u
        # deposit to cell i of w_i (u + c d_i); the response of cell 0 is the sum over cells i of
        # that deposit times e^{-i theta i} (translation invariance)
        total += ((u[..., None] + c[..., None] * d) * w * np.conj(mode)).sum(axis=-1)
    return total / ppc


def amplification(
    theta, sigma: float, ppc: int, alpha: float = 0.0, kernel: str = "tophat", affine: bool = False, symbol=None,
    xpic_order: int = 1, entropy: bool = False,
):  # fmt: skip
    """Largest modulus of the full step's eigenvalues, alpha (1 - S) + S lambda, for each theta
    (``symbol``: S at these theta when the caller has it, else computed); with ``xpic_order`` m > 1
    alpha is XPIC's alpha_m(theta) = 1 - (1 - S)^(m - 1), and with ``entropy`` the eigenvalues are
    those of the entropy carrier's matrix (module docstring)."""
    theta = np.asarray(theta, float)
    s = np.sin(theta)
    S = remap_symbol(theta, ppc, kernel, affine) if symbol is None else symbol
    weight = 1.0 - (1.0 - S) ** (xpic_order - 1) if xpic_order > 1 else alpha  # the FLIP-like share
    if entropy:
        a = weight * (1.0 - S) + S
        b = -1j * sigma * s * S
        d = 1.0 - sigma**2 * s**2 * S
        half_trace = 0.5 * (a + d)
        root = np.sqrt(half_trace**2 - (a * d - b * b) + 0j)
        return np.maximum(np.abs(half_trace + root), np.abs(half_trace - root))
    # eigenvalues of G1: 1 - sigma^2 s^2 / 4 +- i sigma s sqrt(1 - sigma^2 s^2 / 16)
    re = 1.0 - sigma**2 * s**2 / 4.0
    im = sigma * s * np.sqrt(np.maximum(1.0 - sigma**2 * s**2 / 16.0, 0.0) + 0j)
    return np.maximum(*(np.abs(weight * (1.0 - S) + S * (re + sign * 1j * im)) for sign in (1.0, -1.0)))


def sigma_max(
    ppc: int, samples: int = 4000, *, alpha: float = 0.0, kernel: str = "tophat", affine: bool = False,
    xpic_order: int = 1, entropy: bool = False,
) -> float:  # fmt: skip
    """Largest Courant number c tau / h for which no Fourier mode grows (see module doc); 0 when
    every sigma > 0 lets some mode grow (FLIP, APIC with the top-hat, NGP, one centred particle)."""
    theta = np.linspace(1e-3, np.pi - 1e-4, samples)

    symbol = remap_symbol(theta, ppc, kernel, affine)  # independent of sigma: once for the bisection

    def stable(sigma):
        growth = amplification(theta, sigma, ppc, alpha, kernel, affine, symbol, xpic_order, entropy)
        return bool(np.all(growth <= 1.0 + 1e-13))

    if not stable(1e-3):
        return 0.0
    lo, hi = 1e-3, 4.0
    while hi - lo > 1e-6:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


def variant_sigma_max(ppc: int, options: dict) -> float:
    """sigma_max of a PIC variant given by its options (pictune.params.PIC names: transfer,
    flip_fraction, xpic_order, kernel, energy_carrier; the total and internal carriers, resampling
    and the time step do not enter the linear analysis)."""
    transfer = options.get("transfer", "pic")
    alpha = {"pic": 0.0, "apic": 0.0, "xpic": 0.0, "flip": 1.0}.get(transfer, options.get("flip_fraction", 0.5))
    order = int(options.get("xpic_order") or 2) if transfer == "xpic" else 1
    return sigma_max(
        ppc,
        alpha=alpha,
        kernel=options.get("kernel", "tophat"),
        affine=transfer == "apic",
        xpic_order=order,
        entropy=options.get("energy_carrier") == "entropy",
    )


def tau_max_estimate(h: float, ppc: int, max_signal_speed: float, options: dict | None = None) -> float:
    """Von Neumann estimate of the largest stable time step: sigma_max h / max(c + |v|)."""
    return variant_sigma_max(ppc, options or {}) * h / max_signal_speed
