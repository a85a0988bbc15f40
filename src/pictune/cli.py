"""Command line: ``pictune run``, ``pictune info``, ``pictune plot``, ``pictune budget``, ``pictune scenes``,
``pictune compile``.

    pictune run --scene paper --method pic --h 0.005 --tau 0.0005 --ppc 8 --out run.nc
    pictune run --scene paper --method lagrangian --cells 2000 --out ref.nc
    pictune info run.nc
    pictune plot run.nc ref.nc --time 0.35 --out fig.png
    pictune run --scene paper --method pic --geometry rz --h 0.01 --tau 0.0012 --ppc 4 --out rz.nc
    pictune plot rz.nc ref.nc --field density --out rz.png
    pictune scenes
    pictune compile --part multid
    pictune budget --scene paper --set t_end=0.35 --metric-option shock_from=0.1 --h 0.0025 \
        --tau 0.000525 --ppc 16 --cache budget-refs --out budget.csv

Invalid input gives a one-line error naming the option and what is valid, exit status 2, and no
file is written. The result file is written atomically.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from . import __version__
from .budget import PROBES
from .grid import AXES
from .params import METHODS, REQUIRED, ParameterError, resolve
from .scenes import SceneError, get_scene, scene_names, valid_overrides

# The kernels by part: numba compiles a dispatcher with everything it calls, so one tiny run of each
# compiles them all (the multi-D step holds both grids, both kernels and every carrier).
COMPILE_PARTS = ("1d", "multid", "all")
# both time-step policies: a fixed step runs the solvers' advance, an adaptive one their advance_to
_STEPS = ((), (("timestep", "adaptive"),))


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
    _method_options(r, METHODS.values())
    i = sub.add_parser("info", help="a result file's parameters, verdict and provenance in a few lines")
    i.add_argument("run", help="result file (netCDF4, from pictune run or a study)")
    p = sub.add_parser("plot", help="the profiles of one or more result files at one time (as the paper's Fig. 2)")
    p.add_argument(
        "runs",
        nargs="+",
        metavar="RUN",
        help="result files, in any order: Lagrangian runs are drawn in black underneath, PIC runs in colour in the "
        "order given (pictune.plots.profiles)",
    )
    p.add_argument(
        "--time",
        type=float,
        default=None,
        help="snapshot time: each run's snapshot nearest to the first file's snapshot nearest this time "
        "(default: the first file's last snapshot)",
    )
    p.add_argument(
        "--field",
        default="density",
        help="a multi-D run's field for its colour map and rays (pictune.plots.multid; default density); "
        "the other files are 1-D references drawn beside its rays",
    )
    p.add_argument("--out", required=True, help="figure file (.png; a .pdf is written beside it)")
    sub.add_parser("scenes", help="list the scenes and their parameters")
    c = sub.add_parser(
        "compile",
        help="compile the solvers' numba kernels into numba's cache (NUMBA_CACHE_DIR), or load them when there: "
        "a tiny run of each (pictune.run.warm_up)",
    )
    c.add_argument(
        "--part",
        choices=COMPILE_PARTS,
        default="all",
        help="'1d' (the 1-D PIC and Lagrangian kernels), 'multid' (the (r, z) and 3-D kernels) or 'all' (default); "
        "`make kernels` compiles the two parts side by side in two processes",
    )
    b = sub.add_parser(
        "budget",
        help="the error budget of one PIC run against a Lagrangian reference: one controlled run per source "
        "(pictune.budget)",
    )
    b.add_argument("--scene", required=True, help=f"one of: {', '.join(scene_names())}")
    b.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a scene parameter")
    b.add_argument("--reference-cells", type=int, default=4000, help="zones of the Lagrangian reference (default 4000)")
    b.add_argument(
        "--probes",
        default=",".join(PROBES),
        help=f"comma-separated, any of: {', '.join(PROBES)} (default all; pictune.budget says what each switches)",
    )
    b.add_argument(
        "--metric-option",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a detector option as in a scene's metric_options, e.g. shock_from=0.1 (repeatable)",
    )
    b.add_argument("--cache", default=None, help="folder for the reference runs, reused when there (default: none)")
    b.add_argument("--out", default=None, help="CSV file of the rows (written atomically); the table is printed")
    _method_options(b, [METHODS["pic"]])
    return ap


def _method_options(parser, tables) -> None:
    """The options of the methods' parameters (pictune.params) on ``parser``."""
    seen = {}
    for table in tables:
        for name, p in table.items():
            seen.setdefault(name, p)
    for name, p in seen.items():
        default = "" if p.default is REQUIRED else f" (default {p.default})"
        # --geometry rz|xyz is the grid's other name (the multi-D grids: pictune.multid)
        flags = ("--grid", "--geometry") if name == "grid" else (f"--{name.replace('_', '-')}",)
        parser.add_argument(*flags, dest=name, default=None, help=p.description + default)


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
    try:
        ds = run(scene, args.method, out=out, **params)
    except ParameterError as exc:  # what only the grid can check (ppc = s^D, threads)
        raise CLIError(f"--{exc.key.replace('_', '-')}: {exc}") from None
    except SceneError as exc:
        raise CLIError(f"--scene: {exc}") from None
    a = ds.attrs
    print(
        f"{out}: {a['status']}{' (' + a['failure_reason'] + ')' if a['failure_reason'] else ''}, "
        f"{a['steps']} steps, {a['wall_seconds']:.3f} s"
    )
    return 0


def _budget(args) -> int:
    import pandas as pd

    from .atomic import atomic_write
    from .budget import Budget, BudgetError, budget, markdown
    from .metrics import DEFAULTS

    try:
        scene = get_scene(args.scene, **_scene_overrides(args.set))
    except SceneError as exc:
        raise CLIError(f"--scene: {exc}") from None
    given = {name: getattr(args, name) for name in METHODS["pic"] if getattr(args, name) is not None}
    try:
        params = resolve("pic", given)
    except ParameterError as exc:
        raise CLIError(f"--{exc.key.replace('_', '-')}: {exc}") from None
    if params["grid"] != "1d":
        raise CLIError(f"--grid {params['grid']!r} is invalid for budget; valid: '1d' (the reference is 1-D)")
    options = {}
    for item in args.metric_option:
        key, sep, value = item.partition("=")
        valid = (*DEFAULTS, "shock_from")
        if key not in valid or not sep:
            raise CLIError(f"--metric-option {item!r} is invalid; valid: KEY=VALUE with KEY one of {', '.join(valid)}")
        try:
            options[key] = float(value)
        except ValueError:
            raise CLIError(f"--metric-option {key}={value!r} is invalid; the value must be a number") from None
    if args.reference_cells < 2:
        raise CLIError(f"--reference-cells {args.reference_cells} is invalid; valid: an integer of at least 2")
    probes = [p for p in args.probes.split(",") if p]
    bad = [p for p in probes if p not in PROBES]
    if bad or not probes:
        raise CLIError(f"--probes {args.probes!r} is invalid; valid: a comma-separated list of {', '.join(PROBES)}")
    out = _check_out(args.out) if args.out else None
    try:
        rows = budget(Budget(scene, params, args.reference_cells, options, args.cache), probes)
    except BudgetError as exc:
        raise CLIError(f"--probes: {exc}") from None
    print(markdown(rows))
    if out is not None:
        atomic_write(out, lambda tmp: pd.DataFrame(rows).to_csv(tmp, index=False))
        print(f"{out}: {len(rows)} rows")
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


def _read(path):
    from .results import ResultError, read

    try:
        return read(path)
    except ResultError as exc:
        raise CLIError(str(exc)) from None


def _info(args) -> int:
    ds = _read(args.run)
    a = ds.attrs
    from .params import METHODS
    from .scenes import get_scene

    method = a.get("method", "?")
    table = METHODS.get(method, {})
    scene = {k[len("scene_") :]: v for k, v in a.items() if k.startswith("scene_")}
    changed = []
    for name, p in table.items():
        value = a.get(name, "")
        if value not in ("", None) and not (p.default is not REQUIRED and value == p.default):
            changed.append(f"{name}={value:g}" if isinstance(value, float) else f"{name}={value}")
    verdict = a.get("status", "?")
    if verdict != "ok" and a.get("failure_reason"):
        verdict += f" at t = {a.get('failure_time'):.4g} ({a.get('failure_reason')})"
    try:
        description = get_scene(a.get("scene", "")).description
    except Exception:  # a scene this version does not know
        description = ""
    from .plots import run_label

    size = f"{a.get('cells')} cells, {a.get('particles')} particles" if method == "pic" else f"{a.get('cells')} zones"
    lines = [
        f"{args.run}: {run_label(a, tex=False)}",
        f"  scene     {a.get('scene')} ({', '.join(f'{k}={v:g}' for k, v in scene.items())}, t_end={a.get('t_end'):g})"
        + (f": {description}" if description else ""),
        f"  options   {', '.join(changed) or 'all defaults'}",
        f"  verdict   {verdict}",
        f"  cost      {a.get('steps')} steps, {size}, {a.get('wall_seconds'):.3g} s",
        f"  snapshots {ds.sizes['time']}, t = {float(ds['time'][0]):g} to {float(ds['time'][-1]):g}",
        f"  made by   pictune {a.get('package_version')}, git {a.get('git_commit') or 'unknown'}, "
        f"code {a.get('code_hash')}",
    ]
    if method == "pic" and a.get("resampling", "none") != "none":
        resampled = (
            f"{a.get('splits')} splits, {a.get('merges')} merges, {a.get('particles_final')} particles at the end"
        )
        lines.insert(5, f"  resampled {resampled}, at least {a.get('particles_per_cell_min')} in a cell with mass")
    print("\n".join(lines))
    return 0


def _plot(args) -> int:
    out = _check_out(args.out)
    if out.suffix.lower() != ".png":
        raise CLIError(f"--out {args.out!r} is invalid; valid: a .png file name (a .pdf is written beside it)")
    datasets = [_read(path) for path in args.runs]
    from .plots import multid, profiles, save, snapshot_time

    t = snapshot_time(datasets[0], args.time)
    if datasets[0].attrs.get("grid", "1d") in AXES:
        if len(datasets) > 2 or any(d.attrs.get("grid", "1d") in AXES for d in datasets[1:]):
            raise CLIError("a multi-D run is drawn alone or with one 1-D reference run after it")
        try:
            fig = multid(datasets[0], args.field, t, reference=datasets[1] if len(datasets) > 1 else None)
        except ValueError as exc:
            raise CLIError(f"--field: {exc}") from None
        save(fig, out, tight=False)
        print(f"{out} (and {out.with_suffix('.pdf')}): {args.field} of {args.runs[0]} at t = {t:g}")
        return 0
    if args.time is not None and abs(t - args.time) > 1e-9 * max(1.0, abs(args.time)):
        print(f"pictune: no snapshot at t = {args.time:g} in {args.runs[0]}; drawing the nearest, t = {t:g}")
    save(profiles(datasets, t), out)
    print(f"{out} (and {out.with_suffix('.pdf')}): {len(datasets)} run(s) at t = {t:g}")
    return 0


def _compile(args) -> int:
    import time

    from .run import warm_up

    cache = os.environ.get("NUMBA_CACHE_DIR", "numba's default cache")
    for part in ("1d", "multid") if args.part == "all" else (args.part,):
        t0 = time.perf_counter()
        if part == "1d":
            warm_up(("pic", "lagrangian"), variants=_STEPS)
        else:
            warm_up(("pic",), grid="rz", variants=_STEPS)
        print(f"pictune: {part} kernels ready in {time.perf_counter() - t0:.1f} s ({cache})")
    return 0


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    commands = {
        "run": _run,
        "info": _info,
        "plot": _plot,
        "budget": _budget,
        "scenes": lambda _: _scenes(),
        "compile": _compile,
    }
    try:
        return commands[args.command](args)
    except CLIError as exc:
        print(f"pictune: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
