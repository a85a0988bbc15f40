# Config loading and checks, the plan, and the input functions shared by the rules.
from pathlib import Path

from snakemake.exceptions import WorkflowError
from snakemake.utils import min_version, validate

from pictune.results import code_hash
from pictune.study.config import ConfigError, job_key, load, metrics_code_hash, module_hash, plan

min_version("9.0")

# No `configfile:` directive: Snakemake merges --configfile into it key by key, so a study given
# with --configfile would still contain the default study's scenes. The default applies only when
# no config is given.
if not config:
    config.update(load(Path(workflow.basedir) / "config" / "config.yaml"))
validate(config, Path(workflow.basedir) / "workflow" / "schemas" / "config.schema.yaml")
try:
    PLANS = plan(config)
except ConfigError as exc:
    raise WorkflowError(f"invalid config: {exc}") from None

SOLVER = code_hash()
METRICS_CODE = metrics_code_hash()
FIGURES_CODE = module_hash("study/figures.py", "gas.py")


wildcard_constraints:
    scene="|".join(PLANS),
    batch=r"[A-Za-z0-9_.\-]+",
    metric=r"[a-z0-9_]+",


def needs_reference(scene):
    return PLANS[scene].reference["method"] == "lagrangian"


def reference_input(wildcards):
    return {"reference": f"results/{wildcards.scene}/reference.nc"} if needs_reference(wildcards.scene) else {}


def batch_files(wildcards):
    return expand("results/{scene}/batches/{batch}.csv", scene=wildcards.scene, batch=PLANS[wildcards.scene].batches)


def all_outputs():
    out = []
    for name, p in PLANS.items():
        out += [f"results/{name}/metrics.csv", f"reports/{name}/metrics.html"]
        out += expand("reports/{scene}/{fig}.{ext}", scene=name, ext=("png", "pdf"),
                      fig=["stability_map", "error_vs_runtime"] + [f"accuracy_{c}" for c in p.error_columns])
    return out
