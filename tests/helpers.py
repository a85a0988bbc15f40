"""Helpers shared by the test modules (pytest puts tests/ on the import path)."""


def planned_jobs(out) -> dict:
    """{rule: jobs} from the table that `snakemake -n --quiet rules` prints (without the total)."""
    jobs = {}
    for line in out.stdout.splitlines():
        parts = line.split()
        if len(parts) == 2 and parts[1].isdigit() and parts[0] not in ("total", "job"):
            jobs[parts[0]] = int(parts[1])
    return jobs


def run_scene(sp, folder, cache):
    """Scene plan ``sp`` solved in ``folder`` as the workflow's jobs would: its reference
    (run_reference), every sweep batch (run_batch) and the metrics table (aggregate), the solver
    runs shared through the run cache ``cache``. Returns the metrics table (``folder/metrics.csv``)."""
    from pictune.study.sweep import run_batch, run_reference
    from pictune.study.tables import aggregate

    ref = folder / "reference.nc"
    run_reference(sp, ref, cache=cache)
    manifests = []
    for batch in sp.batches:
        out = folder / "batches" / f"{batch}.csv"
        run_batch(sp, batch, out, folder / "runs" / batch, reference_file=ref, cache=cache)
        manifests.append(out)
    return aggregate(sp, manifests, folder / "metrics.csv")
