"""Command line: ``pictune run``, ``pictune scenes``.

    pictune run --scene paper --method pic --h 0.005 --tau 0.0005 --ppc 8 --out run.nc
    pictune run --scene paper --method lagrangian --cells 2000 --out ref.nc
    pictune scenes

Invalid input gives a one-line error naming the option and what is valid, exit status 2, and no
file is written. The result file is written atomically.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from . import __version__
from .params import METHODS, REQUIRED, ParameterError, resolve
from .scenes import SceneError, get_scene, scene_names, valid_overrides


class CLIError(Exception):
    """A one-line user error."""


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="pictune", description=__doc__.split("\n\n")[0])
    ap.add_argument("--version", action="version", version=f"pictune {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run one solver on one scene and write a netCDF result")
    r.add_argument("--scene", required=True, help=f"one of: {', '.join(scene_names())}")
    r.add_argument("--method", required=True, help=f"one of: {', '.join(METHODS)}")
    r.add_argument("--out", required=True, help="result file (netCDF4); written atomically")
    r.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scene parameter, e.g. --set A=100 --set t_end=0.2 (repeatable)",
    )
    seen = {}
    for table in METHODS.values():
        for name, p in table.items():
            seen.setdefault(name, p)
    for name, p in seen.items():
        default = "" if p.default is REQUIRED else f" (default {p.default})"
        r.add_argument(f"--{name.replace('_', '-')}", dest=name, default=None, help=p.description + default)
    sub.add_parser("scenes", help="list the scenes and their parameters")
    return ap


def _scene_overrides(items):
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise CLIError(f"--set {item!r} is invalid; expected KEY=VALUE")
        try:
            out[key] = float(value) if key != "snapshots" else [float(t) for t in value.split(",")]
        except ValueError:
            raise CLIError(f"--set {key}={value!r} is invalid; the value must be a number") from None
    return out


def _check_out(path: str) -> Path:
    out = Path(path)
    folder = out.parent if str(out.parent) else Path(".")
    if out.is_dir():
        raise CLIError(f"--out {path!r} is a folder; give a file name")
    if not folder.is_dir():
        raise CLIError(f"--out {path!r}: folder {str(folder)!r} does not exist")
    if not os.access(folder, os.W_OK):
        raise CLIError(f"--out {path!r}: folder {str(folder)!r} is not writable")
    return out


def _run(args) -> int:
    from .run import run  # heavy imports (numba kernels) only when a run is asked for

    if args.method not in METHODS:
        raise CLIError(f"--method {args.method!r} is invalid; valid: {', '.join(METHODS)}")
    try:
        scene = get_scene(args.scene, **_scene_overrides(args.set))
    except SceneError as exc:
        raise CLIError(f"--scene: {exc}") from None
    given = {name: getattr(args, name) for name in METHODS[args.method] if getattr(args, name) is not None}
    stray = [
        name
        for table in METHODS.values()
        for name in table
        if name not in METHODS[args.method] and getattr(args, name, None) is not None
    ]
    if stray:
        raise CLIError(
            f"--{stray[0].replace('_', '-')} does not apply to --method {args.method}; "
            f"valid options: {', '.join('--' + n.replace('_', '-') for n in METHODS[args.method])}"
        )
    try:
        params = resolve(args.method, given)
    except ParameterError as exc:
        raise CLIError(f"--{exc.key.replace('_', '-')}: {exc}") from None
    if args.method == "pic":
        from .pic import mesh

        try:
            mesh(scene, params["h"])
        except ValueError as exc:
            raise CLIError(f"--h: {exc}") from None
    out = _check_out(args.out)
    ds = run(scene, args.method, out=out, **params)
    a = ds.attrs
    print(
        f"{out}: {a['status']}{' (' + a['failure_reason'] + ')' if a['failure_reason'] else ''}, "
        f"{a['steps']} steps, {a['wall_seconds']:.3f} s"
    )
    return 0


def _scenes() -> int:
    for name in scene_names():
        s = get_scene(name)
        print(f"{name:10s} {s.description}")
        print(
            f"{'':10s} parameters: "
            + ", ".join(
                f"{k}={getattr(s, k, s.params.get(k))}"
                for k in valid_overrides(name)
                if k not in ("snapshots", "snapshot_dt")
            )
        )
    return 0


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    try:
        return _run(args) if args.command == "run" else _scenes()
    except CLIError as exc:
        print(f"pictune: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
