"""The README's performance table is rendered from bench.json (benchmarks/readme.py), not typed."""

import json
import os

import numpy as np
import pytest

from benchmarks import readme
from benchmarks.__main__ import evaluate, member_bytes, step_bytes

ROOT = readme.ROOT


def _bench():
    """A bench.json as make bench writes it, with made-up figures (distinct, to find them again)."""
    out = {
        "machine": {"cores": 2, "python": "3.11.7"},
        "versions": {"numba": "0.68.1"},
        "commit": "0123456789abcdef+changes",
        "date": "2026-12-14",
        "pic": [
            {"cells": 200, "ppc": 4, "pic_vs_numpy_speedup": 11.25},
            {"cells": 20000, "ppc": 32, "pic_vs_numpy_speedup": 23.5, "rounds": 11, "pic_ns_quartiles": [5.5, 6.25]},
        ],
        "variants": {
            "cells": 20000,
            "ppc": 32,
            "bandwidth_bytes_per_second": 4.2e10,
            "variants": {
                "pic": {"ns_per_particle_step": 5.75, "vs_pic": 1.0, "bytes": 56, "vs_bound": 4.31},
                "flip": {
                    "ns_per_particle_step": 7.125,
                    "vs_pic": 1.24,
                    "vs_pic_same_kernel": 1.24,
                    "bytes": 88,
                    "vs_bound": 3.4,
                },
                "entropy_quadratic": {
                    "ns_per_particle_step": 8.0,
                    "vs_pic": 1.39,
                    "vs_pic_same_kernel": 1.125,
                    "bytes": 96,
                    "vs_bound": 3.6,
                },
            },
        },
        "variants_few_ppc": {
            "cells": 160000,
            "ppc": 4,
            "variants": {
                "pic": {"ns_per_particle_step": 9.25, "vs_pic": 1.0},
                "flip": {"ns_per_particle_step": 11.5, "vs_pic": 1.25},
                "entropy_quadratic": {"ns_per_particle_step": 20.0, "vs_pic": 2.125},
            },
        },
        "max_member_vs_pic_few_ppc": 2.125,
        "pic_ns_per_particle_step": 5.75,
        "pic_vs_bandwidth_bound": 4.31,
        "pic_vs_numpy_speedup": 23.5,
        "pic_vs_numpy_speedup_min": 11.25,
        "max_variant_vs_pic": 1.24,
        "max_member_vs_pic": 1.39,
        "max_member_vs_pic_same_kernel": 1.125,
        "scaling_exponent_min": 0.97,
        "scaling_exponent_max": 1.04,
        "peak_memory_ratio": 1.15,
        "warm_start_seconds": 1.1,
        "cold_start_seconds": 9.5,
        "study": {"study_wall_seconds": 200.0, "study_solver_seconds": 150.0, "study_jobs": 81},
        "study_outside_solver_fraction": 0.625,
        "study_outside_core_seconds": 150.0,
        "study_outside_core_seconds_vs_run_o": 150.0 / 175.4,
        "core_utilisation": 0.91,
        "batch_fixed_seconds": 1.75,
        "figure_seconds": float("nan"),
        "planning": {
            "plan": [{"points": 4000}, {"points": 100000}],
            "dry_run_points": 100000,
            "first_solve": [
                {"points": 4000, "first_solve_seconds": 0.75},
                {"points": 100000, "first_solve_seconds": 0.8},
            ],
        },
        "plan_dry_run_seconds": 41.5,
        "plan_exponent": 1.02,
        "plan_first_solve_ratio": 1.0667,
    }
    out["targets"] = evaluate(out)  # the multi-D figures absent: as make bench --skip-multid writes them
    return out


def test_the_table_shows_every_figure_with_its_target_and_verdict():
    text = readme.render(_bench())
    assert "at commit 0123456 with uncommitted changes on 2026-12-14" in text
    assert "| PIC step, ns per particle-step (20000 cells, 32 ppc) | 5.75 | <= 6.0: met |" in text
    assert "middle half of its 11 rounds (spread over the cases' timing) | 5.5 to 6.25 |" in text
    assert "| share of core time outside the solvers | 0.625 | <= 0.15: **missed** |" in text
    assert (
        "| core time outside the solvers, wall x cores - solver time (s), against run o's 175.4 (5f70045; issue 22: "
        "halve it) | 150, 0.855 | <= 0.5: **missed** |" in text
    )
    assert "(200, 4): 11.2, (20000, 32): 23.5 | 11.2 | >= 10.0: met |" in text
    assert "| one figure, PNG and PDF (s, median) | not measured |" in text  # NaN: the study was skipped
    assert "| flip | 7.12 | 1.24 | 1.24 | 88 | 3.4 | 11.50 | 1.25 |" in text
    assert "| entropy_quadratic | 8.00 | 1.39 | 1.12 | 96 | 3.6 | 20.00 | 2.12 |" in text  # against pic_quadratic
    assert "the same particles at 4 a cell (160000 cells)" in text
    assert "| the same, the same particles at 4 a cell (the variants table's last columns) | 2.12 |  |" in text
    bench = _bench()
    del bench["variants"]["variants"]["flip"]["vs_pic_same_kernel"]  # a bench.json from before the column
    del bench["variants_few_ppc"]  # and from before the second case
    assert "| flip | 7.12 | 1.24 | not measured | 88 | 3.4 | not measured | not measured |" in readme.render(bench)
    assert "| slowest of the adiabat carrier and XPIC members / PIC | 1.39 | <= 1.3: **missed** |" in text
    assert "| the same, each against the paper's PIC with its own kernel | 1.12 |  |" in text
    assert "(min, max) | 0.97, 1.04 | in [0.9, 1.1]: met |" in text
    assert "| snakemake -n of a 100,000-point study (s) | 41.5 | < 60.0: met |" in text
    assert "| the plan's cost exponent in points (fit over 4,000, 100,000) | 1.02 | <= 1.1: met |" in text
    assert "4,000- and 100,000-point studies, and their ratio | 0.75 / 0.8, 1.07 | <= 1.2: met |" in text


def test_a_row_of_two_figures_is_met_only_when_both_are():
    bench = _bench()
    bench["scaling_exponent_max"] = 1.12
    bench["targets"]["scaling_exponent_max"] = {"value": 1.12, "target": "in [0.9, 1.1]", "met": False}
    assert "(min, max) | 0.97, 1.12 | in [0.9, 1.1]: **missed** |" in readme.render(bench)


def test_update_replaces_only_the_table_between_the_markers(tmp_path):
    path = tmp_path / "README.md"
    path.write_text(f"# title\n\nbefore\n\n{readme.START}\nold table\n{readme.END}\n\nafter\n")
    readme.update(path, _bench())
    text = path.read_text()
    assert text.startswith("# title\n\nbefore\n\n" + readme.START + "\n")
    assert text.endswith(readme.END + "\n\nafter\n")
    assert "old table" not in text and "5.75" in text
    readme.update(path, _bench())  # idempotent
    assert path.read_text() == text
    path.write_text("no markers\n")
    with pytest.raises(ValueError, match="no performance table markers"):
        readme.update(path, _bench())


def test_the_readme_table_is_the_generated_one():
    """README.md holds the markers and, between them, a table make bench wrote (its header line
    names the commit it measured), not one typed by hand."""
    text = (ROOT / "README.md").read_text()
    block = text.split(readme.START, 1)[1].split(readme.END, 1)[0]
    assert block.strip().startswith("Measured by `make bench` at commit"), block[:200]
    assert "| figure | measured | target |" in block


def test_the_bytes_a_step_must_move():
    """Position read and written, mass read, weights (cell and fraction) read and written: 56 bytes;
    a FLIP-like transfer or APIC adds the carried velocity and energy read and written (32), the
    quadratic kernel its second fraction (16); NGP runs the two-cell loops with one fraction
    (pictune.kernels.transfer.stage_two)."""
    assert step_bytes(0.0, False, 0, False) == step_bytes(0.0, False, 1, False) == 56
    assert step_bytes(1.0, False, 0, False) == step_bytes(0.0, False, 0, True) == 88
    assert step_bytes(0.0, False, 2, False) == 72
    # the entropy carrier: A read and written, the velocity written (a blend reads it too: FLIP's 32);
    # each of XPIC's extra sweeps reads the mass, the cell and the fraction (and the quadratic's second)
    assert member_bytes((0.0, False, 0, False), "entropy", 1) == 56 + 24
    assert member_bytes((0.5, False, 2, False), "entropy", 1) == 72 + 32
    assert member_bytes((0.0, False, 0, False), "total", 3) == 56 + 2 * 24
    assert member_bytes((0.0, False, 2, False), "total", 2) == 72 + 32


def test_the_layout_experiment_compares_two_layouts_of_the_same_step():
    """benchmarks/layout.py times one step in two layouts of the particle arrays; the comparison is
    fair only if both do the same arithmetic. They do it in the same order, so after 50 steps of a
    fiftieth of a cell at speeds up to about 1 (particles cross cells, so the weights change) every
    particle quantity and every grid sum must agree to the last bit."""
    from benchmarks import layout

    arrays, rows = layout.case(3 * layout.BLOCK + 17, seed=3)  # three blocks and a partial one
    h = arrays[-1]
    arrays = arrays[:-2] + (h / 50, h)
    rows = rows[:-2] + (h / 50, h)
    cells_before = arrays[5].copy()
    for _ in range(50):
        layout.step_arrays(*arrays)
        layout.step_rows(*rows)
    x, m, up, qp, frac, cell = arrays[:6]
    P = rows[0]
    assert (cell != cells_before).any(), "no particle changed cell: the test would not see the weights"
    for j, a in enumerate((x, m, up, qp, frac, cell.astype(np.float64))):
        assert np.array_equal(a, P[:, j]), layout.FIELDS[j]
    for a, b in zip(arrays[-5:-2], rows[-5:-2]):  # mass, momentum, energy on the grid
        assert np.array_equal(a, b)
        assert a.any()


def test_the_study_bench_names_a_bad_config_or_core_count(tmp_path, capsys):
    from benchmarks import study

    for argv, named in (
        (["--configfile", str(tmp_path / "missing.yaml")], "--configfile"),
        (["--cores", "0"], "--cores 0"),
    ):
        with pytest.raises(SystemExit) as exc:
            study.main(argv)
        assert exc.value.code == 2
        assert named in capsys.readouterr().err


def test_the_study_bench_writes_what_it_measured(tmp_path, monkeypatch, capsys):
    """The JSON holds the measured figures with the config and commit beside them (the study itself
    is stood in for: running one is make bench's job)."""
    from benchmarks import study

    figures = {
        "study_jobs": 7,
        "study_wall_seconds": 12.5,
        "study_solver_seconds": 20.0,
        "study_outside_solver_fraction": 0.2,
        "study_outside_core_seconds": 5.0,
        "core_utilisation": 0.9,
    }
    calls = []
    monkeypatch.setattr(study, "bench_study", lambda cores, config: calls.append((cores, config)) or figures)
    config = ROOT / "config" / "test.yaml"
    out = tmp_path / "s.json"
    study.main(["--configfile", str(config), "--cores", "1", "--out", str(out)])
    assert calls == [(1, config.resolve())]
    written = json.loads(out.read_text())
    assert written["config"] == str(config) and written["study_outside_solver_fraction"] == 0.2
    assert "0.200 of the cores' time (5.0 core-seconds)" in capsys.readouterr().out


def test_the_study_s_solver_time_counts_every_run_file_once(tmp_path):
    """Runs sit in job folders below results/{scene}/runs/ (a batch's, a bisection's), the store's
    cache holds each solved run once and the job folders hard-link it; a metrics table is not a
    run. The solver time is each run file's wall_seconds, once per file, at any depth."""
    import netCDF4

    from benchmarks.__main__ import solver_seconds

    def nc(path, **attrs):
        path.parent.mkdir(parents=True, exist_ok=True)
        with netCDF4.Dataset(path, "w") as ds:
            ds.setncatts(attrs)
        return path

    results = tmp_path / "results"
    a = nc(results / ".run-cache" / "a.nc", wall_seconds=1.5)
    b = nc(results / ".run-cache" / "b.nc", wall_seconds=0.25)
    c = nc(results / ".run-cache" / "c.nc", wall_seconds=2.0)
    for run, folder in ((a, "paper/runs/pic-h0.01-x"), (b, "paper/runs/boundary-pic-h0.01-ppc4-y"), (a, "sod/runs/z")):
        (results / folder).mkdir(parents=True, exist_ok=True)
        os.link(run, results / folder / run.name)
    os.link(c, results / "paper" / "reference.nc")
    nc(results / "paper" / "metrics.nc", scene="paper")
    assert solver_seconds(results) == (3.75, 3)
