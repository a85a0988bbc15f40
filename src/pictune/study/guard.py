"""One study per folder: the guard that ``make study`` runs Snakemake through.

``python -m pictune.study.guard [snakemake arguments]`` runs ``snakemake`` with those arguments in
the current folder, and before it:

1. takes an exclusive lock on ``.snakemake/pictune-study.lock`` (``flock``). A second study in the
   same folder refuses at once, naming the process that holds the folder; the kernel releases the
   lock when that process ends, however it ends, so a killed study never leaves it behind.
2. removes Snakemake's own lock (``.snakemake/locks``) only when it is stale: no Snakemake process
   runs in this folder. A kill leaves that lock behind; a live Snakemake started by hand keeps it.
3. asks Snakemake to rerun (``--forcerun``) every job whose run files changed since its manifest
   recorded them (:func:`pictune.study.store.damaged`), so a truncated or overwritten run is solved
   again and everything downstream follows. The Snakefile warns about such files too, but cannot
   force a rerun itself (Snakemake reads its targets before it parses the Snakefile).

Exit status: Snakemake's, or 75 (EX_TEMPFAIL) when another study holds the folder.
"""

from __future__ import annotations

import argparse
import fcntl
import os
import subprocess
import sys
from pathlib import Path

import psutil
import yaml

from . import paths
from .configfile import load, merge, study_config
from .errors import ConfigError
from .jobserver import is_snakemake

LOCK = Path(".snakemake") / "pictune-study.lock"
BUSY = 75


def live_snakemake(folder=".") -> list[int]:
    """PIDs of running Snakemake processes whose working folder is ``folder`` (this process and its
    parents excluded)."""
    folder = Path(folder).resolve()
    mine = {os.getpid(), os.getppid()}
    pids = []
    for proc in psutil.process_iter(["pid", "cmdline", "cwd"]):  # a field it may not read is None
        pid, cmd, cwd = proc.info["pid"], proc.info["cmdline"] or [], proc.info["cwd"]
        if pid in mine or not cwd or not is_snakemake(cmd):
            continue
        if Path(cwd).resolve() == folder:
            pids.append(pid)
    return pids


def stale_lock(folder=".") -> bool:
    """Snakemake's lock exists but no Snakemake runs in ``folder``."""
    locks = Path(folder) / ".snakemake" / "locks"
    return locks.is_dir() and any(locks.iterdir()) and not live_snakemake(folder)


def damaged_jobs(plans: dict, folder=".") -> dict:
    """{manifest: [changed run files]} of the study ``plans`` (:func:`pictune.study.plan.plan`)
    in ``folder``."""
    from .store import damaged

    out = {}
    for p in plans.values():
        for m in paths.manifests(p):
            bad = damaged(m, root=folder)
            if bad:
                out[m] = bad
    return out


def _plans(config: dict, folder) -> dict:
    from .plan import plan
    from .schema import validate

    root = Path(__file__).resolve().parents[3]
    return plan(validate(study_config(config, root / "config" / "config.yaml"), root=root), root=folder)


def snakemake_study(args) -> tuple[dict, Path]:
    """The study config and the study folder that Snakemake's arguments ``args`` give: every
    ``--configfile`` (or ``--configfiles``; each may name several files, each may be repeated)
    merged in order as Snakemake merges them, and ``--directory`` (``-d``, else the current folder)."""
    ap = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    ap.add_argument("--configfile", "--configfiles", dest="files", nargs="+", action="extend", default=[])
    ap.add_argument("--directory", "-d", default=".")
    known, _ = ap.parse_known_args(args)
    config: dict = {}
    for f in known.files:
        merge(config, load(f))  # relative to this folder, as Snakemake reads them
    return config, Path(known.directory)


def main(argv=None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    snakemake = str(Path(sys.executable).parent / "snakemake")
    LOCK.parent.mkdir(exist_ok=True)
    fh = open(LOCK, "a+")
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        fh.seek(0)
        holder = fh.read().strip() or "another process"
        print(
            f"pictune: another study is running in {Path.cwd()} ({holder}); wait for it to finish or "
            f"stop it, then run again",
            file=sys.stderr,
        )
        return BUSY
    fh.seek(0)
    fh.truncate()
    fh.write(f"pid {os.getpid()}, started by: make study {' '.join(args)}\n")
    fh.flush()
    if stale_lock():
        print("pictune: removing Snakemake's lock left by a study that no longer runs", file=sys.stderr)
        subprocess.run([snakemake, *args, "--unlock"], check=False, capture_output=True)
    try:
        config, folder = snakemake_study(args)
        force = damaged_jobs(_plans(config, folder), folder)
    except (ConfigError, OSError, yaml.YAMLError):  # an invalid or unreadable config: Snakemake reports it
        force = {}
    for manifest, bad in force.items():
        print(f"pictune: {', '.join(bad)} changed since {manifest} recorded it; rerunning that job", file=sys.stderr)
    extra = ["--forcerun", *force] if force else []
    return subprocess.run([snakemake, *args, *extra]).returncode


if __name__ == "__main__":
    sys.exit(main())
