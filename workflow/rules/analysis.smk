# The stability boundary, the paper's claim measured, tuned parameters, summary, paper figures.


rule boundary_batch:
    """Bisect for tau_max, the largest tau whose run is stable, at each (h, ppc) of one bisection job
    (pictune.study.batching: a variant's pairs, grouped by planned cost). Output: a row per pair (with
    the metrics of the run at tau_max) and the runs of every probe."""
    input:
        unpack(reference_input),
    output:
        rows=paths.BOUNDARY_MANIFEST,
        runs=directory(paths.BOUNDARY_RUNS),
    log:
        "results/{scene}/logs/boundary-{batch}.log",
    benchmark:
        "results/{scene}/benchmarks/boundary-{batch}.tsv"
    priority: job_priority("boundary_batch")
    threads: 1
    resources:
        **job_resources("boundary_batch"),
    params:
        key=lambda w: job_key(PLANS[w.scene].fingerprint(), PLANS[w.scene].boundary, boundary_batch_pairs(w)),
        code=code("boundary_batch"),
    script:
        "../scripts/boundary_batch.py"


rule boundary:
    """The scene's boundary table: tau_max, sigma_max, runs used, CFL and von Neumann estimates."""
    input:
        boundary_batch_files,
    output:
        paths.BOUNDARY,
    log:
        "results/{scene}/logs/boundary.log",
    benchmark:
        "results/{scene}/benchmarks/boundary.tsv"
    threads: 1
    resources:
        **job_resources("table"),
    params:
        code=code("boundary_table"),
    script:
        "../scripts/boundary_table.py"


rule claim:
    """Error against tau / tau_max: the paper's claim, measured."""
    input:
        metrics=paths.METRICS,
        boundary=paths.BOUNDARY,
    output:
        csv="results/{scene}/claim.csv",
        png=report(
            "reports/{scene}/error_vs_tau_ratio.png",
            caption="../report/error_vs_tau_ratio.rst",
            category="{scene}",
            subcategory="the paper's claim",
            labels={"scene": "{scene}", "figure": "error vs tau / tau_max"},
        ),
        pdf=pdf("reports/{scene}/error_vs_tau_ratio"),
    log:
        "results/{scene}/logs/claim.log",
    benchmark:
        "results/{scene}/benchmarks/claim.tsv"
    threads: 1
    resources:
        **job_resources("figures"),
    params:
        code=code("claim"),
    script:
        "../scripts/claim.py"


rule tuning:
    """Tuned parameters: the best run per ppc and the cheapest run within each error budget."""
    input:
        unpack(boundary_input),
        metrics=paths.METRICS,
    output:
        paths.TUNING,
    log:
        "results/{scene}/logs/tuning.log",
    benchmark:
        "results/{scene}/benchmarks/tuning.tsv"
    threads: 1
    resources:
        **job_resources("table"),
    params:
        tuning=lambda w: PLANS[w.scene].tuning,
        code=code("tuning"),
    script:
        "../scripts/tuning.py"


rule carry_over:
    """A multi-D scene against the 1-D scene it names (config key carry_over): does the 1-D tuning
    carry over? (pictune.study.carry_over)"""
    input:
        unpack(carry_over_input),
    output:
        csv=paths.CARRY_OVER,
        md="reports/{scene}/carry_over.md",
        html=report(
            "reports/{scene}/carry_over.html",
            caption="../report/carry_over.rst",
            category="{scene}",
            subcategory="summary",
            labels={"scene": "{scene}", "figure": "carry-over of the 1-D tuning"},
        ),
    log:
        "results/{scene}/logs/carry_over.log",
    benchmark:
        "results/{scene}/benchmarks/carry_over.tsv"
    threads: 1
    resources:
        **job_resources("table"),
    params:
        code=code("carry_over"),
    script:
        "../scripts/carry_over.py"


rule summary:
    """The paper's question and this run's answer, in numbers from the tables."""
    input:
        metrics=paths.METRICS,
        boundary=paths.BOUNDARY,
        tuning=paths.TUNING,
        claim="results/{scene}/claim.csv",
    output:
        md="reports/{scene}/summary.md",
        html=report(
            "reports/{scene}/summary.html",
            caption="../report/summary.rst",
            category="{scene}",
            subcategory="summary",
            labels={"scene": "{scene}", "figure": "summary"},
        ),
    log:
        "results/{scene}/logs/summary.log",
    benchmark:
        "results/{scene}/benchmarks/summary.tsv"
    threads: 1
    resources:
        **job_resources("table"),
    params:
        code=code("summary"),
    script:
        "../scripts/summary.py"


rule headline:
    """The report's front page (Snakemake's global report description): every scene's answer from its
    tables, with links to its figures, and above the text each tuned scene's picture (its recommended
    run against the reference, and each variant's front of the combined error against run time)."""
    input:
        headline_inputs,
    output:
        rst="reports/headline.rst",
        pictures=[
            report(
                picture,
                caption="../report/answer.rst",
                category=scene,
                subcategory="the answer",
                labels={"scene": scene, "figure": "the answer"},
            )
            for scene, picture in headline_pictures().items()
        ],
        pdf=[p for picture in headline_pictures().values() for p in pdf(picture.removesuffix(".png"))],
    log:
        "results/logs/headline.log",
    benchmark:
        "results/benchmarks/headline.tsv"
    threads: 1
    resources:
        **job_resources("study"),
    params:
        code=code("headline"),
    script:
        "../scripts/headline.py"


rule fig1:
    """Fig. 1: the initial profiles, from the reference run's t = 0 snapshot."""
    input:
        reference=paths.REFERENCE,
    output:
        png=report(
            "reports/{scene}/fig1_initial.png",
            caption="../report/fig1.rst",
            category="{scene}",
            subcategory="the paper's figures",
            labels={"scene": "{scene}", "figure": "Fig. 1"},
        ),
        pdf=pdf("reports/{scene}/fig1_initial"),
    log:
        "results/{scene}/logs/fig1.log",
    benchmark:
        "results/{scene}/benchmarks/fig1.tsv"
    threads: 1
    resources:
        **job_resources("figures"),
    params:
        code=code("fig1"),
    script:
        "../scripts/fig1.py"


rule fig2:
    """Fig. 2 (the final frame, PIC at the tuned parameters against the reference) and the radius
    time series, from result files only; {stamp} is the end time, 035 for t = 0.35."""
    input:
        reference=paths.REFERENCE,
        tuning=paths.TUNING,
    output:
        fig2_png=report(
            "reports/{scene}/fig2_t{stamp}.png",
            caption="../report/fig2.rst",
            category="{scene}",
            subcategory="the paper's figures",
            labels={"scene": "{scene}", "figure": "Fig. 2"},
        ),
        fig2_pdf=pdf("reports/{scene}/fig2_t{stamp}"),
        series_png=report(
            "reports/{scene}/time_series_t{stamp}.png",
            caption="../report/time_series.rst",
            category="{scene}",
            subcategory="the paper's figures",
            labels={"scene": "{scene}", "figure": "radii against time"},
        ),
        series_pdf=pdf("reports/{scene}/time_series_t{stamp}"),
    log:
        "results/{scene}/logs/fig2-t{stamp}.log",
    benchmark:
        "results/{scene}/benchmarks/fig2-t{stamp}.tsv"
    threads: 1
    resources:
        **job_resources("figures"),
    params:
        code=code("fig2"),
    script:
        "../scripts/fig2.py"
