"""Where a study's core time goes, for any study config: ``make bench`` measures the default study
this way (:func:`benchmarks.__main__.bench_study`); this runs it for the study you give.

    .venv/bin/python -m benchmarks.study --configfile config/paper.yaml   # writes results/bench/study-paper.json

The study runs in a fresh temporary folder (nothing of yours is reused or overwritten) with numba's
cache of this checkout, and prints its wall time, solver time, the share of the cores' time outside
the solvers and the cores' utilisation.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from .__main__ import ROOT, _commit, bench_study


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.study", description=__doc__.split("\n\n")[0])
    ap.add_argument("--configfile", default=str(ROOT / "config" / "config.yaml"), help="the study's config")
    ap.add_argument("--cores", type=int, default=2, help="cores given to Snakemake (default 2)")
    ap.add_argument("--out", default=None, help="JSON written (default results/bench/study-<config name>.json)")
    args = ap.parse_args(argv)
    config = Path(args.configfile)
    if not config.is_file():
        ap.error(f"--configfile {args.configfile!r}: no such file; give a study config such as config/paper.yaml")
    if args.cores < 1:
        ap.error(f"--cores {args.cores}: give a whole number of cores, 1 or more")
    result = {"config": str(config), "commit": _commit(), **bench_study(args.cores, config.resolve())}
    out = Path(args.out) if args.out else ROOT / "results" / "bench" / f"study-{config.stem}.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1) + "\n")
    print(
        f"{config}: {result['study_jobs']} jobs in {result['study_wall_seconds']:.1f} s on {args.cores} cores, "
        f"{result['study_solver_seconds']:.1f} s solving; outside the solvers "
        f"{result['study_outside_solver_fraction']:.3f} of the cores' time "
        f"({result['study_outside_core_seconds']:.1f} core-seconds), utilisation "
        f"{result['core_utilisation']:.3f} (written to {out})"
    )
    return result


if __name__ == "__main__":
    main()
