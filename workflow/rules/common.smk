# Config loading and checks, the plan, rerun triggers, and the input functions shared by the rules.
from pathlib import Path

from snakemake.exceptions import WorkflowError
from snakemake.logging import logger
from snakemake.utils import min_version

from pictune.provenance import job_hash, script_job
from pictune.study import resources as _resources
from pictune.study.config import ConfigError, job_key, load, plan
from pictune.study.schema import validate

min_version("9.0")

# No `configfile:` directive: Snakemake merges --configfile into it key by key, so a study given
# with --configfile would still contain the default study's scenes. The default applies only when
# no study is given; keys given with --config (e.g. batch_seconds=60) then apply on top of it.
if "scenes" not in config:
    _given = dict(config)
    config.update(load(Path(workflow.basedir) / "config" / "config.yaml"))
    config.update(_given)
try:
    validate(config, root=workflow.basedir)
    PLANS = plan(config, root=Path.cwd())
except ConfigError as exc:
    raise WorkflowError(f"invalid config: {exc}") from None


def code(script):
    """Rerun trigger of the step whose script is workflow/scripts/<script>.py: a hash of every
    package module the pictune.study.jobs function that script calls can execute
    (pictune.provenance), so any edit of one of them reruns the rule. (Snakemake's own code trigger
    sees the one-line script only.)"""
    return job_hash(script_job(Path(workflow.basedir) / "workflow" / "scripts" / f"{script}.py"))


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


def batch_limit(resource):
    """A batch's ``resource`` (runtime in minutes, mem_mb): what --set-resources gives for
    sweep_batch, else the plan's. A param of the batch, so that a rerun with another limit reruns it
    (Snakemake does not compare params computed from resources)."""

    def limit(wildcards):
        given = workflow.resource_settings.overwrite_resources.get("sweep_batch", {}).get(resource)
        given = getattr(given, "value", given)
        if isinstance(given, (int, float)):
            return given
        return _resources.batch(PLANS[wildcards.scene], wildcards.batch)[resource]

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


def needs_reference(scene):
    return PLANS[scene].has_reference_run


def reference_input(wildcards):
    return {"reference": f"results/{wildcards.scene}/reference.nc"} if needs_reference(wildcards.scene) else {}


def boundary_input(wildcards):
    return {"boundary": f"results/{wildcards.scene}/boundary.csv"} if PLANS[wildcards.scene].boundary else {}


def boundary_batch_files(wildcards):
    return [f"results/{wildcards.scene}/boundary/{batch}.csv" for batch in PLANS[wildcards.scene].boundary_batches]


def boundary_batch_pairs(wildcards):
    """The (variant, h, ppc) of a bisection job, for its rerun key."""
    plan = PLANS[wildcards.scene]
    return [plan.boundary_pairs[pair] for pair in plan.boundary_batches[wildcards.batch]]


def time_stamp(plan):
    """The end time in the paper's figure names: t = 0.35 -> '035'."""
    return f"{round(plan.scene().t_end * 100):03d}"


def batch_files(wildcards):
    return expand("results/{scene}/batches/{batch}.csv", scene=wildcards.scene, batch=PLANS[wildcards.scene].batches)


def headline_inputs(wildcards):
    """Every scene's tables that the report's front page reads (pictune.study.headline.tables)."""
    from pictune.study.headline import tables

    return [path for scene in tables(PLANS).values() for path in scene.values()]


def all_outputs():
    """Every final output of the study: per scene its tables, maps and, where enabled, the
    boundary, the claim, the tuning, the summary and the paper's figures."""
    out = ["reports/headline.rst"]
    for name, p in PLANS.items():
        out += [f"results/{name}/metrics.csv", f"results/{name}/metrics.nc", f"reports/{name}/metrics.html"]
        out += expand(
            "reports/{scene}/{fig}.{ext}",
            scene=name,
            ext=("png", "pdf"),
            fig=["stability_map", "error_vs_runtime"] + [f"accuracy_{c}" for c in p.error_columns],
        )
        if p.boundary:
            out.append(f"results/{name}/boundary.csv")
            out += expand("reports/{scene}/error_vs_tau_ratio.{ext}", scene=name, ext=("png", "pdf"))
            if p.tuning:
                out.append(f"reports/{name}/summary.md")
        if p.tuning:
            out.append(f"results/{name}/tuning.csv")
        if p.paper_figures:
            stamp = time_stamp(p)
            out += expand(
                "reports/{scene}/{fig}.{ext}",
                scene=name,
                ext=("png", "pdf"),
                fig=["fig1_initial", f"fig2_t{stamp}", f"time_series_t{stamp}"],
            )
    return out
