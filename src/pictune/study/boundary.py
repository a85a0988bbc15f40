"""The stability boundary located by bisection: tau_max, the largest stable tau, per (variant, h, ppc)
(for a variant with an adaptive step: the largest stable Courant number).

Stable means the run's verdict is ``ok``: it reached the end time, stayed physical (positive
density and internal energy, finite values) and kept its total energy within ``energy_tol`` of
the initial value (:mod:`pictune.status`).

The search starts at the CFL step of the initial state, tau_cfl = h / max(c + |v|), doubles or
halves until it holds a stable and an unstable tau, then bisects (geometric midpoints) until the
unstable end is within ``tolerance`` (relative) of the stable one. The stable end is tau_max; both
ends' runs are stored like sweep points and evaluated against the reference, so the runs at the
boundary are in the metrics too.
"""

from __future__ import annotations

import logging

import pandas as pd

from ..grid import dims
from ..stability import variant_sigma_max
from .bisection import find_tau_max
from .evaluate import evaluate_point, reference_values
from .model import Point, ScenePlan
from .store import RunStore, manifest_frame, stamp
from .tables import write_csv

log = logging.getLogger("pictune.study")


def boundary_batch(plan: ScenePlan, pairs, out_csv, runs_dir, reference_file=None, cache=None) -> pd.DataFrame:
    """Locate tau_max for each (variant, h, ppc) of ``pairs`` (ids of ``plan.boundary_pairs``; a
    bisection job's are ``plan.boundary_batches[job]``) in turn and write one row each (plus the
    metrics of the run at tau_max) to ``out_csv``; every probe's run goes to ``runs_dir``.
    The probes are runs of the variant with the sweep's options (those of its points).

    A variant with an adaptive step is bisected in its Courant number on max(c + |v|) instead,
    starting at 1; its row gives that Courant number as ``sigma_max`` and ``courant_max`` (the sweep's
    sigma means the same for it) and, in the tau columns, the nominal steps sigma h / c0 that place
    it in the (h, tau) maps."""
    scene = plan.scene()
    ref = reference_values(plan, scene, reference_file)
    store = RunStore(runs_dir, cache)
    df = manifest_frame([_bisect(plan, plan.boundary_pairs[pair], scene, ref, store) for pair in pairs])
    write_csv(df, out_csv)
    return df


def _bisect(plan: ScenePlan, q, scene, ref, store: RunStore) -> dict:
    """The boundary row of the pair ``q`` (:func:`boundary_batch`)."""
    h, ppc = q.h, q.ppc
    extra = plan.extra_of(q.variant)
    options = dict(extra)
    adaptive = options.get("timestep") == "adaptive"
    cmax = scene.max_signal_speed()
    c0 = scene.ambient_sound_speed
    results = {}
    # the probed quantity: tau (fixed step) or the Courant number (adaptive step), and its nominal tau
    nominal = (lambda courant: courant * h / c0) if adaptive else (lambda tau: tau)

    def stable(value):
        value = float(f"{value:.10g}")
        tau = nominal(value)
        sigma = value if adaptive else c0 * tau / h
        point = Point(h, tau, sigma, ppc, extra, q.variant)
        ds, reused = store.get(point.id, scene, "pic", {**point.params(), **plan.limits})
        results[value] = (point, ds)
        log.info("%s, h = %g, ppc = %d, %s = %.6g: %s%s", q.variant, h, ppc, "courant" if adaptive else "tau", value,
                 ds.attrs["status"], " (stored)" if reused else "")  # fmt: skip
        return ds.attrs["status"] == "ok"

    tolerance = plan.boundary["tolerance"]
    lo, hi, probes = find_tau_max(stable, 1.0 if adaptive else h / cmax, tolerance)
    lo, hi = (float(f"{v:.10g}") if v == v else v for v in (lo, hi))
    # The linear estimate (docs/stability.md), in the local Courant number; per variant. On a multi-D
    # grid, that of a plane wave along an axis: the 1-D estimate at the particles per cell along an
    # axis, s = ppc^(1/D) (the grid is the tensor product of the 1-D one)
    sigma_vn = variant_sigma_max(round(ppc ** (1.0 / dims(plan.grid))), options)
    row = {
        "scene": plan.name,
        "variant": q.variant,
        "timestep": "adaptive" if adaptive else "fixed",
        "h": h,
        "ppc": ppc,
        "tau_max": nominal(lo),
        "tau_unstable": nominal(hi),
        "sigma_max": lo if adaptive else c0 * lo / h,
        "courant_max": lo if adaptive else cmax * lo / h,
        "runs": len(probes),
        "tau_cfl": nominal(1.0) if adaptive else h / cmax,
        "tau_von_neumann": nominal(sigma_vn) if adaptive else sigma_vn * h / cmax,
        "sigma_von_neumann": sigma_vn if adaptive else sigma_vn * c0 / cmax,
        "failure_reason_above": results[hi][1].attrs["failure_reason"] if hi in results else "",
        "tolerance": tolerance,
    }
    if lo in results:
        point, ds = results[lo]
        row.update({"wall_seconds": ds.attrs["wall_seconds"], **stamp(store.path(point.id))})
        # as a sweep run is measured (evaluate_point: through its views on a multi-D grid, and at the
        # times of metric_options.also_at too), so that the run at tau_max is judged like any other
        row.update(evaluate_point(plan, ds, scene, ref))
    return row


def collect(plan: ScenePlan, files, out_csv) -> pd.DataFrame:
    """The scene's boundary table, by ppc then h."""
    df = pd.concat([pd.read_csv(f) for f in files], ignore_index=True).sort_values(["variant", "ppc", "h"])
    write_csv(df, out_csv)
    return df
