rule stability_map:
    """Every run of the scene in the (h, tau) plane, marked ok / unstable / nonphysical."""
    input:
        unpack(boundary_input),
        metrics="results/{scene}/metrics.csv",
    output:
        png=report("reports/{scene}/stability_map.png", caption="../report/stability_map.rst",
                   category="{scene}", subcategory="maps", labels={"scene": "{scene}", "figure": "stability map"}),
        pdf="reports/{scene}/stability_map.pdf",
    params:
        code=FIGURES_CODE,
    log:
        "results/{scene}/logs/stability_map.log",
    script:
        "../scripts/stability_map.py"


rule accuracy_map:
    """One metric's error over (h, tau) per ppc."""
    input:
        unpack(boundary_input),
        metrics="results/{scene}/metrics.csv",
    output:
        png=report("reports/{scene}/accuracy_{metric}.png", caption="../report/accuracy_map.rst",
                   category="{scene}", subcategory="maps", labels={"scene": "{scene}", "figure": "accuracy: {metric}"}),
        pdf="reports/{scene}/accuracy_{metric}.pdf",
    params:
        code=FIGURES_CODE,
    log:
        "results/{scene}/logs/accuracy_{metric}.log",
    script:
        "../scripts/accuracy_map.py"


rule error_vs_runtime:
    """Error against wall time per run, with the Pareto front and the reference's cost."""
    input:
        unpack(reference_input),
        metrics="results/{scene}/metrics.csv",
    output:
        png=report("reports/{scene}/error_vs_runtime.png", caption="../report/error_vs_runtime.rst",
                   category="{scene}", subcategory="cost", labels={"scene": "{scene}", "figure": "error vs run time"}),
        pdf="reports/{scene}/error_vs_runtime.pdf",
    params:
        code=FIGURES_CODE,
    log:
        "results/{scene}/logs/error_vs_runtime.log",
    script:
        "../scripts/error_vs_runtime.py"
