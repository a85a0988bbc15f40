"""The run store: the one owner of stored solver runs.

Two layers:

- **Declared outputs.** A job that makes runs (a sweep batch, a bisection) declares the folder
  ``results/{scene}/runs/{job}/`` as a Snakemake ``directory()`` output, so ``snakemake --summary``,
  ``--list-changes`` and ``--delete-all-output`` see every run file, and Snakemake removes the
  folder before the job runs again. :meth:`RunStore.get` puts each run there.
- **A content-addressed cache** beneath them, ``results/.run-cache/{key}.nc``, where ``key`` hashes
  the scene (with its snapshot times), the method, the exact parameters and limits, the solver
  code (:func:`pictune.provenance.solver_hash`) and what else changes a run's numbers
  (:func:`environment`: the versions of numba, llvmlite and numpy, the C library, and the CPU the
  kernels are compiled for). A rerun job finds the runs it already made there (after a kill, or
  when a sweep change regroups its points) and links them into its fresh folder (a hard link: no
  copy, same file) instead of solving again. A key matches only a run made by the same code with the
  same inputs and libraries on the same kind of CPU, so a lock bump solves again; deleting the cache
  only costs time (``make clean`` does).

Every file is written atomically (:mod:`pictune.atomic`); temporary files a killed job left are
removed when a job opens the store. A run whose file no longer reads back completely is solved
again. Each manifest row records the size and modification time of its run file
(:func:`stamp`); :func:`damaged` finds the files changed since, so the workflow reruns their job.
"""

from __future__ import annotations

import csv
import hashlib
import json
import logging
import os
import platform
import shutil
from functools import lru_cache
from importlib.metadata import version
from pathlib import Path

from ..atomic import atomic_write, remove_leftovers
from ..provenance import solver_hash
from ..results import ResultError, read, write

log = logging.getLogger("pictune.study")

CACHE = Path("results") / ".run-cache"
STAMP_COLUMNS = ("run_file", "run_bytes", "run_mtime_ns")


# The libraries whose version can change a run's numbers: numba and llvmlite compile the kernels
# (code generation, and with fastmath's reassociation the order of sums), numpy makes the initial
# state and runs the drivers' array arithmetic. xarray and netCDF4 only store the float64 arrays
# (exactly); pandas, matplotlib and the rest come after the run (metrics, tables, figures), and a
# change there reruns its job through the code and params triggers, not through this cache.
LIBRARIES = ("numba", "llvmlite", "numpy")


@lru_cache(maxsize=1)
def environment() -> dict:
    """What besides the code and the inputs changes a run's numbers, for :func:`run_key`: the
    versions of :data:`LIBRARIES`, the C library (numba's math calls go to its libm), and the CPU
    the kernels are compiled for. Kernels with fastmath reassociation vectorise their sums to the
    width of the CPU's vector units, and numpy picks SIMD loops by the CPU's features, so one CPU's
    last bits are not another's: ``NUMBA_CPU_NAME`` and ``NUMBA_CPU_FEATURES`` when set (numba
    compiles for them), else the model and feature flags of /proc/cpuinfo (read, not imported:
    importing llvmlite to ask costs 0.14 to 0.35 s, measured with python -X importtime on this
    machine, which a job whose runs all come from the cache would pay), else the machine's name."""
    env = {name: version(name) for name in LIBRARIES}
    env["libc"] = "-".join(platform.libc_ver())
    if os.environ.get("NUMBA_CPU_NAME"):
        env["cpu"] = f"{os.environ['NUMBA_CPU_NAME']} {os.environ.get('NUMBA_CPU_FEATURES', '')}".strip()
    else:
        env["cpu"] = _cpuinfo() or f"{platform.machine()} {platform.processor()}".strip()
    return env


def _cpuinfo() -> str:
    """The first processor's model name and feature flags of /proc/cpuinfo, hashed ('' elsewhere)."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return ""
    first = text.split("\n\n")[0]
    keep = [line for line in first.splitlines() if line.split(":")[0].strip() in ("model name", "flags", "Features")]
    return hashlib.sha256("\n".join(keep).encode()).hexdigest()[:16] if keep else ""


def run_key(scene, method: str, params: dict) -> str:
    """Hash of everything a run's numbers depend on: the scene with its snapshot times, the
    method, the exact parameters (floats by ``repr``), the solver code and :func:`environment`."""
    blob = json.dumps(
        [scene.resolved(), list(scene.snapshots), method, params, solver_hash(), environment()],
        sort_keys=True,
        default=repr,
    )
    return hashlib.sha256(blob.encode()).hexdigest()[:24]


class RunStore:
    """The runs of one job, in ``folder`` (the job's declared output), backed by the cache."""

    def __init__(self, folder, cache=None):
        self.folder = Path(folder)
        self.cache = Path(cache) if cache is not None else CACHE
        for d in (self.folder, self.cache):
            d.mkdir(parents=True, exist_ok=True)
        # Temporary files killed jobs left in the cache, once a job: only old ones (another job may
        # be writing the same key this moment), and one listing of a folder that holds every run.
        remove_leftovers(self.cache, older_than=3600.0)

    def path(self, name: str) -> Path:
        return self.folder / f"{name}.nc"

    def has(self, name: str, scene, method: str, params: dict) -> bool:
        """Whether the cache holds this run (a cheap look: the file exists; :meth:`get` checks it)."""
        return (self.cache / f"{run_key(scene, method, params)}.nc").exists()

    def get(self, name: str, scene, method: str, params: dict):
        """The run ``name`` of ``method`` on ``scene`` with ``params``: from the cache when a
        complete run with the same key is there, else solved and stored. Returns (dataset, reused)."""
        key = run_key(scene, method, params)
        cached = self.cache / f"{key}.nc"
        remove_leftovers(self.folder, self.path(name).name)  # this run's, which a killed job left
        ds = None
        if cached.exists():
            try:
                ds = read(cached)
                if ds.attrs.get("run_key") != key:
                    log.warning("%s: holds another run (key %s); solving again", cached, ds.attrs.get("run_key"))
                    ds = None
            except ResultError as exc:
                log.warning("%s; solving again", exc)
                ds = None
        reused = ds is not None
        if not reused:
            from ..run import run  # the solvers (numba) are loaded only by a job that solves

            ds = run(scene, method, **params)
            ds.attrs["run_key"] = key
            write(ds, cached)
        self._link(cached, self.path(name))
        return ds, reused

    def _link(self, cached: Path, target: Path) -> None:
        """Put the cached run at ``target``: a hard link (a copy where links are impossible) made
        under a temporary name and renamed over it (:func:`pictune.atomic.atomic_write`), so that
        ``target`` is at every moment the old file or the new one."""

        def put(tmp: Path) -> None:
            tmp.unlink()  # the temporary name, free for the link
            try:
                os.link(cached, tmp)
            except OSError:  # another file system, or no hard links: a copy does the same job
                shutil.copyfile(cached, tmp)

        atomic_write(target, put)


def stamp(path) -> dict:
    """The columns a manifest row records for its run file: path, size, modification time."""
    st = Path(path).stat()
    return {"run_file": str(path), "run_bytes": st.st_size, "run_mtime_ns": st.st_mtime_ns}


def manifest_frame(rows):
    """A manifest's rows as a table whose stamp columns stay exact integers. Where a row has no run
    file (a point not run, a bisection that found no stable step) pandas would make the column
    float, and a float rounds a modification time in nanoseconds (about 1.8e18: 61 bits), so the
    run would look changed to :func:`damaged` forever after."""
    import pandas as pd

    df = pd.DataFrame(rows)
    for column in STAMP_COLUMNS[1:]:
        if column in df:
            df[column] = pd.array([row.get(column) for row in rows], dtype="Int64")
    return df


def damaged(manifest, root=".") -> list[str]:
    """Run files listed in ``manifest`` (a CSV with :data:`STAMP_COLUMNS`) that are missing or
    changed (size or modification time) since it was written; [] when the manifest does not exist."""
    manifest = Path(root) / manifest
    if not manifest.exists():
        return []
    with open(manifest, newline="") as fh:
        rows = list(csv.DictReader(fh))
    bad = []
    for row in rows:
        if not row.get("run_file"):
            continue
        run_file = Path(root) / row["run_file"]
        try:
            st = run_file.stat()
            changed = str(st.st_size) != row.get("run_bytes") or str(st.st_mtime_ns) != row.get("run_mtime_ns")
        except OSError:
            changed = True
        if changed:
            bad.append(row["run_file"])
    return bad


__all__ = [
    "RunStore",
    "run_key",
    "environment",
    "LIBRARIES",
    "stamp",
    "manifest_frame",
    "damaged",
    "CACHE",
    "STAMP_COLUMNS",
]
