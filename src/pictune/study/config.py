"""The study configuration: checks beyond the JSON schema, and the plan it implies.

``workflow/schemas/config.schema.yaml`` documents every key with its default and checks types and
ranges (``snakemake.utils.validate``). :func:`check` adds what a schema cannot express (h must
divide the domain, a metric must make sense for the scene and its reference, snapshots inside the
run) and :func:`plan` expands each enabled scene's sweep into points and batches.

Batches: the points of one variant, in order of h (coarse first), ppc and tau, grouped so that
each batch is expected to take about ``batch_seconds`` (and holds at most ``batch_size`` points):
cheap points share a job, so a job's fixed cost (start-up, imports, kernel loading) is paid once
for many of them, and an expensive point gets a job of its own. A batch is named after its first
and last h and a hash of its points, so an unchanged group keeps its name and its outputs. A sweep
change regroups the batches after the first point it touches; each regrouped batch takes the runs
it already has from the run cache (see :mod:`pictune.study.store`), so only new points are solved.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from ..params import LIMITS, PIC, ParameterError, resolve
from ..problems import METRICS, PROBLEMS, SERIES_METRICS
from ..scenes import SceneError, get_scene

NAME = re.compile(r"^[A-Za-z0-9_-]+$")


class ConfigError(ValueError):
    """An invalid study configuration; the message names the key, the value and what is valid."""


def exact_id(readable: str, *values) -> str:
    """``readable`` plus a hash of the exact ``values``: two different values never share an id,
    however they print (floats are hashed by ``repr``, which round-trips exactly)."""
    blob = json.dumps(values, sort_keys=True, default=repr)
    return f"{readable}-{hashlib.sha256(blob.encode()).hexdigest()[:10]}"


def _short(v) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


@dataclass(frozen=True)
class Point:
    """One PIC run of a sweep: its variant (a named set of PIC options), h, tau, ppc, and every PIC
    option other than h, tau and ppc (``extra``: the variant's and the sweep's fixed ones)."""

    h: float
    tau: float
    sigma: float
    ppc: int
    extra: tuple = ()  # other PIC parameters, as sorted (key, value) pairs
    variant: str = "pic"

    @property
    def id(self) -> str:
        """Readable prefix (variant, h, tau, ppc, rounded) and a hash of the exact parameters."""
        return exact_id(f"{self.variant}_h{_short(self.h)}_tau{_short(self.tau)}_ppc{self.ppc}", self.params())

    @property
    def adaptive(self) -> bool:
        """An adaptive time step: sigma is then its Courant number on max(c + |v|), and tau only the
        nominal step sigma h / c0 that places the run in the (h, tau) maps."""
        return dict(self.extra).get("timestep") == "adaptive"

    def params(self) -> dict:
        if self.adaptive:
            return {"h": self.h, "courant": self.sigma, "ppc": self.ppc, **dict(self.extra)}
        return {"h": self.h, "tau": self.tau, "ppc": self.ppc, **dict(self.extra)}


@dataclass(frozen=True, order=True)
class Pair:
    """A (variant, h, ppc) whose stability boundary is located (in tau, or in the Courant number of an
    adaptive step)."""

    variant: str
    h: float
    ppc: int


@dataclass
class ScenePlan:
    name: str
    problem: str
    overrides: dict
    reference: dict
    metrics: list
    options: dict
    snapshots: tuple
    limits: dict
    batches: dict = field(default_factory=dict)  # batch id -> list of Points
    variants: dict = field(default_factory=lambda: {"pic": ()})  # name -> sorted (key, value) PIC options
    boundary: dict | None = None  # bisection settings, or None when the scene does not locate tau_max
    boundary_batches: dict = field(default_factory=dict)  # bisection job id -> list of boundary_pairs ids
    tuning: dict | None = None  # tuning settings, or None
    paper_figures: bool = False
    step_axis: str = "sigma"  # the sweep's step axis: 'tau' (steps given) or 'sigma' (Courant numbers given)

    @property
    def has_reference_run(self) -> bool:
        """A Lagrangian reference: run by the workflow, or given as a file."""
        return self.reference["method"] in ("lagrangian", "file")

    def scene(self):
        """The package scene with the overrides and only the snapshots this plan needs."""
        return get_scene(self.problem, **self.overrides, snapshots=list(self.snapshots))

    @property
    def points(self):
        return [p for batch in self.batches.values() for p in batch]

    @property
    def error_columns(self) -> list:
        """The metrics table's error columns of this scene (each gets an accuracy map). The noise
        columns are errors as they stand: the run's grid-scale noise, relative and dimensionless,
        against references whose own is below 5e-5 (2000 zones and more; docs/metrics.md)."""
        cols = []
        for m in self.metrics:
            if m == "profiles":
                cols += [f"l1_{f}" for f in PROBLEMS[self.problem].profile_fields(self.reference["method"])]
            elif m == "cavity":
                cols += ["cavity_radius_err", "central_density_err", "central_temperature_err", "central_entropy_err"]
            elif m == "noise":
                cols += ["velocity_noise", "density_noise"]
            else:
                cols.append(f"{m}_err")
        return cols

    @property
    def boundary_pairs(self) -> dict:
        """{pair id: :class:`Pair`} of the (variant, h, ppc) whose tau_max is located: every one of
        the sweep, by variant, ppc, h. The id is exact (:func:`exact_id`): a file name for any h."""
        # A fixed-step variant is bisected in tau, an adaptive one in its Courant number.
        pairs = sorted({Pair(p.variant, p.h, p.ppc) for p in self.points}, key=lambda q: (q.variant, q.ppc, q.h))
        return {exact_id(f"{q.variant}-h{_short(q.h)}-ppc{q.ppc}", q.variant, q.h, q.ppc): q for q in pairs}

    def fingerprint(self) -> str:
        """Hash of everything but the sweep that a batch's numbers depend on."""
        blob = json.dumps(
            [self.problem, self.overrides, self.reference, self.metrics, self.options, self.snapshots, self.limits],
            sort_keys=True,
            default=str,
        )
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


def load(path) -> dict:
    """Read a YAML config with the safe loader (nothing in it is evaluated as code)."""
    with open(path) as fh:
        return yaml.safe_load(fh) or {}


def _err(key, value, valid):
    return ConfigError(f"config key '{key}': value {value!r} is invalid; valid: {valid}")


def _snapshot_times(t_end, dt, series):
    if not series:
        return (0.0, t_end)
    n = int(math.floor(t_end / dt + 1e-9))
    times = {round(k * dt, 12) for k in range(n + 1)} | {t_end}
    return tuple(sorted(times))


def plan(config: dict, root: Path | None = None) -> dict:
    """Check a (schema-validated, defaults filled) config and expand it into :class:`ScenePlan` s.

    Raises :class:`ConfigError` naming the key, the value and what is valid.
    """
    batch_size = config["batch_size"]
    batch_seconds = config["batch_seconds"]
    limits = config["limits"]
    variants = _variants(config.get("variants") or {})
    plans = {}
    for name, sc in config["scenes"].items():
        key = f"scenes.{name}"
        if not NAME.match(name):
            raise _err(key, name, "a scene name of letters, digits, '_' and '-' (it becomes a folder name)")
        if not sc.get("enabled", True):
            continue
        problem = sc["problem"]
        try:
            scene = get_scene(problem, **sc.get("overrides", {}))
        except SceneError as exc:
            raise ConfigError(f"config key '{key}.problem/overrides': {exc}") from None
        entry = PROBLEMS[problem]
        ref = dict(sc.get("reference") or {"method": entry.default_reference})
        if ref.get("method", "lagrangian") == "exact":
            ref = {"method": "exact"}
        elif ref.get("method") == "file":
            ref = {"method": "file", "path": ref.get("path")}
        else:
            ref = {"method": "lagrangian", **{k: v for k, v in ref.items() if k != "method"}}
        usable = entry.metrics_with(ref["method"])
        metrics = list(dict.fromkeys(sc.get("metrics") or [m for m in entry.default_metrics if m in usable]))
        for m in metrics:
            if m not in METRICS:
                raise _err(f"{key}.metrics", m, ", ".join(METRICS))
            if m not in entry.metrics_with("lagrangian"):
                raise _err(f"{key}.metrics", m, f"a metric of a scene with a shock ({problem!r} has none)")
        if ref["method"] == "file":
            ref["path"] = str(_project_file(f"{key}.reference.path", ref.get("path"), root))
        elif ref["method"] == "exact":
            if entry.exact is None:
                with_exact = [n for n, p in PROBLEMS.items() if p.exact]
                raise _err(
                    f"{key}.reference",
                    ref,
                    f"a Lagrangian reference ({problem!r} has no exact solution; "
                    f"exact solutions exist for {', '.join(with_exact)})",
                )
            missing = [m for m in metrics if m not in entry.exact_metrics]
            if missing:
                raise _err(
                    f"{key}.metrics",
                    missing[0],
                    f"with the exact reference of {problem!r}: {', '.join(sorted(entry.exact_metrics))}",
                )
        else:
            ref = {k: v for k, v in ref.items() if k != "path"}
            try:
                resolve("lagrangian", {k: v for k, v in ref.items() if k != "method"})
            except ParameterError as exc:
                raise ConfigError(f"config key '{key}.reference.{exc.key}': {exc}") from None
        t_end = scene.t_end
        series = any(m in SERIES_METRICS for m in metrics)
        if sc.get("snapshots"):
            bad = [t for t in sc["snapshots"] if not 0 <= t <= t_end]
            if bad:
                raise _err(f"{key}.snapshots", bad[0], f"times in [0, t_end = {t_end}]")
            snapshots = tuple(sorted({0.0, t_end, *map(float, sc["snapshots"])}))
        else:
            snapshots = _snapshot_times(t_end, sc.get("snapshot_dt", 0.01), series)
        options = {**config.get("metric_options", {}), **sc.get("metric_options", {})}
        if options.get("shock_from", 0.0) > t_end:
            raise _err(f"{key}.metric_options.shock_from", options["shock_from"], f"a time in [0, t_end = {t_end}]")
        sp = ScenePlan(
            name=name,
            problem=problem,
            overrides=dict(sc.get("overrides", {})),
            reference=dict(ref),
            metrics=metrics,
            options=options,
            snapshots=snapshots,
            limits=dict(limits),
        )
        names = sc["sweep"].get("variants") or list(variants)
        unknown = [v for v in names if v not in variants]
        if unknown:
            raise _err(f"{key}.sweep.variants", unknown[0], f"a variant of the study: {', '.join(variants)}")
        sp.variants = {v: variants[v] for v in dict.fromkeys(names)}
        sp.batches = _batches(key, scene, sc["sweep"], batch_size, batch_seconds, sp.variants, sp.limits)
        sp.step_axis = "tau" if sc["sweep"].get("tau") else "sigma"
        if sc.get("boundary", {}).get("enabled"):
            sp.boundary = dict(sc["boundary"])
            sp.boundary_batches = _boundary_batches(sp, batch_size, batch_seconds)
        if sc.get("tuning", {}).get("enabled"):
            sp.tuning = dict(sc["tuning"])
            for col in [*sp.tuning.get("combine", []), sp.tuning["budget_metric"]]:
                if col not in sp.error_columns:
                    raise _err(f"{key}.tuning", col, f"an error column of this scene: {', '.join(sp.error_columns)}")
        sp.paper_figures = bool(sc.get("paper_figures", False))
        if sp.paper_figures and (not sp.has_reference_run or not sp.tuning):
            raise _err(f"{key}.paper_figures", True, "true only with a Lagrangian reference and tuning enabled")
        plans[name] = sp
    if not plans:
        raise ConfigError("config key 'scenes': no scene is enabled; enable at least one")
    return plans


def _project_file(key, path, root):
    """A path inside the project (relative to ``root``, the project folder) that exists."""
    root = Path(root or ".").resolve()
    if not path:
        raise _err(key, path, "the path of a pictune result file inside the project")
    full = (root / path).resolve()
    if not full.is_relative_to(root):
        raise _err(key, path, f"a path inside the project folder {root}")
    if not full.is_file():
        raise _err(key, path, "an existing pictune result file (netCDF)")
    return full.relative_to(root)


# PIC options a variant may set: all but the sweep axes and the limits.
# PIC options a variant or a sweep's `pic:` may set: all but the sweep's axes (h, tau or sigma = the
# adaptive step's courant, ppc) and the limits (the study's `limits:`).
VARIANT_OPTIONS = tuple(k for k in PIC if k not in ("h", "tau", "courant", "ppc") and k not in LIMITS)


def _variants(given: dict) -> dict:
    """The study's variants, {name: sorted (key, value) options}, checked; 'pic' (the paper's
    method, no options) is always one of them unless the config defines it otherwise."""
    out = {"pic": ()}
    for name, opts in given.items():
        key = f"variants.{name}"
        if not NAME.match(str(name)):
            raise _err(key, name, "a variant name of letters, digits, '_' and '-' (it becomes part of file names)")
        opts = dict(opts or {})
        for k in opts:
            if k not in VARIANT_OPTIONS:
                raise _err(key, k, f"a PIC option: {', '.join(VARIANT_OPTIONS)}")
        try:
            step = {"courant": 1.0} if opts.get("timestep") == "adaptive" else {"tau": 1.0}
            resolve("pic", {"h": 1.0, "ppc": 1, **step, **opts})  # the options and how they combine
        except ParameterError as exc:
            raise ConfigError(f"config key '{key}.{exc.key}': {exc}") from None
        out[name] = tuple(sorted((k, PIC[k].check(v)) for k, v in opts.items()))
    return out


def _batches(key, scene, sweep, batch_size, batch_seconds, variants, limits):
    c0 = scene.ambient_sound_speed
    for k in ("h", "ppc"):
        if not sweep.get(k):
            raise _err(f"{key}.sweep.{k}", sweep.get(k), "a non-empty list")
    has_tau, has_sigma = bool(sweep.get("tau")), bool(sweep.get("sigma"))
    if has_tau == has_sigma:
        given = "both 'tau' and 'sigma'" if has_tau else "neither 'tau' nor 'sigma'"
        raise ConfigError(f"config key '{key}.sweep': {given} given; valid: exactly one of them, a non-empty list")
    for h in sweep["h"]:
        n = scene.length / h if h > 0 else float("nan")
        if not h > 0 or abs(n - round(n)) > 1e-9 * n:
            raise _err(f"{key}.sweep.h", h, f"a positive cell size that divides the domain length {scene.length}")
    extra = []
    for k, v in sorted(sweep.get("pic", {}).items()):
        if k not in VARIANT_OPTIONS:
            raise _err(f"{key}.sweep.pic", k, ", ".join(VARIANT_OPTIONS))
        try:
            extra.append((k, PIC[k].check(v)))
        except ParameterError as exc:
            raise ConfigError(f"config key '{key}.sweep.pic.{k}': {exc}") from None
    batches = {}
    for variant, options in variants.items():
        clash = [k for k, v in options if k in dict(extra) and dict(extra)[k] != v]
        if clash:
            raise _err(f"{key}.sweep.pic", clash[0], f"not also set, differently, by variant {variant!r}")
        opts = tuple(sorted({**dict(extra), **dict(options)}.items()))
        try:  # the variant's and the sweep's options together, as a run would resolve them
            step = {"courant": 1.0} if dict(opts).get("timestep") == "adaptive" else {"tau": 1.0}
            resolve("pic", {"h": 1.0, "ppc": 1, **step, **dict(opts)})
        except ParameterError as exc:
            raise ConfigError(f"config key '{key}.sweep' with variant {variant!r}: {exc}") from None
        pts = []
        for h in sorted(set(sweep["h"]), reverse=True):
            for ppc in sorted(set(sweep["ppc"])):
                if has_tau and dict(opts).get("timestep") == "adaptive":
                    raise _err(f"{key}.sweep.tau", sweep["tau"], f"sigma, the Courant number of variant {variant!r}, "
                               "whose time step is adaptive")  # fmt: skip
                if has_tau:
                    taus = [(float(t), c0 * t / h) for t in sorted(set(sweep["tau"]))]
                else:
                    taus = [(float(f"{s * h / c0:.10g}"), float(s)) for s in sorted(set(sweep["sigma"]))]
                pts += [Point(h, tau, sigma, ppc, opts, variant) for tau, sigma in taus]
        for group in _groups(pts, scene, batch_size, batch_seconds, limits):
            first, last = _short(group[0].h), _short(group[-1].h)
            name = f"{variant}-h{first}" + (f"-{last}" if last != first else "")
            batches[exact_id(name, [p.id for p in group])] = group
    return batches


def _groups(points, scene, batch_size, batch_seconds, limits):
    """``points`` in order, cut into consecutive groups of at most ``batch_size`` points whose
    expected seconds (:func:`pictune.study.resources.expected_seconds`) add up to at most
    ``batch_seconds``; a point expected to take longer alone is a group of its own."""
    from .resources import expected_seconds  # resources imports this module's Point

    speeds = scene.max_signal_speed(), scene.length, scene.t_end
    return _cut(points, [expected_seconds(p, *speeds, limits) for p in points], batch_size, batch_seconds)


def _cut(items, costs, size, seconds):
    """``items`` in order, cut into consecutive groups of at most ``size`` items whose ``costs`` add
    up to at most ``seconds``; an item that costs more alone is a group of its own."""
    groups, group, total = [], [], 0.0
    for item, cost in zip(items, costs):
        if group and (len(group) == size or total + cost > seconds):
            groups.append(group)
            group, total = [], 0.0
        group.append(item)
        total += cost
    return groups + ([group] if group else [])


# Bisections a bisection job holds at most. A job asks a scheduler for each bisection's worst case
# (pictune.study.resources.boundary_batch: the bracketing down to 2^-10 of the CFL step), so its
# request grows with every pair: config/paper.yaml's bisection jobs ask for 2.7 to 9 hours (`snakemake
# -n` lists them), where 21 pairs a job, as its cost alone would group them, asked for 13.5. Eight
# is also what the SLURM profile grouped into one cluster job before bisections were batched.
BISECTIONS_PER_JOB = 8


def _boundary_batches(sp, batch_size, batch_seconds):
    """The scene's bisections cut into jobs the way its sweep is: the (h, ppc) of one variant, in
    the order of :attr:`ScenePlan.boundary_pairs`, grouped so that a job is expected to take about
    ``batch_seconds`` (:func:`pictune.study.resources.expected_bisection_seconds`), so that cheap
    bisections share a job's fixed cost, and holds at most ``batch_size`` and
    :data:`BISECTIONS_PER_JOB` of them. A job is named after its variant and its first and last
    ppc, and a hash of its pairs."""
    from .resources import expected_bisection_seconds

    pairs = sp.boundary_pairs
    out = {}
    for variant in dict.fromkeys(q.variant for q in pairs.values()):
        ids = [i for i, q in pairs.items() if q.variant == variant]
        costs = [expected_bisection_seconds(sp, pairs[i]) for i in ids]
        for group in _cut(ids, costs, min(batch_size, BISECTIONS_PER_JOB), batch_seconds):
            first, last = pairs[group[0]].ppc, pairs[group[-1]].ppc
            name = f"{variant}-ppc{first}" + (f"-{last}" if last != first else "")
            out[exact_id(name, group)] = group
    return out


def job_key(*parts) -> str:
    """A short hash of a job's inputs that are not files (for Snakemake's params rerun trigger)."""
    return hashlib.sha256(json.dumps(parts, sort_keys=True, default=str).encode()).hexdigest()[:16]
