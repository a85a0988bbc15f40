"""The quadratic B-spline kernel on the (r, z) grid and in the octant (pictune.kernels.multid_quadratic),
checked against physics and against the 1-D solver: the cylindrical weights against quadrature, a
uniform gas, conservation, planar Sod against the 1-D quadratic run, the drift correction's push,
and the explosion with the most accurate 1-D member (config/agreement.yaml's entropy_drift)."""

import os
import subprocess
import sys

import numpy as np
import pytest

from pictune import multid
from pictune.kernels import multid as k
from pictune.kernels import multid_quadratic as kq
from pictune.run import run
from pictune.scenes import get_scene
from pictune.study import multid_metrics

C0 = 5.0 / 3.0  # the hot-spot scenes' ambient sound speed
PPC = {"rz": 4, "xyz": 8}  # 2 particles along each axis of a cell
# config/agreement.yaml's entropy_drift, the member that agrees in detail in 1-D (docs/findings.md)
MEMBER = {"kernel": "quadratic", "energy_carrier": "entropy", "transfer": "blend", "flip_fraction": 0.5,
          "drift_correction": 1.0}  # fmt: skip


def _triangle_masses(x, h, length, n):
    """The triangle particle's mass in each cell along r (element r dr), by Gauss-Legendre on every
    piece between the cell faces, the support's ends and its peak: the integrand is a polynomial of
    degree 2 on each piece, so 3 points are exact; clipped to [0, L] and normalised."""
    cuts = np.unique(np.clip(np.concatenate([np.arange(n + 1) * h, [x - h, x, x + h]]), 0.0, length))
    t, w = np.polynomial.legendre.leggauss(3)
    out = np.zeros(n)
    for a, b in zip(cuts[:-1], cuts[1:]):
        r = 0.5 * (a + b) + 0.5 * (b - a) * t
        shape = np.clip(1.0 - np.abs(r - x) / h, 0.0, None) / h
        out[min(int(0.5 * (a + b) / h), n - 1)] += 0.5 * (b - a) * np.sum(w * shape * r)
    return out / out.sum()


def test_the_cylindrical_weights_are_the_triangle_s_mass_in_each_annulus():
    """Along r the kernel's three weights are the triangle's (two top-hats convolved) mass with the
    element r dr in cells k, k + 1, k + 2, clipped to [0, L] and renormalised: the closed form inside,
    the cumulative form within h of the axis and the wall, both against quadrature to 1e-13 (measured
    1.2e-15), the axis's and the wall's cells included."""
    h, n = 0.1, 10
    length = n * h
    rng = np.random.default_rng(7)
    xs = np.concatenate([rng.uniform(0.0, length, 300), [0.0, 1e-9, 0.05, h, 2 * h, length - 0.03, length]])
    worst = 0.0
    for x in xs:
        kk, w = kq.axis_weights(x, h, 1.0 / h, length, n, True)
        got = np.zeros(n)
        for j in range(3):
            got[min(kk + j, n - 1)] += w[j]
        worst = max(worst, np.abs(got - _triangle_masses(x, h, length, n)).max())
    assert worst < 1e-13


@pytest.mark.parametrize("grid, h", [("rz", 0.05), ("xyz", 0.1)])
def test_a_uniform_gas_stays_uniform_and_at_rest(grid, h):
    """A = 0 with the quadratic kernel: every cell, the axis cells included, reads density 1 and stays
    at rest to round-off. The effective measures are the quadratic kernel's own: with the
    geometric ones the first annulus would read 14% low at 2 particles along r (its geometric
    measure is 1.159 times the deposit there, measured; the top-hat's 16/15, tests/test_multid.py)."""
    edges = np.linspace(0, 1, 21)
    ratio = multid._measure(edges, True) / multid.effective_measures(edges, 2, True, quadratic=True)
    assert ratio[0] > 1.1
    ds = run(get_scene("paper", A=1e-300, t_end=0.1), "pic", grid=grid, h=h, tau=1e-3, ppc=PPC[grid],
             kernel="quadratic")  # fmt: skip
    assert ds.attrs["status"] == "ok"
    assert np.abs(ds["density"].values - 1.0).max() < 1e-14
    assert max(np.abs(ds[v].values).max() for v in ds.data_vars if v.startswith("velocity_")) < 1e-14


@pytest.mark.parametrize("grid, h", [("rz", 0.05), ("xyz", 0.1)])
def test_mass_and_energy_are_kept_to_round_off(grid, h):
    """With the compatible gradient and the total-energy carrier the quadratic kernel keeps mass and
    total energy to round-off, as the top-hat (a particle's weights sum to one, and what it takes is
    what the grid's cells hold at the weights it deposited with). Measured: energy 1.6e-15 (rz) and
    4.4e-15 (xyz), mass 0 and 4.4e-16; the bound 1e-12 as tests/test_multid.py's."""
    ds = run(get_scene("paper", t_end=0.1), "pic", grid=grid, h=h, tau=1e-3, ppc=PPC[grid], gradient="compatible",
             kernel="quadratic")  # fmt: skip
    e, m = ds["total_energy"].values, ds["total_mass"].values
    assert np.abs(e / e[0] - 1).max() < 1e-12
    assert np.abs(m / m[0] - 1).max() < 1e-12


@pytest.mark.parametrize("grid, h", [("rz", 0.02), ("xyz", 0.05)])
@pytest.mark.parametrize("member", [{"kernel": "quadratic"}, MEMBER], ids=["pic", "entropy_drift"])
def test_planar_sod_along_an_axis_is_the_1d_quadratic_run(grid, h, member):
    """Sod along z (rz) or x (octant) with the quadratic kernel: every row is the 1-D planar run with
    the same kernel and particles along the axis, to round-off, for the paper's PIC and for the
    agreement member (the adiabat carrier, the half blend and the drift correction). Not bit for bit:
    the deposit sums in another order. Measured 5.7e-15 (rz) and 3.2e-15 (xyz) for PIC, 3.3e-15 and
    3.0e-15 for the member, whose flagged cell-steps are the 1-D run's times the cells across
    (373 x 50, 125 x 400); the bound 1e-12 leaves room for the steps' accumulation."""
    tau = 0.2 * h
    ds = run("sod", "pic", grid=grid, h=h, tau=tau, ppc=PPC[grid], **member)
    one = run("sod", "pic", h=h, tau=tau, ppc=2, **member)
    rho = ds["density"].values
    rows = rho.reshape(rho.shape[0], rho.shape[1], -1)
    assert np.abs(rows - one["density"].values[:, :, None]).max() < 1e-12
    assert np.abs(one["density"].values[-1] - 1.0).max() > 0.5  # the shock tube has evolved
    if member is MEMBER:
        assert ds.attrs["shock_cell_steps"] == one.attrs["shock_cell_steps"] * rows.shape[2] > 0


def _drift_push(press, xs, h, n, cyl, tau=0.01, drift=1.0):
    """The moving velocity that the quadratic kernel's stage two gives particles at ``xs`` ((D, np))
    on a grid at rest (theta = 0) with density 1 and the cells' pressures ``press`` ((n,) * D): their
    displacement over tau (kernels.multid.drift_fields, then kernels.multid_quadratic._chunk)."""
    dims, count = xs.shape
    cells = n**dims
    strides = np.array([n ** (dims - 1 - d) for d in range(dims)], np.int64)
    aux = np.zeros((k.AUX_ROWS, cells))
    k.drift_fields(np.ones(cells), press.ravel() / 0.4, 1.4, strides, n, h, aux)
    take = np.zeros((cells, k.columns(dims)[-1]))
    moved = xs.copy()
    acc = np.zeros((cells, 3 + dims))
    kq._chunk(moved, np.ones(count), np.zeros((dims, count)), np.zeros(count), np.zeros(count, np.int64), take, 0.0,
              False, n, h, n * h, tau, cyl, acc, 0, count, aux, drift, np.ones(cells), dims)  # fmt: skip
    return (moved - xs) / tau


@pytest.mark.parametrize("grid", ["rz", "xyz"])
def test_the_drift_correction_leaves_a_smooth_pressure_alone_and_restores_the_odd_even_mode(grid):
    """As the top-hat's (tests/test_multid.py) and the 1-D quadratic kernel's, for interior particles:
    a pressure linear in every axis gives no push (the quadratic interpolant's slope and the
    interpolated central differences are both the slope, to round-off; along r too, the slopes' form
    being exact for a linear pressure whatever the weights). An odd-even mode along the first axis,
    P_i = 1 + d (-1)^i: the interpolant's slope there is xi (P0 - 2 P1 + P2) / h = -+4 d xi / h at the
    offset xi from the middle cell's centre (xi = w2 - w0), so a particle's moving velocity points out
    of a high-pressure plane, c tau 4 d |xi| / h (over rho = 1), and none across."""
    dims, h, n = (2 if grid == "rz" else 3), 0.1, 12
    rng = np.random.default_rng(11)
    xs = rng.uniform(0.25, 0.85, (dims, 150))  # kernels within cells 1 to 9: interior on every axis
    centres = (np.arange(n) + 0.5) * h
    grids = np.meshgrid(*([centres] * dims), indexing="ij")
    linear = 2.0 + sum(c * g for c, g in zip((3.0, -1.5, 0.5), grids))
    assert np.abs(_drift_push(linear, xs, h, n, grid == "rz")).max() < 1e-11
    d = 0.01
    odd_even = 1.0 + d * (-1.0) ** np.rint(grids[0] / h - 0.5)
    push = _drift_push(odd_even, xs, h, n, grid == "rz")
    middle = np.rint(xs[0] / h - 0.5).astype(int)  # the cell whose centre is nearest: the kernel's middle
    xi = xs[0] / h - (middle + 0.5)
    away = np.where((-1.0) ** middle > 0, np.sign(xi), -np.sign(xi))
    assert np.all(np.sign(push[0]) == away)
    # c tau = 0.01; the push is read through positions near 0.5 over tau: round-off 0.5 * 1.1e-16 / 0.01
    np.testing.assert_allclose(np.abs(push[0]), 0.01 * 4 * d * np.abs(xi) / h, rtol=1e-12, atol=1e-13)
    assert np.abs(push[1:]).max() < 1e-13
    assert not np.any(_drift_push(odd_even, xs, h, n, grid == "rz", drift=0.0))


_THREADS = """
import numpy as np
from pictune.run import run
from pictune.scenes import get_scene
scene = get_scene("paper", t_end=0.05)
a, b = (run(scene, "pic", grid="rz", h=0.025, tau=5e-4, ppc=4, threads=t, kernel="quadratic") for t in (1, 2))
print(max(float(np.nanmax(np.abs(a[v].values - b[v].values))) for v in ("density", "velocity_r", "pressure")))
"""


def test_two_threads_give_the_one_thread_result():
    """Each thread deposits into its own totals, added afterwards (as the top-hat's): the result
    differs from one thread's only by the order of the sums (round-off; measured 3.6e-15)."""
    env = os.environ | {"NUMBA_NUM_THREADS": "2"}
    out = subprocess.run([sys.executable, "-c", _THREADS], env=env, capture_output=True, text=True, check=True)
    assert float(out.stdout.strip()) < 1e-10


def test_the_agreement_member_keeps_the_hot_cavity_on_the_rz_grid():
    """The paper's explosion on the (r, z) grid at h = 0.01, ppc 4, with the member that agrees in
    detail in 1-D (adaptive step, Courant number 1.0) against the 2000-zone 1-D reference at t = 0.35:
    the angle-averaged cavity radius and central density, temperature and entropy within 1% (measured
    0.21%, 0.39%, 0.02%, 0.24%), where the paper's PIC with the same kernel is off by 95%, 49% and
    67% at sigma 0.2 (measured; the cavity drains). And the quadratic kernel leaves less of the grid's
    imprint: the shock radius's anisotropy over the rays 0.0018 against the top-hat adiabat carrier's
    0.0049 (sigma 0.2, measured)."""
    scene = get_scene("paper")
    ref = run(scene, "lagrangian", cells=2000)
    ds = run(scene, "pic", grid="rz", h=0.01, ppc=4, timestep="adaptive", courant=1.0, **MEMBER)
    row = multid_metrics.view_metrics(ds, scene, ref, ["shock_radius", "cavity"])
    errors = ("cavity_radius_err", "central_density_err", "central_temperature_err", "central_entropy_err")
    assert ds.attrs["status"] == "ok" and all(abs(row[c]) < 0.01 for c in errors)
    pic = run(scene, "pic", grid="rz", h=0.01, ppc=4, tau=0.2 * 0.01 / C0, kernel="quadratic")
    pic_row = multid_metrics.view_metrics(pic, scene, ref, ["cavity"])
    assert all(abs(pic_row[c]) > 0.3 for c in errors[1:])
    tophat = run(scene, "pic", grid="rz", h=0.01, ppc=4, tau=0.2 * 0.01 / C0, energy_carrier="entropy")
    tophat_row = multid_metrics.view_metrics(tophat, scene, ref, ["shock_radius"])
    assert row["anisotropy_shock_radius"] < 0.5 * tophat_row["anisotropy_shock_radius"]
