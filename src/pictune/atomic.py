"""Atomic file writes: a temporary file in the target's folder, then a rename.

A crash or a kill at any point leaves either the old file or the new one, never a half-written
file; the temporary file is removed on any error. Temporary names start with a dot and end in
``.tmp`` (``.{name}.XXXX.tmp``), so :func:`remove_leftovers` can clear those a killed process left.
"""

from __future__ import annotations

import os
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

_UMASK = os.umask(0)
os.umask(_UMASK)


def atomic_write(path, write: Callable[[Path], object], *, make_folder: bool = False) -> Path:
    """Call ``write(tmp)`` to produce the file at a temporary path, then rename it to ``path``.

    Raises FileNotFoundError naming the folder when it does not exist (unless ``make_folder``).
    """
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if make_folder:
        folder.mkdir(parents=True, exist_ok=True)
    elif not folder.is_dir():
        raise FileNotFoundError(f"cannot write {path}: folder {folder} does not exist")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    os.close(fd)
    try:
        write(Path(tmp))
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; the result gets the usual permissions
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def remove_leftovers(folder, name: str = "*", older_than: float = 0.0) -> list[Path]:
    """Delete the temporary files of :func:`atomic_write` for ``name`` (``"*"``: for any name) left
    in ``folder`` (only those last modified more than ``older_than`` seconds ago).

    One listing of the folder with plain string tests: a glob pattern per name compiled a regular
    expression each time (0.8 ms a call; a study calls this for every run it stores). The random
    part :func:`tempfile.mkstemp` puts between has no dot, so the temporary file of ``p.nc.x.nc``
    is not taken for one of ``p.nc``."""
    prefix = "." if name == "*" else f".{name}."
    gone = []
    now = time.time()
    try:
        entries = list(os.scandir(folder))
    except FileNotFoundError:
        return gone
    for entry in entries:
        if not (entry.name.startswith(prefix) and entry.name.endswith(".tmp")):
            continue
        middle = entry.name[len(prefix) : -len(".tmp")]
        if not middle or (name != "*" and "." in middle):  # mkstemp's part has no dot: not another file's
            continue
        try:
            if now - entry.stat().st_mtime >= older_than:
                os.unlink(entry.path)
                gone.append(Path(entry.path))
        except FileNotFoundError:
            pass
    return gone


__all__ = ["atomic_write", "remove_leftovers"]
