"""The plan written once and read by key: the workflow's main process plans the study and writes it
here; a job reads its scene's settings and its own batch only, so what a job pays for its plan does
not grow with the study.

The file is an SQLite table of pickled entries, in the study folder (``.snakemake/pictune-plan/``,
named by a hash of the config and of the planning code):

- ``config``: the digest of the validated config the plan is of (a job compares its own);
- ``scenes``: the names of the planned scenes;
- ``scene/<name>``: the scene's :class:`~pictune.study.model.ScenePlan` without its batches'
  points (their ids only), its bisection jobs and pairs included;
- ``batch/<name>/<id>``: the points of one sweep batch.

A plan read back holds its batches as :class:`StoredBatches`, a mapping that reads a batch when it
is looked up.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import pickle
import sqlite3
from collections.abc import Mapping
from pathlib import Path

from ..atomic import atomic_write
from ..provenance import source_hash

FOLDER = Path(".snakemake") / "pictune-plan"
ENV = "PICTUNE_PLAN"  # the plan file of the running workflow, for its jobs (set by workflow/rules/common.smk)
KEEP = 4  # plan files kept in a study folder (older ones are removed when a new one is written)


def config_digest(config: dict) -> str:
    """A hash of a validated config (what a plan is of)."""
    return hashlib.sha256(json.dumps(config, sort_keys=True, default=str).encode()).hexdigest()[:20]


def path_for(config: dict, folder=".") -> Path:
    """The plan file of ``config`` in the study ``folder``: named by the config and the code that plans."""
    key = hashlib.sha256(f"{config_digest(config)} {source_hash('pictune.study.plan')}".encode()).hexdigest()[:16]
    return Path(folder) / FOLDER / f"{key}.sqlite"


def write(plans: dict, config: dict, path) -> Path:
    """Write ``plans`` (:func:`pictune.study.plan.plan` of ``config``) to ``path`` (atomically)."""

    def put(tmp):
        with sqlite3.connect(tmp) as db:
            db.execute("CREATE TABLE plan (key TEXT PRIMARY KEY, value BLOB)")
            rows = [("config", pickle.dumps(config_digest(config))), ("scenes", pickle.dumps(list(plans)))]
            for name, sp in plans.items():
                head = dataclasses.replace(sp, batches=tuple(sp.batches))
                rows.append((f"scene/{name}", pickle.dumps(head, protocol=pickle.HIGHEST_PROTOCOL)))
                rows += [
                    (f"batch/{name}/{b}", pickle.dumps(pts, protocol=pickle.HIGHEST_PROTOCOL))
                    for b, pts in sp.batches.items()
                ]
            db.executemany("INSERT INTO plan VALUES (?, ?)", rows)
        db.close()

    path = atomic_write(path, put, make_folder=True)
    for old in sorted(Path(path).parent.glob("*.sqlite"), key=lambda p: p.stat().st_mtime)[:-KEEP]:
        old.unlink(missing_ok=True)
    return path


class StoredBatches(Mapping):
    """{batch id: points} of one scene of a plan file, each batch read when it is looked up."""

    def __init__(self, path, scene: str, ids):
        self.path, self.scene, self.ids = str(path), scene, tuple(ids)
        self._known = set(self.ids)

    def __getitem__(self, batch):
        if batch not in self._known:
            raise KeyError(batch)
        return _get(self.path, f"batch/{self.scene}/{batch}")

    def __iter__(self):
        return iter(self.ids)

    def __len__(self):
        return len(self.ids)


def _get(path, key):
    db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        row = db.execute("SELECT value FROM plan WHERE key = ?", (key,)).fetchone()
    finally:
        db.close()
    if row is None:
        raise KeyError(f"{path} has no entry {key!r}")
    return pickle.loads(row[0])


def read_scene(path, name: str):
    """The plan of scene ``name`` from the plan file ``path``, its batches read on demand."""
    head = _get(path, f"scene/{name}")
    return dataclasses.replace(head, batches=StoredBatches(path, name, head.batches))


def read(path) -> dict:
    """Every scene's plan from the plan file ``path`` (batches read on demand)."""
    return {name: read_scene(path, name) for name in _get(path, "scenes")}


def of(config: dict, path=None) -> Path | None:
    """The plan file of ``config`` if one is there for it: ``path``, else the one the workflow named
    (:data:`ENV`); None when there is none or it is of another config."""
    path = path or os.environ.get(ENV)
    if not path or not Path(path).is_file():
        return None
    try:
        return Path(path) if _get(path, "config") == config_digest(config) else None
    except (sqlite3.Error, KeyError):
        return None


__all__ = ["FOLDER", "ENV", "config_digest", "path_for", "write", "read", "read_scene", "of", "StoredBatches"]
