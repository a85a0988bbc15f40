# pictune study: PIC sweeps over (h, tau, ppc) judged against a Lagrangian reference or an
# exact solution. `make study` runs it with config/config.yaml; give another study with
# `--configfile config/paper.yaml`. Outputs: results/{scene}/..., figures: reports/{scene}/...
include: "workflow/rules/common.smk"


# Batch ids (sweep and bisection jobs) are exact ids (pictune.study.ids.exact_id); the scene
# must be a planned one.
wildcard_constraints:
    scene="|".join(PLANS),
    batch=r"[A-Za-z0-9_.\-]+",
    stamp=r"[0-9]+",


# The report opens on the study's answer: the front page that rule headline writes from the tables
# (absolute: the study folder, -d, need not be the Snakefile's). Only once it exists, that is when
# `snakemake --report` runs after the study.
if Path("reports/headline.rst").exists():

    report: str(Path("reports/headline.rst").resolve())


include: "workflow/rules/reference.smk"
include: "workflow/rules/sweep.smk"
include: "workflow/rules/figures.smk"
include: "workflow/rules/analysis.smk"


localrules:
    all,


rule all:
    default_target: True
    input:
        all_outputs(),
