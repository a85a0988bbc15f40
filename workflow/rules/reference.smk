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
    threads: 1
    resources:
        **job_resources("reference"),
    params:
        key=lambda w: job_key(PLANS[w.scene].fingerprint()),
        code=code("reference"),
    script:
        "../scripts/reference.py"
