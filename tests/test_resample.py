"""Conservative particle resampling (split and merge, pictune.kernels.resample): the band it keeps,
what it conserves exactly, that its incremental grid update equals a fresh deposit, and what it
does in a run (the rarefied cavity keeps its particles; mass and energy as without it)."""

import numpy as np
import pytest

from pictune.kernels import pic as k
from pictune.kernels.resample import cell_counts, resample
from pictune.params import ParameterError, resolve
from pictune.run import run

N, H, L = 20, 0.05, 1.0
PPC = 8


def _particles(spherical, internal, seed=0):
    """Sorted particles whose count per cell runs from 1 (sparse, left) to 30 (crowded, right), with
    random masses, velocities and energies, and the grid their deposit, in arrays of spare capacity."""
    rng = np.random.default_rng(seed)
    counts = np.linspace(1, 30, N).astype(int)
    x = np.concatenate([np.sort(rng.uniform(i * H, (i + 1) * H, c)) for i, c in enumerate(counts)])
    cap = 4 * x.size
    arrays = [np.zeros(cap) for _ in range(4)]
    arrays[0][: x.size] = x
    arrays[1][: x.size] = rng.uniform(0.5, 1.5, x.size) * 1e-3
    arrays[2][: x.size] = rng.normal(0.0, 1.0, x.size)
    arrays[3][: x.size] = rng.uniform(1.0, 3.0, x.size)
    return arrays, x.size


def _grid(x, m, up, qp, vol, sph, kernel, internal):
    """Grid state deposited from the particles, as the PIC step makes it."""
    mass, mom, etot = np.empty(N), np.empty(N), np.empty(N)
    k.deposit(x, m, up, H, L, N, sph, mass, mom, kernel)
    k.deposit(x, m, qp, H, L, N, sph, mass, etot, kernel)
    rho, v, eps = np.empty(N), np.empty(N), np.empty(N)
    k.grid_from_totals(mass, mom, etot, vol, rho, v, eps, internal)
    return rho, v, eps


def _resample(arrays, count, vol, sph, kernel, internal, lo=PPC // 2, hi=2 * PPC):
    x, m, up, qp = arrays
    rho, v, eps = _grid(x[:count], m[:count], up[:count], qp[:count], vol, sph, kernel, internal)
    before = rho.copy(), v.copy(), eps.copy()
    cap = x.size
    work = [np.empty(cap) for _ in range(4)] + [np.empty(N) for _ in range(3)]
    code, new, splits, merges = resample(
        x, m, up, qp, count, H, L, sph, kernel, lo, hi, int(internal), 5 / 3, rho, v, eps, vol, np.zeros(N),
        np.zeros(N), *work, np.zeros(N, np.bool_),
    )  # fmt: skip
    return code, new, splits, merges, before, (rho, v, eps)


def _vol(sph):
    edges = np.arange(N + 1) * H
    return 4 * np.pi / 3 * np.diff(edges**3) if sph else np.full(N, H)


def _totals(m, u, q, internal):
    return m.sum(), (m * u).sum(), (m * (q + (0.5 * u * u if internal else 0.0))).sum()


@pytest.mark.parametrize("kernel", [0, 2])
@pytest.mark.parametrize("sph", [True, False])
@pytest.mark.parametrize("internal", [False, True])
def test_resampling_keeps_the_band_and_conserves_exactly(kernel, sph, internal):
    arrays, count = _particles(sph, internal)
    x0 = arrays[0][:count].copy()
    old = _totals(*(a[:count].copy() for a in arrays[1:]), internal)
    vol = _vol(sph)
    code, new, splits, merges, before, after = _resample(arrays, count, vol, sph, kernel, internal)
    assert code == k.OK
    x, m, up, qp = (a[:new] for a in arrays)
    # the band: a cell below ppc/2 doubles, a cell above 2 ppc halves (rounded up), the rest is kept
    c_old, c_new = np.zeros(N, np.int64), np.zeros(N, np.int64)
    cell_counts(x0, H, N, c_old)
    cell_counts(x, H, N, c_new)
    want = np.where(c_old < PPC // 2, 2 * c_old, np.where(c_old > 2 * PPC, (c_old + 1) // 2, c_old))
    # (split children stay in their parent's cell, a merged pair's centre of mass too)
    np.testing.assert_array_equal(c_new, want)
    assert splits == c_old[c_old < PPC // 2].sum() and merges == (c_old[c_old > 2 * PPC] // 2).sum()
    assert np.all(np.diff(x) >= 0) and x[0] >= 0 and x[-1] <= L  # still sorted, in the domain
    # the particles' mass, momentum and energy sums: exact to round-off
    np.testing.assert_allclose(_totals(m, up, qp, internal), old, rtol=1e-13)
    # the grid's mass, momentum and (total carrier) total energy unchanged to round-off; with the
    # internal carrier the grid's heat gains the merged pairs' relative kinetic energy, and its kinetic
    # energy (of cell velocities) is not the particles', so only mass and momentum are the grid's
    (r0, v0, e0), (r1, v1, e1) = before, after
    grid = [(r * vol).sum() for r in (r0, r1)], [(r * vol * u).sum() for r, u in ((r0, v0), (r1, v1))]
    if not internal:
        grid += ([(r * vol * (e + 0.5 * u * u)).sum() for r, u, e in ((r0, v0, e0), (r1, v1, e1))],)
    for old_total, new_total in grid:
        assert new_total == pytest.approx(old_total, rel=1e-13, abs=1e-16)
    # and the incremental update is the deposit of the new particles, cell by cell
    fresh = _grid(x, m, up, qp, vol, sph, kernel, internal)
    for a, b in zip(after, fresh, strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-11, atol=1e-13)


def test_nothing_to_do_leaves_everything_bit_for_bit():
    arrays, count = _particles(False, False)
    copies = [a.copy() for a in arrays]
    code, new, splits, merges, before, after = _resample(arrays, count, _vol(False), False, 0, False, lo=1, hi=100)
    assert (new, splits, merges) == (count, 0, 0)
    for a, b in zip(arrays, copies, strict=True):
        np.testing.assert_array_equal(a, b)
    for a, b in zip(before, after, strict=True):
        np.testing.assert_array_equal(a, b)


def test_splits_that_do_not_fit_are_skipped():
    arrays, count = _particles(False, False)
    small = [a[: count + 3].copy() for a in arrays]  # room for 3 more particles only
    code, new, splits, merges, *_ = _resample(small, count, _vol(False), False, 0, False, hi=1000)
    assert code == k.OK and new <= count + 3 and merges == 0


def test_merging_moving_pairs_turns_their_relative_kinetic_energy_into_heat():
    """Two particles of one cell, moving apart: with the internal carrier the merged particle's heat
    gains m1 m2 (u1 - u2)^2 / (2 M^2) per unit mass, so the total energy is exact."""
    x = np.array([0.01, 0.02, 0.0, 0.0])
    m = np.array([1.0, 3.0, 0.0, 0.0])
    up = np.array([-2.0, 2.0, 0.0, 0.0])
    qp = np.array([1.0, 1.0, 0.0, 0.0])
    vol = _vol(False)
    work = [np.empty(4) for _ in range(4)] + [np.empty(N) for _ in range(3)]
    rho, v, eps = _grid(x[:2], m[:2], up[:2], qp[:2], vol, False, 0, True)
    code, new, splits, merges = resample(
        x, m, up, qp, 2, H, L, False, 0, 0, 1, 1, 5 / 3, rho, v, eps, vol, np.zeros(N), np.zeros(N), *work,
        np.zeros(N, np.bool_),
    )  # fmt: skip
    assert (new, merges) == (1, 1)
    assert m[0] == 4.0 and up[0] == pytest.approx(1.0) and x[0] == pytest.approx(0.0175)
    assert qp[0] == pytest.approx(1.0 + 0.5 * 3.0 * 16.0 / 16.0)  # 1 + m1 m2 du^2 / (2 M^2) = 2.5
    assert 4.0 * (qp[0] + 0.5 * up[0] ** 2) == pytest.approx(1.0 * (1 + 2) + 3.0 * (1 + 2))


def test_resampling_options_are_refused_by_name():
    with pytest.raises(ParameterError, match="resampling = 'x'.*valid: one of 'none', 'split_merge'"):
        resolve("pic", {"h": 0.1, "tau": 1e-3, "ppc": 4, "resampling": "x"})
    with pytest.raises(ParameterError, match="resample_every = 5 is given with resampling = 'none'") as e:
        resolve("pic", {"h": 0.1, "tau": 1e-3, "ppc": 4, "resample_every": 5})
    assert e.value.key == "resample_every"
    with pytest.raises(ParameterError, match="resample_every = 0 is invalid"):
        resolve("pic", {"h": 0.1, "tau": 1e-3, "ppc": 4, "resampling": "split_merge", "resample_every": 0})


@pytest.mark.parametrize("gradient", ["paper", "compatible"])
def test_in_a_run_the_cavity_keeps_its_particles_and_mass_and_energy_are_kept(gradient):
    """The paper scene on a fine grid (h = 1/800, tau = 1e-4, ppc = 8; 2e8 particle-steps): without
    resampling the rarefied cavity ends with cells that hold mass but 1 particle or none (measured:
    1 with the paper's gradient, 0 with the compatible one); with resampling every 10 steps the
    sparsest such cell holds 4 (2 with the compatible gradient: a cell can empty between two
    resamplings, and a split cannot fill an empty cell). Mass stays exact to round-off, and with the
    compatible gradient (the total-energy carrier) so does energy, as without resampling."""
    common = dict(h=0.00125, tau=1e-4, ppc=8, gradient=gradient)
    plain = run("paper", "pic", **common)
    ds = run("paper", "pic", resampling="split_merge", **common)
    for d in (plain, ds):
        assert d.attrs["status"] == "ok"
        assert abs(d.total_mass.values[-1] / d.total_mass.values[0] - 1) < 1e-14
        if gradient == "compatible":
            assert abs(d.total_energy.values[-1] / d.total_energy.values[0] - 1) < 1e-12  # measured 1.3e-14
    assert plain.attrs["splits"] == 0 and plain.attrs["particles_final"] == plain.attrs["particles"]
    assert plain.attrs["particles_per_cell_min"] <= 1
    assert ds.attrs["splits"] > 100 and ds.attrs["particles_final"] > ds.attrs["particles"]
    assert ds.attrs["particles_per_cell_min"] >= 2
