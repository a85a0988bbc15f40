"""Study integrity: rerun triggers that cannot miss an edit, exact run ids, the run store, the
problem registry, and table-only code that does not load the solvers."""

import json
import os
import re
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
import yaml
from helpers import planned_jobs
from hypothesis import given, settings
from hypothesis import strategies as st

from pictune import provenance
from pictune.problems import METRICS, PROBLEMS
from pictune.results import read
from pictune.scenes import SCENES, get_scene
from pictune.study import jobs
from pictune.study.errors import ConfigError
from pictune.study.ids import exact_id
from pictune.study.model import Point
from pictune.study.plan import plan
from pictune.study.schema import load_schema, validate
from pictune.study.store import RunStore, damaged, manifest_frame, stamp
from pictune.study.tables import write_csv

ROOT = Path(__file__).resolve().parents[1]
SNAKEMAKE = Path(sys.executable).parent / "snakemake"
WILDCARD = re.compile(r"^[A-Za-z0-9_.\-]+$")  # the workflow's constraint on batch ids (sweep and bisection jobs)

# A study with every rule (reference, batch, metrics, maps, bisection, boundary, claim, tuning,
# summary, Fig. 1, Fig. 2) in a few seconds: one coarse point, a short run.
TINY = {
    "batch_size": 4,
    "scenes": {
        "tiny": {
            "problem": "paper",
            "reference": {"method": "lagrangian", "cells": 100},
            "metrics": ["shock_radius", "front_speed", "cavity", "profiles"],
            "snapshot_dt": 0.05,
            "boundary": {"enabled": True, "tolerance": 0.3},
            "tuning": {"enabled": True, "budgets": [0.5]},
            "paper_figures": True,
            "sweep": {"h": [0.05], "sigma": [0.3], "ppc": [2]},
        }
    },
}
SOLVER_RULES = {"reference", "sweep_batch", "boundary_batch"}
ALL_RULES = SOLVER_RULES | {"metrics", "figures_tiny", "boundary", "claim", "tuning", "summary", "fig1", "fig2"}

# Which rules an edit of each module must rerun (at least), and which it must leave alone, read off
# what each job does (not computed from the import graph, which is what is being tested): the
# solvers feed the three solver jobs; the detectors and the evaluation feed the jobs that score
# runs; the tables, the plan and the package root feed every job.
EDITS = {
    "pic.py": (SOLVER_RULES, set()),
    "lagrangian.py": (SOLVER_RULES, set()),
    "kernels/pic.py": (SOLVER_RULES, set()),
    "kernels/transfer.py": (SOLVER_RULES, set()),
    "kernels/weights.py": (SOLVER_RULES, set()),
    "metrics.py": ({"sweep_batch", "boundary_batch"}, set()),
    "problems.py": ({"sweep_batch", "boundary_batch"}, set()),
    "stability.py": ({"boundary_batch"}, {"reference", "sweep_batch"}),
    "study/evaluate.py": ({"sweep_batch", "boundary_batch"}, set()),
    "study/store.py": (SOLVER_RULES, set()),
    "study/sweep.py": ({"reference", "sweep_batch"}, set()),
    "study/boundary.py": ({"boundary_batch", "boundary"}, {"reference", "sweep_batch"}),
    "study/tables.py": ({"sweep_batch", "metrics", "boundary_batch", "boundary", "tuning", "claim", "summary"}, set()),
    "study/analysis.py": ({"tuning", "claim", "summary"}, {"reference", "sweep_batch", "boundary_batch"}),
    "study/figures.py": ({"figures_tiny", "claim", "fig1", "fig2"}, {"reference", "sweep_batch", "boundary_batch"}),
    "study/paper_figures.py": ({"claim", "fig1", "fig2"}, {"reference", "sweep_batch", "boundary_batch", "metrics"}),
    "study/plan.py": (ALL_RULES, set()),
    "study/jobs.py": (ALL_RULES, set()),
    # The guard and the schema run before Snakemake plans; no job executes them.
    "study/guard.py": (set(), ALL_RULES),
    "study/schema.py": (set(), ALL_RULES),
}


def _env(project):
    env = dict(os.environ, PYTHONPATH=str(project / "src"))
    env.setdefault("NUMBA_CACHE_DIR", str(ROOT / ".numba_cache"))
    if (project / NUMBA_CACHE).is_dir():  # the copy's own cache (_seed_numba_cache)
        env["NUMBA_CACHE_DIR"] = str(project / NUMBA_CACHE)
    return env


NUMBA_CACHE = "numba-cache"  # the copy's numba cache, a folder of the copied project


def _seed_numba_cache(proj):
    """Give the copy its own numba cache holding what this checkout's kernels have compiled so far.
    numba files a kernel's cache entries under a name made from its source folder's path and checks
    each entry against a hash of the source file's contents (numba 0.68, numba.core.caching); the
    copy's kernels are the same files at another path, so this checkout's entries, copied under the
    copy's folder name, serve the copy unchanged, and its first solver jobs load the kernels instead
    of compiling them afresh. Measured in a fresh clone: the fixture took 226 s at a load of 4 to 5
    with the copy compiling, 107 s at a load of 5 to 5.6 with this cache (no entry written to it:
    nothing compiled). A kernel whose entry is missing or stale compiles as before."""
    from numba.core.caching import _CacheLocator

    from pictune.kernels import cache_folder

    def subpath(kernels):
        return _CacheLocator.get_suitable_cache_subpath(str(kernels / "__init__.py"))

    kernels, copied = ROOT / "src" / "pictune" / "kernels", proj / "src" / "pictune" / "kernels"
    shared = Path(cache_folder(copied, os.environ.get("NUMBA_CACHE_DIR"))) / subpath(kernels)
    own = Path(cache_folder(copied, str(proj / NUMBA_CACHE))) / subpath(copied)
    own.parent.mkdir(parents=True)
    if shared.is_dir():
        shutil.copytree(shared, own)


def _snakemake(project, *args, timeout=600):
    cmd = [
        str(SNAKEMAKE),
        "-s",
        str(project / "Snakefile"),
        "-d",
        str(project / "work"),
        "-c2",
        "--configfile",
        str(project / "tiny.yaml"),
        *args,
    ]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=_env(project))


def _assert_it_runs_its_own_package(proj):
    where = subprocess.run(
        [sys.executable, "-c", "import pictune; print(pictune.__file__)"],
        capture_output=True,
        text=True,
        env=_env(proj),
    )
    assert where.stdout.strip().startswith(str(proj)), where  # the copy is what runs


@pytest.fixture(scope="module")
def project(tmp_path_factory):
    """A copy of the project whose package the workflow imports (PYTHONPATH), with the tiny study
    run to completion in it."""
    proj = tmp_path_factory.mktemp("project")
    for name in ("src", "workflow", "config"):
        shutil.copytree(ROOT / name, proj / name, ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
    shutil.copy(ROOT / "Snakefile", proj / "Snakefile")
    (proj / "work").mkdir()
    (proj / "tiny.yaml").write_text(yaml.safe_dump(TINY))
    _assert_it_runs_its_own_package(proj)
    _seed_numba_cache(proj)
    # A kernel this checkout has not compiled yet compiles in the copy's first solver jobs (minutes
    # on a loaded machine): a longer timeout than the dry runs'.
    out = _snakemake(proj, timeout=1800)
    assert out.returncode == 0, out.stderr[-3000:]
    assert "Nothing to be done" in _snakemake(proj, "-n").stdout
    return proj


def _code_edit(text):
    return text + "\n_EDITED_BY_TEST = 1  # a code change, however small\n"


def _prose_edit(text):
    return text.replace('"""', '"""Reworded. ', 1).replace("\n", "\n# a new comment\n", 3)


# The edits the two tests below judge: (name, module, edit).
EDITED = [*((module, module, _code_edit) for module in EDITS), ("prose", "study/analysis.py", _prose_edit)]


def _dry_run_after_edit(project, module, edit):
    """`snakemake -n --quiet rules` of the finished study with one module of the project's package
    edited; the module is restored afterwards."""
    path = project / "src" / "pictune" / module
    original = path.read_text()
    try:
        path.write_text(edit(original))
        return _snakemake(project, "-n", "--quiet", "rules")
    finally:
        path.write_text(original)


@pytest.fixture(scope="module")
def edited(project, tmp_path_factory):
    """The dry run after each edit of EDITED, one edit at a time in each of two copies of the
    finished project (the fixture's and a copy of it, each importing its own package), the two
    copies side by side (a dry run is one process on one core for a few seconds; the machine has
    two): {name: finished process}. Every edit is undone before this returns."""
    twin = tmp_path_factory.mktemp("twin") / "project"
    shutil.copytree(project, twin, ignore=shutil.ignore_patterns(NUMBA_CACHE))
    _assert_it_runs_its_own_package(twin)
    assert "Nothing to be done" in _snakemake(twin, "-n").stdout  # the copy is the finished study

    def dry_runs(proj, edits):
        return {name: _dry_run_after_edit(proj, module, edit) for name, module, edit in edits}

    with ThreadPoolExecutor(max_workers=2) as pool:
        halves = pool.submit(dry_runs, project, EDITED[0::2]), pool.submit(dry_runs, twin, EDITED[1::2])
        return {**halves[0].result(), **halves[1].result()}


@pytest.mark.parametrize("module", list(EDITS))
def test_an_edit_of_any_module_reruns_the_jobs_that_use_it(edited, module):
    must, must_not = EDITS[module]
    out = edited[module]
    assert out.returncode == 0, out.stderr[-2000:]
    planned = set(planned_jobs(out)) - {"all"}
    assert must <= planned, f"editing {module} left {sorted(must - planned)} stale"
    assert not (must_not & planned), f"editing {module} reran {sorted(must_not & planned)}, which never execute it"


def test_an_edit_of_comments_and_docstrings_reruns_nothing(edited):
    """The hashes cover code, not prose: rewording a docstring or a comment leaves results current."""
    out = edited["prose"]
    assert out.returncode == 0 and "Nothing to be done" in out.stdout + out.stderr, out.stdout[-1500:]


_CACHED = ("_tree", "_module_imports", "_module_digest", "_is_module", "closure", "source_hash", "entry_hash")


@pytest.fixture
def kept_hashes(tmp_path, monkeypatch):
    """provenance on a copy of the package with a cache file of its own, as a fresh process sees it;
    afterwards the real package and empty in-process caches again. Returns (the copy, reset), where
    reset() forgets what this process computed (a new process: only the cache file remains)."""
    copy = tmp_path / "pictune"
    shutil.copytree(provenance.ROOT, copy, ignore=shutil.ignore_patterns("__pycache__"))

    def reset():
        monkeypatch.setattr(provenance, "_kept", None)
        monkeypatch.setattr(provenance, "_dirty", False)
        for name in _CACHED:
            getattr(provenance, name).cache_clear()

    monkeypatch.setattr(provenance, "ROOT", copy)
    monkeypatch.setattr(provenance, "CACHE_FILE", tmp_path / "kept.json")
    reset()
    yield copy, reset
    monkeypatch.undo()
    for name in _CACHED:
        getattr(provenance, name).cache_clear()


def test_the_kept_hashes_equal_a_fresh_parse_and_follow_every_edit(kept_hashes, monkeypatch):
    """The digests and imports that provenance keeps across processes (keyed by each file's bytes)
    give the hash a parse from scratch gives; an edit that keeps the file's size and modification
    time is parsed again all the same; a damaged cache file is parsed around, and one that cannot be
    written is not kept."""
    copy, reset = kept_hashes
    fresh = provenance.solver_hash()
    provenance._save()
    assert provenance.CACHE_FILE.exists()
    reset()
    parse = provenance.normalised_source
    monkeypatch.setattr(provenance, "normalised_source", lambda path: pytest.fail(f"{path} parsed again"))
    assert provenance.solver_hash() == fresh  # served from the file, nothing parsed
    monkeypatch.setattr(provenance, "normalised_source", parse)
    # a code edit of the same length, with the file's modification time put back
    path = copy / "kernels" / "entropy.py"
    text, stat = path.read_text(), path.stat()
    assert "beta = 1.0 - alpha" in text
    path.write_text(text.replace("beta = 1.0 - alpha", "beta = 2.0 - alpha", 1))
    os.utime(path, ns=(stat.st_atime_ns, stat.st_mtime_ns))
    assert path.stat().st_size == stat.st_size
    reset()
    assert provenance.solver_hash() != fresh
    path.write_text(text)
    provenance.CACHE_FILE.write_text("{not json")
    reset()
    assert provenance.solver_hash() == fresh
    monkeypatch.setattr(provenance, "CACHE_FILE", copy / "__init__.py" / "kept.json")  # under a file
    reset()
    assert provenance.solver_hash() == fresh
    provenance._save()  # fails quietly
    assert not (copy / "__init__.py").is_dir()


def test_every_module_a_job_loads_is_in_its_code_hash(project):
    """Measured, not derived: each job logs the package modules it had loaded when it ended; every
    one of them must be covered by the job's code hash (the import graph read statically)."""
    logs = project / "work" / "results" / "tiny" / "logs"
    job_of = {"batch": "batch", "boundary": "boundary_batch", "fig2": "fig2"}
    checked = served = 0
    for log in logs.glob("*.log"):
        served += "(served by the job server)" in log.read_text()
        stem = log.stem
        job = "boundary_table" if stem == "boundary" else job_of.get(stem.split("-")[0], stem.split("-")[0])
        lines = [line for line in log.read_text().splitlines() if "modules loaded:" in line]
        assert lines, f"{log.name} has no module record"
        loaded = set(lines[-1].split("modules loaded:")[1].split())
        covered = set(jobs.modules(job))
        assert loaded <= covered, f"job {job} loaded {sorted(loaded - covered)} outside its code hash"
        checked += 1
    assert checked >= 10  # every kind of job of the tiny study was checked
    # jobs run in forks of the job server (pictune.study.jobserver) are among them: what the server
    # loaded before the fork is in their record too
    assert served >= 1


def test_snakemake_sees_every_run_file(project):
    """The run folders are declared outputs: --summary lists exactly the plan's, one per sweep batch
    and one per bisection job; a sweep batch's folder holds exactly the runs the metrics table
    names, and a bisection job's exactly one run per probe its table counts (``runs``), the run at
    tau_max among them (named in its table)."""
    import pandas as pd

    out = _snakemake(project, "--summary")
    assert out.returncode == 0, out.stderr[-2000:]
    folders = {line.split("\t")[0] for line in out.stdout.splitlines() if "/runs/" in line}
    work = project / "work"
    sp = plan(validate(yaml.safe_load((project / "tiny.yaml").read_text()), root=ROOT), root=work)["tiny"]
    assert sp.batches and sp.boundary_batches
    sweeps = {f"results/tiny/runs/{batch}" for batch in sp.batches}
    bisections = {f"results/tiny/runs/boundary-{batch}": batch for batch in sp.boundary_batches}
    assert folders == sweeps | set(bisections)

    def runs(folder):
        return {str(p.relative_to(work)) for p in (work / folder).glob("*.nc")}

    named = set(pd.read_csv(work / "results" / "tiny" / "metrics.csv")["run_file"])
    for folder in sweeps:
        assert runs(folder) and runs(folder) <= named, folder
    assert set().union(*map(runs, sweeps)) == named
    for folder, batch in bisections.items():
        rows = pd.read_csv(work / "results" / "tiny" / "boundary" / f"{batch}.csv")
        assert len(runs(folder)) == rows["runs"].sum() > 0, folder
        assert set(rows["run_file"].dropna()) <= runs(folder), folder


def test_an_h_that_prints_inexactly_runs_its_bisection(tmp_path):
    """h = 1/48 divides the domain but prints as 0.0208333; the bisection job gets the exact h
    from the plan (its wildcard is an exact id, never a printed float) and finishes."""
    cfg = json.loads(json.dumps(TINY))
    cfg["scenes"]["tiny"]["sweep"]["h"] = [1 / 48]
    proj = tmp_path
    (proj / "work").mkdir()
    (proj / "tiny.yaml").write_text(yaml.safe_dump(cfg))
    p = plan(validate(yaml.safe_load((proj / "tiny.yaml").read_text()), root=ROOT))["tiny"]
    ((pair, q),) = p.boundary_pairs.items()
    ((batch, pairs),) = p.boundary_batches.items()
    assert q.h == 1 / 48 and q.variant == "pic" and pairs == [pair] and WILDCARD.match(batch)
    cmd = [
        str(SNAKEMAKE),
        f"results/tiny/boundary/{batch}.csv",
        "-s",
        str(ROOT / "Snakefile"),
        "-d",
        str(proj / "work"),
        "-c1",
        "--configfile",
        str(proj / "tiny.yaml"),
    ]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    row = (proj / "work" / "results" / "tiny" / "boundary" / f"{batch}.csv").read_text()
    assert "0.0208333" in row


# ---------------------------------------------------------------- run ids
positive = st.floats(min_value=1e-9, max_value=10.0, allow_nan=False, allow_infinity=False)


@settings(max_examples=200, deadline=None)
@given(h1=positive, t1=positive, h2=positive, t2=positive, ppc1=st.integers(1, 512), ppc2=st.integers(1, 512))
def test_point_ids_are_equal_exactly_when_the_parameters_are(h1, t1, h2, t2, ppc1, ppc2):
    a, b = Point(h1, t1, 0.0, ppc1), Point(h2, t2, 0.0, ppc2)
    assert (a.id == b.id) == (a.params() == b.params())
    assert WILDCARD.match(a.id) and a.id == Point(h1, t1, 0.0, ppc1).id  # a file name, and stable


@settings(max_examples=100, deadline=None)
@given(tau=positive, ulps=st.integers(1, 1000))
def test_ids_of_nearby_floats_differ(tau, ulps):
    import numpy as np

    other = float(np.nextafter(tau, np.inf)) if ulps == 1 else tau * (1 + ulps * 1e-15)
    if other != tau:
        assert Point(0.01, tau, 0.0, 8).id != Point(0.01, other, 0.0, 8).id


def test_the_collision_the_old_ids_had():
    """tau = 1e-4 and 1.0000004e-4 printed alike with %.6g and shared a file."""
    assert Point(0.01, 1e-4, 0.0, 8).id != Point(0.01, 1.0000004e-4, 0.0, 8).id
    assert exact_id("h0.0208", 1 / 48) != exact_id("h0.0208", 0.0208333)


def test_solver_options_are_part_of_the_id():
    """The options enter the hash (any number of them, no special cases); the variant's name, which
    stands for them, is the readable prefix."""
    plain = Point(0.01, 1e-3, 0.0, 8)
    jitter = Point(0.01, 1e-3, 0.0, 8, (("jitter", 0.5), ("seed", 3)))
    blend = Point(0.01, 1e-3, 0.0, 8, (("flip_fraction", 0.5), ("transfer", "blend")), "blend")
    assert len({plain.id, jitter.id, blend.id}) == 3
    assert plain.id.startswith("pic_h0.01_tau0.001_ppc8-") and blend.id.startswith("blend_h0.01_tau0.001_ppc8-")


# ---------------------------------------------------------------- the run store
PARAMS = {"h": 0.05, "tau": 0.004, "ppc": 2}


@pytest.fixture
def small_scene():
    return get_scene("paper", t_end=0.02, snapshots=[0.02])


def test_the_store_solves_once_and_links_the_cached_run(tmp_path, small_scene):
    cache = tmp_path / "cache"
    first, reused = RunStore(tmp_path / "a", cache).get("p", small_scene, "pic", PARAMS)
    assert not reused
    second, reused = RunStore(tmp_path / "b", cache).get("p", small_scene, "pic", PARAMS)
    assert reused and first.attrs["run_key"] == second.attrs["run_key"]
    a, b = (tmp_path / "a" / "p.nc").stat(), (tmp_path / "b" / "p.nc").stat()
    assert a.st_ino == b.st_ino  # one file, two names: the cache costs no copy
    other, reused = RunStore(tmp_path / "c", cache).get("p", small_scene, "pic", {**PARAMS, "ppc": 3})
    assert not reused and other.attrs["run_key"] != first.attrs["run_key"]


def test_a_damaged_cache_entry_is_solved_again(tmp_path, small_scene):
    cache = tmp_path / "cache"
    RunStore(tmp_path / "a", cache).get("p", small_scene, "pic", PARAMS)
    (entry,) = cache.glob("*.nc")
    with open(entry, "r+b") as fh:
        fh.truncate(100)
    ds, reused = RunStore(tmp_path / "b", cache).get("p", small_scene, "pic", PARAMS)
    assert not reused and read(tmp_path / "b" / "p.nc").attrs["status"] == ds.attrs["status"]


def test_leftover_temporary_files_are_removed(tmp_path, small_scene):
    folder = tmp_path / "a"
    folder.mkdir()
    leftover = folder / ".p.nc.abc123.tmp"
    leftover.write_bytes(b"half a file")
    RunStore(folder, tmp_path / "cache").get("p", small_scene, "pic", PARAMS)
    assert not leftover.exists()


def test_leftovers_are_those_of_the_name_and_the_age(tmp_path):
    """remove_leftovers takes a name's temporary files only (not the file itself, not another
    file's, not one whose name extends it), all of them for '*', and only the old ones when asked;
    the run store clears the shared cache's old ones when it opens, and leaves a fresh one (another
    job may be writing it)."""
    from pictune.atomic import remove_leftovers

    names = [".p.nc.abc_12.tmp", ".p.nc.x.nc.abc.tmp", ".q.nc.zz9.tmp", "p.nc", ".p.nc..tmp"]
    for name in names:
        (tmp_path / name).write_bytes(b"x")
    assert [p.name for p in remove_leftovers(tmp_path, "p.nc")] == [".p.nc.abc_12.tmp"]
    assert sorted(p.name for p in remove_leftovers(tmp_path, "*", older_than=3600.0)) == []
    assert sorted(p.name for p in remove_leftovers(tmp_path)) == [".p.nc..tmp", ".p.nc.x.nc.abc.tmp", ".q.nc.zz9.tmp"]
    assert [p.name for p in tmp_path.iterdir()] == ["p.nc"]
    cache = tmp_path / "cache"
    cache.mkdir()
    old, fresh = cache / ".k1.nc.aaa.tmp", cache / ".k2.nc.bbb.tmp"
    for f in (old, fresh):
        f.write_bytes(b"x")
    os.utime(old, (0, 0))
    RunStore(tmp_path / "job", cache)
    assert not old.exists() and fresh.exists()


def test_damaged_names_changed_and_missing_runs(tmp_path, small_scene):
    store = RunStore(tmp_path / "runs", tmp_path / "cache")
    rows = []
    for name, ppc in (("one", 2), ("two", 3)):
        store.get(name, small_scene, "pic", {**PARAMS, "ppc": ppc})
        rows.append(stamp(store.path(name)))
    manifest = tmp_path / "manifest.csv"
    import pandas as pd

    pd.DataFrame(rows).to_csv(manifest, index=False)
    assert damaged(manifest) == []
    os.utime(store.path("one"), ns=(0, 0))
    store.path("two").unlink()
    assert damaged(manifest) == [str(store.path("one")), str(store.path("two"))]
    assert damaged(tmp_path / "no-such-manifest.csv") == []


def test_a_manifest_with_a_row_without_a_run_keeps_its_stamps_exact(tmp_path, small_scene):
    """A batch's point that was not run, or a bisection that found no stable step, has a row without
    a run file; the other rows' stamps must still read back exactly (as floats, the nanosecond
    modification times would be rounded and the runs look changed at every study)."""
    store = RunStore(tmp_path / "runs", tmp_path / "cache")
    store.get("one", small_scene, "pic", PARAMS)
    os.utime(store.path("one"), ns=(1765789012345678901, 1765789012345678901))  # 61 bits: not a float
    rows = [{"status": "ok", **stamp(store.path("one"))}, {"status": "not_run"}]
    manifest = tmp_path / "manifest.csv"
    write_csv(manifest_frame(rows), manifest)
    assert damaged(manifest) == []
    assert "1765789012345678901" in manifest.read_text()
    os.utime(store.path("one"), ns=(1765789012345678901, 1765789012345678902))  # a nanosecond later
    assert damaged(manifest) == [str(store.path("one"))]


# ---------------------------------------------------------------- the problem registry
def test_the_schema_lists_the_registry():
    scene = load_schema(ROOT)["$defs"]["scene"]["properties"]
    assert scene["problem"]["enum"] == list(PROBLEMS) and set(PROBLEMS) == set(SCENES)
    assert scene["metrics"]["items"]["enum"] == list(METRICS)


def test_the_registry_is_consistent():
    for name, p in PROBLEMS.items():
        assert set(p.default_metrics) <= set(p.metrics_with(p.default_reference)), name
        assert p.exact_metrics <= set(METRICS)
        assert (p.exact is None) == (not p.exact_metrics)
        assert p.shock or "shock_radius" not in p.metrics_with("lagrangian")


def test_a_scene_without_reference_or_metrics_gets_its_problems_defaults():
    cfg = {
        "scenes": {
            "pulse": {"problem": "acoustic", "sweep": {"h": [0.01], "sigma": [0.5], "ppc": [4]}},
            "blast": {"problem": "paper", "sweep": {"h": [0.01], "sigma": [0.5], "ppc": [4]}},
        }
    }
    plans = plan(validate(cfg, root=ROOT))
    assert plans["pulse"].reference == {"method": "exact"}
    assert plans["pulse"].metrics == list(PROBLEMS["acoustic"].default_metrics)
    assert plans["pulse"].error_columns == ["front_speed_err", "l1_pressure"]  # the exact pulse gives P only
    assert plans["blast"].reference["method"] == "lagrangian" and plans["blast"].reference["cells"] == 2000
    assert "shock_radius" in plans["blast"].metrics


def test_defaults_live_in_the_parameter_table():
    from pictune.params import LAGRANGIAN, LIMITS

    cfg = validate(
        {
            "scenes": {
                "s": {
                    "problem": "paper",
                    "sweep": {"h": [0.01], "sigma": [0.5], "ppc": [4]},
                    "reference": {"cells": 300},
                }
            }
        },
        root=ROOT,
    )
    assert cfg["limits"] == {k: p.default for k, p in LIMITS.items()}
    assert cfg["scenes"]["s"]["reference"]["c_quad"] == LAGRANGIAN["c_quad"].default
    assert "energy_tol:" not in (ROOT / "config" / "config.yaml").read_text()
    assert "energy_tol:" not in (ROOT / "workflow" / "schemas" / "config.schema.yaml").read_text()


def test_an_exact_reference_without_the_metric_is_refused():
    cfg = {
        "scenes": {
            "s": {
                "problem": "sedov",
                "reference": {"method": "exact"},
                "metrics": ["cavity"],
                "sweep": {"h": [0.02], "tau": [1e-4], "ppc": [4]},
            }
        }
    }
    with pytest.raises(ConfigError, match="scenes.s.metrics.*cavity.*density_jump, shock_radius"):
        plan(validate(cfg, root=ROOT))


# ---------------------------------------------------------------- light table jobs
@pytest.mark.parametrize(
    "module",
    [
        "pictune.study.analysis",
        "pictune.study.tables",
        "pictune.study.boundary",
        "pictune.study.plan",
        "pictune.study.schema",
    ],
)
def test_table_code_does_not_load_the_solvers(module):
    code = f"import sys, {module}; print(any(m.startswith('numba') for m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == "False", out.stderr[-1000:]


def test_delete_all_output_removes_every_run_file(project, tmp_path):
    """Snakemake owns every output, run files included: --delete-all-output leaves no result file
    (only the run cache, which is not an output, and logs). On a copy of the finished project, so
    that the tests sharing the study's folder see it whole, whatever order they run in."""
    copy = tmp_path / "project"
    shutil.copytree(project, copy)
    work = copy / "work"
    assert list((work / "results" / "tiny" / "runs").rglob("*.nc"))
    assert "Nothing to be done" in _snakemake(copy, "-n").stdout  # the copy is the finished study
    out = _snakemake(copy, "--delete-all-output")
    assert out.returncode == 0, out.stderr[-2000:]
    left = [p for p in (work / "results" / "tiny").rglob("*") if p.is_file() and p.suffix in (".nc", ".csv")]
    assert left == []
    assert not list((work / "reports").rglob("*.png"))
    assert list((work / "results" / ".run-cache").glob("*.nc"))  # a rerun would be cheap
    assert list((project / "work" / "results" / "tiny" / "runs").rglob("*.nc"))  # the shared study is whole
