"""The adiabat (entropy) carrier, ``energy_carrier = 'entropy'`` (pictune.kernels.entropy), and the
XPIC(m) transfer (pictune.kernels.xpic): what each keeps, what each conserves, and the shock's
entropy against Rankine-Hugoniot."""

import numpy as np
import pytest

from pictune import pic
from pictune.exact import riemann_star
from pictune.kernels import entropy as ke
from pictune.kernels import pic as k
from pictune.kernels import xpic
from pictune.params import ParameterError, resolve
from pictune.run import run
from pictune.scenes import get_scene


def _advance(scene, h, ppc, tau, steps, kernel="tophat", **options):
    """An entropy-carrier state advanced ``steps`` steps of ``tau``; returns (state, code, done)."""
    p = resolve("pic", dict(h=h, tau=tau, ppc=ppc, energy_carrier="entropy", kernel=kernel, **options))
    s = pic.initial_state(scene, h, ppc, energy_carrier="entropy", kernel=kernel)
    args = (*s.particles(), s.rho, s.v, s.eps, s.area, s.vol, h, scene.length)
    scheme = (scene.gamma, s.sph, True, 0.0, False, pic.KERNELS[kernel], False)
    e0 = k.total_energy(s.rho, s.v, s.eps, s.vol)
    work = s.work(True, p["shock_threshold"], p["shock_width"], 1)
    code, done = k.advance(*args, tau, *scheme, steps, e0, 1.0, *work)
    return s, code, done


def test_a_shock_free_run_keeps_every_particle_s_adiabat_exactly():
    """The acoustic pulse (amplitude 1e-3 of the ambient pressure: no cell reaches the detector's
    10% jump) for 150 steps at sigma = 0.5: no cell is flagged, so every particle's A (and K =
    A^gamma) is the one it started with, bit for bit (the particles are re-sorted as they move, so
    the values are compared as sorted sets)."""
    scene = get_scene("acoustic")
    h = 0.01
    tau = 0.5 * h / scene.ambient_sound_speed
    start = np.sort(pic.initial_state(scene, h, 4, energy_carrier="entropy").qp)
    s, code, done = _advance(scene, h, 4, tau, 150)
    assert (code, done) == (k.OK, 150)
    assert s.stats[1] == 0  # no flagged cell-step
    assert np.array_equal(np.sort(s.qp), start)
    assert np.abs(s.v).max() > 1e-6  # the pulse did move the gas (measured: max |v| = 2.1e-5 at step 150)


def test_mass_is_conserved_to_round_off_and_the_energy_drift_is_recorded():
    """The paper scene at h = 0.02: mass to round-off (the deposit); the run file records the
    drift of the total energy (not conserved away from shocks: module docstring) and the heat the
    shock switch added."""
    ds = run("paper", "pic", h=0.02, tau=0.002, ppc=4, energy_carrier="entropy", kernel="quadratic")
    assert ds.attrs["status"] == "ok"
    m = ds["total_mass"].values
    assert np.max(np.abs(m / m[0] - 1.0)) < 1e-13
    drift = np.max(np.abs(ds["total_energy"].values / ds["total_energy"].values[0] - 1.0))
    assert ds.attrs["energy_drift"] == pytest.approx(drift)
    assert 0.0 < ds.attrs["energy_drift"] < 0.05  # measured 3e-4 to 2e-3 on the paper scene (docs/findings.md)
    assert ds.attrs["shock_heat"] > 0.0 and ds.attrs["shock_cell_steps"] > 0  # the shock forms by t = 0.35


def test_a_cell_that_holds_two_adiabats_at_one_pressure_reads_that_pressure():
    """Hopkins's pressure-entropy form: two gases at P = 2.5 with densities 1 and 0.2, their
    masses filling a cell of volume 1 (m1 / rho1 + m2 / rho2 = 1); the deposit of m A gives P
    exactly, from the particles' adiabats and masses alone."""
    gamma, pressure = 5.0 / 3.0, 2.5
    rho1, rho2, v1 = 1.0, 0.2, 0.3  # gas 1 fills 0.3 of the volume
    m1, m2 = rho1 * v1, rho2 * (1.0 - v1)
    a1, a2 = pressure ** (1 / gamma) / rho1, pressure ** (1 / gamma) / rho2
    one = lambda x: np.array([x], float)  # noqa: E731
    rho, v, eps, a_old, a_new, press, raw, flags = (np.zeros(1) for _ in range(8))
    code, energy, heat, flagged = ke.grid_from_entropy(
        one(m1 + m2), one(0.0), one(m1 * a1 + m2 * a2), one(0.0), one(1.0), np.array([0.0, 1.0]), gamma, 0.1, 1,
        rho, v, eps, a_old, a_new, press, raw, flags,
    )  # fmt: skip
    assert code == k.OK and (heat, flagged) == (0.0, 0)
    assert (gamma - 1.0) * rho[0] * eps[0] == pytest.approx(pressure, rel=1e-14)


def _sod_post_shock_entropy_error(h, sigma=0.5, ppc=8):
    """Mean K = A^gamma of the particles between the contact and the shock at t = 0.2 (the middle
    60% of the region), relative to the exact Rankine-Hugoniot value, and its spread."""
    scene = get_scene("sod")
    g, p = scene.gamma, scene.params
    left = {"density": p["rho_left"], "velocity": 0.0, "pressure": p["p_left"]}
    right = {"density": p["rho_right"], "velocity": 0.0, "pressure": p["p_right"]}
    p_star, u_star = riemann_star(left, right, g)
    mu = (g - 1) / (g + 1)
    ratio = p_star / right["pressure"]
    rho_star = right["density"] * (ratio + mu) / (mu * ratio + 1)  # Rankine-Hugoniot
    shock_speed = u_star / (1 - right["density"] / rho_star)  # mass conservation across the shock
    tau = sigma * h / scene.max_signal_speed()
    steps = int(round(scene.t_end / tau))
    s, code, done = _advance(scene, h, ppc, tau, steps)
    assert (code, done) == (k.OK, steps)
    t = steps * tau
    contact, shock = p["x0"] + u_star * t, p["x0"] + shock_speed * t
    width = shock - contact
    inside = (s.x > contact + 0.2 * width) & (s.x < shock - 0.2 * width)
    kp = s.qp[inside] ** g
    exact = p_star / rho_star**g
    return kp.mean() / exact - 1.0, kp.std() / exact


def test_sod_post_shock_entropy_matches_rankine_hugoniot_under_refinement():
    """The entropy the shock switch gives (the kinetic energy the velocity transfer removes in the
    flagged cells) against the exact post-shock adiabat, top-hat kernel, sigma = 0.5 on the largest
    signal speed. Measured: -1.02%, -0.95%, -0.87% at h = 0.01, 0.005, 0.0025 (spread under
    0.2%); the error falls under refinement, and each stays within 1.1% (the measured coarse value
    and a margin of 8%). (The first design, which took the total-energy scheme's internal energy
    wherever it exceeded the adiabats', overshot by 2.5-5% at every h: the max of a remapped energy
    rectifies the remap's heat conduction.)"""
    errors = [_sod_post_shock_entropy_error(h)[0] for h in (0.01, 0.005, 0.0025)]
    assert all(abs(e) < 0.011 for e in errors), errors
    assert abs(errors[2]) < abs(errors[1]) < abs(errors[0]), errors


def test_options_of_the_new_members_are_refused_by_name():
    base = {"h": 0.1, "tau": 1e-3, "ppc": 4}
    with pytest.raises(ParameterError, match="shock_threshold = 0.2 is given with energy_carrier = 'total'"):
        resolve("pic", {**base, "shock_threshold": 0.2})
    with pytest.raises(ParameterError, match="transfer = 'apic' does not combine with energy_carrier = 'entropy'"):
        resolve("pic", {**base, "transfer": "apic", "energy_carrier": "entropy"})
    with pytest.raises(ParameterError, match="xpic_order = 3 is given with transfer = 'pic'") as e:
        resolve("pic", {**base, "xpic_order": 3})
    assert e.value.key == "xpic_order"
    with pytest.raises(ParameterError, match="xpic_order = 0 is invalid; valid: an integer >= 1 and <= 32"):
        resolve("pic", {**base, "transfer": "xpic", "xpic_order": 0})
    out = resolve("pic", {**base, "transfer": "xpic", "xpic_order": 3, "energy_carrier": "entropy"})
    assert (out["flip_fraction"], out["xpic_order"], out["shock_width"]) == (0.0, 3, 1)
    assert resolve("pic", base)["xpic_order"] is None and resolve("pic", base)["shock_threshold"] is None


def test_xpic_of_order_one_is_pic_bit_for_bit():
    """m = 1: g* = g^n, so the particles take v^{n+1} exactly (kernels.xpic.take_values is not
    even called for m = 1, and with m = 1 passed to it, it returns v_new itself)."""
    a = run("paper", "pic", h=0.02, tau=0.002, ppc=4)
    b = run("paper", "pic", h=0.02, tau=0.002, ppc=4, transfer="xpic", xpic_order=1)
    for name in ("density", "velocity", "specific_internal_energy"):
        assert np.array_equal(a[name].values, b[name].values)
    rng = np.random.default_rng(0)
    n, count = 10, 40
    x = np.sort(rng.random(count))
    cell, frac, frac2 = np.empty(count, np.int64), np.empty(count), np.zeros(count)
    k.all_weights(x, 0.1, 1.0, n, False, 0, cell, frac, frac2)
    v_old, v_new, q_old, q_new = (rng.random(n) for _ in range(4))
    out = [np.empty(n) for _ in range(8)]
    xpic.take_values(1, rng.random(count), cell, frac, frac2, 0, v_old, v_new, q_old, q_new, *out)
    assert np.array_equal(out[0], v_new) and np.array_equal(out[1], q_new)


@pytest.mark.parametrize("kernel", [0, 2])
def test_xpic_keeps_the_mass_weighted_sums_and_tends_to_flip(kernel):
    """For any order, sum_i M_i (g* - g^n) = 0 (each sweep S+ S keeps sum_i M_i g_i), so the
    particles' momentum after the take is PIC's; and the coefficients (-1)^(k+1) C(m, k) sum to 1
    (a uniform field passes unchanged). On a field the grid represents exactly on random particles
    (uniform: S+ S g = g in every cell that holds mass), g* = g^n for every m."""
    rng = np.random.default_rng(1)
    n, count, h = 12, 60, 1.0 / 12
    x = np.sort(rng.random(count))
    m = 0.5 + rng.random(count)
    cell, frac, frac2 = np.empty(count, np.int64), np.empty(count), np.empty(count)
    k.all_weights(x, h, 1.0, n, False, kernel, cell, frac, frac2)
    mass = np.zeros(n)
    k.deposit(x, m, np.zeros(count), h, 1.0, n, False, mass, np.empty(n), kernel)
    v_old, v_new, q_old, q_new = (rng.standard_normal(n) for _ in range(4))
    for order in (2, 3, 5):
        assert sum(xpic.coefficients(order)) == 1.0
        out = [np.empty(n) for _ in range(8)]
        xpic.take_values(order, m, cell, frac, frac2, kernel, v_old, v_new, q_old, q_new, *out)
        assert np.dot(mass, out[0] - v_new) == pytest.approx(0.0, abs=1e-12)
        assert np.dot(mass, out[1] - q_new) == pytest.approx(0.0, abs=1e-12)
        uniform = np.full(n, 2.0)
        xpic.take_values(order, m, cell, frac, frac2, kernel, uniform, uniform, uniform, uniform, *out)
        assert np.allclose(out[0][mass > 0], 2.0, rtol=0, atol=1e-13)


@pytest.mark.parametrize("kernel, segment_min_ppc", [(0, 0), (0, 10**9), (1, 0), (1, 10**9), (2, 0)])
def test_xpic_s_band_matrix_is_the_particles_round_trip(kernel, segment_min_ppc):
    """kernels.xpic.bands and apply give S+ S g, the round trip particle by particle written out
    here from its definition (each particle interpolates g at its cells, then deposits it back
    mass-weighted), on random particles with the cells near both walls (where the weights clip)
    and an empty cell; to round-off (the sums are the same products in another order). The
    two-cell weights' bands both ways: by segments (``segment_min_ppc`` 0) and in one pass."""
    rng = np.random.default_rng(7)
    n, count, h = 12, 80, 1.0 / 12
    x = np.sort(np.concatenate([rng.random(count - 4), [0.0, 0.01, 0.995, 1.0]]))
    x = x[(x < 3 * h) | (x > 8 * h)]  # no particle's kernel reaches cell 5
    m = 0.5 + rng.random(x.size)
    cell, frac, frac2 = np.empty(x.size, np.int64), np.empty(x.size), np.zeros(x.size)
    k.all_weights(x, h, 1.0, n, False, kernel, cell, frac, frac2)
    g = rng.standard_normal(n)
    cells = np.stack([np.minimum(cell + j, n - 1) for j in range(3)])
    w = np.stack([frac, frac2, 1.0 - frac - frac2] if kernel == 2 else [frac, 1.0 - frac, 0.0 * frac])
    at_particles = (w * g[cells]).sum(axis=0)
    mass, back = np.zeros(n), np.zeros(n)
    for j in range(3):
        np.add.at(mass, cells[j], m * w[j])
        np.add.at(back, cells[j], m * w[j] * at_particles)
    want = np.where(mass > 0, back / np.where(mass > 0, mass, 1.0), 0.0)
    bands = [np.empty(n) for _ in range(4)]
    xpic.bands(m, cell, frac, frac2, kernel, *bands, segment_min_ppc)
    got = g.copy()
    xpic.apply(got, *bands, kernel == 2)
    assert mass[5] == 0.0 and got[5] == 0.0
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-13)
    np.testing.assert_allclose(bands[0], mass, rtol=1e-14)


def test_xpic_removes_the_scheme_viscosity_of_a_linear_pulse():
    """The acoustic pulse at h = 0.004, sigma = 0.05, ppc 8, where PIC's repeated round trips slow
    nothing but smear the front (front-speed error 24.9%, the paper's effect): XPIC(2) keeps the
    particles' own field but its null-space part, and the error falls to 0.03% (FLIP: 0.06%; the
    L1 pressure error 0.025 against PIC's 0.79 and FLIP's 0.045). Bound: 1%, thirty times the
    measured value and 25 times below PIC's."""
    from pictune.problems import exact_reference
    from pictune.study.evaluate import evaluate

    scene = get_scene("acoustic")
    ref = exact_reference(scene, {})
    tau = 0.05 * 0.004 / scene.ambient_sound_speed
    errors = {}
    for name, options in {"pic": {}, "xpic2": {"transfer": "xpic", "xpic_order": 2}}.items():
        ds = run(scene, "pic", h=0.004, tau=tau, ppc=8, **options)
        errors[name] = evaluate(ds, scene, ref, ["front_speed"], {})["front_speed_err"]
    assert errors["pic"] > 0.2 and errors["xpic2"] < 0.01, errors


def test_the_adiabat_carrier_agrees_in_detail_with_the_lagrangian_reference():
    """The finding of docs/findings.md ("The adiabat carrier"): the entropy carrier with the half
    blend's velocity, the quadratic kernel, an adaptive step at courant 0.6 and ppc 8, at
    h = 0.002, against the 4000-zone Lagrangian reference at t = 0.35, with the study's own
    detectors. Measured: shock radius 0.20%, front speed 0.96%, cavity radius 0.01%, central
    density, temperature and entropy 0.02%, 0.02%, 0.00%, not noisy. Bound: the criterion itself
    (each within 1%); the front speed's margin is the smallest (4%)."""
    from pictune.study.evaluate import evaluate, lagrangian_reference

    scene = get_scene("paper")
    ref = lagrangian_reference(run(scene, "lagrangian", cells=4000), scene, {"shock_from": 0.1})
    member = dict(energy_carrier="entropy", transfer="blend", flip_fraction=0.5, kernel="quadratic")
    ds = run(scene, "pic", h=0.002, ppc=8, timestep="adaptive", courant=0.6, **member)
    row = evaluate(ds, scene, ref, ["shock_radius", "front_speed", "cavity", "noise"], {"shock_from": 0.1})
    errors = {k: row[f"{k}_err"] for k in ("shock_radius", "front_speed", "cavity_radius", "central_density",
                                           "central_temperature", "central_entropy")}  # fmt: skip
    assert max(errors.values()) < 0.01 and not row["noisy"], errors
    assert errors["central_entropy"] < 1e-3  # nothing carries the cavity's heat away (PIC: 6.6% in the paper study)


# ---- the drift correction (drift_correction) ------------------------------------------------


def _push3(press, x, h, n, drift=1.0, tau=0.01):
    """The moving velocities :func:`pictune.kernels.entropy._block3` gives particles at ``x`` on a
    planar grid of ``n`` cells at rest (theta = 0, rho = 1) with cell pressures ``press``."""
    from pictune.kernels.weights import particle_weights3

    count = x.size
    cell, frac, frac2 = np.empty(count, np.int64), np.empty(count), np.empty(count)
    particle_weights3(x, h, n * h, n, False, 2, cell, frac, frac2)
    pgrad = np.zeros(n)
    pgrad[1:-1] = (press[2:] - press[:-2]) / (2 * h)
    zero, one = np.zeros(n), np.ones(n)
    push, es, up, ap = np.empty(count), np.empty(count), np.zeros(count), np.zeros(count)
    ke._block3(x, np.ones(count), up, ap, cell, frac, frac2, push, es, 0, count, zero, zero, zero, zero, zero, zero,
               0.0, False, press, pgrad, one, drift, h, tau)  # fmt: skip
    return push


def test_the_drift_correction_leaves_a_smooth_pressure_alone_and_restores_the_odd_even_mode():
    """Quadratic kernel, planar, interior particles. A linear pressure: the kernel interpolant's
    gradient at the particle and the interpolated central difference are both the slope, so the
    push is zero to round-off. The odd-even mode P_i = 1 + d (-1)^i, which the central difference
    does not see (G = 0): a particle right of a high-pressure cell's centre moves right, towards
    the low-pressure cell, by c tau |G_p| / rho, with G_p = 2 d xi' / h from the B-spline's slopes."""
    h, n = 0.1, 20
    x = np.linspace(0.35, 1.65, 27) + 1e-3  # within the interior, off the cells' centres and faces
    centres = (np.arange(n) + 0.5) * h
    assert np.max(np.abs(_push3(2.0 + 3.0 * centres, x, h, n))) < 1e-12
    d = 0.01
    odd_even = 1.0 + d * (-1.0) ** np.arange(n)
    push = _push3(odd_even, x, h, n)
    own = np.floor(x / h).astype(int)  # the cell that holds the particle
    off = x / h - (own + 0.5)  # offset from its centre, in cells
    high = odd_even[own] > 1.0
    away = np.where(high, np.sign(off), -np.sign(off))  # out of a high cell, into a low one
    assert np.all(np.sign(push) == away)
    assert np.allclose(np.abs(push), 0.01 * 2 * d * 2 * np.abs(off) / h, rtol=1e-12)
    assert np.array_equal(_push3(odd_even, x, h, n, drift=0.0), np.zeros(x.size))


def test_the_drift_correction_keeps_mass_and_every_adiabat_of_a_shock_free_run():
    """It moves positions only: the acoustic pulse's particles keep their A bit for bit and the
    mass to round-off, and the run differs from the uncorrected one (the correction acts)."""
    scene = get_scene("acoustic")
    h = 0.01
    tau = 0.5 * h / scene.ambient_sound_speed
    start = np.sort(pic.initial_state(scene, h, 4, energy_carrier="entropy", kernel="quadratic").qp)
    runs = {}
    for c in (0.0, 1.0):
        p = resolve("pic", dict(h=h, tau=tau, ppc=4, energy_carrier="entropy", kernel="quadratic",
                                drift_correction=c))  # fmt: skip
        s = pic.initial_state(scene, h, 4, energy_carrier="entropy", kernel="quadratic")
        m0 = s.m.sum()
        args = (*s.particles(), s.rho, s.v, s.eps, s.area, s.vol, h, scene.length)
        scheme = (scene.gamma, s.sph, True, 0.0, False, pic.KERNELS["quadratic"], False)
        e0 = k.total_energy(s.rho, s.v, s.eps, s.vol)
        work = s.work(True, p["shock_threshold"], p["shock_width"], 1, p["drift_correction"])
        assert k.advance(*args, tau, *scheme, 150, e0, 1.0, *work) == (k.OK, 150)
        assert s.stats[1] == 0 and np.array_equal(np.sort(s.qp), start)
        assert abs(s.m.sum() / m0 - 1.0) < 1e-14
        runs[c] = s.x.copy()
    assert np.max(np.abs(runs[1.0] - runs[0.0])) > 0.0


@pytest.mark.parametrize(
    "kernel, alpha, drift", [("tophat", 0.0, 0.0), ("tophat", 0.5, 0.0), ("tophat", 0.0, 1.0), ("tophat", 0.5, 1.0),
                             ("ngp", 0.0, 0.0), ("quadratic", 0.0, 0.0), ("quadratic", 0.5, 1.0)],
)  # fmt: skip
def test_the_carrier_s_stage_two_by_segments_is_the_one_block_by_block(kernel, alpha, drift):
    """From 16 particles a cell the two-cell kernels' stage two runs by segments (as PIC's), below it
    block by block with the deposit fused in; the quadratic kernel's deposit by segments from 12, below
    it in one pass. Both ways, on a disturbed explosion (spherical,
    jittered, ppc 24, a moving grid, shock increments dA in a band of cells, particles' own velocities
    unlike the grid's) stepped three times through the same grid values: the take is the same
    arithmetic, so positions, velocities and every A are the same bit for bit; the deposit differs
    only in where a segment's sums are split (at block boundaries) and reassociated, so the totals
    agree to round-off (within 1e-14 relative; measured: 1.0e-15 relative at most, for a momentum
    near zero, and 1.6e-16 of an array's largest value). A outside the band is untouched in both."""
    scene = get_scene("paper")
    out = []
    for segment_min_ppc in (0, 10**9):  # always by segments, never
        s = pic.initial_state(scene, 0.02, 24, jitter=0.4, seed=3, energy_carrier="entropy", kernel=kernel)
        n, count = s.rho.size, s.x.size
        rng = np.random.default_rng(1)
        v_old, v_new = rng.normal(0.0, 0.3, n), rng.normal(0.0, 0.3, n)
        a_old = 1.0 + rng.random(n)
        a_new = a_old.copy()
        a_new[20:26] += 0.1 * rng.random(6)  # the shocked band
        e_new = 1.0 + rng.random(n)
        s.up[:] = rng.normal(0.0, 0.3, count)
        a0 = s.qp.copy()
        mass, mom, atot, etot = (np.empty(n) for _ in range(4))
        press, pgrad = np.empty(n), np.empty(n)
        k.all_weights(s.x, s.h, s.length, n, s.sph, pic.KERNELS[kernel], s.cell, s.frac, s.frac2)
        tau = 0.02 * s.h / 0.3
        touched = np.zeros(count, bool)
        for _ in range(3):
            touched |= (s.cell >= (18 if kernel == "quadratic" else 19)) & (s.cell <= 25)  # kernels reaching 20-25
            code, _ = ke.entropy_stage_two(
                s.x, s.m, s.up, s.qp, s.cell, s.frac, s.frac2, s.push, s.es, s.grad, v_old, v_new,
                0.5 * (v_old + v_new), a_old, a_new, e_new, alpha, s.h, s.length, tau, s.sph, pic.KERNELS[kernel],
                mass, mom, atot, etot, s.rho, s.eps, scene.gamma, drift, press, pgrad, segment_min_ppc,
                segment_min_ppc,
            )  # fmt: skip
            assert code == k.OK
        assert np.array_equal(s.qp[~touched], a0[~touched]) and not np.array_equal(s.qp, a0)
        out.append(((s.x.copy(), s.up.copy(), s.qp.copy()), (mass, mom, atot, etot)))
    (own, grid), (own_b, grid_b) = out
    for a, b in zip(own, own_b):
        assert np.array_equal(a, b)
    for a, b in zip(grid, grid_b):
        np.testing.assert_allclose(a, b, rtol=1e-14, atol=1e-15 * np.abs(b).max())


def test_the_drift_correction_keeps_the_fine_grid_cavity_and_agrees_in_detail():
    """The finding of docs/findings.md ("The drift correction"): the entropy carrier with the half
    blend at h = 0.0005 (2000 cells), courant 0.6, ppc 8, t = 0.2. Without the correction the hot
    cavity's odd-even mode grows from t = 0.06 (measured at t = 0.2: noisy, central temperature
    32% and entropy 37% off; nonphysical by t = 0.23); with drift_correction 1 every one of the
    six quantities is within 1% of the Lagrangian reference (measured against 4000 zones: 0.04,
    0.59, 0.06, 0.28, 0.18, 0.01%) and the run is not noisy. Bound: the criterion itself; the
    front speed's margin is the smallest. The reference has 2000 zones here: its own error against
    4000 zones at t = 0.2 is 0.11% in the front speed and under 0.005% in the others (measured by
    `pictune budget --reference-cells 2000 --probes member,reference`; the member's front speed is
    then 0.48% off)."""
    from pictune.study.evaluate import evaluate, lagrangian_reference

    scene = get_scene("paper", t_end=0.2)
    opts = {"shock_from": 0.1}
    ref = lagrangian_reference(run(scene, "lagrangian", cells=2000), scene, opts)
    member = dict(energy_carrier="entropy", transfer="blend", flip_fraction=0.5, kernel="quadratic")
    keys = ("shock_radius", "front_speed", "cavity_radius", "central_density", "central_temperature",
            "central_entropy")  # fmt: skip
    rows = {}
    for c in (0.0, 1.0):
        ds = run(scene, "pic", h=0.0005, ppc=8, timestep="adaptive", courant=0.6, drift_correction=c, **member)
        rows[c] = evaluate(ds, scene, ref, ["shock_radius", "front_speed", "cavity", "noise"], opts)
    errors = {k: rows[1.0][f"{k}_err"] for k in keys}
    assert max(errors.values()) < 0.01 and not rows[1.0]["noisy"], errors
    assert rows[0.0]["noisy"] and rows[0.0]["central_temperature_err"] > 0.1, rows[0.0]


def test_the_drift_correction_is_refused_where_it_does_not_apply():
    for bad, named in (
        (dict(drift_correction=1.0), "energy_carrier = 'entropy'"),
        (dict(energy_carrier="entropy", drift_correction=-1.0), "drift_correction = -1.0 is invalid"),
    ):
        with pytest.raises(ParameterError, match=named) as info:
            resolve("pic", dict(dict(h=0.02, tau=0.002, ppc=4), **bad))
        assert info.value.key == "drift_correction"
    assert resolve("pic", dict(h=0.02, tau=0.002, ppc=4))["drift_correction"] is None
    assert resolve("pic", dict(h=0.02, tau=0.002, ppc=4, energy_carrier="entropy"))["drift_correction"] == 0.0


def _flags_by_definition(rho, v, p, area, threshold, width, expansions):
    """The shock detector cell by cell as :func:`ke.shock_flags`' docstring defines it."""
    n = rho.size
    raw = np.zeros(n)
    for i in range(n):
        vl = 0.5 * (v[i - 1] + v[i]) if i > 0 else 0.0  # face velocities, 0 at r = 0 and at the wall
        vr = 0.5 * (v[i] + v[i + 1]) if i + 1 < n else 0.0
        compressing = area[i + 1] * vr - area[i] * vl < 0.0
        pl, pr = p[max(i - 1, 0)], p[min(i + 1, n - 1)]  # mirror values at the ends
        jump = abs(pr - pl) > threshold * min(pl, pr)
        raw[i] = float((compressing or expansions) and jump and rho[i] > 0.0)
    flags = np.array([raw[max(i - width, 0) : i + width + 1].max() for i in range(n)])
    return raw, flags


@pytest.mark.parametrize("n", [1, 2, 3, 40])
def test_the_shock_detector_is_its_definition(n):
    """kernels.entropy.shock_flags (its interior in a loop of its own, the widening by passes)
    against its definition cell by cell: random states with empty cells, the thresholds 0, 0.1 and
    none, widths 0 to 3 (more than some grids' cells), both detectors; exactly the same flags."""
    rng = np.random.default_rng(n)
    for width in range(4):
        for threshold in (0.0, 0.1, np.inf):
            for expansions in (False, True):
                rho = np.where(rng.random(n) < 0.15, 0.0, rng.random(n))
                v, p, area = rng.normal(size=n), rng.random(n), rng.random(n + 1)
                raw, flags = np.zeros(n), np.zeros(n)
                count = ke.shock_flags(rho, v, p, area, np.ones(n), threshold, width, raw, flags, expansions)
                want_raw, want = _flags_by_definition(rho, v, p, area, threshold, width, expansions)
                assert np.array_equal(raw, want_raw) and np.array_equal(flags, want)
                assert count == int(np.count_nonzero(want))


def test_the_jump_detector_flags_expanding_cells_too():
    """shock_detector = 'jump' drops the detector's compression condition: an expansion with a
    pressure jump (a blast's core) is flagged, where the default flags only the compressing side."""
    n = 12
    rho = np.ones(n)
    v = np.where(np.arange(n) < 6, 1.0, -1.0) * np.arange(n)  # expanding up to cell 5, then compressing
    p = np.where(np.arange(n) % 4 < 2, 1.0, 3.0)  # a jump across every other pair of neighbours
    area = np.arange(n + 1, dtype=float) ** 2
    vol = np.ones(n)
    raw, flags = np.zeros(n), np.zeros(n)
    jumps = np.array([abs(p[min(i + 1, n - 1)] - p[max(i - 1, 0)]) > 0.1 for i in range(n)])
    compression = ke.shock_flags(rho, v, p, area, vol, 0.1, 0, raw, flags)
    assert compression == int(flags.sum()) and compression > 0
    assert flags[:5].sum() == 0  # no expanding cell
    both = ke.shock_flags(rho, v, p, area, vol, 0.1, 0, raw, flags, True)
    assert np.array_equal(flags > 0, jumps) and both > compression


def test_the_jump_detector_keeps_the_point_blast_s_energy_that_the_compression_one_loses():
    """The Sedov blast with the adiabat carrier, the quadratic kernel, an adaptive step at courant 0.1
    (h = 0.01, ppc 8): with the default detector the kinetic energy that the velocity transfer smooths
    away in the expanding core is lost at every step (measured: 43% of the total energy by t = 0.3,
    run unbounded); with 'jump' it becomes heat (measured: 2.6%, within the 5% bound). The shock
    radius is still 21% off the exact one: docs/findings.md, "Sedov with the adiabat carrier"."""
    member = dict(h=0.01, ppc=8, timestep="adaptive", courant=0.1, energy_carrier="entropy", kernel="quadratic")
    lost = run("sedov", "pic", energy_tol=1.0, **member)
    kept = run("sedov", "pic", shock_detector="jump", **member)
    assert kept.attrs["status"] == "ok" and kept.attrs["energy_drift"] < 0.05
    assert lost.attrs["energy_drift"] > 0.3


def test_the_jump_detector_is_refused_where_it_does_not_apply():
    for bad, named in (
        (dict(shock_detector="jump"), "energy_carrier = 'entropy'"),
        (dict(energy_carrier="entropy", shock_detector="both"), "shock_detector = 'both' is invalid"),
        (dict(energy_carrier="entropy", shock_detector="jump", grid="rz", ppc=4), "not extended to grid"),
    ):
        with pytest.raises(ParameterError, match=named) as info:
            resolve("pic", dict(dict(h=0.02, tau=0.002, ppc=4), **bad))
        assert info.value.key == "shock_detector"
    assert resolve("pic", dict(h=0.02, tau=0.002, ppc=4, energy_carrier="entropy"))["shock_detector"] == "compression"
