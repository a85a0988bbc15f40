# Config loading and checks, the plan, rerun triggers, and the input functions shared by the rules.
import os
from pathlib import Path

from snakemake.exceptions import WorkflowError
from snakemake.logging import logger
from snakemake.utils import min_version

from pictune.study import resources as _resources
from pictune.study import jobs as _jobs
from pictune.study import paths, planfile
from pictune.study.configfile import study_config
from pictune.study.errors import ConfigError
from pictune.study.ids import job_key
from pictune.study.plan import plan
from pictune.study.schema import validate
from pictune.study.snakemake_api import given_resource

min_version("9.0")

# No `configfile:` directive: Snakemake merges --configfile into it key by key, so a study given
# with --configfile would still contain the default study's scenes. The default applies only when
# no study is given; keys given with --config (e.g. batch_seconds=60) then apply on top of it.
study_config(config, Path(workflow.basedir) / "config" / "config.yaml")
# The study is planned once, by the main process, which writes the plan to a file (one per config
# and planning code; pictune.study.planfile) and names it to its jobs in their environment: a job
# reads its own entry there, and a cluster job's Snakemake reads the plan instead of planning again.
try:
    validate(config, root=workflow.basedir)
    _PLAN_FILE = planfile.of(config) if workflow.remote_exec else None
    if _PLAN_FILE:
        PLANS = planfile.read(_PLAN_FILE)
    else:
        PLANS = plan(config, root=Path.cwd())
        _PLAN_FILE = planfile.path_for(config)
        if not _PLAN_FILE.is_file():
            planfile.write(PLANS, config, _PLAN_FILE)
    os.environ[planfile.ENV] = str(_PLAN_FILE.resolve())
except ConfigError as exc:
    raise WorkflowError(f"invalid config: {exc}") from None


def code(job):
    """Rerun trigger of a rule whose script calls pictune.study.jobs.<job>: a hash of every package
    module that function can execute (pictune.study.jobs.code_hash), so any edit of one of them
    reruns the rule. (Snakemake's own code trigger sees the one-line script only; tests/test_jobs.py
    checks that each rule names the function its script calls.)"""
    return _jobs.code_hash(job)


def job_resources(kind, scene=None):
    """mem_mb, runtime (minutes) and cpus_per_task of a job, derived from the plan by
    pictune.study.resources (a batch's planned particle-steps, the largest run's arrays). ``scene``
    for the rules generated per scene (their outputs have no scene wildcard)."""
    of = {
        "sweep_batch": lambda w: _resources.batch(PLANS[w.scene], w.batch),
        "boundary_batch": lambda w: _resources.boundary_batch(PLANS[w.scene], w.batch),
        "reference": lambda w: _resources.reference(PLANS[w.scene]),
        "figures": lambda w: _resources.table(PLANS[scene or w.scene], figures=True),
        "table": lambda w: _resources.table(PLANS[w.scene]),
        "study": lambda w: _resources.table(None),
    }[kind]
    return {key: (lambda w, key=key: of(w)[key]) for key in ("mem_mb", "runtime", "cpus_per_task")}


def job_priority(kind):
    """A solver job's priority: its expected seconds (pictune.study.resources), so that of the jobs
    ready to run the longest start first and no long batch is left to run alone at the end of a
    study (a local run of the default study had 21 s of one busy core for that)."""
    of = {
        "sweep_batch": _resources.expected_batch_seconds,
        "boundary_batch": _resources.expected_boundary_batch_seconds,
    }[kind]
    return lambda w: of(PLANS[w.scene], w.batch)


def batch_limit(resource):
    """A batch's ``resource`` (runtime in minutes, mem_mb): what --set-resources gives for
    sweep_batch, else the plan's. A param of the batch, so that a rerun with another limit reruns it
    (Snakemake does not compare params computed from resources). Read through Snakemake's private
    settings, which pictune.study.snakemake_api checks (an error, not a silent fallback, if they
    change)."""

    def limit(wildcards):
        given = given_resource(workflow, "sweep_batch", resource)
        return given if given is not None else _resources.batch(PLANS[wildcards.scene], wildcards.batch)[resource]

    return limit


# A stored run that changed after its job recorded it (truncated, overwritten, deleted) must not
# be read as if it were the run the metrics came from. Snakemake reads its targets before it
# parses this file, so a rerun cannot be forced from here: `make study` forces it
# (pictune.study.guard); a plain `snakemake` is told how. Nothing is deleted while parsing.
if not workflow.remote_exec:
    from pictune.study.guard import damaged_jobs as _damaged_jobs

    _DAMAGED = _damaged_jobs(PLANS)
    for _manifest, _bad in _DAMAGED.items():
        logger.warning(
            f"{', '.join(_bad)}: changed or missing since {_manifest} recorded it; its job must "
            f"rerun: `make study`, or add `--forcerun {_manifest}`"
        )


def pdf(stem):
    """A figure's PDF, [stem.pdf], where the study asks for PDFs (config key figure_formats), else []."""
    return [f"{stem}.pdf"] if "pdf" in config["figure_formats"] else []


def needs_reference(scene):
    return PLANS[scene].has_reference_run


def reference_input(wildcards):
    return {"reference": paths.of(paths.REFERENCE, scene=wildcards.scene)} if needs_reference(wildcards.scene) else {}


def boundary_input(wildcards):
    return {"boundary": paths.of(paths.BOUNDARY, scene=wildcards.scene)} if PLANS[wildcards.scene].boundary else {}


def carry_over_input(wildcards):
    """A multi-D scene's metrics and its 1-D source's, and their boundaries where they bisect."""
    plan = PLANS[wildcards.scene]
    source = PLANS[plan.carry_over["from"]]
    out = {
        "metrics": paths.of(paths.METRICS, scene=plan.name),
        "source_metrics": paths.of(paths.METRICS, scene=source.name),
    }
    if plan.boundary:
        out["boundary"] = paths.of(paths.BOUNDARY, scene=plan.name)
    if source.boundary:
        out["source_boundary"] = paths.of(paths.BOUNDARY, scene=source.name)
    return out


def boundary_batch_files(wildcards):
    return [
        paths.of(paths.BOUNDARY_MANIFEST, scene=wildcards.scene, batch=b)
        for b in PLANS[wildcards.scene].boundary_batches
    ]


def boundary_batch_pairs(wildcards):
    """The (variant, h, ppc) of a bisection job, for its rerun key."""
    plan = PLANS[wildcards.scene]
    return [plan.boundary_pairs[pair] for pair in plan.boundary_batches[wildcards.batch]]


def time_stamp(plan):
    """The end time in the paper's figure names: t = 0.35 -> '035'."""
    return f"{round(plan.scene().t_end * 100):03d}"


def batch_files(wildcards):
    return [paths.of(paths.MANIFEST, scene=wildcards.scene, batch=b) for b in PLANS[wildcards.scene].batches]


def headline_inputs(wildcards):
    """Every scene's tables that the report's front page reads (pictune.study.headline.tables)."""
    from pictune.study.headline import tables

    return [path for scene in tables(PLANS).values() for path in scene.values()]


def headline_pictures():
    """{scene: PNG} of the pictures on the report's front page (pictune.study.headline.pictured)."""
    from pictune.study.headline import picture_path, pictured

    return {scene: picture_path(scene) for scene in pictured(PLANS)}


def all_outputs():
    """Every final output of the study: per scene its tables, maps and, where enabled, the
    boundary, the claim, the tuning, the summary and the paper's figures."""
    out = ["reports/headline.rst"]
    for name, p in PLANS.items():
        out += [paths.of(paths.METRICS, scene=name), f"results/{name}/metrics.nc", f"reports/{name}/metrics.html"]
        out += expand(
            "reports/{scene}/{fig}.{ext}",
            scene=name,
            ext=config["figure_formats"],
            fig=["stability_map", "error_vs_runtime"] + [f"accuracy_{c}" for c in p.error_columns],
        )
        if p.boundary:
            out.append(paths.of(paths.BOUNDARY, scene=name))
            out += expand("reports/{scene}/error_vs_tau_ratio.{ext}", scene=name, ext=config["figure_formats"])
            if p.tuning:
                out.append(f"reports/{name}/summary.md")
        if p.tuning:
            out.append(paths.of(paths.TUNING, scene=name))
        if p.carry_over:
            out += [paths.of(paths.CARRY_OVER, scene=name), f"reports/{name}/carry_over.md"]
        if p.paper_figures:
            stamp = time_stamp(p)
            out += expand(
                "reports/{scene}/{fig}.{ext}",
                scene=name,
                ext=config["figure_formats"],
                fig=["fig1_initial", f"fig2_t{stamp}", f"time_series_t{stamp}"],
            )
    return out
