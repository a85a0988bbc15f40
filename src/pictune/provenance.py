"""Where a result comes from: the package version, the git commit, and hashes of source code.

Rerun triggers are derived from the import graph, never from hand-written file lists: the hash of
a module covers its own source and the source of every package module it imports, directly or
through others, at module level or inside a function (a lazy import counts like any other). So an
edit of any module changes the hash of every job that can execute it, and of no other job.

Only modules of this package are followed; third-party libraries are pinned by requirements.lock
and recorded by their version in the package metadata.

Parsing every module for its imports and its normalised source takes about a second, and every
Snakemake start (the workflow's, and on a cluster each job's twice) and every job needs the hashes.
So each file's results are kept across processes in ``__pycache__/pictune-provenance.json`` beside
the sources, keyed by the sha256 of the file's bytes (reading and hashing the sources takes a few
milliseconds; parsing them is what costs): a file whose bytes differ in any way is parsed again,
however quickly after the last edit. Where that folder cannot be written, nothing is kept and every
process parses.
"""

from __future__ import annotations

import ast
import atexit
import contextlib
import functools
import hashlib
import json
import os
import subprocess
from pathlib import Path

from . import __version__

PACKAGE = "pictune"
ROOT = Path(__file__).resolve().parent  # src/pictune


def module_file(name: str) -> Path:
    """The source file of package module ``name`` ('pictune.study.store' or 'pictune.kernels')."""
    parts = name.split(".")
    if parts[0] != PACKAGE:
        raise ValueError(f"{name!r} is not a module of package {PACKAGE!r}")
    base = ROOT.joinpath(*parts[1:])
    for path in (base.with_suffix(".py"), base / "__init__.py"):
        if path.is_file():
            return path
    raise ModuleNotFoundError(f"no source file for module {name!r} under {ROOT}")


@functools.cache
def _is_module(name: str) -> bool:
    try:
        module_file(name)
    except (ModuleNotFoundError, ValueError):
        return False
    return True


def _package_of(name: str) -> str:
    return name if module_file(name).name == "__init__.py" else name.rpartition(".")[0]


def _parents(name: str) -> list[str]:
    """'pictune.study.store' -> ['pictune', 'pictune.study']: importing a module runs its packages."""
    parts = name.split(".")
    return [p for p in (".".join(parts[:i]) for i in range(1, len(parts))) if _is_module(p)]


# ------------------------------------------------------------ per-file results kept across processes
CACHE_FILE = ROOT / "__pycache__" / "pictune-provenance.json"
_kept: dict | None = None  # {path: {"bytes": sha256 of the file, "digest": ..., "imports": [...]}}
_dirty = False


def _entry(path: Path) -> dict:
    """The kept results of source file ``path``, emptied when the file's bytes have changed."""
    global _kept
    if _kept is None:
        try:
            _kept = json.loads(CACHE_FILE.read_text())
        except (OSError, ValueError):  # none yet, or damaged: parse what is asked for
            _kept = {}
        if not isinstance(_kept, dict):
            _kept = {}
    key, sha = str(path), hashlib.sha256(path.read_bytes()).hexdigest()
    entry = _kept.get(key)
    if not isinstance(entry, dict) or entry.get("bytes") != sha:
        entry = _kept[key] = {"bytes": sha}
    return entry


def _keep(path: Path, field: str, value):
    global _dirty
    _entry(path)[field] = value
    _dirty = True
    return value


def _save() -> None:
    """Write the kept results (at exit, when something new was computed): atomically, by a rename, so
    that processes writing at once leave one complete file; failures are ignored (nothing kept)."""
    if not _dirty or _kept is None:
        return
    tmp = CACHE_FILE.with_name(f"{CACHE_FILE.name}.{os.getpid()}.tmp")
    try:
        tmp.parent.mkdir(exist_ok=True)
        tmp.write_text(json.dumps(_kept, sort_keys=True))
        os.replace(tmp, CACHE_FILE)
    except OSError:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)


atexit.register(_save)


@functools.cache
def _tree(name: str) -> ast.Module:
    """The syntax tree of package module ``name`` (parsed once per process)."""
    return ast.parse(module_file(name).read_text(), filename=str(module_file(name)))


def imports_of(name: str, tree: ast.AST | None = None) -> set[str]:
    """Package modules that module ``name`` imports anywhere in its source (or in ``tree``)."""
    if tree is None:
        return set(_module_imports(name))
    return _imports(name, tree)


@functools.cache
def _module_imports(name: str) -> frozenset:
    path = module_file(name)
    kept = _entry(path).get("imports")
    if kept is None:
        kept = _keep(path, "imports", sorted(_imports(name, _tree(name))))
    return frozenset(kept)


def _imports(name: str, tree: ast.AST) -> set[str]:
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.split(".")[0] == PACKAGE)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = _package_of(name).split(".")
                base = base[: len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if mod.split(".")[0] != PACKAGE:
                continue
            found.add(mod)
            # `from . import metrics` imports a module; `from .results import read` a name.
            found.update(f"{mod}.{a.name}" for a in node.names if _is_module(f"{mod}.{a.name}"))
    return {m for m in found if _is_module(m)}


@functools.cache
def closure(*names: str) -> tuple[str, ...]:
    """Every package module that importing ``names`` can execute, sorted (the names included)."""
    seen: set[str] = set()
    todo = list(names)
    while todo:
        mod = todo.pop()
        if mod in seen:
            continue
        seen.add(mod)
        todo += [m for m in (*imports_of(mod), *_parents(mod)) if m not in seen]
    return tuple(sorted(seen))


def normalised_source(path) -> str:
    """The code of a source file without its comments, docstrings and layout (its syntax tree with
    docstrings removed): what the hashes cover, so that editing prose reruns nothing."""
    tree = ast.parse(Path(path).read_text())
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if (
            isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef))
            and body
            and isinstance(body[0], ast.Expr)
            and isinstance(body[0].value, ast.Constant)
            and isinstance(body[0].value.value, str)
        ):
            node.body = body[1:] or [ast.Pass()]
    return ast.dump(tree, include_attributes=False)


@functools.cache
def _module_digest(mod: str) -> str:
    path = module_file(mod)
    kept = _entry(path).get("digest")
    if kept is None:
        kept = _keep(path, "digest", hashlib.sha256(normalised_source(path).encode()).hexdigest())
    return kept


def _hash(modules) -> str:
    h = hashlib.sha256(__version__.encode())
    for mod in sorted(set(modules)):
        h.update(mod.encode())
        h.update(_module_digest(mod).encode())
    return h.hexdigest()[:16]


@functools.cache
def source_hash(*names: str) -> str:
    """sha256 (16 hex digits) of the package version and the source of :func:`closure` (names)."""
    return _hash(closure(*names))


def function_imports(module: str, function: str) -> tuple[str, ...]:
    """Package modules that function ``function`` of ``module`` can execute: the module's own
    top-level imports, the imports inside the function, and those of the module's functions it
    calls by name (followed recursively). For entry points whose functions import only what they
    need (the workflow's jobs, :mod:`pictune.study.jobs`)."""
    tree = _tree(module)
    functions = {n.name: n for n in tree.body if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))}
    if function not in functions:
        raise ValueError(f"module {module!r} has no function {function!r}; it has: {', '.join(functions)}")
    top = ast.Module(body=[n for n in tree.body if isinstance(n, (ast.Import, ast.ImportFrom))], type_ignores=[])
    found = imports_of(module, top)
    seen, todo = set(), [function]
    while todo:
        fn = todo.pop()
        if fn in seen:
            continue
        seen.add(fn)
        found |= imports_of(module, functions[fn])
        todo += [
            n.func.id
            for n in ast.walk(functions[fn])
            if isinstance(n, ast.Call) and isinstance(n.func, ast.Name) and n.func.id in functions
        ]
    return tuple(sorted(found))


def entry_modules(module: str, function: str) -> tuple[str, ...]:
    """Every package module that calling ``module.function`` can execute: ``module`` itself and the
    closure of what that function imports (not of the module's other functions)."""
    used = tuple(m for m in function_imports(module, function) if m != module)
    return tuple(sorted({module, *_parents(module), *closure(*used)}))


@functools.cache
def entry_hash(module: str, function: str) -> str:
    """Code hash of the entry point ``module.function`` (:func:`entry_modules`)."""
    return _hash(entry_modules(module, function))


def solver_hash() -> str:
    """Code hash of the solvers: everything :func:`pictune.run.run` can execute. A stored run
    whose recorded hash differs was made by other code."""
    return source_hash("pictune.run")


@functools.lru_cache(maxsize=1)
def git_commit() -> str:
    """The commit of the source tree the package runs from, or '' when it is not a git checkout."""
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return ""
    return out.stdout.strip() if out.returncode == 0 else ""


__all__ = [
    "closure",
    "source_hash",
    "function_imports",
    "entry_modules",
    "entry_hash",
    "solver_hash",
    "git_commit",
    "module_file",
]
