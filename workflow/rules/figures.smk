# Maps and cost figures: one job per scene draws them all (imports and data loading once).
# Rules are generated per scene because each scene has its own list of accuracy maps.
from types import SimpleNamespace

for _scene, _plan in PLANS.items():
    _maps = [f"accuracy_{c}" for c in _plan.error_columns]
    # a multi-D scene's picture of each variant's run (pictune.study.figures.multid_runs)
    _pictures = [f"multid_{v}" for v in _plan.variants] if _plan.multid else []

    rule:
        name:
            f"figures_{_scene}"
        input:
            **reference_input(SimpleNamespace(scene=_scene)),
            **boundary_input(SimpleNamespace(scene=_scene)),
            metrics=paths.of(paths.METRICS, scene=_scene),
        output:
            stability=report(
                f"reports/{_scene}/stability_map.png",
                caption="../report/stability_map.rst",
                category=_scene,
                subcategory="maps",
                labels={"scene": _scene, "figure": "stability map"},
            ),
            cost=report(
                f"reports/{_scene}/error_vs_runtime.png",
                caption="../report/error_vs_runtime.rst",
                category=_scene,
                subcategory="cost",
                labels={"scene": _scene, "figure": "error vs run time"},
            ),
            maps=[
                report(
                    f"reports/{_scene}/{m}.png",
                    caption="../report/accuracy_map.rst",
                    category=_scene,
                    subcategory="maps",
                    labels={"scene": _scene, "figure": m.replace("_", " ")},
                )
                for m in _maps
            ],
            pictures=[
                report(
                    f"reports/{_scene}/{m}.png",
                    caption="../report/multid.rst",
                    category=_scene,
                    subcategory="multi-D run",
                    labels={"scene": _scene, "figure": m.replace("_", " ")},
                )
                for m in _pictures
            ],
            pdf=[
                p
                for f in ["stability_map", "error_vs_runtime", *_maps, *_pictures]
                for p in pdf(f"reports/{_scene}/{f}")
            ],
        log:
            f"results/{_scene}/logs/figures.log",
        benchmark:
            f"results/{_scene}/benchmarks/figures.tsv"
        threads: 1
        resources:
            **job_resources("figures", _scene),
        params:
            scene=_scene,
            columns=_plan.error_columns,
            code=code("figures"),
        script:
            "../scripts/figures.py"
