"""The PIC solver: conservation, symmetry, verdicts, and physics against exact solutions."""

from pathlib import Path

import numpy as np
import pytest

from pictune import exact, metrics
from pictune.kernels import pic as k
from pictune.pic import effective_volumes, initial_state, mesh, particles
from pictune.results import profile
from pictune.run import run
from pictune.scenes import get_scene


def test_mass_is_conserved_to_round_off(paper_pic):
    """Particles carry fixed masses and the kernel fractions sum to one."""
    m = paper_pic["total_mass"].values
    assert paper_pic.attrs["status"] == "ok"
    assert np.max(np.abs(m / m[0] - 1)) < 1e-12


def test_energy_drift_is_bounded_and_reported(paper_pic):
    """The printed central-difference gradient is not the adjoint of the divergence, so stage one
    does not conserve energy exactly; the drift is what the energy_tol verdict guards. Measured:
    -1.1e-5 relative at t = 0.35; 1e-4 leaves a factor ~10 of margin for other platforms' round-off
    and still fails loudly if the transport stopped carrying total energy (that alone would lose
    the kinetic energy the smoothing removes, percents)."""
    e = paper_pic["total_energy"].values
    drift = e[-1] / e[0] - 1
    assert abs(drift) < 1e-4


def test_compatible_gradient_conserves_energy_to_round_off():
    """With the gradient adjoint to the divergence, both stages conserve total energy exactly."""
    ds = run("paper", "pic", h=0.01, tau=0.001, ppc=4, gradient="compatible")
    e = ds["total_energy"].values
    assert ds.attrs["status"] == "ok"
    # 350 steps, each summing O(100) terms: round-off of order 1e-13.
    assert np.max(np.abs(e / e[0] - 1)) < 1e-12


@pytest.mark.parametrize("internal", [False, True])
def test_the_grid_state_from_totals_returns_its_total_energy(internal):
    """grid_from_totals sums the new state's energy in its own loop, which the step checks against
    the energy bound: it must equal total_energy of the state it wrote. Random totals with empty
    (vacuum) cells among them. The two sums add the same 2000 positive terms in another order
    (reassociated): each bounded by about 2000 x 1.1e-16 = 2e-13 relative, a random-walk estimate
    sqrt(2000) x 1.1e-16 = 5e-15, measured 2.1e-15 at this seed; 1e-14 is twice the estimate. The
    state itself against the totals: one reciprocal instead of a division, a few roundings, 1e-12."""
    rng = np.random.default_rng(3)
    n = 2000
    mass = rng.random(n) * (rng.random(n) > 0.1)  # about 10% empty
    mom = rng.normal(size=n) * mass
    kinetic = 0.5 * np.where(mass > 0, mom**2 / np.where(mass > 0, mass, 1.0), 0.0)
    etot = mass * (1.0 + rng.random(n)) + (0.0 if internal else kinetic)
    vol = 0.5 + rng.random(n)
    rho, v, eps = np.empty(n), np.empty(n), np.empty(n)
    code, energy = k.grid_from_totals(mass, mom, etot, vol, rho, v, eps, internal)
    assert code == k.OK
    assert np.all(rho[mass == 0] == 0) and np.all(v[mass == 0] == 0) and np.all(eps[mass == 0] == 0)
    full = mass > 0
    np.testing.assert_allclose(rho[full], mass[full] / vol[full], rtol=1e-12)
    np.testing.assert_allclose(v[full], mom[full] / mass[full], rtol=1e-12)
    np.testing.assert_allclose(eps[full], (etot - (0.0 if internal else kinetic))[full] / mass[full], rtol=1e-12)
    assert energy == pytest.approx(k.total_energy(rho, v, eps, vol), rel=1e-14)


@pytest.mark.parametrize("internal", [False, True])
@pytest.mark.parametrize("blocks", [(1,), (2,), (3,), (1, -1), (1, 0), (1, 1), (1, 2), (1, 3), (2, 5)])
def test_stage_one_and_the_carried_energy_equal_stage_one_written_out_in_numpy(blocks, internal):
    """Stage one as the step calls it (``stage_one``: velocity and energy loops block by block,
    writing the carried energies) against stage one written out in numpy
    (pictune.kernels.numpy_step.eulerian), on grids of 1, 2 and 3 cells and of one or two blocks
    (``GRID_BLOCK``) and a few cells more or less, so that every block edge and both boundary cells
    are met: a random spherical state with empty (vacuum) cells. The velocities agree to round-off
    (the two divide in another order: 1e-13 relative, or 1e-15 of the largest value near zero); the
    carried energies are eps^{n+1} of ``eulerian_stage`` (internal) or eps^{n+1} + v^2 / 2, and
    q^n = eps^n + v^2 / 2 (total) or not written (internal: the step passes eps itself), to the last
    bit (the same operations). A negative and a non-finite energy are reported from any block."""
    from pictune.kernels import numpy_step

    n = blocks[0] if len(blocks) == 1 else blocks[0] * k.GRID_BLOCK + blocks[1]
    rng = np.random.default_rng(n)
    h, tau, gamma = 1.0 / n, 0.05 / n, 1.4
    faces = h * np.arange(n + 1)
    area, vol = 4 * np.pi * faces**2, 4 * np.pi / 3 * np.diff(faces**3)
    rho, eps, v = 0.5 + rng.random(n), 1.0 + rng.random(n), rng.normal(0.0, 0.3, n)
    if n > 3:
        rho[[n // 3, n // 2]] = 0.0  # vacuum
        eps[[n // 3, n // 2]] = v[[n // 3, n // 2]] = 0.0
    v_new, theta, q_old, q_new = (np.full(n, np.nan) for _ in range(4))
    code = k.stage_one(rho, v, eps, area, vol, h, tau, gamma, True, internal, v_new, theta, q_old, q_new)
    assert code == k.OK
    want_v, want_theta, want_eps = numpy_step.eulerian(rho, v, eps, area, vol, h, tau, gamma)
    for got, want in ((v_new, want_v), (theta, want_theta), (q_new - (0.0 if internal else 0.5 * v_new**2), want_eps)):
        np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-15 * np.abs(want).max())
    if internal:
        assert np.all(np.isnan(q_old))
    else:
        np.testing.assert_array_equal(q_old, eps + 0.5 * v * v)
    # the eulerian_stage of the tests and callers is the same loops, writing eps^{n+1}
    eps_new = np.empty(n)
    assert k.eulerian_stage(rho, v, eps, area, vol, h, tau, gamma, True, np.empty(n), np.empty(n), eps_new) == k.OK
    np.testing.assert_array_equal(q_new, eps_new if internal else eps_new + 0.5 * v_new * v_new)
    for cell in {0, n - 1, min(k.GRID_BLOCK, n - 1), min(k.GRID_BLOCK + 1, n - 1)}:
        for bad, verdict in ((-1.0, k.NEGATIVE_ENERGY), (np.nan, k.NONFINITE)):
            e = eps.copy()
            rho_c = rho.copy()
            rho_c[cell], e[cell] = 1.0, bad
            assert k.stage_one(rho_c, v, e, area, vol, h, tau, gamma, True, internal, v_new, theta, q_old,
                               q_new) == verdict, (cell, bad)  # fmt: skip


# slow: the largest test of the suite, measured at 7.4 s and a peak resident set of 1.12 GB (/usr/bin/time
# -v of pytest on this test alone; 0.35 GB for a small test). `make test` runs it; `-m "not slow"` does not.
@pytest.mark.slow
def test_stage_one_reports_a_grid_of_non_finite_energies_however_many_cells():
    """Stage one's cells flag a negative energy and a non-finite value in one reduction. When the
    flags were summed, with a non-finite cell counted as 2^40, a blown-up grid of 2^24 cells summed
    to 2^64, wrapped to 0 and was reported OK; they are or-ed now. 2^24 planar cells of NaN energy
    (nine arrays of the grid: 1.2 GB, about two seconds) must be reported non-finite, and the same
    grid with one negative energy instead must say so."""
    n = 1 << 24
    h, tau, gamma = 1.0 / n, 0.1 / n, 1.4
    area, vol = np.ones(n + 1), np.full(n, h)
    rho, v, eps = np.ones(n), np.zeros(n), np.full(n, np.nan)
    work = [np.empty(n) for _ in range(4)]
    assert k.stage_one(rho, v, eps, area, vol, h, tau, gamma, True, True, *work) == k.NONFINITE
    eps[:] = 1.0
    eps[n // 2] = -1.0
    assert k.stage_one(rho, v, eps, area, vol, h, tau, gamma, True, True, *work) == k.NEGATIVE_ENERGY


def test_uniform_gas_stays_uniform():
    """No spurious force or heat: a uniform gas at rest (A -> 0) stays exactly at rest, including
    at the centre, thanks to the volume correction of the kernel."""
    scene = get_scene("paper", A=1e-300)
    ds = run(scene, "pic", h=0.02, tau=0.002, ppc=3)
    x, f = profile(ds, 0.35)
    assert np.max(np.abs(f["density"] - 1)) < 1e-13
    assert np.max(np.abs(f["velocity"])) < 1e-13


def test_effective_volumes_partition_the_domain():
    """The corrected volumes differ from the cells' only near the centre and sum to the sphere."""
    scene = get_scene("paper")
    edges, _, _, vol = mesh(scene, 0.01)
    veff = effective_volumes(scene, edges, 8)
    assert veff.sum() == pytest.approx(4 * np.pi / 3, rel=1e-13)
    assert abs(veff[0] / vol[0] - 1) > 0.05  # the correction matters at the centre ...
    assert np.max(np.abs(veff[20:-1] / vol[20:-1] - 1)) < 1e-3  # ... and is O(h^2/r^2) beyond


def test_symmetry_at_the_centre(paper_pic):
    """v -> 0 at r = 0: the first cell moves slowly compared with the flow. Measured: |v_0| is at
    most 2.6% of max |v| after t = 0.1 (PIC noise of the centre cell, whose volume is tiny); a
    broken centre condition (velocity ghost not mirrored) gives a first cell as fast as the flow."""
    v = paper_pic["velocity"].sel(time=slice(0.1, None)).values
    assert np.all(np.abs(v[:, 0]) < 0.05 * np.abs(v).max(axis=1))


def test_particles_never_cross_the_centre_or_the_wall():
    """A strong explosion, stepped through the solver's own kernels one step at a time: every
    particle stays in [0, L] after every step, and a particle that the push would carry through
    r = 0 or the wall is mirrored there (x -> -x, x -> 2L - x), exactly, while every other particle
    moves by tau u. The stiff scene (A = 1e3, hot-spot sound speed 32 c0) at h = 0.02, ppc = 4 and
    half the initial CFL step is chosen because it exercises both reflections: in its 1846 steps
    to t = 0.35 the push carries a particle through the centre 1712 times and through the wall 813
    times (measured; the test requires at least 100 of each), and 554 steps leave particles out of
    order, which the stage must report (it counts descents block by block after the move; the test
    requires 100). Without the reflection the kernel would report ESCAPED (and clamp the particle),
    which fails the checks on the code and on the mirrored positions. At the end the grid equals the
    solver's own run (pictune.run), so the stepping here is the solver's."""
    scene = get_scene("stiff")
    h, ppc, length = 0.02, 4, scene.length
    tau = 0.5 * h / scene.max_signal_speed()
    s = initial_state(scene, h, ppc)
    n = s.rho.size
    v_new, theta, mass, mom, etot, q_old, e_new = s.work()[:7]
    k.particle_weights(s.x, h, length, n, s.sph, s.cell, s.frac)
    steps = int(np.rint(scene.t_end / tau))
    through_centre = through_wall = disordered = 0
    for _ in range(steps):
        assert (
            k.eulerian_stage(s.rho, s.v, s.eps, s.area, s.vol, h, tau, scene.gamma, True, v_new, theta, e_new) == k.OK
        )
        e_new += 0.5 * v_new**2  # the particles carry specific total energy (as in k.advance)
        # where the push x + tau u(x) would take each particle, u from the kernel weights at x
        right = np.minimum(s.cell + 1, n - 1)
        pushed = s.x + tau * (s.frac * theta[s.cell] + (1.0 - s.frac) * theta[right])
        q_old[:] = s.eps + 0.5 * s.v**2  # read only by FLIP-like transfers (alpha > 0); here alpha = 0
        code, ordered = k.lagrangian_stage(
            s.x, s.m, s.up, s.qp, s.cell, s.frac, s.grad, s.push, s.v, v_new, theta, q_old, e_new, 0.0, h, length, tau,
            s.sph, mass, mom, etot,
        )  # fmt: skip
        assert code == k.OK
        assert np.all((s.x >= 0.0) & (s.x <= length))
        # the stage's order verdict, counted block by block after the move, is the positions' own
        assert ordered == bool(np.all(np.diff(s.x) >= 0.0))
        disordered += not ordered
        below, above = pushed < 0.0, pushed > length
        # the same floating-point operations as the kernel's, so equal to the last bit
        np.testing.assert_array_equal(s.x[below], -pushed[below])
        np.testing.assert_array_equal(s.x[above], 2.0 * length - pushed[above])
        np.testing.assert_array_equal(s.x[~below & ~above], pushed[~below & ~above])
        through_centre += int(below.sum())
        through_wall += int(above.sum())
        if not ordered:
            k.sort_particles(s.x, s.m, s.up, s.qp, 64 * s.x.size, s.cell, s.frac, s.frac2)
        assert k.grid_from_totals(mass, mom, etot, s.vol, s.rho, s.v, s.eps)[0] == k.OK
    assert through_centre >= 100 and through_wall >= 100
    assert disordered >= 100
    ds = run(scene, "pic", h=h, tau=tau, ppc=ppc)
    assert ds.attrs["status"] == "ok"
    np.testing.assert_array_equal(ds["density"].values[-1], s.rho)


@pytest.mark.parametrize("kernel", [0, 1, 2])
def test_the_sort_moves_each_particle_s_kernel_weights_with_it(kernel):
    """The step does not weigh the particles again after a sort (:func:`k.sort_particles` moves the
    weights along): after swapping neighbours and particles near r = 0 and the wall (where the
    quadratic kernel's weights take the exact routine), the sorted weights are those computed at
    the sorted positions, to the last bit, and every particle keeps its own mass and velocity."""
    rng = np.random.default_rng(3)
    n, h, count = 50, 0.02, 400
    x = np.sort(rng.uniform(0.0, 1.0, count))
    x[:3] = [1e-12, 3e-3, 5e-3]
    x[-2:] = [1.0 - 4e-3, 1.0 - 1e-9]
    x = np.sort(x)
    m, up, qp = rng.uniform(1, 2, count), rng.normal(size=count), rng.uniform(1, 2, count)
    order = np.arange(count)
    for i in [0, 1, 7, 100, 201, count - 2]:  # swapped pairs, as moved particles that crossed
        order[i], order[i + 1] = order[i + 1], order[i]
    x, m, up, qp = x[order], m[order], up[order], qp[order]
    cell, frac, frac2 = np.zeros(count, np.int64), np.zeros(count), np.zeros(count)
    k.all_weights(x, h, 1.0, n, True, kernel, cell, frac, frac2)
    tag = m.copy(), up.copy(), qp.copy()
    assert k.sort_particles(x, m, up, qp, 64 * count, cell, frac, frac2)
    assert np.all(np.diff(x) >= 0.0)
    fresh = np.zeros(count, np.int64), np.zeros(count), np.zeros(count)
    k.all_weights(x, h, 1.0, n, True, kernel, *fresh)
    np.testing.assert_array_equal(cell, fresh[0])
    np.testing.assert_array_equal(frac, fresh[1])
    if kernel == 2:  # the two-cell kernels do not use frac2
        np.testing.assert_array_equal(frac2, fresh[2])
    back = np.argsort(order)
    for a, b in zip((m, up, qp), tag):
        np.testing.assert_array_equal(a, b[back])


def test_jittered_particles_start_inside_the_domain_and_are_reproducible():
    """Jitter moves a particle by at most half its spacing, so even jitter = 1 keeps every one
    inside [0, L]; the seeded generator makes the layout reproducible."""
    scene = get_scene("paper")
    edges = mesh(scene, 0.05)[0]
    x, m, init, cell = particles(scene, edges, 4, jitter=1.0, seed=3)
    assert np.all((x >= 0) & (x <= 1))
    x2, *_ = particles(scene, edges, 4, jitter=1.0, seed=3)
    assert np.array_equal(x, x2)


def test_a_blow_up_is_recorded_not_raised():
    """tau four times the CFL step of the hot spot: the run stops with a verdict and NaN afterwards."""
    ds = run("paper", "pic", h=0.01, tau=0.008, ppc=4)
    assert ds.attrs["status"] in ("unstable", "nonphysical")
    assert ds.attrs["failure_reason"]
    assert 0 < ds.attrs["failure_time"] < 0.35
    assert np.isnan(ds["density"].values[-1]).all()
    assert np.isfinite(ds["density"].values[0]).all()


def test_acoustic_front_speed():
    """Front speed within 1% of c0 = 5/3 at the stability boundary (sigma = c0 tau / h = 0.67).

    Front: outermost point where r |P - P_amb| reaches 10% of its maximum, fitted over the
    snapshots with the front in [0.3, 0.85] (pictune.metrics). Measured error: 0.03%.
    """
    scene = get_scene("acoustic")
    ds = run(scene, "pic", h=0.002, tau=0.0008, ppc=8)
    ts = metrics.time_series(ds, scene)
    speed = metrics.front_speed(ds["time"].values, ts["front_radius"], scene.length)
    assert speed == pytest.approx(5 / 3, rel=0.01)


def test_scheme_viscosity_speeds_up_the_front_at_small_tau():
    """The paper's point: with u tau << h the smoothing acts as viscosity. At sigma = 0.17 the
    front runs ahead of c0 by far more than at the stability boundary (measured 10.6% vs 0.03%)."""
    scene = get_scene("acoustic")
    errs = []
    for h, tau in ((0.005, 0.0005), (0.005, 0.002)):
        ds = run(scene, "pic", h=h, tau=tau, ppc=8)
        ts = metrics.time_series(ds, scene)
        errs.append(abs(metrics.front_speed(ds["time"].values, ts["front_radius"], 1.0) / (5 / 3) - 1))
    assert errs[0] > 0.05 > 0.02 > errs[1]


def _sod_l1(ds):
    x, f = profile(ds, 0.2)
    grid = np.linspace(0, 1, 2001)
    ex = exact.riemann(grid, 0.2, exact.SOD_LEFT, exact.SOD_RIGHT, 1.4)
    return metrics.l1_error(x, f["density"], grid, ex["density"], 1.0)


def test_sod_converges_to_the_exact_solution():
    """L1 density error against the exact Riemann solution falls under refinement at fixed
    Courant number (tau / h = 0.2, sigma = 0.24 on the left state). Measured: 0.040, 0.026, 0.017
    for h = 0.01, 0.005, 0.0025: about h^0.6, typical of a smeared contact."""
    errs = [_sod_l1(run("sod", "pic", h=h, tau=0.2 * h, ppc=8)) for h in (0.01, 0.005, 0.0025)]
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 0.025  # 1.5x the measured value: a regression in the scheme shows well above it


@pytest.mark.parametrize("scene_name, h", [("paper", 0.01), ("sod", 0.02)])
def test_numba_step_matches_the_numpy_implementation(scene_name, h):
    """Two independent implementations of the step (numba loops, vectorised numpy) agree to
    round-off after 20 steps, in spherical and planar geometry."""
    from pictune.kernels import numpy_step
    from pictune.pic import initial_state

    scene = get_scene(scene_name)
    tau = 0.2 * h / scene.max_signal_speed()
    a = initial_state(scene, h, 4, jitter=0.3, seed=1)
    b = initial_state(scene, h, 4, jitter=0.3, seed=1)
    x, rho, v, eps = b.x.copy(), b.rho.copy(), b.v.copy(), b.eps.copy()
    code, done = k.advance(
        a.x,
        a.m,
        a.up,
        a.qp,
        a.cell,
        a.frac,
        a.frac2,
        a.grad,
        a.push,
        a.rho,
        a.v,
        a.eps,
        a.area,
        a.vol,
        h,
        scene.length,
        tau,
        scene.gamma,
        a.sph,
        True,
        0.0,  # alpha: the paper's PIC transfer
        False,  # the particles carry total energy
        0,  # the paper's top-hat kernel
        False,  # no affine (APIC) velocity
        20,
        1.0,
        1e9,
        *a.work(),
    )
    for _ in range(20):
        x, rho, v, eps = numpy_step.step(x, b.m, rho, v, eps, b.area, b.vol, h, scene.length, tau, scene.gamma, b.sph)
    assert code == k.OK and done == 20
    np.testing.assert_allclose(a.x, x, rtol=0, atol=1e-13)
    for got, want in ((a.rho, rho), (a.v, v), (a.eps, eps)):
        np.testing.assert_allclose(got, want, rtol=1e-11, atol=1e-13 * np.abs(want).max())


def test_an_edit_of_any_kernel_module_starts_a_fresh_numba_cache(tmp_path):
    """numba's cache checks only the compiled function's own file, so a kernel calling into another
    module would run that module's old code after an edit (measured: the quadratic kernel's step
    kept a replaced deposit loop, 15 ns instead of 8 per particle-step). The cache folder is named
    after every kernel module's contents: the same sources give the same folder, an edit of any
    one of them another."""
    import shutil

    import pictune.kernels as kernels

    src = Path(kernels.__file__).parent
    copy = tmp_path / "kernels"
    shutil.copytree(src, copy, ignore=shutil.ignore_patterns("__pycache__"))
    before = kernels.cache_folder(copy, "/cache")
    assert before == kernels.cache_folder(src, "/cache") and before.startswith("/cache/kernels-")
    for module in ("transfer.py", "weights.py", "codes.py"):
        (copy / module).write_text((copy / module).read_text() + "\n# edited\n")
        after = kernels.cache_folder(copy, "/cache")
        assert after != before, module
        before = after
    assert kernels.cache_folder(copy, None).startswith(str(copy / "__pycache__"))
