"""The error budget of a PIC member on a scene with a Lagrangian reference: which source sets its error.

A *member* is one PIC run: its resolved parameters (:func:`pictune.params.resolve`) on a scene.
Each *probe* is a controlled measurement that isolates one source of the member's error, by
measuring that source alone or by switching it off (or halving it) in an otherwise identical run:

``member``
    the member itself, against the reference of ``cells`` zones.
``reference``
    the reference's own error: the reference of ``cells`` zones measured against one of twice as
    many zones (the same scheme, the same detectors).
``core_average``
    the metric's core average on the member's cells: the reference's profile averaged onto the
    member's cells (mass and internal energy conserved zone by zone, :func:`zones_to_cells`) and
    measured by the same detectors, against the reference measured on its own zones. Only the
    detectors of one profile (cavity radius, central values) have this error.
``initial``
    the initial state as the particles represent it: the member's grid at t = 0 against the
    reference's initial profile averaged onto the same cells (so the core average is not counted
    twice). Its central entropy is the error the particles carry from the start.
``energy_remap``
    the member with the energy remap switched: the adiabat carrier (``energy_carrier='entropy'``)
    for a member that remaps its energy, the total-energy carrier for one that does not. The
    difference from the member is the remap's share.
``velocity_remap``
    the member with half its velocity remap: PIC/FLIP blend with flip_fraction (1 + alpha) / 2 for
    a member of flip_fraction alpha (PIC is alpha 0). The difference from the member is about half
    the remap's share. For a member that remaps its energy too (the total and internal carriers),
    the blend halves that remap as well. XPIC and APIC members have no such probe (refused by name).
``noise``
    the member on a jittered particle layout (jitter 0.5) with three seeds: the spread (largest
    minus smallest) of each error over the seeds. The member's own even layout has no random part.
``refinement``
    the member at h / 2 with the same Courant number (tau / 2, or the same ``courant``) and ppc:
    every error that falls with h changes, stage one's truncation among them.

:func:`budget` runs the probes asked for and returns one row per probe run (the noise probe has one
row per seed and a row ``noise`` with the spreads); ``pictune budget`` is its command line, and
docs/findings.md quotes its tables with the command that made each.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
from pathlib import Path

import numpy as np

from .params import ParameterError, resolve
from .study.columns import AGREEMENT

# pictune.metrics and pictune.results (xarray) are imported where they are used: the command line
# imports this module for PROBES alone.

PROBES = ("member", "reference", "core_average", "initial", "energy_remap", "velocity_remap", "noise", "refinement")
# The errors every row gives: those of agreement in detail (relative; the study's columns of the
# same names, docs/metrics.md).
ERRORS = AGREEMENT
# The detectors of one profile: the only errors the core-average and initial probes have.
PROFILE_ERRORS = ("cavity_radius_err", "central_density_err", "central_temperature_err", "central_entropy_err")
NOISE_SEEDS = (1, 2, 3)
NOISE_JITTER = 0.5
WANTED = ("shock_radius", "front_speed", "cavity", "noise")


class BudgetError(ValueError):
    """A probe that does not apply to the member, named with the reason."""


def zone_edges(ds, j: int, geometry: str) -> np.ndarray:
    """Edges of a Lagrangian run's zones at snapshot ``j``, rebuilt from each zone's mass: the zones
    start uniform on [0, L] (:mod:`pictune.lagrangian`), and a zone's volume is its mass over its
    density, so r_{i+1}^k = r_i^k + (R_{i+1}^k - R_i^k) rho_i(0) / rho_i(t) (k = 3 spherical, 1 planar)."""
    k = 3 if geometry == "spherical" else 1
    n = ds.sizes["r"]
    x0 = ds["position"].values[0] if "position" in ds else ds["r"].values
    length = float(x0[-1] + x0[0])  # uniform zones: the last centre is L - dr/2, the first dr/2
    edges0 = np.linspace(0.0, length, n + 1)
    dv = np.diff(edges0**k) * ds["density"].values[0] / ds["density"].values[j]
    return np.concatenate([[0.0], np.cumsum(dv)]) ** (1.0 / k)


def zones_to_cells(edges, density, energy, cell_edges, geometry: str):
    """Average a profile of zones (``edges``, uniform ``density`` and specific ``energy`` in each)
    onto the cells ``cell_edges``: each cell gets the mass and internal energy of the parts of the
    zones it holds, so both totals are kept to round-off. Returns (density, specific energy) per cell;
    a cell beyond the zones gets NaN."""
    k = 3 if geometry == "spherical" else 1
    ze, ce = np.asarray(edges, float) ** k, np.asarray(cell_edges, float) ** k  # volume coordinates
    mass = np.concatenate([[0.0], np.cumsum(density * np.diff(ze))])
    heat = np.concatenate([[0.0], np.cumsum(density * energy * np.diff(ze))])
    # Mass and heat are linear in the volume coordinate inside a zone: interpolate their running sums.
    m, q = np.diff(np.interp(ce, ze, mass)), np.diff(np.interp(ce, ze, heat))
    vol = np.diff(ce)
    inside = ce[1:] <= ze[-1] * (1 + 1e-12)
    with np.errstate(invalid="ignore", divide="ignore"):
        rho = np.where(inside, m / vol, np.nan)
        eps = np.where(inside & (m > 0), q / m, np.nan)
    return rho, eps


def profile_values(x, density, temperature, scene, options) -> dict:
    """Cavity radius and central density, temperature and entropy of one profile (the study's detectors)."""
    from . import metrics

    opt = {**metrics.DEFAULTS, **options}
    out = metrics.cavity(x, density, temperature, scene.ambient["density"], scene.geometry, opt["core_radius"])
    out["central_entropy"] = metrics.central_entropy(
        x, density, temperature, scene.geometry, scene.gamma, opt["core_radius"]
    )
    return out


def _rel_errors(values: dict, ref: dict) -> dict:
    out = {}
    for key in PROFILE_ERRORS:
        name = key[: -len("_err")]
        v, r = values.get(name, np.nan), ref.get(name, np.nan)
        out[key] = float(abs(v - r) / abs(r)) if np.isfinite(v) and np.isfinite(r) and r != 0 else np.nan
    return out


def averaged_reference(ref_ds, scene, h: float, j: int, options) -> dict:
    """The detectors of one profile on the reference's snapshot ``j`` averaged onto cells of width h."""
    edges = zone_edges(ref_ds, j, scene.geometry)
    eps = ref_ds["specific_internal_energy"].values[j]
    n = int(round(scene.length / h))
    cells = np.linspace(0.0, scene.length, n + 1)
    rho, e = zones_to_cells(edges, ref_ds["density"].values[j], eps, cells, scene.geometry)
    temp = (scene.gamma - 1.0) * e  # T = P / rho = (gamma - 1) eps
    return profile_values(0.5 * (cells[1:] + cells[:-1]), rho, temp, scene, options)


def _zone_values(ds, scene, j: int, options) -> dict:
    x = ds["position"].values[j] if "position" in ds else ds["r"].values
    return profile_values(x, ds["density"].values[j], ds["temperature"].values[j], scene, options)


@dataclasses.dataclass
class Budget:
    """What :func:`budget` measures with: the scene, the member's parameters, the reference."""

    scene: object
    params: dict
    cells: int = 4000
    options: dict = dataclasses.field(default_factory=dict)
    cache: Path | None = None

    def reference_file(self, cells: int) -> Path | None:
        if self.cache is None:
            return None
        s = self.scene
        key = repr((s.name, sorted(s.params.items()), tuple(float(t) for t in s.snapshots), cells))
        return Path(self.cache) / f"lagrangian_{s.name}_{cells}_{hashlib.sha256(key.encode()).hexdigest()[:12]}.nc"

    def reference(self, cells: int):
        """A Lagrangian run of ``cells`` zones, read from the cache folder when it is there."""
        from .results import read
        from .run import run

        path = self.reference_file(cells)
        if path is not None and path.exists():
            return read(path)
        if path is not None:
            os.makedirs(path.parent, exist_ok=True)
        return run(self.scene, "lagrangian", cells=cells, out=path)


def probe_params(params: dict, probe: str) -> list[tuple[str, dict]]:
    """The runs a probe makes, each (label, parameters): the member's parameters with one thing changed."""
    p = dict(params)
    if probe == "member":
        return [("member", p)]
    if probe == "energy_remap":
        carrier = "total" if p["energy_carrier"] == "entropy" else "entropy"
        q = {**p, "energy_carrier": carrier}
        if carrier != "entropy":  # the entropy carrier's own options go with it
            q["shock_threshold"] = q["shock_width"] = q["shock_detector"] = q["drift_correction"] = None
        return [("energy_remap", q)]
    if probe == "velocity_remap":
        if p["transfer"] not in ("pic", "blend", "flip"):
            raise BudgetError(
                f"probe 'velocity_remap' does not apply to transfer = {p['transfer']!r}; valid: a member of "
                "transfer 'pic', 'blend' or 'flip' (its velocity remap is the share 1 - flip_fraction)"
            )
        if p["transfer"] == "flip":
            raise BudgetError("probe 'velocity_remap': transfer = 'flip' has no velocity remap to halve")
        alpha = float(p["flip_fraction"])
        return [("velocity_remap", {**p, "transfer": "blend", "flip_fraction": 0.5 * (1.0 + alpha)})]
    if probe == "noise":
        return [(f"noise_seed{s}", {**p, "jitter": NOISE_JITTER, "seed": s}) for s in NOISE_SEEDS]
    if probe == "refinement":
        q = {**p, "h": 0.5 * p["h"]}
        if p.get("timestep", "fixed") == "fixed":
            q["tau"] = 0.5 * p["tau"]
        return [("refinement", q)]
    raise BudgetError(f"probe {probe!r} makes no PIC run")


def _clean(params: dict) -> dict:
    """Parameters as given to :func:`pictune.run.run`: the resolved ones without those recorded as None."""
    return {k: v for k, v in params.items() if v is not None}


def budget(b: Budget, probes=PROBES) -> list[dict]:
    """Run the probes (see the module docstring) and return their rows: ``probe``, ``label``,
    ``status``, ``wall_seconds`` and the errors of :data:`ERRORS` (relative), NaN where a probe has
    no value."""
    from .run import run
    from .study.evaluate import evaluate, lagrangian_reference

    bad = [p for p in probes if p not in PROBES]
    if bad:
        raise BudgetError(f"probe {bad[0]!r} is invalid; valid: {', '.join(PROBES)}")
    # every probe's runs checked before anything runs: a probe that does not apply costs nothing
    planned = {}
    for probe in probes:
        if probe in ("reference", "core_average", "initial"):
            continue
        planned[probe] = []
        for label, q in probe_params(b.params, probe):
            try:
                planned[probe].append((label, resolve("pic", _clean(q))))
            except ParameterError as exc:
                raise BudgetError(f"probe {probe!r}: {exc}") from None
    scene, opt = b.scene, b.options
    ref_ds = b.reference(b.cells)
    ref = lagrangian_reference(ref_ds, scene, opt)
    last = ref_ds.sizes["time"] - 1
    rows = []

    def row(probe, label, values, status="ok", seconds=np.nan):
        rows.append({"probe": probe, "label": label, "status": status, "wall_seconds": seconds,
                     **{k: float(values.get(k, np.nan)) for k in ERRORS}})  # fmt: skip

    member_ds = None
    for probe in probes:
        if probe == "reference":
            fine = b.reference(2 * b.cells)
            values = evaluate(ref_ds, scene, lagrangian_reference(fine, scene, opt), WANTED, opt)
            row(probe, f"{b.cells} zones against {2 * b.cells}", values, seconds=ref_ds.attrs.get("wall_seconds"))
        elif probe == "core_average":
            values = _rel_errors(averaged_reference(ref_ds, scene, b.params["h"], last, opt), ref)
            row(probe, f"reference averaged on cells of h = {b.params['h']:g}", values)
        elif probe == "initial":
            if member_ds is None:
                member_ds = run(scene, "pic", **_clean(b.params))
            x, f = member_ds["r"].values, {k: member_ds[k].values[0] for k in ("density", "temperature")}
            mine = profile_values(x, f["density"], f["temperature"], scene, opt)
            theirs = averaged_reference(ref_ds, scene, b.params["h"], 0, opt)
            row(probe, "the member's grid at t = 0", _rel_errors(mine, theirs), member_ds.attrs["status"])
        else:
            errs = []
            for label, q in planned[probe]:
                ds = run(scene, "pic", **_clean(q))
                if label == "member":
                    member_ds = ds
                values = evaluate(ds, scene, ref, WANTED, opt)
                row(probe, label, values, ds.attrs["status"], ds.attrs.get("wall_seconds"))
                errs.append([values.get(k, np.nan) for k in ERRORS])
            if probe == "noise":
                e = np.asarray(errs, float)
                spread = dict(zip(ERRORS, np.max(e, axis=0) - np.min(e, axis=0)))
                row(probe, f"spread over seeds {', '.join(map(str, NOISE_SEEDS))} (jitter {NOISE_JITTER:g})", spread,
                    "ok" if np.isfinite(e).all() else "a seed failed")  # fmt: skip
    return rows


def markdown(rows: list[dict]) -> str:
    """The rows as a markdown table, errors in percent."""
    head = ["probe", "run", "status", *(k[: -len("_err")].replace("_", " ") for k in ERRORS)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [r["probe"], r["label"], r["status"]]
        cells += ["" if not np.isfinite(r[k]) else f"{100 * r[k]:.3g}" for k in ERRORS]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
