"""Helpers shared by the test modules (pytest puts tests/ on the import path)."""


def planned_jobs(out) -> dict:
    """{rule: jobs} from the table that `snakemake -n --quiet rules` prints (without the total)."""
    jobs = {}
    for line in out.stdout.splitlines():
        parts = line.split()
        if len(parts) == 2 and parts[1].isdigit() and parts[0] not in ("total", "job"):
            jobs[parts[0]] = int(parts[1])
    return jobs
