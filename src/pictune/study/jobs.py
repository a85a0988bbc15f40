"""Entry points of the workflow's scripts: each takes Snakemake's ``snakemake`` object, sets up
logging to the job's log file, rebuilds the plan from the config, and calls one function.
"""

from __future__ import annotations

import atexit
import logging
import os
import sys

from .config import plan

# Each function imports only what its job needs (a batch job does not pay for matplotlib, a table
# job not for the solvers); pictune.provenance.job_hash reads these imports to derive each rule's
# code hash, so a change in any module a job can execute reruns that job.


def configure_logging(path=None):
    """Log to the job's log file (Snakemake ``log:``) and to stderr."""
    handlers = [logging.StreamHandler()]
    if path:
        handlers.append(logging.FileHandler(path, mode="w"))
    logging.basicConfig(
        level=logging.INFO, format="%(asctime)s %(levelname)s %(message)s", handlers=handlers, force=True
    )


def _log_modules(path):
    """The package modules the job loaded, last in its log file (not on the terminal): the measured
    side of the job's code hash (tests/test_integrity.py compares the two)."""
    used = sorted(m for m in sys.modules if m == "pictune" or m.startswith("pictune."))
    with open(path, "a") as fh:
        fh.write(f"modules loaded: {' '.join(used)}\n")


def _logging(smk):
    """The job's log file, ending with the modules the job loaded."""
    configure_logging(smk.log[0] if smk.log else None)
    if smk.log:
        atexit.register(_log_modules, smk.log[0])


def process_seconds() -> float:
    """Seconds since this process started (Linux's /proc), interpreter start-up included."""
    with open("/proc/self/stat") as fh:
        start_ticks = int(fh.read().rsplit(")", 1)[1].split()[19])
    with open("/proc/uptime") as fh:
        uptime = float(fh.read().split()[0])
    return uptime - start_ticks / os.sysconf("SC_CLK_TCK")


def _ready(first: str):
    """Log the job's fixed cost so far: process start to its first solve or figure (the benchmarks
    read it from the job logs: benchmarks/__main__.py, bench_study)."""
    logging.getLogger(__name__).info("ready for the first %s after %.2f s", first, process_seconds())


def _setup(smk):
    _logging(smk)
    scene = smk.params.scene if "scene" in smk.params.keys() else smk.wildcards.scene
    return plan(dict(smk.config))[scene]


def warm_up(*methods):
    from ..run import warm_up as _warm_up

    _warm_up(methods)


def reference(smk):
    from . import sweep

    p = _setup(smk)
    warm_up("lagrangian")
    sweep.run_reference(p, smk.output[0])


def batch(smk):
    from . import sweep

    p = _setup(smk)
    warm_up("pic")
    _ready("solve")
    ref = smk.input.reference if "reference" in smk.input.keys() else None
    # Under a scheduler the job's runtime and memory are hard limits: the batch stays within them
    # (sweep.run_batch records the points that would not fit as not_run).
    limits = {}
    if os.environ.get("SLURM_JOB_ID"):
        limits = {"time_limit": 60.0 * smk.resources.runtime, "mem_limit_mb": smk.resources.mem_mb}
    sweep.run_batch(p, smk.wildcards.batch, smk.output.manifest, smk.output.runs, ref, **limits)


def metrics(smk):
    from . import cube, tables

    p = _setup(smk)
    tables.aggregate(p, list(smk.input), smk.output.csv)
    cube.write_cube(p, smk.output.csv, smk.output.nc)
    tables.metrics_html(smk.output.csv, p, smk.output.html)


def figures(smk):
    """Every map of one scene, and error against run time."""
    from ..results import read
    from . import figures as fig

    p = _setup(smk)
    scene = p.scene()
    boundary_csv = smk.input.get("boundary")
    title = p.name if p.name == p.problem else f"{p.name} ({p.problem})"  # the study's scene, then its problem
    _ready("figure")
    start = process_seconds()
    fig.stability_map(smk.input.metrics, scene, smk.output.stability, boundary_csv=boundary_csv, title=title)
    for column, png in zip(smk.params.columns, smk.output.maps):
        fig.accuracy_map(smk.input.metrics, scene, column, png, boundary_csv=boundary_csv, title=title)
    ref_seconds = read(smk.input.reference).attrs["wall_seconds"] if "reference" in smk.input.keys() else None
    fig.error_vs_runtime(
        smk.input.metrics, scene, p.error_columns, smk.output.cost, reference_seconds=ref_seconds, title=title
    )
    count = 2 + len(smk.output.maps)
    logging.getLogger(__name__).info("wrote %d figures (PNG and PDF) in %.2f s", count, process_seconds() - start)


def boundary_batch(smk):
    from . import boundary

    p = _setup(smk)
    warm_up("pic")
    ref = smk.input.reference if "reference" in smk.input.keys() else None
    boundary.boundary_batch(p, p.boundary_batches[smk.wildcards.batch], smk.output.rows, smk.output.runs, ref)


def boundary_table(smk):
    from . import boundary

    p = _setup(smk)
    boundary.collect(p, list(smk.input), smk.output[0])


def claim(smk):
    from . import analysis, paper_figures

    p = _setup(smk)
    analysis.claim(p, smk.input.metrics, smk.input.boundary, smk.output.csv)
    paper_figures.error_vs_tau_ratio(p, smk.input.metrics, smk.input.boundary, smk.output.png, smk.output.pdf)


def tuning(smk):
    from . import analysis

    p = _setup(smk)
    analysis.tuning(p, smk.input.metrics, smk.output[0], smk.input.get("boundary"))


def summary(smk):
    from . import analysis

    p = _setup(smk)
    analysis.summary(
        p, smk.input.metrics, smk.input.boundary, smk.input.tuning, smk.input.claim, smk.output.md, smk.output.html
    )


def headline(smk):
    """The report's front page: every scene's answer, from its tables."""
    from . import headline as front

    _logging(smk)
    plans = plan(dict(smk.config))
    front.headline(plans, front.tables(plans), smk.output[0])


def fig1(smk):
    from . import paper_figures

    p = _setup(smk)
    paper_figures.fig1_initial(smk.input.reference, p.scene(), smk.output.png, smk.output.pdf)


def fig2(smk):
    from . import paper_figures

    p = _setup(smk)
    scene = p.scene()
    best = paper_figures.tuned_run(smk.input.tuning)
    paper_figures.fig2_final(best["run_file"], smk.input.reference, scene, smk.output.fig2_png, smk.output.fig2_pdf)
    paper_figures.time_series(
        best["run_file"], smk.input.reference, scene, smk.output.series_png, smk.output.series_pdf, p.options
    )
