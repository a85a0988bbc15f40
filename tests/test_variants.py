"""The PIC family: transfer (PIC, FLIP, blends) and energy carrier (total, internal), each tested
like the paper's PIC: mass to round-off, its own conservation statement, the acoustic front
speed, Sod under refinement, and bad values refused by name."""

import numpy as np
import pytest

from pictune import exact, metrics
from pictune.params import ParameterError, resolve
from pictune.results import profile
from pictune.run import run
from pictune.scenes import get_scene

C0 = 5.0 / 3.0
VARIANTS = {
    "pic": {},
    "blend": {"transfer": "blend", "flip_fraction": 0.5},
    "flip": {"transfer": "flip"},
    "pic-internal": {"energy_carrier": "internal"},
    "blend-internal": {"transfer": "blend", "energy_carrier": "internal"},
    "flip-internal": {"transfer": "flip", "energy_carrier": "internal"},
    "pic-resampled": {"resampling": "split_merge"},
}
TOTAL = [k for k in VARIANTS if not k.endswith("internal")]


def _rel(ds, var):
    a = ds[var].values
    return (a[-1] - a[0]) / a[0]


@pytest.mark.parametrize("name", list(VARIANTS))
def test_mass_is_conserved_to_round_off(name):
    ds = run("sod", "pic", h=0.005, tau=0.0005, ppc=8, **VARIANTS[name])
    assert ds.attrs["status"] == "ok"
    assert abs(_rel(ds, "total_mass")) < 1e-14  # measured below 4e-16: the deposit moves mass, never makes it


@pytest.mark.parametrize("name", TOTAL)
@pytest.mark.parametrize("scene", ["sod", "acoustic"])
def test_the_total_energy_carrier_conserves_energy_for_every_flip_fraction(name, scene):
    """With the particles carrying total energy, the transfer hands on exactly the grid's energy
    after stage one for any FLIP fraction (sum_p m_p I[q]_p = sum_i m_i q_i, because the grid
    masses are the particles' deposit), so with the compatible gradient the whole scheme conserves
    total energy to round-off (measured: 2e-15 on Sod, 1.6e-14 on the pulse, 1e-16-scale per step)."""
    h = 0.005 if scene == "sod" else 0.004
    tau = 0.0005 if scene == "sod" else 0.05 * h / C0
    ds = run(scene, "pic", h=h, tau=tau, ppc=8, gradient="compatible", **VARIANTS[name])
    assert ds.attrs["status"] == "ok"
    assert abs(_rel(ds, "total_energy")) < 1e-12


@pytest.mark.parametrize("name", [k for k in VARIANTS if k.endswith("internal") and not k.startswith("flip")])
def test_the_internal_energy_carrier_loses_the_kinetic_energy_the_projection_smooths(name):
    """Carrying internal energy, a particle's heat changes only by the pressure work of stage one;
    the kinetic energy that averaging velocities in the projection removes (sum m u^2/2 over the
    particles exceeds the grid's by Jensen's inequality) is not turned into heat, so total energy
    falls even with the energy-conserving gradient. Measured on Sod, h = 0.005, tau = 5e-4, ppc 8:
    -0.92% (PIC), -0.69% (blend 0.5); with the total carrier the same runs keep it to 2e-15."""
    ds = run("sod", "pic", h=0.005, tau=0.0005, ppc=8, gradient="compatible", **VARIANTS[name])
    assert ds.attrs["status"] == "ok"
    de = _rel(ds, "total_energy")
    assert -0.02 < de < -1e-3


def test_flip_removes_the_scheme_viscosity_that_speeds_up_the_front():
    """At a small Courant number PIC's projection diffuses the pulse ahead of its true front
    (measured front-speed error 25% at sigma = 0.05, h = 0.004, ppc 8); FLIP keeps the particles'
    own velocities and does not (measured 0.06%); the blend halves PIC's error (measured 14%)."""
    scene = get_scene("acoustic")
    h = 0.004
    errors = {}
    for name in ("pic", "blend", "flip"):
        ds = run(scene, "pic", h=h, tau=0.05 * h / C0, ppc=8, **VARIANTS[name])
        assert ds.attrs["status"] == "ok"
        ts = metrics.time_series(ds, scene)
        c = metrics.front_speed(ds["time_actual"].values, ts["front_radius"], scene.length)
        errors[name] = abs(c / C0 - 1)
    assert errors["flip"] < 2e-3  # measured 5.9e-4: the linear theory's speed
    assert errors["flip"] < errors["blend"] < errors["pic"]
    assert errors["pic"] > 0.1  # the effect is large, not a fluctuation


def _sod_l1(h, **kw):
    scene = get_scene("sod")
    ds = run(scene, "pic", h=h, tau=0.2 * h, ppc=8, **kw)
    assert ds.attrs["status"] == "ok", (h, kw, ds.attrs["failure_reason"])
    x, f = profile(ds, scene.t_end)
    p = scene.params
    left = {"density": p["rho_left"], "velocity": p["v_left"], "pressure": p["p_left"]}
    right = {"density": p["rho_right"], "velocity": p["v_right"], "pressure": p["p_right"]}
    ex = exact.riemann(x, scene.t_end, left, right, scene.gamma, p["x0"])
    return float(np.abs(f["density"] - ex["density"]).mean())


@pytest.mark.parametrize("name", ["pic", "blend", "pic-internal", "blend-internal", "pic-resampled"])
def test_sod_converges_under_refinement(name):
    """The density's L1 error against the exact Riemann solution falls at each halving of h
    (tau = 0.2 h, ppc 8). Measured: PIC 0.0228, 0.0147, 0.0096; blend 0.0163, 0.0100, 0.0065;
    PIC-internal 0.0234, 0.0157, 0.0111; blend-internal 0.0172, 0.0114, 0.0083; PIC resampled
    0.0228, 0.0147, 0.0095 (186 splits and 485 merges on the finest grid): a ratio of 0.63 to
    0.73 per halving (a shock-dominated L1 error converges at order 1/2 to 1); 0.8 allows for that.
    Pure FLIP is not convergent here: at h = 0.0025 it ends nonphysical (grid-scale ringing)."""
    errs = [_sod_l1(h, **VARIANTS[name]) for h in (0.01, 0.005, 0.0025)]
    assert errs[1] < 0.8 * errs[0] and errs[2] < 0.8 * errs[1], errs
    assert errs[2] < 0.012


def test_a_tiny_blend_is_pic():
    """The blend is continuous in alpha: alpha = 1e-9 is PIC (whose path skips the particles' own
    values altogether) to within 1e-7 relative in every field."""
    kw = dict(h=0.01, tau=0.001, ppc=4)
    pic = run("sod", "pic", **kw)
    tiny = run("sod", "pic", transfer="blend", flip_fraction=1e-9, **kw)
    for var in ("density", "velocity", "pressure"):
        a, b = pic[var].values[-1], tiny[var].values[-1]
        assert np.max(np.abs(a - b)) < 1e-7 * np.max(np.abs(a)) + 1e-12


def test_run_files_record_the_variant():
    ds = run("sod", "pic", h=0.02, tau=0.002, ppc=2, transfer="blend", flip_fraction=0.25, energy_carrier="internal")
    assert (ds.attrs["transfer"], ds.attrs["flip_fraction"], ds.attrs["energy_carrier"]) == ("blend", 0.25, "internal")
    pic = run("sod", "pic", h=0.02, tau=0.002, ppc=2)
    assert (pic.attrs["transfer"], pic.attrs["flip_fraction"], pic.attrs["energy_carrier"]) == ("pic", 0.0, "total")


@pytest.mark.parametrize(
    "params, key, needle",
    [
        ({"transfer": "vlasov"}, "transfer", "'pic', 'flip', 'blend', 'apic', 'xpic'"),
        ({"transfer": "blend", "flip_fraction": 1.5}, "flip_fraction", "<= 1"),
        ({"transfer": "flip", "flip_fraction": 0.5}, "flip_fraction", "only with transfer = 'blend' (flip is 1)"),
        ({"energy_carrier": "adiabat"}, "energy_carrier", "'total', 'internal', 'entropy'"),
    ],
)
def test_bad_variant_options_are_refused_by_name(params, key, needle):
    with pytest.raises(ParameterError) as info:
        resolve("pic", {"h": 0.01, "tau": 1e-3, "ppc": 4, **params})
    assert info.value.key == key and needle in str(info.value)


# ---------------------------------------------------------------- time step policy
def test_an_adaptive_step_lets_pic_follow_the_sedov_blast():
    """The point blast needs a step thousands of times smaller at t = 0 than at the end; with
    tau = courant h / max(c + |v|) at every step PIC follows the similarity law and converges:
    shock-radius error at t = 0.3 (courant 0.3, ppc 8) measured 6.3%, 4.3%, 2.9% at h = 0.02, 0.01,
    0.005 (the default study's best fixed-tau run is 51% off). Snapshots land on their times exactly."""
    scene = get_scene("sedov")
    radius = exact.sedov_shock_radius(scene.t_end, scene.params["energy"], scene.params["rho0"], scene.gamma)
    errors = []
    for h in (0.02, 0.01, 0.005):
        ds = run(scene, "pic", h=h, ppc=8, timestep="adaptive", courant=0.3)
        assert ds.attrs["status"] == "ok"
        assert np.array_equal(ds["time_actual"].values, np.asarray(scene.snapshots))
        errors.append(abs(metrics.time_series(ds, scene)["shock_radius"][-1] / radius - 1))
    assert errors[0] > errors[1] > errors[2] and errors[2] < 0.04, errors


def test_an_adaptive_step_keeps_the_courant_number():
    """Steps = the time integral of max(c + |v|) / (courant h): on the linear pulse, whose signal
    speed stays within 1e-3 of its initial maximum, a run with one snapshot at the end takes
    ceil(t_end max(c + |v|) / (courant h)) steps, the last one shortened (measured: 117 at h = 0.01,
    courant 0.5, against 116.72)."""
    scene = get_scene("acoustic", snapshots=[0.35])
    ds = run(scene, "pic", h=0.01, ppc=4, timestep="adaptive", courant=0.5)
    expected = scene.t_end * scene.max_signal_speed() / (0.5 * 0.01)
    assert ds.attrs["steps"] == int(np.ceil(expected))


@pytest.mark.parametrize(
    "params, key, needle",
    [
        ({"timestep": "adaptive", "tau": 1e-3}, "tau", "tau only with timestep = 'fixed'"),
        ({"courant": 0.5, "tau": 1e-3}, "courant", "courant only with timestep = 'adaptive'"),
        ({}, "tau", "missing parameter 'tau'"),
        ({"timestep": "adaptive", "courant": 0}, "courant", "> 0"),
    ],
)
def test_bad_time_step_options_are_refused_by_name(params, key, needle):
    with pytest.raises(ParameterError) as info:
        resolve("pic", {"h": 0.01, "ppc": 4, **params})
    assert info.value.key == key and needle in str(info.value)


# ---------------------------------------------------------------- kernels
def test_the_planar_quadratic_kernel_is_the_textbook_tsc_spline():
    """Away from the walls the planar quadratic weights are the quadratic B-spline of
    triangular-shaped-cloud assignment (Hockney and Eastwood): with xi = (x - x_j) / h in
    [-1/2, 1/2] for the nearest centre x_j, w_{j-1} = (1/2 - xi)^2 / 2, w_j = 3/4 - xi^2,
    w_{j+1} = (1/2 + xi)^2 / 2; an independent formula, to round-off."""
    from pictune.kernels import pic as k

    n, h = 50, 0.02
    x = np.linspace(0.1, 0.9, 257)
    cell, w0, w1 = np.empty(x.size, np.int64), np.empty(x.size), np.empty(x.size)
    k.particle_weights3(x, h, 1.0, n, False, 2, cell, w0, w1)
    j = np.floor(x / h).astype(int)
    xi = x / h - (j + 0.5)
    expected = [(j - 1, 0.5 * (0.5 - xi) ** 2), (j, 0.75 - xi**2), (j + 1, 0.5 * (0.5 + xi) ** 2)]
    got = np.zeros((x.size, n))
    rows = np.arange(x.size)
    np.add.at(got, (rows, cell), w0)
    np.add.at(got, (rows, cell + 1), w1)
    np.add.at(got, (rows, cell + 2), 1.0 - w0 - w1)
    for idx, w in expected:
        np.testing.assert_allclose(got[rows, idx], w, atol=1e-13)


@pytest.mark.parametrize("spherical", [True, False])
def test_the_quadratic_weights_are_the_triangles_mass_in_each_cell(spherical):
    """Each weight is the mass of the triangle of half-width h centred on x that lies in the cell,
    with the volume element r^2 (spherical) or 1, clipped to [0, L] and renormalised: integrated
    here by 3-point Gauss-Legendre on each polynomial piece (exact for these cubics), an independent
    evaluation of the closed forms the kernel uses away from the walls and of its cumulative sums
    near them; to round-off, at positions all over the domain including within h of both ends."""
    from pictune.kernels import pic as k

    n, h, length = 40, 0.025, 1.0
    rng = np.random.default_rng(3)
    x = np.concatenate([rng.uniform(0, length, 300), [1e-9, 0.5 * h, h, 1.5 * h, length - 0.5 * h, length - 1e-9]])
    cell, w0, w1 = np.empty(x.size, np.int64), np.empty(x.size), np.empty(x.size)
    k.particle_weights3(x, h, length, n, spherical, 2, cell, w0, w1)
    nodes, gw = np.polynomial.legendre.leggauss(3)

    def mass(xp, lo, hi):
        total = 0.0
        for a, b in ((lo, min(hi, xp)), (max(lo, xp), hi)):  # the triangle's two linear pieces
            if b > a:
                r = 0.5 * (b - a) * nodes + 0.5 * (a + b)
                shape = (1 - np.abs(r - xp) / h) * (r**2 if spherical else 1.0)
                total += 0.5 * (b - a) * np.dot(gw, shape)
        return total

    for p, xp in enumerate(x):
        a, b = max(xp - h, 0.0), min(xp + h, length)
        cells = [min(cell[p] + i, n - 1) for i in range(3)]
        want = np.array([mass(xp, max(a, c * h), min(b, (c + 1) * h)) if c == cell[p] + i else 0.0
                         for i, c in enumerate(cells)]) / mass(xp, a, b)  # fmt: skip
        got = np.array([w0[p], w1[p], 1.0 - w0[p] - w1[p]])
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-13, err_msg=f"x = {xp!r}")


@pytest.mark.parametrize("kernel", ["tophat", "ngp", "quadratic"])
def test_every_kernel_reads_a_uniform_gas_exactly(kernel):
    """The density is the deposit over the deposit of a uniform gas of the same layout (Verboncoeur's
    correction), so this holds by construction when both use the same kernel: what it checks is
    that the kernel option reaches both (effective volumes made with another kernel read the first
    cells wrong by up to 16%: the quadratic against the top-hat volumes at h = 0.02, ppc 4)."""
    from pictune.pic import initial_state

    s = initial_state(get_scene("paper", A=1e-300), 0.02, 4, kernel=kernel)
    np.testing.assert_allclose(s.rho, 1.0, rtol=1e-13)


@pytest.mark.parametrize("kernel", ["ngp", "quadratic"])
def test_every_kernel_conserves_mass_and_with_the_compatible_gradient_energy(kernel):
    """Measured on Sod, h = 0.005, tau = 5e-4, ppc 8, compatible gradient: mass to 2e-16, total energy
    to 6.3e-15 (quadratic) and 9.7e-16 (NGP)."""
    ds = run("sod", "pic", h=0.005, tau=0.0005, ppc=8, kernel=kernel, gradient="compatible")
    assert ds.attrs["status"] == "ok"
    assert abs(_rel(ds, "total_mass")) < 1e-14 and abs(_rel(ds, "total_energy")) < 1e-12


def test_the_quadratic_kernel_converges_on_sod_and_ngp_does_not():
    """L1 density error against the exact solution at h = 0.01, 0.005, 0.0025 (tau = 0.2 h, ppc 8).
    Measured: quadratic 0.0286, 0.0189, 0.0122 (a little more diffusive than the top-hat's 0.0228,
    0.0147, 0.0096); NGP 0.053, 0.072, 0.127: nearest-grid-point weighting makes each particle's
    deposit jump by a whole cell, and the noise grows as the cells shrink (Harlow's original
    weighting, kept for contrast)."""
    quad = [_sod_l1(h, kernel="quadratic") for h in (0.01, 0.005, 0.0025)]
    assert quad[1] < 0.8 * quad[0] and quad[2] < 0.8 * quad[1] and quad[2] < 0.015, quad
    ngp = [_sod_l1(h, kernel="ngp") for h in (0.01, 0.005, 0.0025)]
    assert ngp[2] > ngp[0] > quad[0], ngp


# ---------------------------------------------------------------- APIC
def test_apic_conserves_like_pic_and_keeps_the_velocity_slope():
    """APIC (transfer='apic') deposits each particle's affine velocity u_p + c_p (x_i - x_p), c_p the
    grid's gradient between its cells: mass and, with the compatible gradient, total energy stay at
    round-off (measured on Sod: 0 and 1.6e-15), and because the projection no longer averages the
    slope away, the linear pulse's front error at sigma = 0.05, h = 0.004 falls from PIC's 25% to
    7.9% (measured)."""
    ds = run("sod", "pic", h=0.005, tau=0.0005, ppc=8, transfer="apic", gradient="compatible")
    assert ds.attrs["status"] == "ok"
    assert abs(_rel(ds, "total_mass")) < 1e-14 and abs(_rel(ds, "total_energy")) < 1e-12
    scene = get_scene("acoustic")
    errors = {}
    for transfer in ("pic", "apic"):
        ds = run(scene, "pic", h=0.004, tau=0.05 * 0.004 / C0, ppc=8, transfer=transfer)
        ts = metrics.time_series(ds, scene)
        errors[transfer] = abs(metrics.front_speed(ds["time_actual"].values, ts["front_radius"], 1.0) / C0 - 1)
    assert errors["apic"] < 0.12 and errors["pic"] > 2 * errors["apic"], errors


def test_apic_on_sod_improves_under_refinement():
    """L1 density error (tau = 0.2 h, ppc 8) measured 0.0197, 0.0132, 0.0111 at h = 0.01, 0.005,
    0.0025: below PIC's on the coarser grids (0.0228, 0.0147), and falling at each halving, more
    slowly on the finest grid (ratio 0.84), where the undamped slope starts to ring at the shock."""
    errs = [_sod_l1(h, transfer="apic") for h in (0.01, 0.005, 0.0025)]
    assert errs[0] > errs[1] > errs[2] and errs[2] < 0.012, errs


def test_apic_needs_a_kernel_with_a_slope():
    with pytest.raises(ParameterError) as info:
        resolve("pic", {"h": 0.01, "tau": 1e-3, "ppc": 4, "transfer": "apic", "kernel": "ngp"})
    assert info.value.key == "kernel" and "'tophat' or 'quadratic'" in str(info.value)


@pytest.mark.parametrize("kernel", ["tophat", "quadratic"])
@pytest.mark.parametrize("spherical", [True, False])
def test_apic_moves_a_uniform_flow_as_a_uniform_flow(kernel, spherical):
    """A uniform velocity has no gradient, so APIC's remap (tau = 0) must give it back unchanged in
    every cell, including those where the kernel is clipped (at r = 0 and at the wall) and with the
    spherical weighting, whose weights are not centred on the particle; and it adds no momentum.
    (An earlier APIC measured offsets from x_p, and a uniform v = 1 then showed c h up to 1.8 next
    to the walls.)"""
    from pictune.kernels import pic as k
    from pictune.pic import initial_state

    scene = get_scene("paper" if spherical else "sod", **({} if spherical else {"rho_right": 1.0, "p_right": 1.0}))
    s = initial_state(scene, 0.05, 4, kernel=kernel)
    n = s.rho.size
    v = np.full(n, 1.0)
    mass, mom, qtot, q = (np.empty(n) for _ in range(4))
    q[:] = 1.0
    if kernel == "tophat":
        k.particle_weights(s.x, s.h, s.length, n, s.sph, s.cell, s.frac)
        k.lagrangian_stage(s.x, s.m, s.up, s.qp, s.cell, s.frac, s.grad, s.push, v, v, v * 0.0, q, q, 0.0, s.h,
                           s.length, 0.0, s.sph, mass, mom, qtot, True)  # fmt: skip
    else:
        k.particle_weights3(s.x, s.h, s.length, n, s.sph, 2, s.cell, s.frac, s.frac2)
        k.lagrangian_stage3(s.x, s.m, s.up, s.qp, s.cell, s.frac, s.frac2, s.grad, s.push, v, v, v * 0.0, q, q, 0.0,
                            s.h, s.length, 0.0, s.sph, 2, mass, mom, qtot, True)  # fmt: skip
    np.testing.assert_allclose(mom / mass, 1.0, rtol=1e-12)
    assert mom.sum() == pytest.approx(s.m.sum(), rel=1e-13)


# (FLIP fraction, internal energy carried, kernel code, affine): every transfer and kernel of stage two
STAGE_VARIANTS = {
    "pic": (0.0, False, 0, False),
    "blend": (0.5, False, 0, False),
    "flip-internal": (1.0, True, 0, False),
    "apic": (0.0, False, 0, True),
    "ngp": (0.0, False, 1, False),
    "quadratic-blend": (0.5, False, 2, False),
    "quadratic-apic": (0.0, False, 2, True),
}


@pytest.mark.parametrize("ppc", [3, 16])
@pytest.mark.parametrize("name", list(STAGE_VARIANTS))
def test_stage_two_by_segments_equals_stage_two_particle_by_particle(name, ppc):
    """Stage two takes and deposits by segments (many particles per cell) or particle by particle
    (few): both must give the same particles and the same grid totals, for every transfer and
    kernel (with the three-cell kernel PIC and APIC take particle by particle at any count, so their
    two ways differ in the deposit alone), on a disturbed explosion (spherical, jittered particles,
    a moving grid, FLIP's own values different from the grid's) stepped three times. They differ
    only in the order of the sums (segment sums are reassociated), so to round-off: within 2e-14
    relative, or 1e-15 of the array's largest value for entries near zero (measured: 1.1e-14
    relative at most where a value is not near zero; 1.2e-13 relative for a FLIP velocity near
    zero). The three-cell deposit's own threshold (``deposit_min_ppc``) is varied with the take's."""
    from pictune.kernels import pic as k
    from pictune.pic import KERNELS, initial_state

    alpha, internal, kernel, affine = STAGE_VARIANTS[name]
    scene = get_scene("paper")
    kname = {v: key for key, v in KERNELS.items()}[kernel]
    out = []
    for segment_min_ppc in (0, 10**9):  # always by segments, never
        s = initial_state(scene, 0.02, ppc, jitter=0.4, seed=3, kernel=kname)
        n = s.rho.size
        rng = np.random.default_rng(1)
        v_old, v_new = rng.normal(0.0, 0.3, n), rng.normal(0.0, 0.3, n)
        q_old, q_new = 1.0 + rng.random(n), 1.0 + rng.random(n)
        s.up[:] = rng.normal(0.0, 0.3, s.x.size)
        s.qp[:] = 1.0 + rng.random(s.x.size)
        mass, mom, qtot = np.empty(n), np.empty(n), np.empty(n)
        k.all_weights(s.x, s.h, s.length, n, s.sph, kernel, s.cell, s.frac, s.frac2)
        tau = 0.02 * s.h / 0.3
        for _ in range(3):
            code, _ = k.stage_two(
                s.x, s.m, s.up, s.qp, s.cell, s.frac, s.frac2, s.grad, s.push, v_old, v_new, 0.5 * (v_old + v_new),
                q_old, q_new, alpha, s.h, s.length, tau, s.sph, kernel, mass, mom, qtot, affine, segment_min_ppc,
                segment_min_ppc,
            )  # fmt: skip
            assert code == k.OK
        out.append((s.x.copy(), s.up.copy(), s.qp.copy(), mass, mom, qtot))
    for a, b in zip(*out):
        np.testing.assert_allclose(a, b, rtol=2e-14, atol=1e-15 * np.abs(b).max())


@pytest.mark.parametrize("ppc", [3, 16])
@pytest.mark.parametrize("name", list(STAGE_VARIANTS))
def test_stage_two_reports_whether_the_particles_are_still_in_order(name, ppc):
    """Stage two counts the moved particles' descents block by block (or segment by segment) and
    reports whether there are none; the step sorts the particles when there are. Particles that do
    not move (a grid at rest), with two neighbours swapped at the start, inside, at either side of a
    block boundary (transfer.BLOCK) or at the end, and not at all: the stage reports them out of
    order exactly when a pair is swapped, both ways (by segments, particle by particle)."""
    from pictune.kernels import pic as k
    from pictune.kernels.transfer import BLOCK
    from pictune.pic import KERNELS, initial_state

    alpha, internal, kernel, affine = STAGE_VARIANTS[name]
    scene = get_scene("paper")
    kname = {v: key for key, v in KERNELS.items()}[kernel]
    base = initial_state(scene, 0.005, ppc, jitter=0.4, seed=3, kernel=kname)
    count, n = base.x.size, base.rho.size
    assert count > BLOCK + 1
    rest = np.zeros(n)
    for swapped in (None, 1, 7, BLOCK - 1, BLOCK, BLOCK + 1, count - 1):
        for segment_min_ppc in (0, 10**9):
            s = initial_state(scene, 0.005, ppc, jitter=0.4, seed=3, kernel=kname)
            if swapped is not None:
                s.x[[swapped - 1, swapped]] = s.x[[swapped, swapped - 1]]
            k.all_weights(s.x, s.h, s.length, n, s.sph, kernel, s.cell, s.frac, s.frac2)
            mass, mom, qtot = np.empty(n), np.empty(n), np.empty(n)
            code, ordered = k.stage_two(
                s.x, s.m, s.up, s.qp, s.cell, s.frac, s.frac2, s.grad, s.push, rest, rest, rest, rest + 1.0,
                rest + 1.0, alpha, s.h, s.length, 1e-3 * s.h, s.sph, kernel, mass, mom, qtot, affine, segment_min_ppc,
            )  # fmt: skip
            assert code == k.OK
            assert ordered == (swapped is None), (swapped, segment_min_ppc)
            assert ordered == bool(np.all(np.diff(s.x) >= 0.0))


def _numpy_stage_two(s, kernel, v_old, v_new, theta, q_old, q_new, alpha, affine, tau):
    """Stage two with a three-cell kernel written out in numpy from its weights (NGP's are one cell
    of the three): take at the old weights (APIC's slope measured from the weights' centre), move,
    reflect at r = 0 and the wall, weigh again, deposit by bincount."""
    from pictune.kernels import pic as k

    n, h = s.rho.size, s.h
    cell, w0, w1 = (np.empty(s.x.size, np.int64), np.empty(s.x.size), np.empty(s.x.size))
    k.all_weights(s.x, h, s.length, n, s.sph, kernel, cell, w0, w1)
    w = (w0, w1, 1.0 - w0 - w1)
    c = [np.minimum(cell + i, n - 1) for i in range(3)]

    def interp(g):
        return sum(w[i] * g[c[i]] for i in range(3))

    up = alpha * (s.up + interp(v_new) - interp(v_old)) + (1 - alpha) * interp(v_new)
    qp = alpha * (s.qp + interp(q_new) - interp(q_old)) + (1 - alpha) * interp(q_new)
    slope = np.zeros(s.x.size)
    if affine:
        d0 = (cell + 0.5) * h - s.x
        d0 = d0 - sum(w[i] * (d0 + i * h) for i in range(3))
        d = [d0 + i * h for i in range(3)]
        spread = sum(w[i] * d[i] ** 2 for i in range(3))
        slope = np.where(
            spread > 0, sum(w[i] * v_new[c[i]] * d[i] for i in range(3)) / np.where(spread > 0, spread, 1), 0
        )
    x = s.x + tau * interp(theta)
    x = np.where(x < 0, -x, x)
    x = np.where(x > s.length, 2 * s.length - x, x)
    k.all_weights(x, h, s.length, n, s.sph, kernel, cell, w0, w1)
    w = (w0, w1, 1.0 - w0 - w1)
    c = [np.minimum(cell + i, n - 1) for i in range(3)]
    d0 = -h * (w1 + 2.0 * w[2])
    mass = sum(np.bincount(c[i], s.m * w[i], n) for i in range(3))
    mom = sum(np.bincount(c[i], s.m * (up + slope * (d0 + i * h)) * w[i], n) for i in range(3))
    qtot = sum(np.bincount(c[i], s.m * qp * w[i], n) for i in range(3))
    return x, up, qp, mass, mom, qtot


@pytest.mark.parametrize("alpha, affine", [(0.0, False), (0.5, False), (0.0, True)])
@pytest.mark.parametrize("ppc", [3, 16])
@pytest.mark.parametrize("kernel", ["ngp", "quadratic"])
def test_stage_two_of_ngp_and_the_quadratic_kernel_equals_it_written_out_in_numpy(kernel, ppc, alpha, affine):
    """The solver's stage two (pictune.kernels.transfer.stage_two: NGP by the top-hat's two-cell
    loops with one-cell weights, the quadratic B-spline by the three-cell loops, both taking a run
    of particles' grid values once) against the same stage written out in numpy, particle by
    particle, from the kernels' weights (tested against their integrals above): the same particles
    and grid totals, for PIC, a blend and APIC (whose affine term NGP has not: APIC with NGP is PIC
    with NGP), on a disturbed explosion (spherical, jittered particles, a moving grid, the
    particles' own values unlike the grid's), NGP's deposit both by segments and in registers.
    Only the order of the sums differs: within 1e-13 relative, or 1e-15 of the array's largest
    value for entries near zero."""
    from pictune.kernels import pic as k
    from pictune.pic import KERNELS, initial_state

    scene = get_scene("paper")
    s = initial_state(scene, 0.02, ppc, jitter=0.4, seed=3, kernel=kernel)
    n = s.rho.size
    rng = np.random.default_rng(1)
    v_old, v_new = rng.normal(0.0, 0.3, n), rng.normal(0.0, 0.3, n)
    q_old, q_new = 1.0 + rng.random(n), 1.0 + rng.random(n)
    theta = 0.5 * (v_old + v_new)
    s.up[:] = rng.normal(0.0, 0.3, s.x.size)
    s.qp[:] = 1.0 + rng.random(s.x.size)
    tau = 0.02 * s.h / 0.3
    want = _numpy_stage_two(s, KERNELS[kernel], v_old, v_new, theta, q_old, q_new, alpha, affine, tau)
    for segment_min_ppc in (0, 10**9):  # the two-cell deposit by segments, in registers
        t = initial_state(scene, 0.02, ppc, jitter=0.4, seed=3, kernel=kernel)
        t.up[:], t.qp[:] = s.up, s.qp
        k.all_weights(t.x, t.h, t.length, n, t.sph, KERNELS[kernel], t.cell, t.frac, t.frac2)
        mass, mom, qtot = np.empty(n), np.empty(n), np.empty(n)
        code, _ = k.stage_two(t.x, t.m, t.up, t.qp, t.cell, t.frac, t.frac2, t.grad, t.push, v_old, v_new, theta,
                              q_old, q_new, alpha, t.h, t.length, tau, t.sph, KERNELS[kernel], mass, mom, qtot, affine,
                              segment_min_ppc)  # fmt: skip
        assert code == k.OK
        for a, b in zip((t.x, t.up, t.qp, mass, mom, qtot), want):
            np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-15 * np.abs(b).max())
