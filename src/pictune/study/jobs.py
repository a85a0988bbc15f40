"""Entry points of the workflow's scripts: each takes Snakemake's ``snakemake`` object, sets up
logging to the job's log file, looks its scene's plan up, and calls one function.
"""

from __future__ import annotations

import functools
import gc
import logging
import os
import sys
import time

from . import jobserver, planfile

# Each function imports only what its job needs (a batch job does not pay for matplotlib, a table
# job not for the solvers); code_hash reads these imports (pictune.provenance) to derive each rule's
# code hash, so a change in any module a job can execute reruns that job.


def modules(job: str) -> tuple[str, ...]:
    """Every package module the job function ``job`` of this module can execute."""
    from ..provenance import entry_modules

    return entry_modules(__name__, job)


def code_hash(job: str) -> str:
    """The rerun trigger of the rules whose script calls the job function ``job``: a hash of the
    source of :func:`modules` (``job``)."""
    from ..provenance import entry_hash

    return entry_hash(__name__, job)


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


def _log_failure(kind, value, tb):
    """The job's uncaught exception, traceback and all, into its log (and to stderr, once): the log
    that Snakemake names when a job fails holds its error."""
    logging.getLogger(__name__).critical("the job failed", exc_info=(kind, value, tb))


def _logging(smk):
    """The job's log file, ending with the modules the job loaded, and holding the job's traceback
    if it fails."""
    configure_logging(smk.log[0] if smk.log else None)
    sys.excepthook = _log_failure
    if smk.log:
        jobserver.at_exit(functools.partial(_log_modules, smk.log[0]))


def _job(function):
    """A job function of the workflow: run by this Snakemake run's job server when there is one
    (:mod:`pictune.study.jobserver`: a fork of a process that has loaded the libraries already),
    in this process otherwise. The job's exit status is this process's either way."""

    @functools.wraps(function)
    def job(smk):
        status = jobserver.delegate(__name__, function.__name__, smk)
        if status is None:
            _fewer_collections()
            return function(smk)
        if status:
            raise SystemExit(status)
        return None

    return job


# Python's cyclic garbage collector runs after every 700 net allocations of container objects by
# default; a figure job allocates millions (matplotlib's artists, transforms and ticks). At 20,000
# the paper scene's figures spent 0.06 to 0.09 s in collections against 0.50 to 0.60 s (0.22 to
# 0.31 s with the job server's heap frozen only), of 3.8 to 5.7 s; a batch job spends 4 ms in them
# either way. The garbage waits longer for its collection: the paper scene's figures, drawn twice
# in a fresh process, peaked at 225 against 186 MB (resource.getrusage), within the 512 MB a
# figure job asks for (pictune.study.resources.BASE_MB). Measured 25 December with /tmp scripts
# timing gc.callbacks around those figures and reading the peak after them.
GC_THRESHOLD = (20_000, 20, 20)


def _fewer_collections() -> None:
    gc.set_threshold(*GC_THRESHOLD)


def process_seconds() -> float:
    """Seconds since the job's process started, interpreter start-up included (a served job's: since
    its client started, :mod:`pictune.study.jobserver`)."""
    return time.time() - jobserver.started()


def _ready(first: str):
    """Log the job's fixed cost so far: process start to its first solve or figure (the benchmarks
    read it from the job logs: benchmarks/__main__.py, bench_study)."""
    how = " (served by the job server)" if jobserver.served() else ""
    logging.getLogger(__name__).info("ready for the first %s after %.2f s%s", first, process_seconds(), how)


def _plans(smk, scene=None):
    """The study's plan: read from the plan file the workflow wrote (:mod:`pictune.study.planfile`;
    only ``scene``'s settings, its batches on demand), or, for a job run without one, planned again
    from the config."""
    path = planfile.of(dict(smk.config))
    log = logging.getLogger(__name__)
    if path is not None:
        log.info("plan read from %s", path)
        return {scene: planfile.read_scene(path, scene)} if scene else planfile.read(path)
    from .plan import plan

    log.info("no plan file of this config: planning the study again")
    plans = plan(dict(smk.config))
    return {scene: plans[scene]} if scene else plans


def _setup(smk):
    _logging(smk)
    scene = smk.params.scene if "scene" in smk.params.keys() else smk.wildcards.scene
    return _plans(smk, scene)[scene]


def _pdf(paths):
    """The PDF a figure rule declares (a list of one or none: config key figure_formats), or False
    for none (pictune.study.figures.save)."""
    return paths[0] if len(paths) else False


def warm_up(*methods, grid="1d", variants=((),)):
    from ..run import warm_up as _warm_up

    _warm_up(methods, grid, variants)


def _warm_up_variants(p, variants):
    """PIC's kernels on the scene's grid for each of ``variants`` (names, repeats allowed) that a
    solver job runs, so that its runs' wall times hold no compiling."""
    warm_up("pic", grid=p.grid, variants=[p.extra_of(v) for v in dict.fromkeys(variants)])


@_job
def reference(smk):
    from . import sweep

    p = _setup(smk)
    warm_up("lagrangian")
    sweep.run_reference(p, smk.output[0])


@_job
def batch(smk):
    from . import sweep

    p = _setup(smk)
    _warm_up_variants(p, (q.variant for q in p.batches[smk.wildcards.batch]))
    _ready("solve")
    ref = smk.input.reference if "reference" in smk.input.keys() else None
    # Under a scheduler the job's runtime and memory are hard limits: the batch stays within them
    # (sweep.run_batch records the points that would not fit as not_run).
    limits = {}
    if os.environ.get("SLURM_JOB_ID"):
        limits = {"time_limit": 60.0 * smk.resources.runtime, "mem_limit_mb": smk.resources.mem_mb}
    sweep.run_batch(p, smk.wildcards.batch, smk.output.manifest, smk.output.runs, ref, **limits)


@_job
def metrics(smk):
    from . import cube, tables

    p = _setup(smk)
    tables.aggregate(p, list(smk.input), smk.output.csv)
    cube.write_cube(p, smk.output.csv, smk.output.nc)
    tables.metrics_html(smk.output.csv, p, smk.output.html)


@_job
def figures(smk):
    """Every map of one scene, and error against run time."""
    from ..results import read
    from . import figures as fig

    p = _setup(smk)
    scene = p.scene()
    boundary_csv = smk.input.get("boundary")
    title = p.name if p.name == p.problem else f"{p.name} ({p.problem})"  # the study's scene, then its problem
    # the PDFs the rule declares (config key figure_formats), in the order of its figures, or none
    pictures = list(smk.output.get("pictures", []))
    count = 2 + len(smk.output.maps) + len(pictures)
    stability_pdf, cost_pdf, *pdfs = list(smk.output.pdf) or [False] * count
    map_pdfs, picture_pdfs = pdfs[: len(smk.output.maps)], pdfs[len(smk.output.maps) :]
    _ready("figure")
    start = process_seconds()
    fig.stability_map(
        smk.input.metrics, scene, smk.output.stability, stability_pdf, boundary_csv=boundary_csv, title=title
    )
    fig.accuracy_maps(
        smk.input.metrics, scene, smk.params.columns, smk.output.maps, map_pdfs, boundary_csv=boundary_csv, title=title
    )
    ref_seconds = read(smk.input.reference).attrs["wall_seconds"] if "reference" in smk.input.keys() else None
    fig.error_vs_runtime(
        smk.input.metrics, scene, p.error_columns, smk.output.cost, cost_pdf, reference_seconds=ref_seconds, title=title
    )
    if pictures:
        reference = smk.input.reference if "reference" in smk.input.keys() else None
        fig.multid_runs(smk.input.metrics, p, reference, pictures, picture_pdfs, title=title)
    formats = "PNG and PDF" if smk.output.pdf else "PNG"
    logging.getLogger(__name__).info("wrote %d figures (%s) in %.2f s", count, formats, process_seconds() - start)


@_job
def boundary_batch(smk):
    from . import boundary

    p = _setup(smk)
    _warm_up_variants(p, (p.boundary_pairs[i].variant for i in p.boundary_batches[smk.wildcards.batch]))
    ref = smk.input.reference if "reference" in smk.input.keys() else None
    boundary.boundary_batch(p, p.boundary_batches[smk.wildcards.batch], smk.output.rows, smk.output.runs, ref)


@_job
def boundary_table(smk):
    from . import boundary

    p = _setup(smk)
    boundary.collect(p, list(smk.input), smk.output[0])


@_job
def claim(smk):
    from . import analysis, paper_figures

    p = _setup(smk)
    analysis.claim(p, smk.input.metrics, smk.input.boundary, smk.output.csv)
    paper_figures.error_vs_tau_ratio(p, smk.input.metrics, smk.input.boundary, smk.output.png, _pdf(smk.output.pdf))


@_job
def tuning(smk):
    from . import analysis

    p = _setup(smk)
    analysis.tuning(p, smk.input.metrics, smk.output[0], smk.input.get("boundary"))


@_job
def carry_over(smk):
    from . import carry_over as table

    p = _setup(smk)
    i, source = smk.input, p.carry_over["from"]
    table.write(
        p,
        _plans(smk, source)[source],
        i.metrics,
        i.source_metrics,
        smk.output.csv,
        smk.output.md,
        smk.output.html,
        i.get("boundary"),
        i.get("source_boundary"),
    )


@_job
def summary(smk):
    from . import analysis

    p = _setup(smk)
    analysis.summary(
        p, smk.input.metrics, smk.input.boundary, smk.input.tuning, smk.input.claim, smk.output.md, smk.output.html
    )


@_job
def headline(smk):
    """The report's front page: every scene's answer, from its tables."""
    from . import headline as front

    _logging(smk)
    plans = _plans(smk)
    tables = front.tables(plans)
    pictures = {}
    scenes = front.pictured(plans)
    if scenes:
        from .answer import answer_figure

        pdfs = list(smk.output.pdf) or [False] * len(scenes)
        for scene, png, pdf in zip(scenes, smk.output.pictures, pdfs):
            f = tables[scene]
            text = answer_figure(plans[scene], f["metrics"], f.get("boundary"), f["reference"], png, pdf)
            pictures[scene] = (png, text)
    front.headline(plans, tables, smk.output.rst, pictures)


@_job
def fig1(smk):
    from . import paper_figures

    p = _setup(smk)
    paper_figures.fig1_initial(smk.input.reference, p.scene(), smk.output.png, _pdf(smk.output.pdf))


@_job
def fig2(smk):
    from . import paper_figures

    p = _setup(smk)
    scene = p.scene()
    best = paper_figures.tuned_run(smk.input.tuning)
    paper_figures.fig2_final(
        best["run_file"], smk.input.reference, scene, smk.output.fig2_png, _pdf(smk.output.fig2_pdf)
    )
    paper_figures.time_series(
        best["run_file"], smk.input.reference, scene, smk.output.series_png, _pdf(smk.output.series_pdf), p.options
    )
