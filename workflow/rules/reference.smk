rule reference:
    """The scene's Lagrangian reference run, at the snapshots its metrics read (or the given
    reference file, checked and copied)."""
    input:
        lambda w: PLANS[w.scene].reference.get("path", []),
    output:
        paths.REFERENCE,
    log:
        "results/{scene}/logs/reference.log",
    benchmark:
        "results/{scene}/benchmarks/reference.tsv"
    # only a scene with a reference run or file has one: a scene judged against its exact solution
    # has no rule for it (Snakemake says so) instead of a job that fails asking for a mesh
    wildcard_constraints:
        scene="|".join(s for s in PLANS if needs_reference(s)) or "(?!)",
    threads: 1
    resources:
        **job_resources("reference"),
    params:
        key=lambda w: job_key(PLANS[w.scene].fingerprint()),
        code=code("reference"),
    script:
        "../scripts/reference.py"
