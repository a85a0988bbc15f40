"""How the study writes a file: atomically (:func:`pictune.atomic.atomic_write`: a temporary file in
the target's folder, then a rename), so that a crash or a kill leaves the old file or the new one,
never a half-written one. Every table, page and figure of a study is written through :func:`write`
(tests/test_atomic_outputs.py injects a crash into each writer's file writes).

A write first removes the temporary files a killed writer left for the same file: each output has
one job that writes it (Snakemake's rule), so none of them is another process's work in progress.
(The run cache, which jobs share, clears its own: :mod:`pictune.study.store`.)
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from ..atomic import atomic_write, remove_leftovers


def clear(path) -> None:
    """Remove the temporary files a killed writer of ``path`` left beside it."""
    path = Path(path)
    if path.parent.is_dir():
        remove_leftovers(path.parent, path.name)


def write(path, write_to: Callable[[Path], object]) -> Path:
    """Produce ``path`` by ``write_to(tmp)`` into a temporary file, then rename it (making the folder)."""
    clear(path)
    return atomic_write(path, write_to, make_folder=True)


def write_text(path, text: str) -> Path:
    """Write ``text`` to ``path`` (UTF-8) atomically."""
    return write(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


__all__ = ["clear", "write", "write_text"]
