rule sweep_batch:
    """A batch of PIC sweep points in one process: its run files (one per point, from the run
    store) and its manifest, the batch's rows of the metrics table."""
    input:
        unpack(reference_input),
    output:
        manifest=paths.MANIFEST,
        runs=directory(paths.RUNS),
    log:
        "results/{scene}/logs/batch-{batch}.log",
    benchmark:
        "results/{scene}/benchmarks/batch-{batch}.tsv"
    priority: job_priority("sweep_batch")
    threads: 1
    resources:
        **job_resources("sweep_batch"),
    params:
        key=lambda w: job_key(PLANS[w.scene].fingerprint(), [p.id for p in PLANS[w.scene].batches[w.batch]]),
        code=code("batch"),
        # under a scheduler the batch keeps within its runtime and memory (points that would not
        # fit are recorded as not_run); a rerun with more of either must rerun it
        runtime=batch_limit("runtime"),
        mem_mb=batch_limit("mem_mb"),
    script:
        "../scripts/sweep_batch.py"


rule metrics:
    """One row per run: the scene's metrics table, the same as an xarray cube (netCDF) and as an HTML
    table for the report."""
    input:
        batch_files,
    output:
        csv=paths.METRICS,
        nc="results/{scene}/metrics.nc",
        html=report(
            "reports/{scene}/metrics.html",
            caption="../report/metrics.rst",
            category="{scene}",
            subcategory="table",
            labels={"scene": "{scene}", "figure": "metrics table"},
        ),
    log:
        "results/{scene}/logs/metrics.log",
    benchmark:
        "results/{scene}/benchmarks/metrics.tsv"
    threads: 1
    resources:
        **job_resources("table"),
    params:
        code=code("metrics"),
    script:
        "../scripts/metrics.py"
