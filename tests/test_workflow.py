"""The Snakemake workflow: DAGs of the shipped configs, an end-to-end run of config/test.yaml in a
temporary folder, and configs that must be refused before any job runs."""

import base64
import importlib
import os
import re
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pandas as pd
import pytest
import yaml
from helpers import planned_jobs

from pictune.study import jobserver
from pictune.study.configfile import load
from pictune.study.plan import plan
from pictune.study.schema import validate

ROOT = Path(__file__).resolve().parents[1]
SNAKEMAKE = Path(sys.executable).parent / "snakemake"
PNG = b"\x89PNG\r\n\x1a\n"


def snakemake(workdir, *args, config=None, env=None):
    cmd = [str(SNAKEMAKE), "-s", str(ROOT / "Snakefile"), "-d", str(workdir), "-c2", *args]
    if config:
        cmd += ["--configfile", str(config)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600, env={**os.environ, **(env or {})})


def _base():
    return yaml.safe_load((ROOT / "config" / "test.yaml").read_text())


def _bad(change):
    cfg = _base()
    change(cfg)
    return cfg


# The configs the workflow must refuse (the tests at the end of this file), each one change of
# config/test.yaml.
BAD = {
    "unknown key": lambda c: c["scenes"]["paper"].__setitem__("sweeep", {}),
    "negative h": lambda c: c["scenes"]["paper"]["sweep"].__setitem__("h", [0.01, -0.02]),
    "h not dividing the domain": lambda c: c["scenes"]["paper"]["sweep"].__setitem__("h", [0.03]),
    "unknown metric": lambda c: c["scenes"]["paper"].__setitem__("metrics", ["shock_radius", "vorticity"]),
    "shock metric without shock": lambda c: c["scenes"]["acoustic"].__setitem__("metrics", ["shock_radius"]),
    "slash in a scene name": lambda c: c["scenes"].__setitem__("pa/per", c["scenes"].pop("paper")),
}


@pytest.fixture(scope="module")
def dry_runs(tmp_path_factory):
    """The dry runs that read nothing but their config, each in a folder of its own: the shipped
    studies' and the refused configs'. A dry run is one Snakemake process on one core for a few
    seconds; they are started together when the first test asks, two at a time (the machine's two
    cores), and each test waits for its own and judges it. {name: (folder, finished process)}."""
    runs = {}
    for name in ("test.yaml", "config.yaml", "paper.yaml", "multid.yaml", "agreement.yaml"):
        runs[name] = (tmp_path_factory.mktemp("dry"), ("-n", "--quiet", "rules"), ROOT / "config" / name)
    # the default study (no --configfile), as given and with one key overridden
    runs["default"] = (tmp_path_factory.mktemp("dry"), ("-n", "--quiet", "rules"), None)
    runs["batch_seconds=60"] = (
        tmp_path_factory.mktemp("dry"),
        ("-n", "--quiet", "rules", "--config", "batch_seconds=60"),
        None,
    )
    for name, change in BAD.items():
        folder = tmp_path_factory.mktemp("bad")
        (folder / "bad.yaml").write_text(yaml.safe_dump(_bad(change)))
        runs[name] = (folder, ("-n",), folder / "bad.yaml")
    with ThreadPoolExecutor(max_workers=2) as pool:
        started = {
            name: pool.submit(snakemake, folder, *args, config=config) for name, (folder, args, config) in runs.items()
        }
        yield {name: (runs[name][0], started[name]) for name in runs}


def _dry(dry_runs, name):
    folder, started = dry_runs[name]
    return folder, started.result()


# The jobs of config/test.yaml, counted by hand from that file (batch_size 4; every point is
# expected to take well under a second, so batch_seconds never splits a batch there):
TEST_YAML_JOBS = {
    # paper, stiff, extremes, paper_rz, paper_rz_1d; acoustic and sedov are judged by their exact solutions
    "reference": 5,
    # paper: one per variant (pic, blend; 4 points each); acoustic: one per variant (3 points);
    # stiff, sedov, extremes, paper_rz, paper_rz_1d: PIC only, one each (2 points)
    "sweep_batch": 9,
    "metrics": 7,  # one per scene
    **{f"figures_{s}": 1 for s in ("paper", "acoustic", "stiff", "sedov", "extremes", "paper_rz", "paper_rz_1d")},
    "carry_over": 1,  # paper_rz from paper_rz_1d
    # paper: (variant, h, ppc) = (pic or blend, 0.02 or 0.01, 4), a job per variant (its two
    # bisections are expected to take well under batch_seconds)
    "boundary_batch": 2,
    "boundary": 1,
    "claim": 1,
    "tuning": 1,
    "summary": 1,
    "fig1": 1,
    "fig2": 1,
    "headline": 1,  # the report's front page, for the whole study
    "all": 1,
}


def test_dry_run_of_the_test_study_plans_the_jobs_counted_by_hand(dry_runs):
    _, out = _dry(dry_runs, "test.yaml")
    assert out.returncode == 0, out.stderr[-2000:]
    assert planned_jobs(out) == TEST_YAML_JOBS


def _header_counts(path) -> tuple[int, int]:
    """(PIC runs, jobs in all) that the comment at the top of a shipped config claims."""
    head = "\n".join(line[2:] for line in path.read_text().splitlines() if line.startswith("#"))
    head = " ".join(head.split())
    runs, jobs = re.search(r"(\d+) PIC (?:sweep )?runs", head), re.search(r"(\d+) jobs in all", head)
    assert runs and jobs, f"{path.name}'s header gives no 'N PIC runs' or 'N jobs in all'"
    return int(runs.group(1)), int(jobs.group(1))


@pytest.mark.parametrize("name", ["config.yaml", "paper.yaml", "multid.yaml", "agreement.yaml"])
def test_dry_run_builds_the_dag_with_every_point_in_a_batch(dry_runs, name):
    """The shipped studies plan; every point of their sweeps (counted by arithmetic on the YAML
    file itself: per scene, variant and h, the tau or sigma values times the ppc values) is in
    exactly one batch, and the DAG has one sweep_batch job per batch of the plan. The runs and
    jobs that the config's own header claims are those."""
    _, out = _dry(dry_runs, name)
    assert out.returncode == 0, out.stderr[-2000:]
    cfg = load(ROOT / "config" / name)
    points = 0
    for sc in cfg["scenes"].values():
        if sc.get("enabled", True):
            sweep = sc["sweep"]
            per_h = len(set(sweep.get("tau") or sweep["sigma"])) * len(set(sweep["ppc"]))
            variants = len(sweep.get("variants") or {"pic", *cfg.get("variants", {})})
            points += variants * len(set(sweep["h"])) * per_h
    validate(cfg, root=ROOT)
    plans = plan(cfg, root=ROOT)
    ids = [(sp.name, p.id) for sp in plans.values() for batch in sp.batches.values() for p in batch]
    assert len(ids) == len(set(ids)) == points
    assert planned_jobs(out)["sweep_batch"] == sum(len(sp.batches) for sp in plans.values())
    assert _header_counts(ROOT / "config" / name) == (points, sum(planned_jobs(out).values()))


def test_config_overrides_apply_on_top_of_the_default_study(dry_runs):
    """`snakemake --config batch_seconds=60` (no --configfile) plans the default study with longer
    batches: the keys given apply on top of config/config.yaml, not instead of it."""
    default = planned_jobs(_dry(dry_runs, "default")[1])
    _, out = _dry(dry_runs, "batch_seconds=60")
    assert out.returncode == 0, out.stderr[-2000:]
    longer = planned_jobs(out)
    cfg = load(ROOT / "config" / "config.yaml")
    cfg["batch_seconds"] = 60
    validate(cfg, root=ROOT)
    assert longer["sweep_batch"] == sum(len(sp.batches) for sp in plan(cfg, root=ROOT).values())
    assert longer["sweep_batch"] < default["sweep_batch"]
    assert {k: v for k, v in longer.items() if k not in ("sweep_batch", "total")} == {
        k: v for k, v in default.items() if k not in ("sweep_batch", "total")
    }


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """config/test.yaml run end to end in a fresh folder, every job in a process of its own (no job
    server, pictune.study.jobserver): Snakemake's benchmark files then hold each job's own memory,
    which test_every_job_asks_for_resources_that_cover_what_it_used checks."""
    work = tmp_path_factory.mktemp("study")
    shutil.copy(ROOT / "config" / "test.yaml", work / "test.yaml")
    first = snakemake(work, config=work / "test.yaml", env={jobserver.ENV: "0"})
    assert first.returncode == 0, first.stderr[-3000:]
    return work


def test_metrics_table(study):
    df = pd.read_csv(study / "results" / "paper" / "metrics.csv")
    for col in (
        "scene",
        "variant",
        "method",
        "h",
        "tau",
        "sigma",
        "ppc",
        "status",
        "failure_time",
        "wall_seconds",
        "shock_radius",
        "shock_radius_err",
        "front_speed_err",
        "cavity_radius_err",
        "central_density_err",
        "central_temperature_err",
        "central_entropy_err",
        "l1_density",
        "l1_velocity",
        "l1_pressure",
        "velocity_noise",
        "density_noise",
        "noisy",
        "mass_err",
        "energy_err",
    ):
        assert col in df, col
    assert len(df) == 8  # every planned run has its row, failed ones included: 2 variants x 2 h x 2 sigma
    ok = df[df["status"] == "ok"]
    assert len(ok) >= 1 and (df["status"] != "ok").any()  # the sweep crosses the boundary
    err_cols = [c for c in df if c.endswith("_err") or c.startswith("l1_")]
    assert ok[err_cols].notna().all().all() and (ok[err_cols].abs() < float("inf")).all().all()
    assert (ok["wall_seconds"] > 0).all()
    assert df.loc[df["status"] != "ok", "failure_time"].notna().all()
    # metric_options.also_at [0.1, 0.2]: the agreement quantities and the noise at those times too,
    # other values than at the end (the cavity has grown)
    quantities = ("shock_radius_err", "front_speed_err", "cavity_radius_err", "central_density_err",
                  "central_temperature_err", "central_entropy_err", "noisy")  # fmt: skip
    early = [f"{c}_at_t{t}" for t in ("0p1", "0p2") for c in quantities]
    assert set(early) <= set(df.columns)
    assert ok["central_density_err_at_t0p2"].notna().all()
    assert (ok["central_density_err_at_t0p2"] != ok["central_density_err"]).all()
    # the bisection's run at tau_max is measured as a sweep run is, at those times too
    b = pd.read_csv(study / "results" / "paper" / "boundary.csv").dropna(subset=["tau_max"])
    assert len(b) and set(early) <= set(b.columns) and b["central_density_err_at_t0p2"].notna().all()


@pytest.mark.parametrize("scene, axis", [("paper", "sigma"), ("sedov", "tau")])
def test_the_metrics_cube_holds_the_table(study, scene, axis):
    """results/{scene}/metrics.nc: dims (variant, h, step axis, ppc), every table value in its cell,
    units and long names on every variable, the verdict as a variable, provenance as attributes."""
    import numpy as np

    from pictune.study.cube import open_cube

    df = pd.read_csv(study / "results" / scene / "metrics.csv")
    with open_cube(study / "results" / scene / "metrics.nc") as ds:
        assert list(ds["status"].dims) == ["variant", "h", axis, "ppc"]
        # string variables (status, reasons, names) have no units under CF (pictune.cf)
        assert all(
            ("units" in ds[v].attrs or ds[v].dtype.kind in "OUS") and ds[v].attrs["long_name"]
            for v in [*ds.data_vars, *ds.coords]
        )
        assert ds.attrs["scene"] == scene and ds.attrs["git_commit"] and ds.attrs["code_hash"]
        assert int((ds["status"] != "").sum()) == len(df)  # every run in one cell, no cell twice
        for _, row in df.iterrows():
            cell = ds.sel(variant=row["variant"], h=row["h"], ppc=row["ppc"], **{axis: row[axis]})
            assert cell["status"].item() == row["status"]
            for col in ("wall_seconds", "energy_err", "shock_radius_err"):
                assert np.array_equal(cell[col].item(), row[col], equal_nan=True), (col, row["run_file"])
        if scene == "paper":
            assert set(ds["noisy"].values[np.isfinite(ds["noisy"].values)]) <= {0.0, 1.0}
            assert ds["central_entropy_err_at_t0p1"].attrs["long_name"].endswith("measured on the run up to t = 0.1")
            assert list(ds["transfer"].values) == ["pic", "blend"]  # the variants' options, along variant
            assert list(ds["flip_fraction"].values) == [0.0, 0.5]  # the alpha in use
            ds["shock_radius_err"].sel(variant="pic", ppc=4).plot()  # the documented one-liner works


def test_every_map_is_a_nonempty_image(study):
    for scene in ("paper", "acoustic"):
        figs = list((study / "reports" / scene).glob("*.png"))
        assert len(figs) >= 4
        for f in figs:
            assert f.read_bytes()[:8] == PNG and f.stat().st_size > 5000, f
            assert f.with_suffix(".pdf").read_bytes()[:4] == b"%PDF"


def test_a_scene_without_shock_has_no_shock_columns_or_maps(study):
    df = pd.read_csv(study / "results" / "acoustic" / "metrics.csv")
    assert not [c for c in df if "shock" in c]
    assert not list((study / "reports" / "acoustic").glob("*shock*"))
    assert not (study / "results" / "acoustic" / "reference.nc").exists()  # the exact solution serves


def test_the_rz_scene_has_its_picture_and_its_carry_over_table(study):
    """paper_rz (10 x 10 cells) ran on the (r, z) grid; its carry-over table has a row for its one
    (variant, h, ppc) and one over the sweep, both from the two scenes' metrics tables."""
    rz = pd.read_csv(study / "results" / "paper_rz" / "metrics.csv")
    assert len(rz) == 2 and set(rz["grid"]) == {"rz"} and (rz["particles"] == 400).all()
    one = pd.read_csv(study / "results" / "paper_rz_1d" / "metrics.csv")
    assert len(one) == 2 and (one["particles"] == 40).all()
    table = pd.read_csv(study / "results" / "paper_rz" / "carry_over.csv")
    assert list(table["kind"]) == ["pair", "overall"] and set(table["sigma_1d"].dropna()) <= {0.1, 0.2}
    assert (study / "reports" / "paper_rz" / "carry_over.md").read_text().startswith("# Scene paper_rz")
    picture = study / "reports" / "paper_rz" / "multid_pic.png"
    assert picture.read_bytes()[:8] == PNG and picture.stat().st_size > 5000
    assert "Carry-over from paper_rz_1d" in (study / "reports" / "headline.rst").read_text()


def test_a_scene_judged_by_its_exact_solution_has_no_reference_rule(study):
    """Asking for the reference run of a scene without one (acoustic and sedov are judged against
    their exact solutions) is a missing rule, not a job that fails asking for a Lagrangian mesh."""
    for scene in ("acoustic", "sedov"):
        out = snakemake(study, "-n", f"results/{scene}/reference.nc", config=study / "test.yaml")
        assert out.returncode != 0 and "MissingRuleException" in out.stdout + out.stderr, out.stdout[-2000:]
    assert snakemake(study, "-n", "results/paper/reference.nc", config=study / "test.yaml").returncode == 0


def test_second_run_executes_nothing(study):
    again = snakemake(study, "-n", config=study / "test.yaml")
    assert again.returncode == 0
    assert "Nothing to be done" in again.stdout + again.stderr


def test_changing_one_sweep_value_reruns_only_its_batch(study, tmp_path):
    cfg = yaml.safe_load((study / "test.yaml").read_text())
    # 0.01 -> 0.005: the one batch of each variant (both h, 4 points) changes; acoustic's do not
    cfg["scenes"]["paper"]["sweep"]["h"] = [0.02, 0.005]
    changed = tmp_path / "changed.yaml"
    changed.write_text(yaml.safe_dump(cfg))
    out = snakemake(study, "-n", "--quiet", "rules", config=changed)
    assert out.returncode == 0, out.stderr[-2000:]
    jobs = {
        line.split()[0]: int(line.split()[1])
        for line in out.stdout.splitlines()
        if len(line.split()) == 2 and line.split()[1].isdigit()
    }
    assert jobs["sweep_batch"] == 2 and "reference" not in jobs  # the batch of pic and of blend
    assert "acoustic" not in out.stdout


def test_report_renders(study, monkeypatch):
    out = snakemake(study, "--report", str(study / "reports" / "report.html"), config=study / "test.yaml")
    assert out.returncode == 0, out.stderr[-2000:]
    html = (study / "reports" / "report.html").read_text()
    assert "stability map" in html and "metrics table" in html
    # it opens on the answer: the front page, read from the tables, with each scene's headline
    front = (study / "reports" / "headline.rst").read_text()
    df = pd.read_csv(study / "results" / "paper" / "metrics.csv")
    ok = int((df["status"] == "ok").sum())
    assert f"**paper** (`paper`_): {len(df)} PIC runs: {ok} ok" in front
    tuned = pd.read_csv(study / "results" / "paper" / "tuning.csv")
    best = tuned[tuned["kind"] == "best_for_ppc"]["combined_error"].min()
    assert f"Tuned (combined error {best:.2g})" in front
    # the paper's claim as a test, at the three times of the scene (metric_options.also_at)
    assert "Agreement in detail (each quantity within 1%, not noisy at t = 0.1, 0.2, 0.35): " in front
    assert all(f"**{scene}**" in front for scene in ("acoustic", "stiff", "sedov", "extremes"))
    assert "PIC discretisation tuned against a Lagrangian reference" in html  # the description is in the report
    # above the text, the tuned scene's picture, embedded in the report (the PNG's bytes, base64)
    assert front.index(".. embeddedfigure:: reports/paper/answer.png") < front.index("**paper**")
    png = (study / "reports" / "paper" / "answer.png").read_bytes()
    assert base64.b64encode(png).decode()[:4000] in html
    # no run of the tiny sweep agrees in detail, so it shows the tuned run of tuning.csv (found by
    # another path: analysis.tuning's per-ppc minima)
    row = tuned.loc[tuned[tuned["kind"] == "best_for_ppc"]["combined_error"].idxmin()]
    assert "no run agrees in detail; the smallest combined error" in front
    assert f"{row['variant']} at h={row['h']:g} tau={row['tau']:.3g} ppc={int(row['ppc'])}" in front
    # valid reStructuredText: no warning (Snakemake adds the scenes' link targets, and defines the
    # embeddedfigure directive, which reads the picture from the study folder)
    from docutils.core import publish_parts

    importlib.import_module("snakemake.report")  # registers embeddedfigure with docutils

    scenes = yaml.safe_load((study / "test.yaml").read_text())["scenes"]
    targets = "".join(f"\n.. _{scene}: #\n" for scene in scenes)
    monkeypatch.chdir(study)
    publish_parts(front + targets, writer="html", settings_overrides={"halt_level": 2, "report_level": 5})


def _refused(dry_runs, name, *needles):
    folder, out = _dry(dry_runs, name)
    assert out.returncode != 0
    msg = out.stdout + out.stderr
    for needle in needles:
        assert needle in msg, msg[-1500:]
    assert not (folder / "results").exists()


def test_unknown_key_is_refused(dry_runs):
    _refused(dry_runs, "unknown key", "sweeep")


def test_negative_h_is_refused(dry_runs):
    _refused(dry_runs, "negative h", "-0.02", "h")


def test_h_that_does_not_divide_the_domain_is_refused(dry_runs):
    _refused(dry_runs, "h not dividing the domain", "scenes.paper.sweep.h", "0.03")


def test_unknown_metric_is_refused(dry_runs):
    _refused(dry_runs, "unknown metric", "vorticity")


def test_shock_metric_on_the_acoustic_pulse_is_refused(dry_runs):
    _refused(dry_runs, "shock metric without shock", "scenes.acoustic.metrics", "shock_radius")


def test_scene_name_with_a_slash_is_refused(dry_runs):
    _refused(dry_runs, "slash in a scene name", "pa/per")


def test_every_job_asks_for_resources_that_cover_what_it_used(study):
    """Each job's mem_mb, runtime and cpus_per_task come from the plan (pictune.study.resources);
    in the test study every job's measured wall time and peak memory (Snakemake's benchmark files)
    are below what it asks for (memory: the script's peak; on a cluster Snakemake's own process
    comes on top, which BASE_MB allows for). The test study's jobs are small, so their requests are
    mostly the floors (60 s a job, the base memory): this checks coverage, not the cost model's
    figures, which the next test checks by hand on jobs large enough to show them."""
    from pictune.study import resources
    from pictune.study.plan import plan
    from pictune.study.schema import validate

    plans = plan(validate(load(study / "test.yaml"), root=ROOT), root=study)
    checked = 0
    for name, p in plans.items():
        bench = study / "results" / name / "benchmarks"
        asked = {f"batch-{b}.tsv": resources.batch(p, b) for b in p.batches}
        if p.boundary:
            asked.update({f"boundary-{b}.tsv": resources.boundary_batch(p, b) for b in p.boundary_batches})
        if p.has_reference_run:
            asked["reference.tsv"] = resources.reference(p)
        asked["metrics.tsv"] = resources.table(p)
        asked["figures.tsv"] = resources.table(p, figures=True)
        for f, res in asked.items():
            row = pd.read_csv(bench / f, sep="\t").iloc[0]
            assert row["s"] < 60 * res["runtime"] and row["max_rss"] < res["mem_mb"], (name, f, dict(row), res)
            assert res["cpus_per_task"] == 1
            checked += 1
    assert checked >= 20


def test_the_requests_of_large_jobs_are_the_cost_model_s_worked_by_hand():
    """Each job's request, worked out by hand from the cost model's stated figures
    (pictune.study.resources: 100 ns a particle-step or zone-step, 50 us a step, 0.5 s a run, 60 s a job, a
    margin of 2, 144 bytes a particle and 64 a cell and snapshot, a base of 512 MB for solver jobs
    and figures and 320 MB for tables; 0.05 s of tables or 0.2 s of figures and 0.05 MB a row), on
    jobs large enough that the one-minute and base floors do not decide the result: a tenfold
    error in any of the per-particle, per-zone or per-row figures changes every number below (by
    hand, e.g. the batch: 100 ns -> 10 ns gives 3 minutes, -> 1 us 33 minutes; and the batch of
    many steps: 50 us a step -> 5 us gives 3 minutes, -> 500 us 12 minutes). The test study's
    jobs (test above) are too small for that: their requests are the floors."""
    from pictune.study import resources

    many = {"h": [0.02, 0.01, 0.005, 0.004, 0.0025], "sigma": [0.01 * (i + 1) for i in range(20)],
            "ppc": list(range(1, 21))}  # fmt: skip
    cfg = {
        "batch_seconds": 1e6,
        "scenes": {
            "big": {
                "problem": "paper",
                "reference": {"method": "lagrangian", "cells": 20000},
                "metrics": ["shock_radius"],
                "snapshots": [0.0, 0.35],
                "sweep": {"variants": ["pic"], "h": [0.000625], "sigma": [0.02], "ppc": [32]},
            },
            "many": {"problem": "paper", "metrics": ["shock_radius"], "sweep": {"variants": ["pic"], **many}},
            "steps": {
                "problem": "paper",
                "reference": {"method": "lagrangian", "cells": 20000},
                "metrics": ["shock_radius"],
                "snapshots": [0.0, 0.35],
                "sweep": {"variants": ["pic"], "h": [0.1], "sigma": [1e-5], "ppc": [1]},
            },  # fmt: skip
        },
    }
    plans = plan(validate(cfg, root=ROOT), root=ROOT)
    big = plans["big"]
    (batch,) = big.batches
    # The sweep batch: one point, 1600 cells of 32 particles (51200), tau = sigma h / c0 = 0.02 x
    # 0.000625 / (5/3) = 7.5e-6, ceil(0.35 / 7.5e-6) = 46667 steps: 2.3894e9 particle-steps, 238.94 s,
    # and 46667 steps at 50 us, 2.33 s (241.27 s, below max_wall_seconds, 900), + 0.5 s a run + 60 s
    # a job = 301.77 s, x 2 = 603.5 s: 11 minutes.
    # Memory: 51200 x 144 B = 7.3728 MB and 1600 x 2 snapshots x 64 B = 0.2048 MB, x 2 = 15.16 MB
    # above 512: 528 MB.
    assert resources.batch(big, batch) == {"runtime": 11, "mem_mb": 528, "cpus_per_task": 1}
    # The batch of many steps: 10 cells of 1 particle, tau = 1e-5 x 0.1 / (5/3) = 6e-7, ceil(0.35 /
    # 6e-7) = 583334 steps: 5.83e6 particle-steps, 0.58 s, and 583334 steps at 50 us, 29.17 s, + 0.5 s
    # + 60 s = 90.25 s, x 2 = 180.5 s: 4 minutes.
    (batch,) = plans["steps"].batches
    assert resources.batch(plans["steps"], batch)["runtime"] == 4
    # The reference: 20000 zones, steps 2 x t_end x max(c + |v|) x zones / (cfl x length) = 2 x 0.35
    # x 5.2705 x 20000 / 0.4 = 184466 (max(c + |v|) = c0 sqrt(1 + A) = (5/3) sqrt(10) at the hot
    # centre): 3.689e9 zone-steps, 368.9 s, + 60 s = 428.9 s, x 2 = 857.9 s: 15 minutes. Memory: 20000
    # zones x 2 snapshots x 64 B x 2 (the copy), x 2 = 10.24 MB above 512: 523 MB.
    assert resources.reference(big) == {"runtime": 15, "mem_mb": 523, "cpus_per_task": 1}
    # The tables and figures of 5 x 20 x 20 = 2000 rows: 60 + 0.05 x 2000 = 160 s, x 2 = 320 s: 6
    # minutes, 320 + 100 MB; figures 60 + 0.2 x 2000 = 460 s, x 2 = 920 s: 16 minutes, 512 + 100 MB.
    rows = plans["many"]
    assert len(rows.points) == 2000
    assert resources.table(rows) == {"runtime": 6, "mem_mb": 420, "cpus_per_task": 1}
    assert resources.table(rows, figures=True) == {"runtime": 16, "mem_mb": 612, "cpus_per_task": 1}


def test_the_schema_says_which_keys_have_a_default():
    """The schema's description (workflow/schemas/config.schema.yaml) claims: a required key has no
    default (it could never apply); every other key has one, but for the solver options of a
    variant and of a sweep's `pic:` (the solver's own), a scene's reference, metrics and
    carry_over, and metric_options.front_level (absent is 'own'; not filled in, so that a scene
    without it keeps its fingerprint). Checked on the completed schema, every object of it walked."""
    from pictune.study.schema import complete, load_schema
    from pictune.study.variants import VARIANT_OPTIONS

    with_default, without = [], []

    def walk(node, path):
        if not isinstance(node, dict):
            return
        required = set(node.get("required", []))
        for key, sub in node.get("properties", {}).items():
            where = f"{path}.{key}" if path else key
            if isinstance(sub, dict):
                (with_default if "default" in sub else without).append((where, key in required))
            walk(sub, where)
        if isinstance(node.get("additionalProperties"), dict):
            walk(node["additionalProperties"], f"{path}.*")
        for name, sub in node.get("$defs", {}).items():
            walk(sub, f"#{name}")

    walk(complete(load_schema(ROOT)), "")
    assert [w for w, req in with_default if req] == []
    options = {f"{where}.{k}" for where in ("variants.*", "#scene.sweep.pic") for k in VARIANT_OPTIONS}
    named = {"#scene.reference", "#scene.metrics", "#scene.carry_over", "#metric_options.front_level"}
    assert {w for w, req in without if not req} == options | named
