"""The PIC method on the (r, z) grid and the 3-D octant (pictune.multid), checked against physics:
a uniform gas, conservation, planar Sod against the 1-D planar run, the linear acoustic pulse against
its exact solution, and the explosion against the 1-D spherical reference under refinement."""

import os
import subprocess
import sys

import numpy as np
import pytest

from pictune import exact, metrics, multid, views
from pictune.kernels import multid as k
from pictune.params import ParameterError
from pictune.results import read, write
from pictune.run import run
from pictune.scenes import SceneError, get_scene
from pictune.study import multid_metrics

C0 = 5.0 / 3.0  # the hot-spot scenes' ambient sound speed
PPC = {"rz": 4, "xyz": 8}  # 2 particles along each axis of a cell


def _velocities(ds):
    return [ds[v].values for v in ds.data_vars if v.startswith("velocity_")]


@pytest.mark.parametrize("grid, h", [("rz", 0.05), ("xyz", 0.1)])
def test_a_uniform_gas_stays_uniform_and_at_rest(grid, h):
    """A = 0: every cell, the axis cells included, reads density 1 and stays at rest to round-off
    (the effective measures make the deposit of the even layout exact: with the geometric ones the
    first cell along r would read 6% low at 2 particles along r, below)."""
    scene = get_scene("paper", A=1e-300, t_end=0.1)
    if grid == "rz":  # what the correction corrects: the first annulus's top-hat share (measured 1/1.0667)
        edges = np.linspace(0, 1, 21)
        ratio = multid._measure(edges, True) / multid.effective_measures(edges, 2, True)
        # and the wall's cell, whose clipped annuli weigh 0.16% differently; the cells between, none
        assert ratio[0] == pytest.approx(16 / 15) and ratio[-1] == pytest.approx(0.9984)
        assert np.allclose(ratio[1:-1], 1.0)
    ds = run(scene, "pic", grid=grid, h=h, tau=1e-3, ppc=PPC[grid])
    assert ds.attrs["status"] == "ok"
    assert np.abs(ds["density"].values - 1.0).max() < 1e-14
    assert max(np.abs(v).max() for v in _velocities(ds)) < 1e-14
    p = ds["pressure"].values
    assert np.abs(p / p[(0,) * p.ndim] - 1).max() < 1e-13


def _stage_one_numpy(rho, u, eps, mu, phi, n, h, tau, gamma, paper_gradient, internal, kick):
    """Stage one written out in numpy, axis by axis on the (n,) * D array of the grid (the docstring
    of kernels.multid._stage_one): mirror ghosts for the pressure, zero face velocity on every
    boundary plane, vacuum cells at rest with no energy."""
    dims = u.shape[0]
    shape = (n,) * dims
    r, e = rho.reshape(shape), eps.reshape(shape)
    p = (gamma - 1.0) * r * e
    full = r > 0.0
    un, th = np.empty((dims, *shape)), np.empty((dims, *shape))
    div = np.zeros(shape)
    for d in range(dims):
        along = [1] * dims
        along[d] = n
        ph_l, ph_r, mu_d = phi[d, :-1].reshape(along), phi[d, 1:].reshape(along), mu[d].reshape(along)
        pm = np.concatenate([np.take(p, [0], axis=d), np.take(p, range(n - 1), axis=d)], axis=d)
        pp = np.concatenate([np.take(p, range(1, n), axis=d), np.take(p, [n - 1], axis=d)], axis=d)
        grad = (pp - pm) / (2.0 * h) if paper_gradient else (ph_r * (pp - p) + ph_l * (p - pm)) / (2.0 * mu_d)
        ud = u[d].reshape(shape)
        with np.errstate(divide="ignore", invalid="ignore"):
            vn = ud - tau * grad / r
        un[d] = np.where(full, vn, 0.0)
        th[d] = np.where(full, vn if kick else 0.5 * (ud + vn), 0.0)
        zero = np.zeros_like(np.take(th[d], [0], axis=d))
        inner = 0.5 * (np.take(th[d], range(n - 1), axis=d) + np.take(th[d], range(1, n), axis=d))
        faces = np.concatenate([zero, inner, zero], axis=d)  # the face velocities, n + 1 along d
        w_l, w_r = np.take(faces, range(n), axis=d), np.take(faces, range(1, n + 1), axis=d)
        div += (ph_r * w_r - ph_l * w_l) / mu_d
    e_new = np.where(full, e * (1.0 - tau * (gamma - 1.0) * div), 0.0)
    k_new, k_old = (un**2).sum(axis=0), (u.reshape(dims, *shape) ** 2).sum(axis=0)
    q_new = e_new if internal else e_new + 0.5 * k_new
    q_old = e if internal else e + 0.5 * k_old
    return un.reshape(dims, -1), th.reshape(dims, -1), q_new.ravel(), q_old.ravel()


@pytest.mark.parametrize("grid", ["rz", "xyz"])
@pytest.mark.parametrize("paper_gradient", [True, False])
@pytest.mark.parametrize("internal, kick", [(False, False), (True, False), (False, True)])
def test_stage_one_is_the_scheme_written_out_in_numpy(grid, paper_gradient, internal, kick):
    """Stage one (row by row on contiguous planes, the boundary cells peeled off: the kernel's
    docstring) against :func:`_stage_one_numpy` on a random grid with empty (vacuum) cells, on both
    geometries' effective measures and face factors, serial and parallel: every column of the take
    to round-off (1e-13 relative to the column's largest value; the two differ only in the order of
    a few products, e.g. tau * grad / rho)."""
    scene = get_scene("paper")
    g = multid.mesh(scene, 1.0 / 12, grid, PPC[grid])
    rng = np.random.default_rng(7)
    cells = g.n**g.dims
    rho = rng.uniform(0.5, 2.0, cells)
    rho[rng.choice(cells, cells // 10, replace=False)] = 0.0
    eps = np.where(rho > 0, rng.uniform(0.1, 3.0, cells), 0.0)
    u = np.where(rho > 0, rng.normal(0.0, 0.3, (g.dims, cells)), 0.0)
    tau = 2e-3
    want = _stage_one_numpy(rho, u, eps, g.mu, g.phi, g.n, g.h, tau, scene.gamma, paper_gradient, internal, kick)
    U_NEW, THETA, Q_NEW, U_OLD, Q_OLD, _, width = k.columns(g.dims)
    for stage in (k.stage_one_serial, k.stage_one):
        take = np.full((cells, width), np.nan)
        planes = np.full((2 + 2 * g.dims, cells), np.nan)  # work: what it held before must not matter
        code = stage(rho, u, eps, g.mu, g.phi, g.strides, g.n, g.h, tau, scene.gamma, paper_gradient, internal, take,
                     planes, kick)  # fmt: skip
        assert code == k.OK
        got = (take[:, U_NEW : U_NEW + g.dims].T, take[:, THETA : THETA + g.dims].T, take[:, Q_NEW], take[:, Q_OLD])
        for a, b in zip(got, want):
            assert np.abs(a - b).max() <= 1e-13 * np.abs(b).max()
        assert np.array_equal(take[:, U_OLD : U_OLD + g.dims].T, u)


@pytest.mark.parametrize("grid, h, ppc", [("rz", 0.05, PPC["rz"]), ("rz", 0.05, 16), ("xyz", 0.1, PPC["xyz"])])
def test_mass_and_energy_are_kept_to_round_off(grid, h, ppc):
    """With the compatible gradient stage one keeps the total energy (the divergence and gradient are
    adjoint on the effective volumes and face areas), and stage two keeps mass, momentum and energy
    (each particle's weights sum to one; its momentum balance is the next test). Measured: energy 2e-15
    (rz), 6e-14 (xyz); mass 2e-16, 1e-15. At ppc 16 on the (r, z) grid the deposit sums by segments
    (kernels.multid.SEGMENT_MIN_PPC_RZ), which keep both alike (measured: energy 8e-16, mass 0).
    The bound is 1e-12: thousands of steps of round-off, far below the paper gradient's drift
    (1.8e-5 on the same rz run; in the octant the printed gradient (P_{i+1} - P_{i-1}) / 2h is the
    compatible one, every face factor being 1 and every effective measure h to round-off)."""
    scene = get_scene("paper", t_end=0.1)
    ds = run(scene, "pic", grid=grid, h=h, tau=1e-3, ppc=ppc, gradient="compatible")
    e, m = ds["total_energy"].values, ds["total_mass"].values
    assert np.abs(e / e[0] - 1).max() < 1e-12
    assert np.abs(m / m[0] - 1).max() < 1e-12
    paper = run(scene, "pic", grid=grid, h=h, tau=1e-3, ppc=ppc)
    if grid == "rz":
        assert paper.attrs["energy_drift"] > 1e-8  # the check above can tell the two gradients apart
    else:
        assert paper.attrs["energy_drift"] < 1e-12


def test_z_momentum_changes_by_the_impulse_of_the_mirror_plane_and_the_wall():
    """On the (r, z) grid the z-momentum is not conserved: the mirror plane z = 0 and the wall z = L
    push on the gas. One step changes it by exactly tau sum_i A_i (P_i,first - P_i,last), A_i the
    z-faces' areas (stage one: the gradient telescopes to its ghost-cell ends; stage two keeps
    momentum), to round-off."""
    scene = get_scene("paper", A=9.0)
    s = multid.initial_state(scene, 0.05, 4, "rz")
    g = s.g
    n = g.n
    tau = 1e-3
    p0 = ((scene.gamma - 1) * s.rho * s.eps).reshape(n, n)
    mom0 = float(np.dot(s.rho * g.vol, s.u[0]))
    impulse = tau * float(np.dot(g.mu[1], p0[0] - p0[-1]))
    e0 = k.total_energy(s.rho, s.u, s.eps, g.vol)
    code, done = k.step(*s.advance_args(), tau, scene.gamma, False, 0.0, False, True, e0, 1.0, *s.work())
    assert code == k.OK and done
    mom1 = float(np.dot(s.rho * g.vol, s.u[0]))
    assert abs(impulse) > 1e-4  # a real force (measured 4.1e-4): the hot spot pushes on the plane
    assert mom1 - mom0 == pytest.approx(impulse, rel=1e-12)


@pytest.mark.parametrize("grid, h", [("rz", 0.02), ("xyz", 0.05)])
def test_planar_sod_along_an_axis_is_the_1d_planar_run(grid, h):
    """Sod along z (rz) or x (octant), uniform across: every row is the 1-D planar run with the same
    particles along the axis (2 a cell), to round-off. Not bit for bit: the deposit sums the same
    shares in another order, and the r weights sum to one only to round-off. Measured 7e-16 at
    h = 0.05 and 7e-15 at h = 0.02 (rz), 2e-15 (xyz, h = 0.05); the bound 1e-12 leaves room for the
    steps' accumulation."""
    tau = 0.2 * h
    ds = run("sod", "pic", grid=grid, h=h, tau=tau, ppc=PPC[grid])
    one = run("sod", "pic", h=h, tau=tau, ppc=2)
    rho = ds["density"].values
    rows = rho.reshape(rho.shape[0], rho.shape[1], -1)
    assert np.abs(rows - one["density"].values[:, :, None]).max() < 1e-12
    assert np.abs(rows[-1].std(axis=1)).max() < 1e-12  # uniform across the other axes
    assert np.abs(one["density"].values[-1] - 1.0).max() > 0.5  # the shock tube has evolved


@pytest.mark.parametrize("carrier", ["total", "entropy"])
def test_planar_sod_with_many_particles_a_cell_is_the_1d_run(carrier):
    """The (r, z) deposit sums segment by segment from 8 particles a cell
    (kernels.multid.SEGMENT_MIN_PPC_RZ; by runs below): Sod along z at ppc 16 (4 along each axis) is
    the 1-D planar run with 4 particles a cell, every row, to round-off, with the total-energy
    carrier and with the adiabat carrier (whose segments also sum the shadow energy). Measured
    4.3e-15 and 5.9e-15; the bound 1e-12 as in the test above."""
    h = 0.02
    assert 16 >= k.SEGMENT_MIN_PPC_RZ > 4
    ds = run("sod", "pic", grid="rz", h=h, tau=0.2 * h, ppc=16, energy_carrier=carrier)
    one = run("sod", "pic", h=h, tau=0.2 * h, ppc=4, energy_carrier=carrier)
    rho = ds["density"].values
    rows = rho.reshape(rho.shape[0], rho.shape[1], -1)
    assert np.abs(rows - one["density"].values[:, :, None]).max() < 1e-12
    assert np.abs(one["density"].values[-1] - 1.0).max() > 0.5  # the shock tube has evolved


def _acoustic_errors(h):
    """Front speed error and L1 error of the angle-averaged pressure perturbation at t = 0.35 against
    the exact spherical solution (r < 0.9, before the wall), acoustic pulse on the (r, z) grid at
    sigma 0.6, ppc 4."""
    scene = get_scene("acoustic")
    ds = run(scene, "pic", grid="rz", h=h, tau=0.6 * h / C0, ppc=4)
    avg = views.angle_average(ds)
    ts = metrics.time_series(avg, scene)
    speed = metrics.front_speed(avg["time"].values, ts["front_radius"], scene.length)
    p = scene.params
    r = avg["r"].values
    # P = rho T: the initial perturbation is rho0 T0 A exp(-(r / r_h)^2)
    p1 = lambda x: p["rho0"] * p["T0"] * p["A"] * np.exp(-((x / p["r_h"]) ** 2))  # noqa: E731
    ex = exact.spherical_acoustic_pressure(r, 0.35, p1, C0)
    inside = r < 0.9
    dp = avg["pressure"].values[-1] - scene.ambient["pressure"]
    return abs(speed / C0 - 1), np.abs(dp - ex)[inside].sum() / np.abs(ex)[inside].sum()


def test_the_acoustic_pulse_converges_to_its_exact_solution():
    """The linear pulse on the (r, z) grid against d'Alembert's spherical solution. Measured (front
    speed error, L1 of the pressure perturbation): h = 0.02: 6.4%, 0.35; 0.01: 2.8%, 0.15; 0.005:
    1.3%, 0.069 (order 1.2 and 1.1: PIC's scheme viscosity, first order in h at fixed sigma)."""
    errs = [_acoustic_errors(h) for h in (0.02, 0.01, 0.005)]
    speed, l1 = np.array(errs).T
    assert speed[-1] < 0.02 and l1[-1] < 0.1
    assert np.all(np.log2(speed[:-1] / speed[1:]) > 0.8)
    assert np.all(np.log2(l1[:-1] / l1[1:]) > 0.8)


@pytest.fixture(scope="module")
def explosion():
    """The paper's explosion on the (r, z) grid at h = 0.04, 0.02, 0.01 (sigma 0.2, ppc 4), and the
    1-D spherical Lagrangian reference (2000 zones)."""
    scene = get_scene("paper")
    ref = run(scene, "lagrangian", cells=2000)
    runs = {h: run(scene, "pic", grid="rz", h=h, tau=0.2 * h / C0, ppc=4) for h in (0.04, 0.02, 0.01)}
    rows = {
        h: multid_metrics.view_metrics(ds, scene, ref, ["shock_radius", "cavity", "profiles"]) for h, ds in runs.items()
    }
    return runs, rows, ref


def test_the_explosion_converges_to_the_spherical_reference(explosion):
    """Angle-averaged shock radius and density profile against the 1-D reference at t = 0.35.
    Measured: shock radius error 0.195, 0.102, 0.056 (order 0.93, 0.87); L1 density 0.128, 0.095,
    0.060 (order 0.43, 0.66): first order at best, as the 1-D PIC at these coarse grids."""
    runs, rows, _ = explosion
    hs = sorted(rows, reverse=True)
    shock = np.array([abs(rows[h]["shock_radius_err"]) for h in hs])
    l1 = np.array([rows[h]["l1_density"] for h in hs])
    assert all(runs[h].attrs["status"] == "ok" for h in hs)
    assert np.all(np.log2(shock[:-1] / shock[1:]) > 0.7)
    assert np.all(np.log2(l1[:-1] / l1[1:]) > 0.3)
    assert shock[-1] < 0.07


def test_the_axis_and_the_diagonal_agree_within_a_cell(explosion):
    """The grid's imprint: the shock radius along the axis and along the diagonal (r = z) differ by
    less than one cell at h = 0.01 (measured 0.0030 = 0.3 h; 1.0 h at h = 0.02). One cell because each
    ray locates the smeared shock's half height to within half a cell of its own samples."""
    runs, rows, _ = explosion
    row = rows[0.01]
    assert abs(row["ray_axis_shock_radius"] - row["ray_diagonal_shock_radius"]) < 0.01
    assert row["anisotropy_shock_radius"] < 0.01


def test_a_multid_run_file_reads_back(tmp_path):
    """The run file holds the fields on (time, z, r) with a velocity per axis and the cell volumes."""
    scene = get_scene("paper", t_end=0.02)
    ds = run(scene, "pic", grid="rz", h=0.1, tau=1e-3, ppc=4, out=tmp_path / "run.nc")
    back = read(tmp_path / "run.nc")
    assert back["density"].dims == ("time", "z", "r")
    assert {"velocity_r", "velocity_z", "cell_volume"} <= set(back.data_vars)
    assert back.attrs["geometry"] == "rz" and back.attrs["symmetry"] == "spherical"
    assert float(back["cell_volume"].sum()) == pytest.approx(np.pi, rel=1e-13)  # pi L^2 L
    np.testing.assert_array_equal(back["density"].values, ds["density"].values)
    write(back, tmp_path / "again.nc")


@pytest.mark.parametrize(
    "params, key",
    [
        ({"kernel": "ngp"}, "kernel"),
        ({"transfer": "apic"}, "transfer"),
        ({"resampling": "split_merge"}, "resampling"),
        ({"ppc": 8}, "ppc"),
    ],
)
def test_what_does_not_extend_is_refused_by_name(params, key):
    kw = {"grid": "rz", "h": 0.1, "tau": 1e-3, "ppc": 4} | params
    with pytest.raises(ParameterError) as err:
        run(get_scene("paper", t_end=0.01), "pic", **kw)
    assert err.value.key == key and "rz" in str(err.value)


def test_threads_only_with_a_multid_grid_and_within_numba_s_limit():
    with pytest.raises(ParameterError, match="threads"):
        run(get_scene("paper", t_end=0.01), "pic", h=0.1, tau=1e-3, ppc=4, threads=2)
    with pytest.raises(ParameterError, match="NUMBA_NUM_THREADS"):
        run(get_scene("paper", t_end=0.01), "pic", grid="rz", h=0.1, tau=1e-3, ppc=4, threads=10_000)


def test_the_point_blast_has_no_point_wise_state():
    with pytest.raises(SceneError, match="sedov"):
        run("sedov", "pic", grid="rz", h=0.1, tau=1e-3, ppc=4)


_THREADS = """
import numpy as np
from pictune.run import run
from pictune.scenes import get_scene
scene = get_scene("paper", t_end=0.05)
a, b = (run(scene, "pic", grid="rz", h=0.025, tau=5e-4, ppc=4, threads=t) for t in (1, 2))
print(max(float(np.nanmax(np.abs(a[v].values - b[v].values))) for v in ("density", "velocity_r", "pressure")))
"""


def test_two_threads_give_the_one_thread_result():
    """Each thread deposits into its own totals, added afterwards: the result differs from one
    thread's only by the order of the sums (round-off; measured below 1e-13)."""
    env = os.environ | {"NUMBA_NUM_THREADS": "2"}
    out = subprocess.run([sys.executable, "-c", _THREADS], env=env, capture_output=True, text=True, check=True)
    assert float(out.stdout.strip()) < 1e-10


def test_the_cli_runs_and_draws_a_multid_run(tmp_path, capsys):
    """``pictune run --geometry rz`` writes a multi-D run file, ``pictune plot`` draws it beside a
    1-D reference, and a ppc that is not a square is refused with exit status 2, naming --ppc."""
    from pictune.cli import main

    rz, ref, fig = tmp_path / "rz.nc", tmp_path / "ref.nc", tmp_path / "rz.png"
    common = ["run", "--scene", "paper", "--set", "t_end=0.05", "--method"]
    assert (
        main([*common, "pic", "--geometry", "rz", "--h", "0.05", "--tau", "0.002", "--ppc", "4", "--out", str(rz)]) == 0
    )
    assert read(rz).attrs["grid"] == "rz"
    assert main([*common, "lagrangian", "--cells", "200", "--out", str(ref)]) == 0
    assert main(["plot", str(rz), str(ref), "--field", "pressure", "--out", str(fig)]) == 0
    assert fig.stat().st_size > 10_000
    bad = tmp_path / "bad.nc"
    assert (
        main([*common, "pic", "--geometry", "rz", "--h", "0.05", "--tau", "0.002", "--ppc", "8", "--out", str(bad)])
        == 2
    )
    assert "--ppc" in capsys.readouterr().err and not bad.exists()


@pytest.mark.parametrize("drift", [0.0, 1.0])
def test_the_adiabat_carrier_keeps_every_particle_s_adiabat_where_no_shock_is(drift):
    """The acoustic pulse (no cell flagged): after 100 steps the particles' A are the initial ones bit
    for bit (as a multiset: the kernels reorder the particles), dA being exactly 0 outside flagged
    cells; with the drift correction too, which moves positions only (and does move them)."""
    scene = get_scene("acoustic", t_end=0.2)
    s = multid.initial_state(scene, 0.02, 4, "rz", "entropy")
    before = np.sort(s.qp)
    m0 = s.m.sum()
    work = s.work(True, 0.1, 1, drift)
    e0 = k.total_energy(s.rho, s.u, s.eps, s.g.vol)
    code, done = k.advance(
        *s.advance_args(), 0.2 * 0.02 / C0, scene.gamma, True, 0.0, False, True, 100, e0, 0.05, *work
    )
    assert (code, done) == (k.OK, 100) and s.stats[1] == 0
    assert np.array_equal(np.sort(s.qp), before)
    assert abs(s.m.sum() / m0 - 1.0) < 1e-14
    assert np.abs(s.u).max() > 1e-5  # the pulse moved the gas
    if drift:
        plain = multid.initial_state(scene, 0.02, 4, "rz", "entropy")
        k.advance(*plain.advance_args(), 0.2 * 0.02 / C0, scene.gamma, True, 0.0, False, True, 100, e0, 0.05,
                  *plain.work(True, 0.1, 1))  # fmt: skip
        assert np.abs(np.sort(s.xs[1]) - np.sort(plain.xs[1])).max() > 0.0  # the correction acts


def _drift_push(press, xs, h, n, cyl=False, drift=1.0, tau=0.01):
    """The moving velocities (z, r) that the (r, z) grid's drift correction gives particles at
    ``xs`` ((2, np)) on a grid at rest with density 1 and the cells' pressures ``press`` ((n, n),
    axes (z, r)): kernels.multid.drift_fields, then kernels.multid._drift_rz on theta = 0."""
    count = xs.shape[1]
    cells, fracs = np.empty((2, count), np.int32), np.empty((2, count))
    k.weigh_rz(xs, h, n * h, n, cyl, cells, fracs)
    aux = np.zeros((k.AUX_ROWS, n * n))
    gamma = 1.4
    eps = press.ravel() / (gamma - 1.0)  # P = (gamma - 1) rho eps with rho = 1
    k.drift_fields(np.ones(n * n), eps, gamma, np.array([n, 1], np.int64), n, h, aux)
    pz, pr = np.zeros(count), np.zeros(count)
    k._drift_rz(aux, np.ones(n * n), 0, count, cells[0], fracs[0], cells[1], fracs[1], pz, pr, n, h, tau, drift)
    return pz, pr


@pytest.mark.parametrize("cyl", [False, True])
def test_the_rz_drift_correction_leaves_a_smooth_pressure_alone_and_restores_the_odd_even_mode(cyl):
    """As in 1-D (tests/test_entropy.py), along each axis of the (r, z) grid, for interior particles.
    A pressure linear in z and r: the bilinear interpolant's gradient at a particle and the
    interpolated central differences are both the slope (whatever the kernel's weights, which sum
    to 1), so the push is 0 to round-off. An odd-even mode along z, P = 1 + d (-1)^i, which the
    central difference does not see: a particle moves out of a high-pressure plane into a low one,
    by c tau |G_p| / rho with |G_p| = 2 d / h (the linear interpolant's slope between its kernel's
    two planes); the push along r stays 0 (the mode is uniform in r)."""
    h, n = 0.1, 12
    rng = np.random.default_rng(3)
    xs = rng.uniform(0.25, 0.95, (2, 200))  # kernels within cells 1 to 9: interior along both axes
    centres = (np.arange(n) + 0.5) * h
    linear = 2.0 + 3.0 * centres[:, None] - 1.5 * centres[None, :]
    for push in _drift_push(linear, xs, h, n, cyl):
        assert np.abs(push).max() < 1e-12
    d = 0.01
    odd_even = np.broadcast_to(1.0 + d * (-1.0) ** np.arange(n)[:, None], (n, n)).copy()
    pz, pr = _drift_push(odd_even, xs, h, n, cyl)
    own = np.floor(xs[0] / h).astype(int)
    off = xs[0] / h - (own + 0.5)
    away = np.where(odd_even[own, 0] > 1.0, np.sign(off), -np.sign(off))
    assert np.all(np.sign(pz) == away) and np.abs(pr).max() < 1e-15
    assert np.allclose(np.abs(pz), 0.01 * 2 * d / h, rtol=1e-12)
    assert not np.any(np.concatenate(_drift_push(odd_even, xs, h, n, cyl, drift=0.0)))


def test_the_octant_s_drift_correction_leaves_a_smooth_pressure_alone_and_restores_the_odd_even_mode():
    """The octant's drift correction (kernels.multid._drift_xyz) as the (r, z) grid's above: no push
    for a pressure linear in x, y and z (to round-off); for an odd-even mode along x (uniform in y
    and z) a push out of the high-pressure planes of c tau 2 d / h along x and none along y and z."""
    h, n = 0.1, 10
    rng = np.random.default_rng(5)
    xs = rng.uniform(0.25, 0.75, (3, 100))  # kernels within cells 1 to 7 along every axis
    centres = (np.arange(n) + 0.5) * h
    cx, cy, cz = np.meshgrid(centres, centres, centres, indexing="ij")
    strides = np.array([n * n, n, 1], np.int64)

    def pushes(press):
        aux = np.zeros((k.AUX_ROWS, n**3))
        k.drift_fields(np.ones(n**3), press.ravel() / 0.4, 1.4, strides, n, h, aux)
        out = []
        for x, y, z in xs.T:
            c, w = k._corners3(x, y, z, h, 1.0 / h, n * h, n)
            out.append(k._drift_xyz(aux, np.ones(n**3), x, y, z, c, w, h, 1.0 / h, n * h, n, 0.01))
        return -np.array(out).T  # the moving velocity's change (the kernel returns what it subtracts)

    assert np.abs(pushes(2.0 + 3.0 * cx - 1.5 * cy + 0.5 * cz)).max() < 1e-12
    d = 0.01
    odd_even = 1.0 + d * (-1.0) ** np.rint(cx / h - 0.5)  # P_i = 1 + d (-1)^i along x
    px, py, pz = pushes(odd_even)
    own = np.floor(xs[0] / h).astype(int)
    off = xs[0] / h - (own + 0.5)
    high = (-1.0) ** own > 0
    assert np.all(np.sign(px) == np.where(high, np.sign(off), -np.sign(off)))
    assert np.allclose(np.abs(px), 0.01 * 2 * d / h, rtol=1e-12) and np.abs([py, pz]).max() < 1e-15


@pytest.mark.parametrize("grid, h", [("rz", 0.02), ("xyz", 0.05)])
@pytest.mark.parametrize("drift", [0.0, 1.0])
def test_the_adiabat_carrier_on_planar_sod_is_the_1d_run(grid, h, drift):
    """Sod along an axis with energy_carrier = entropy: every row is the 1-D entropy-carrier run (the
    detector, the shock heat and the particles' A alike), to round-off; with the drift correction
    too (the grids', against 1-D's). Measured 6e-15 (rz) and 5e-15 (xyz); the shock heat
    equal to 1e-15 relative, the flagged cell-steps the 1-D count times the cells across (432 x 50,
    123 x 400)."""
    tau = 0.2 * h
    member = {"energy_carrier": "entropy", "drift_correction": drift}
    ds = run("sod", "pic", grid=grid, h=h, tau=tau, ppc=PPC[grid], **member)
    one = run("sod", "pic", h=h, tau=tau, ppc=2, **member)
    rho = ds["density"].values
    rows = rho.reshape(rho.shape[0], rho.shape[1], -1)
    assert np.abs(rows - one["density"].values[:, :, None]).max() < 1e-12
    assert ds.attrs["shock_heat"] == pytest.approx(one.attrs["shock_heat"], rel=1e-12)
    assert ds.attrs["shock_cell_steps"] == one.attrs["shock_cell_steps"] * rows.shape[2] > 0


def test_the_adiabat_carrier_keeps_the_hot_cavity_on_the_rz_grid(explosion):
    """The paper's explosion on the (r, z) grid at h = 0.01, sigma 0.2, ppc 4 with particles that keep
    their adiabat: the angle-averaged central density, temperature and entropy within 1% of the 1-D
    reference, where the paper's PIC on the same grid is off by 60%, 38% and 55% (measured 0.70%,
    0.35%, 0.11%; shock radius 3.7% against PIC's 5.6%)."""
    scene = get_scene("paper")
    runs, rows, ref = explosion
    ds = run(scene, "pic", grid="rz", h=0.01, tau=0.2 * 0.01 / C0, ppc=4, energy_carrier="entropy")
    row = multid_metrics.view_metrics(ds, scene, ref, ["shock_radius", "cavity"])
    central = ("central_density_err", "central_temperature_err", "central_entropy_err")
    assert all(abs(row[c]) < 0.01 for c in central)
    assert all(abs(rows[0.01][c]) > 0.3 for c in central)
    assert abs(row["shock_radius_err"]) < abs(rows[0.01]["shock_radius_err"])


@pytest.mark.parametrize("grid, h, ppc", [("rz", 0.05, 4), ("xyz", 0.05, 8)])
def test_the_particles_stay_nearly_sorted_by_their_kernel_s_first_cell(grid, h, ppc):
    """Stage two writes each particle's new kernel's first cell (the sort key), and a step sorts the
    particles again when more than SORT_DESCENTS of them are out of order (the deposit is right in
    any order; the order is the memory locality): after every step of a run whose particles cross
    cells (the explosion to t = 0.35 at the paper's step) at most that fraction is out of order, on
    the (r, z) grid the sort ran, and the keys are the kernels' first cells."""
    scene = get_scene("paper")
    s = multid.initial_state(scene, h, ppc, grid)
    n = s.g.n
    e0 = k.total_energy(s.rho, s.u, s.eps, s.g.vol)
    tau = 0.2 * h / C0
    history = [0]
    for _ in range(int(0.35 / tau)):
        code, done = k.advance(*s.advance_args(), tau, scene.gamma, True, 0.0, False, grid == "rz", 1, e0, 0.05,
                               *s.work())  # fmt: skip
        assert (code, done) == (k.OK, 1)
        history.append(k.descents(s.keys))
        assert history[-1] == int(np.sum(np.diff(s.keys) < 0)) <= k.SORT_DESCENTS * s.m.size
    down = np.array(history)
    assert down.max() > 0  # the particles left their order
    if grid == "rz":  # and a step sorted them again (the octant's run stays below: 618 of 64,000 at most)
        assert np.any((down[:-1] > 0) & (down[1:] == 0))
    first = np.minimum((np.maximum(s.xs - 0.5 * h, 0.0) * (1.0 / h)).astype(np.int64), n - 1)  # as axis_weight
    np.testing.assert_array_equal(s.keys, (first * s.g.strides[:, None]).sum(axis=0))


@pytest.mark.parametrize("chunks", [1, 2, 3])
@pytest.mark.parametrize("parallel", [False, True])
def test_the_sort_orders_the_particles_by_key_stably(chunks, parallel):
    """kernels.multid.sort_particles (and its parallel twin, one chunk a thread) against numpy's
    stable argsort, on keys in a random order with many repeats and some keys absent: every particle
    array permuted alike, the keys ascending, whatever the number of chunks."""
    rng = np.random.default_rng(5)
    count, cells, d = 5000, 300, 3
    keys = rng.integers(0, cells - 20, count)  # the last 20 keys absent
    xs, us = rng.random((d, count)), rng.random((d, count))
    m, qp = rng.random(count), rng.random(count)
    order = np.argsort(keys, kind="stable")
    want = [xs[:, order], us[:, order], m[order], qp[order], keys[order]]
    sort = k.sort_particles_parallel if parallel else k.sort_particles
    sort(xs, m, us, qp, keys, np.empty((2 + 2 * d, count)), np.empty((chunks, cells + 1), np.int64))
    for got, expect in zip((xs, us, m, qp, keys), want):
        np.testing.assert_array_equal(got, expect)


@pytest.mark.parametrize("grid", ["rz", "xyz"])
def test_the_warm_up_loads_the_multid_kernels_before_a_batch_s_runs(grid):
    """A batch job warms up the kernels of its scene's grid (pictune.study.jobs.batch: run.warm_up
    with the plan's grid) before its first run, so that no run's wall time or wall-clock limit pays
    for numba's loading or, with a cold cache, compiling of the multi-D kernels (measured: with a
    cold cache one (r, z) run of config/test.yaml's size spends 41 s of its 60 s limit compiling)."""
    import subprocess
    import sys

    code = (
        "from pictune.run import warm_up\n"
        "from pictune.kernels import multid as k\n"
        f"warm_up(('pic',), {grid!r})\n"
        "assert k.advance.signatures and k.total_energy.signatures, 'not loaded'\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-2000:]


def _grid_flags_by_definition(rho, u, press, mu, phi, n, threshold, width):
    """The grid's shock detector as :func:`k.shock_flags`' docstring defines it: cell by cell from
    its index along each axis, and the widening as the maximum over each cell's box of neighbours."""
    dims = u.shape[0]
    shape = (n,) * dims
    raw = np.zeros(shape)
    for at in np.ndindex(shape):
        c = np.ravel_multi_index(at, shape)
        div, jump = 0.0, False
        for d, i in enumerate(at):
            step = np.ravel_multi_index(tuple(1 if e == d else 0 for e in range(dims)), shape) if n > 1 else 0
            wl = 0.5 * (u[d, c - step] + u[d, c]) if i > 0 else 0.0  # zero on the boundary planes
            wr = 0.5 * (u[d, c] + u[d, c + step]) if i < n - 1 else 0.0
            div += (phi[d, i + 1] * wr - phi[d, i] * wl) / mu[d, i]
            pl = press[c - step] if i > 0 else press[c]  # mirror values
            pr = press[c + step] if i < n - 1 else press[c]
            jump |= abs(pr - pl) > threshold * min(pl, pr)
        raw[at] = float(div < 0.0 and jump and rho[c] > 0.0)
    flags = np.zeros(shape)
    for at in np.ndindex(shape):
        flags[at] = raw[tuple(slice(max(i - width, 0), i + width + 1) for i in at)].max()
    return flags.ravel()


@pytest.mark.parametrize("dims", [2, 3])
def test_the_grid_s_shock_detector_is_its_definition(dims):
    """kernels.multid.shock_flags (the cells' indices counted, the widening axis by axis) against
    its definition cell by cell and box by box: random states with empty cells on grids of 1, 2 and
    5 cells a side, widths 0 to 2, the thresholds 0, 0.1 and none; exactly the same flags."""
    rng = np.random.default_rng(dims)
    for n in (1, 2, 5):
        cells = n**dims
        strides = np.array([n ** (dims - 1 - d) for d in range(dims)], np.int64)
        for width in range(3):
            for threshold in (0.0, 0.1, np.inf):
                rho = np.where(rng.random(cells) < 0.1, 0.0, rng.random(cells))
                u, press = rng.normal(size=(dims, cells)), rng.random(cells)
                mu, phi = 0.5 + rng.random((dims, n)), rng.random((dims, n + 1))
                raw, flags = np.zeros(cells), np.zeros(cells)
                count = k.shock_flags(rho, u, press, mu, phi, strides, n, threshold, width, raw, flags)
                want = _grid_flags_by_definition(rho, u, press, mu, phi, n, threshold, width)
                assert np.array_equal(flags, want), (n, width, threshold)
                assert count == int(np.count_nonzero(want))
