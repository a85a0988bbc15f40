"""numba kernels of the quadratic B-spline kernel on the multi-D grids (``kernel: quadratic`` with
``grid: rz`` or ``xyz``; the top-hat's are :mod:`pictune.kernels.multid`, whose stage one, grid and
step these share).

The kernel is the tensor product of the 1-D quadratic B-spline (a triangle of half-width h, two
top-hats convolved: :func:`pictune.kernels.weights._weights3`) along each axis: 3 x 3 cells on the
(r, z) grid, 3 x 3 x 3 in the octant. Along a planar axis a particle's three weights are the 1-D
planar ones, bit for bit; along r they are the triangle's mass in each cell with the cylindrical
volume element r dr (:func:`cylindrical_weights`), as the 1-D spherical kernel takes r^2 dr. Near
the axis and the walls the support is clipped to [0, L] and renormalised, so a particle's 3^D
weights sum to one, and the effective measures (:func:`axis_deposit`, Verboncoeur's correction as
for the top-hat) make a uniform gas read uniform in every cell.

Stage two (:func:`stage_two`) does what the top-hat's does, particle by particle: the transfer
(PIC, a blend, the adiabat carrier's A + I[dA] and shadow energy), the drift correction (the
gradient of the quadratic interpolant of the pressure against the interpolated central gradient,
axis by axis, as :func:`pictune.kernels.entropy._block3` in 1-D), the move with reflection, and the
deposit into the thread's totals. No run cache and no block passes: the plain per-particle loop of
the octant's top-hat (:func:`pictune.kernels.multid._xyz_chunk`), 9 or 27 cells a particle.
"""

from numba import njit, prange

from .multid_common import DRIFT_G, DRIFT_P, _blend, _reflect, columns
from .weights import _weights3

_PAR = {"cache": True, "error_model": "numpy", "parallel": True}
_FAST = {"cache": True, "error_model": "numpy"}


@njit(cache=True, inline="always")
def _cyl_cumulative(s, x, h, inv_h):
    """Mass of the triangle particle centred at x between r = x and r = x + s (negative for s < 0)
    with the cylindrical element r dr (2 pi dropped): the integral of (1 - |t|/h)/h (x + t) dt,
    written in the offset t (no cancellation)."""
    u = min(abs(s), h)
    u2 = u * u
    i0 = (u - 0.5 * u2 * inv_h) * inv_h
    i1 = (0.5 * u2 - u2 * u * inv_h / 3.0) * inv_h
    return x * i0 + i1 if s >= 0.0 else -(x * i0 - i1)


@njit(cache=True, inline="always")
def cylindrical_weights(x, h, inv_h, length, n):
    """The quadratic B-spline's weights (k, w0, w1) along r, cells k, k + 1, k + 2 (the third
    1 - w0 - w1): the triangle's mass in each cell with the element r dr. Inside the domain the two
    tails of lengths d0 and d2 = h - d0 have the masses (y d0^2 / 2 + d0^3 / 3) / h^2 and
    (z d2^2 / 2 - d2^3 / 3) / h^2 of the total x (support [y, z] = [x - h, x + h]); within h of the
    axis or the wall the support is clipped to [0, L] and renormalised."""
    y = x - h
    z = x + h
    if y > 0.0 and z < length:
        k = int(y * inv_h)
        d0 = (k + 1) * h - y
        d2 = h - d0
        scale = inv_h * inv_h / x
        w0 = d0 * d0 * (0.5 * y + d0 / 3.0) * scale
        w2 = d2 * d2 * (0.5 * z - d2 / 3.0) * scale
        return min(k, n - 1), w0, 1.0 - w0 - w2
    a = max(y, 0.0)
    b = min(z, length)
    k = min(int(a * inv_h), n - 1)
    ca = _cyl_cumulative(a - x, x, h, inv_h)
    c1 = _cyl_cumulative(min((k + 1) * h, b) - x, x, h, inv_h)
    c2 = _cyl_cumulative(min((k + 2) * h, b) - x, x, h, inv_h)
    cb = _cyl_cumulative(b - x, x, h, inv_h)
    inv_total = 1.0 / (cb - ca)
    return k, (c1 - ca) * inv_total, (c2 - c1) * inv_total


@njit(cache=True, inline="always")
def axis_weights(x, h, inv_h, length, n, cyl):
    """The quadratic kernel along one axis: (k, (w0, w1, w2)) of cells k, k + 1, k + 2 (each index
    clipped to n - 1); ``cyl``: the r axis's element r dr, else the 1-D planar weights."""
    if cyl:
        k, w0, w1 = cylindrical_weights(x, h, inv_h, length, n)
    else:
        k, w0, w1 = _weights3(x, h, inv_h, length, n, False, 2)
    return k, (w0, w1, 1.0 - w0 - w1)


@njit(cache=True, inline="always")
def _kernel(xs, p, dims, h, inv_h, length, n, cyl):
    """Particle p's kernel: per axis its first cell and three weights; on the (r, z) grid (axes z, r)
    a third axis of one cell with weight 1 and stride 0, so that one loop serves both grids."""
    k0, w0 = axis_weights(xs[0, p], h, inv_h, length, n, False)
    k1, w1 = axis_weights(xs[1, p], h, inv_h, length, n, cyl)
    if dims == 3:
        k2, w2 = axis_weights(xs[2, p], h, inv_h, length, n, False)
    else:
        k2, w2 = 0, (1.0, 0.0, 0.0)
    return k0, k1, k2, w0, w1, w2


@njit(cache=True, inline="always")
def _strides(dims, n):
    """The flat strides of the axes (the (r, z) grid's third axis: 0) and the third axis's cells."""
    if dims == 3:
        return n * n, n, 1, 3
    return n, 1, 0, 1


@njit(cache=True, inline="always")
def _slopes(w):
    """The planar quadratic B-spline's slopes (times h) at its three cells, -(1/2 - xi), -2 xi,
    1/2 + xi, at the offset xi = w2 - w0 from the middle cell's centre (exact for the planar weights;
    along r, near the axis where the cylindrical ones differ, the same form, as the 1-D spherical
    kernel's drift correction: :func:`pictune.kernels.entropy._block3`)."""
    xi = w[2] - w[0]
    return (-(0.5 - xi), -2.0 * xi, 0.5 + xi)


@njit(**_PAR)
def stage_two(xs, m, us, qp, keys, take, alpha, entropy, n, h, length, tau, cyl, acc, aux, drift, rho):
    """Stage two with the quadratic kernel on either grid (arguments as
    :func:`pictune.kernels.multid.stage_two_rz`): each thread's particles into its own totals
    ``acc[t]``. Returns the count of particles that left the domain even after reflection."""
    threads = acc.shape[0]
    count = m.shape[0]
    escaped = 0
    dims = xs.shape[0]
    for t in prange(threads):
        lo, hi = count * t // threads, count * (t + 1) // threads
        # the dimension as a constant: the compiled loops carry no test of it, and the innermost loop
        # over the third axis's cells is unrolled
        if dims == 3:
            e = _chunk(xs, m, us, qp, keys, take, alpha, entropy, n, h, length, tau, cyl, acc[t], lo, hi, aux, drift,
                       rho, 3)  # fmt: skip
        else:
            e = _chunk(xs, m, us, qp, keys, take, alpha, entropy, n, h, length, tau, cyl, acc[t], lo, hi, aux, drift,
                       rho, 2)  # fmt: skip
        escaped += e
    return escaped


@njit(**_FAST)
def _chunk(xs, m, us, qp, keys, take, alpha, entropy, n, h, length, tau, cyl, a, lo, hi, aux, drift, rho, dims):
    """:func:`stage_two` for particles lo to hi - 1, deposited into ``a`` (zeroed first), each
    particle's new kernel's first cell into ``keys``; returns their count of escapes.

    Per particle: gather over the kernel's cells the new velocity, theta, the carried energy's new
    value (the adiabat carrier: the shock increment) and, for a blend, the old ones, and the shadow
    energy; with the drift correction, also the pressure's interpolant gradient G_p (the slopes of
    :func:`_slopes` along the axis times the other axes' weights), the interpolated central gradient
    I[G] and density I[rho]; move, reflect, weigh again and deposit mass, momentum, the carried
    energy and the shadow energy. ``dims``: the grid's dimension (xs.shape[0]), a constant at the
    call."""
    U_NEW, THETA, Q_NEW, U_OLD, Q_OLD, SHADOW, _ = columns(dims)
    s0, s1, s2, m2 = _strides(dims, n)
    inv_h = 1.0 / h
    beta = 1.0 - alpha
    flip = alpha != 0.0
    ct = drift * tau
    press = aux[DRIFT_P]
    escaped = 0
    a[:] = 0.0
    for p in range(lo, hi):
        k0, k1, k2, w0, w1, w2 = _kernel(xs, p, dims, h, inv_h, length, n, cyl)
        d0, d1, d2 = _slopes(w0), _slopes(w1), _slopes(w2)
        v0 = v1 = v2 = o0 = o1 = o2 = t0 = t1 = t2 = q = oq = es = 0.0
        rp = g0 = g1 = g2 = c0 = c1 = c2 = 0.0
        for i in range(3):
            ci = min(k0 + i, n - 1) * s0
            for j in range(3):
                cj = ci + min(k1 + j, n - 1) * s1
                wij = w0[i] * w1[j]
                for ll in range(m2):
                    c = cj + min(k2 + ll, n - 1) * s2
                    w = wij * w2[ll]
                    v0 += w * take[c, U_NEW]
                    v1 += w * take[c, U_NEW + 1]
                    t0 += w * take[c, THETA]
                    t1 += w * take[c, THETA + 1]
                    q += w * take[c, Q_NEW]
                    if dims == 3:
                        v2 += w * take[c, U_NEW + 2]
                        t2 += w * take[c, THETA + 2]
                    if flip:
                        o0 += w * take[c, U_OLD]
                        o1 += w * take[c, U_OLD + 1]
                        oq += w * take[c, Q_OLD]
                        if dims == 3:
                            o2 += w * take[c, U_OLD + 2]
                    if entropy:
                        es += w * take[c, SHADOW]
                    if drift > 0.0:
                        pc = press[c]
                        rp += w * rho[c]
                        c0 += w * aux[DRIFT_G, c]
                        c1 += w * aux[DRIFT_G + 1, c]
                        g0 += d0[i] * w1[j] * w2[ll] * pc
                        g1 += w0[i] * d1[j] * w2[ll] * pc
                        if dims == 3:
                            c2 += w * aux[DRIFT_G + 2, c]
                            g2 += wij * d2[ll] * pc
        v0 = _blend(flip, alpha, beta, us[0, p], v0, o0)
        v1 = _blend(flip, alpha, beta, us[1, p], v1, o1)
        v2 = _blend(flip, alpha, beta, us[2, p], v2, o2) if dims == 3 else 0.0
        if entropy:
            q = qp[p] + q
        else:
            q = _blend(flip, alpha, beta, qp[p], q, oq)
        us[0, p] = v0
        us[1, p] = v1
        if dims == 3:
            us[2, p] = v2
        qp[p] = q
        if drift > 0.0 and rp > 0.0:  # along an axis not where the kernel reaches the last plane (as in 1-D)
            if k0 + 2 < n:
                t0 -= ct * (g0 * inv_h - c0) / rp
            if k1 + 2 < n:
                t1 -= ct * (g1 * inv_h - c1) / rp
            if dims == 3 and k2 + 2 < n:
                t2 -= ct * (g2 * inv_h - c2) / rp
        x, e0 = _reflect(xs[0, p], t0, tau, length)
        xs[0, p] = x
        y, e1 = _reflect(xs[1, p], t1, tau, length)
        xs[1, p] = y
        escaped += e0 + e1
        if dims == 3:
            z, e2 = _reflect(xs[2, p], t2, tau, length)
            xs[2, p] = z
            escaped += e2
        k0, k1, k2, w0, w1, w2 = _kernel(xs, p, dims, h, inv_h, length, n, cyl)
        keys[p] = k0 * s0 + k1 * s1 + k2 * s2
        _scatter(a, dims, m[p], k0, k1, k2, w0, w1, w2, s0, s1, s2, m2, n, v0, v1, v2, q, es, entropy)
    return escaped


@njit(cache=True, inline="always")
def _scatter(a, dims, mp, k0, k1, k2, w0, w1, w2, s0, s1, s2, m2, n, v0, v1, v2, q, es, entropy):
    """Add a particle's mass, momentum, carried energy and (``entropy``) shadow energy to its
    kernel's cells in the totals ``a`` (columns: mass, D momenta, carried energy, shadow)."""
    for i in range(3):
        ci = min(k0 + i, n - 1) * s0
        for j in range(3):
            cj = ci + min(k1 + j, n - 1) * s1
            mij = mp * w0[i] * w1[j]
            for ll in range(m2):
                c = cj + min(k2 + ll, n - 1) * s2
                mw = mij * w2[ll]
                a[c, 0] += mw
                a[c, 1] += mw * v0
                a[c, 2] += mw * v1
                if dims == 3:
                    a[c, 3] += mw * v2
                a[c, dims + 1] += mw * q
                if entropy:
                    a[c, dims + 2] += mw * es


@njit(**_FAST)
def deposit(xs, m, us, qp, n, h, length, cyl, acc):
    """The particles' mass, momentum and carried energy at their positions into ``acc[0]`` with the
    quadratic kernel (the initial projection, as :func:`pictune.kernels.multid.deposit`)."""
    acc[:] = 0.0
    a = acc[0]
    dims = xs.shape[0]
    inv_h = 1.0 / h
    s0, s1, s2, m2 = _strides(dims, n)
    for p in range(m.shape[0]):
        k0, k1, k2, w0, w1, w2 = _kernel(xs, p, dims, h, inv_h, length, n, cyl)
        v2 = us[2, p] if dims == 3 else 0.0
        _scatter(a, dims, m[p], k0, k1, k2, w0, w1, w2, s0, s1, s2, m2, n, us[0, p], us[1, p], v2, qp[p], 0.0, False)


@njit(**_FAST)
def axis_deposit(x, vol, h, length, n, cyl, out):
    """The 1-D deposit of particle 'volumes' ``vol`` at positions ``x`` along one axis with the
    quadratic kernel: the effective measures of :func:`pictune.multid.effective_measures`."""
    out[:] = 0.0
    inv_h = 1.0 / h
    for p in range(x.shape[0]):
        k, w = axis_weights(x[p], h, inv_h, length, n, cyl)
        for j in range(3):
            out[min(k + j, n - 1)] += vol[p] * w[j]
