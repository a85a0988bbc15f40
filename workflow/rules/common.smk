# Config loading and checks, the plan, and the input functions shared by the rules.
from pathlib import Path

from snakemake.exceptions import WorkflowError
from snakemake.utils import min_version, validate

from snakemake.logging import logger

from pictune.results import code_hash
from pictune.study.sweep import damaged_runs
from pictune.study.config import ConfigError, job_key, load, metrics_code_hash, module_hash, plan

min_version("9.0")

# No `configfile:` directive: Snakemake merges --configfile into it key by key, so a study given
# with --configfile would still contain the default study's scenes. The default applies only when
# no config is given.
if not config:
    config.update(load(Path(workflow.basedir) / "config" / "config.yaml"))
validate(config, Path(workflow.basedir) / "workflow" / "schemas" / "config.schema.yaml")
try:
    PLANS = plan(config, root=Path.cwd())
except ConfigError as exc:
    raise WorkflowError(f"invalid config: {exc}") from None

# A stored run that changed after its batch recorded it (truncated, overwritten, deleted) must
# not feed the metrics: its batch's table and the scene's metrics table are removed, so that the
# batch reruns (recomputing that run, reusing the others) and everything downstream follows.
for _plan in PLANS.values():
    for _table, _bad in damaged_runs(_plan).items():
        logger.warning(f"{', '.join(_bad)}: changed or missing since {_table} was written; "
                       + ("that batch would rerun" if workflow.dryrun else "rerunning that batch"))
        if not workflow.dryrun:
            Path(f"results/{_plan.name}/metrics.csv").unlink(missing_ok=True)
            Path(_table).unlink()

SOLVER = code_hash()
METRICS_CODE = metrics_code_hash()
FIGURES_CODE = module_hash("study/figures.py", "gas.py")


wildcard_constraints:
    scene="|".join(PLANS),
    batch=r"[A-Za-z0-9_.\-]+",
    h=r"[0-9.e\-]+",
    ppc=r"[0-9]+",
    stamp=r"[0-9]+",


def needs_reference(scene):
    return PLANS[scene].has_reference_run


def reference_input(wildcards):
    return {"reference": f"results/{wildcards.scene}/reference.nc"} if needs_reference(wildcards.scene) else {}


def boundary_input(wildcards):
    return {"boundary": f"results/{wildcards.scene}/boundary.csv"} if PLANS[wildcards.scene].boundary else {}


def boundary_pair_files(wildcards):
    return [f"results/{wildcards.scene}/boundary/h{h:g}-ppc{ppc}.csv" for h, ppc in PLANS[wildcards.scene].boundary_pairs]


def time_stamp(plan):
    """The end time in the paper's figure names: t = 0.35 -> '035'."""
    return f"{round(plan.scene().t_end * 100):03d}"


def batch_files(wildcards):
    return expand("results/{scene}/batches/{batch}.csv", scene=wildcards.scene, batch=PLANS[wildcards.scene].batches)


def all_outputs():
    out = []
    for name, p in PLANS.items():
        out += [f"results/{name}/metrics.csv", f"reports/{name}/metrics.html"]
        out += expand("reports/{scene}/{fig}.{ext}", scene=name, ext=("png", "pdf"),
                      fig=["stability_map", "error_vs_runtime"] + [f"accuracy_{c}" for c in p.error_columns])
        if p.boundary:
            out += [f"results/{name}/boundary.csv", f"reports/{name}/summary.md"] if p.tuning else [f"results/{name}/boundary.csv"]
            out += expand("reports/{scene}/error_vs_tau_ratio.{ext}", scene=name, ext=("png", "pdf"))
        if p.tuning:
            out.append(f"results/{name}/tuning.csv")
        if p.paper_figures:
            stamp = time_stamp(p)
            out += expand("reports/{scene}/{fig}.{ext}", scene=name, ext=("png", "pdf"),
                          fig=["fig1_initial", f"fig2_t{stamp}", f"time_series_t{stamp}"])
    return out
