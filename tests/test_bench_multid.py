"""The multi-D benchmarks (benchmarks/multid.py) at tiny sizes: what they report, that their targets
are evaluated and shown in the README's table, and that the steps they time are the solver's. The
speed itself is make bench's to measure, not a test's."""

import math

import numpy as np
import pytest

from benchmarks import multid, readme
from benchmarks.__main__ import TARGETS, evaluate

MULTID_TARGETS = [k for k in TARGETS if k.startswith("multid_")]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """bench_multid at its quick sizes. The parallel case runs as make bench runs it, in a fresh
    process with NUMBA_NUM_THREADS=2; the two large runs run in this process with one thread (a
    fresh process each would only load the kernels again)."""
    real = multid.in_subprocess

    def here_or_there(function, numba_threads, **kwargs):
        if function == "child_run":
            return {**getattr(multid, function)(**kwargs), "process_seconds": 0.0}
        return real(function, numba_threads, **kwargs)

    mp = pytest.MonkeyPatch()
    mp.setattr(multid, "in_subprocess", here_or_there)
    try:
        yield multid.bench_multid(large=True, quick=True, threads=1)
    finally:
        mp.undo()


def test_every_headline_figure_is_reported_and_every_target_evaluated(tiny):
    assert set(multid.HEADLINE) <= set(tiny)
    assert all(math.isfinite(tiny[k]) for k in multid.HEADLINE), {k: tiny[k] for k in multid.HEADLINE}
    targets = evaluate(tiny)
    assert sorted(targets) == sorted(MULTID_TARGETS)
    assert {"multid_step_vs_1d_max", "multid_parallel_speedup", "multid_rz_large_seconds"} <= set(targets)
    for key, t in targets.items():
        assert isinstance(t["met"], bool) and t["value"] == tiny[key] and t["target"], key


def test_the_comparison_is_at_the_same_particles_and_ppc(tiny):
    rows = tiny["compare"]
    assert [(r["n"], r["ppc"]) for r in rows] == multid.QUICK["compare"]
    for r in rows:
        assert r["particles_2d"] == r["particles_1d"] == r["n"] ** 2 * r["ppc"]
        assert r["ratio_2d_vs_1d"] > 0 and r["ns_per_particle_step_2d"] > 0 and r["ns_per_particle_step_1d"] > 0
        assert r["rounds"] == multid.QUICK["rounds"]
    assert tiny["multid_step_vs_1d_max"] == max(r["ratio_2d_vs_1d"] for r in rows)


def test_the_parallel_case_runs_with_two_numba_threads_and_agrees_to_round_off(tiny):
    p = tiny["parallel"]
    assert p["numba_threads"] == 2  # the subprocess's environment, not make bench's NUMBA_NUM_THREADS=1
    assert p["same_steps"] and p["run_steps"] >= 1
    assert {"density", "pressure", "velocity_r", "velocity_z"} <= set(p["relative_difference"])
    assert p["max_relative_difference"] < 1e-12
    assert len(p["run_seconds_1"]) == len(p["run_seconds_2"]) == multid.QUICK["run_rounds"]
    assert tiny["multid_parallel_speedup"] == p["run_speedup"] > 0


def test_the_large_runs_count_their_arrays(tiny):
    """Particles: D positions, D velocities, mass, energy, the int64 keys and the sort's copy of the
    first five (2 + 2D), 8 bytes each, and on the (r, z) grid the kept kernel weights; grid: at
    least density, D velocities, energy, the stage-one take and the deposits."""
    for key, grid, dims in (("rz", "rz", 2), ("xyz", "xyz", 3)):
        r = tiny["runs"][key]
        n, ppc = multid.QUICK[f"large_{key}"]
        assert r["grid"] == grid and r["particles"] == n**dims * ppc and r["cells"] == n**dims
        # and on the (r, z) grid each particle's kept kernel cells (2 x int32) and fractions (2 x 8)
        kept = 2 * 4 + 2 * 8 if grid == "rz" else 0
        assert r["particle_bytes"] == ((2 * (2 * dims + 2) + 1) * 8 + kept) * r["particles"]
        assert r["grid_bytes"] >= (2 + dims + 2 + dims) * 8 * r["cells"]
        assert r["snapshot_bytes"] == (4 + dims) * r["snapshots"] * r["cells"] * 8
        assert r["array_bytes"] == r["particle_bytes"] + r["grid_bytes"] + r["snapshot_bytes"]
        assert r["steps"] >= 1 and r["wall_seconds"] > 0 and r["peak_rss_bytes"] >= r["base_rss_bytes"] > 0
        assert r["tau"] == pytest.approx(0.2 * r["h"] / (5.0 / 3.0))  # the paper's step
    assert tiny["multid_rz_large_seconds"] == tiny["runs"]["rz"]["wall_seconds"]


def test_the_fits_span_their_sizes(tiny):
    f = tiny["fit"]
    assert f["particles"] == [n * n * 4 for n in multid.QUICK["fit_particles"]]
    assert len(f["seconds_at_fixed_steps"]) == len(f["particles"])
    assert len(f["seconds_at_fixed_particles"]) == len(multid.QUICK["fit_step_counts"])
    assert tiny["multid_exponent_particles"] == multid.exponent(f["particles"], f["seconds_at_fixed_steps"])


def test_the_kernels_comparison_times_both_kernels_for_pic_and_the_member(tiny):
    k = tiny["kernels"]
    n, ppc = multid.QUICK["kernels"]
    assert (k["n"], k["ppc"], k["particles"]) == (n, ppc, n * n * ppc)
    assert all(k[f"ns_{m}_{kernel}"] > 0 for m in ("pic", "member") for kernel in ("tophat", "quadratic"))
    assert tiny["multid_quadratic_vs_tophat"] == k["ratio_pic"] > 0
    assert tiny["multid_member_quadratic_vs_tophat"] == k["ratio_member"] > 0


def test_a_member_case_steps_as_the_solver_does():
    """The agreement member's Case (benchmarks.multid.MEMBER with the quadratic kernel) gives the grid
    that pictune.run.run gives with config/agreement.yaml's member at the same fixed step, to the last bit."""
    from pictune.run import run
    from pictune.scenes import get_scene

    n, ppc = 8, 4
    case = multid.Case(n, ppc, kernel="quadratic", member=True)
    tau = case.head[14]
    case.advance(6)
    member = {"kernel": "quadratic", "energy_carrier": "entropy", "transfer": "blend", "flip_fraction": 0.5,
              "drift_correction": 1.0}  # fmt: skip
    ds = run(get_scene("paper", t_end=6 * tau, snapshots=[6 * tau]), "pic", grid="rz", h=1 / n, tau=tau, ppc=ppc,
             **member)  # fmt: skip
    assert ds.attrs["steps"] == 6
    assert np.array_equal(ds["density"].values[-1].ravel(), case.head[4])


def test_the_readme_table_shows_the_multid_rows(tiny):
    bench = {
        "machine": {"cores": 2, "python": "3.11.7"},
        "versions": {"numba": "0.68.1"},
        "pic": [{"cells": 20000, "ppc": 32, "pic_vs_numpy_speedup": 23.5}],
        "variants": {"cells": 20000, "ppc": 32, "bandwidth_bytes_per_second": 4.2e10, "variants": {}},
        "multid": tiny,
        **{k: tiny[k] for k in multid.HEADLINE},
    }
    bench["variants"]["variants"]["pic"] = {"ns_per_particle_step": 5.75, "vs_pic": 1.0, "bytes": 56, "vs_bound": 4.3}
    for key in ("pic_ns_per_particle_step", "pic_vs_bandwidth_bound", "pic_vs_numpy_speedup", "max_variant_vs_pic",
                "pic_vs_numpy_speedup_min", "scaling_exponent_min", "scaling_exponent_max", "peak_memory_ratio",
                "warm_start_seconds", "cold_start_seconds", "study_outside_solver_fraction", "core_utilisation",
                "batch_fixed_seconds", "figure_seconds"):  # fmt: skip
        bench[key] = float("nan")
    bench["targets"] = evaluate(bench)
    text = readme.render(bench)
    t = bench["targets"]["multid_step_vs_1d_max"]
    verdict = "met" if t["met"] else "**missed**"
    assert f"| {readme._num(tiny['multid_step_vs_1d_max'])} | <= 2.0: {verdict} |" in text
    assert "(r, z) run, h = 1/10, ppc 4 (400 particles) to t = 0.01, 1 thread, " in text
    assert "octant run, h = 1/6, ppc 8 (1,728 particles)" in text
    assert "| its peak memory above the warmed-up process / its arrays |" in text
    quad = (
        f"{readme._num(tiny['multid_quadratic_vs_tophat'])}, {readme._num(tiny['multid_member_quadratic_vs_tophat'])}"
    )
    assert "(r, z) step with the quadratic kernel / with the top-hat (144 particles, ppc 4; PIC " in text
    assert f"the agreement member (adiabat carrier, half blend, drift correction) | {quad} |" in text
    for key in ("multid_parallel_speedup", "multid_threads_difference", "multid_rz_large_seconds"):
        assert bench["targets"][key]["target"] in text


def test_without_the_multid_bench_its_rows_read_not_measured():
    from test_bench import _bench

    text = readme.render(_bench())
    assert "| (r, z) run, h = 1/200, ppc 16 to t = 0.35 (s) | not measured |" in text
    assert "| octant run, h = 1/50, ppc 8 to t = 0.35 (s) | not measured |" in text
    assert "2 threads against 1: the run's speed-up, and its step's | not measured, not measured |" in text


def test_the_timed_steps_are_the_solver_s():
    """A Case's steps (benchmarks.multid.advance_arguments fills the kernel's parameters by name)
    give the grid that pictune.run.run gives with the same step, to the last bit."""
    from pictune.run import run
    from pictune.scenes import get_scene

    for grid, n, ppc in (("rz", 8, 4), ("xyz", 4, 8)):
        case = multid.Case(n, ppc, grid=grid)
        tau = case.head[14]
        case.advance(6)
        rho = case.head[4].copy()
        ds = run(get_scene("paper", t_end=6 * tau, snapshots=[6 * tau]), "pic", grid=grid, h=1 / n, tau=tau, ppc=ppc)
        assert ds.attrs["steps"] == 6
        assert np.array_equal(ds["density"].values[-1].ravel(), rho), grid


def test_make_bench_writes_the_multid_figures_and_their_verdicts(tiny, tmp_path, monkeypatch):
    """python -m benchmarks with the 1-D parts stood in for (they have their own tests): bench.json
    holds the multi-D section, its headline figures and their targets; --skip-multid-large reaches
    bench_multid, --skip-multid leaves the figures out and their targets unevaluated."""
    import json

    import benchmarks.__main__ as bench

    row = {"cells": 20000, "ppc": 32, "steps": 31, "rounds": 11, "pic_vs_numpy_speedup": 23.5}
    row.update(pic_ns_per_particle_step=5.75, pic_vs_streaming_ratio=3.0, pic_particle_steps_per_second=1.7e8,
               streaming_particle_steps_per_second=5e8, numpy_particle_steps_per_second=7e6)  # fmt: skip
    variants = {
        "variants": {"pic": {"vs_bound": 4.3}},
        "max_variant_vs_pic": 1.2,
        "max_member_vs_pic": 1.25,
        "max_member_vs_pic_same_kernel": 1.1,
    }
    scaling = {"scaling_exponent_particles": 1.0, "scaling_exponent_min": 0.95, "scaling_exponent_max": 1.05}
    monkeypatch.setattr(bench, "bench_pic", lambda cases: [row])
    monkeypatch.setattr(bench, "bench_variants", lambda *case: variants)
    monkeypatch.setattr(
        bench, "bench_lagrangian", lambda sizes: [{"zones": 1000, "lagrangian_zone_steps_per_second": 1e8}]
    )
    monkeypatch.setattr(bench, "bench_scaling", lambda: scaling)
    monkeypatch.setattr(bench, "bench_startup", lambda: {"warm_start_seconds": 1.0, "cold_start_seconds": 9.0})
    monkeypatch.setattr(bench, "bench_memory", lambda: {"peak_memory_ratio": 1.1})
    calls = []
    monkeypatch.setattr(multid, "bench_multid", lambda large: calls.append(large) or tiny)
    out = tmp_path / "bench.json"
    common = ["--skip-study", "--skip-plan", "--readme", "", "--out", str(out)]
    bench.main([*common, "--skip-multid-large"])
    written = json.loads(out.read_text())
    assert calls == [False]
    assert written["multid"]["compare"] == tiny["compare"]
    for key in multid.HEADLINE:
        assert written[key] == pytest.approx(tiny[key], nan_ok=True), key
    assert set(MULTID_TARGETS) <= set(written["targets"])
    bench.main([*common, "--skip-multid"])
    written = json.loads(out.read_text())
    assert calls == [False] and written["multid"] == {}
    assert not set(MULTID_TARGETS) & set(written["targets"]) and "pic_ns_per_particle_step" in written["targets"]
