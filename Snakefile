# pictune study: PIC sweeps over (h, tau, ppc) judged against a Lagrangian reference or an
# exact solution. `make study` runs it with config/config.yaml; give another study with
# `--configfile config/paper.yaml`. Outputs: results/{scene}/..., figures: reports/{scene}/...
include: "workflow/rules/common.smk"
include: "workflow/rules/reference.smk"
include: "workflow/rules/sweep.smk"
include: "workflow/rules/figures.smk"
include: "workflow/rules/analysis.smk"


rule all:
    input:
        all_outputs(),
    default_target: True
