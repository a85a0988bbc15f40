"""The particle arrays' layout, measured apart from the solver: one array per particle quantity
(the solver's layout) against the quantities of a particle interleaved in one row.

Why: the PIC step's cost per particle-step rises at the bench's largest scaling case (1.3e6
particles), and the number of arrays a loop streams at once is one suspect (docs/performance.md).
Interleaving turns a block's six particle streams into one. Rewriting every kernel for it would be
a large change, so this experiment measures the payoff first, on a stripped-down step that does what
PIC's stage two does to the particle arrays: per block of :data:`BLOCK` particles the two-cell take
(the cell pair's grid values held while consecutive particles share it), the move and the top-hat
weights; then the deposit of mass, momentum and energy in one pass. Both layouts do the same
arithmetic in the same order, so their results are identical (tests/test_bench.py checks this).

    .venv/bin/python -m benchmarks.layout        # writes results/bench/layout.json

It is not part of ``make bench``: it answers one question and does not track a target.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np
from numba import njit

BLOCK = 512  # as pictune.kernels.transfer.BLOCK
FIELDS = ("x", "m", "up", "qp", "frac", "cell")  # a row of the interleaved layout (the cell as a float)
SIZES = (20_000, 80_000, 320_000, 1_280_000)  # particles, 8 a cell: the bench's scaling sizes
PPC = 8


@njit(cache=True, inline="always")
def _take(w, own_v, own_q, vn0, vn1, vo0, vo1, qn0, qn1, qo0, qo1):
    """A half-FLIP blend of one particle's velocity and energy (the arithmetic of both layouts)."""
    r = 1.0 - w
    vp = w * vn0 + r * vn1
    ep = w * qn0 + r * qn1
    return 0.5 * (own_v + vp - (w * vo0 + r * vo1)) + 0.5 * vp, 0.5 * (own_q + ep - (w * qo0 + r * qo1)) + 0.5 * ep


@njit(cache=True, inline="always")
def _weigh(x, inv_h, n):
    s = x * inv_h - 0.5
    c = min(max(int(np.floor(s)), 0), n - 2)
    return c, s - c


@njit(cache=True, inline="always")
def _add(mass, mom, qtot, k, ml, mr, pl, pr, el, er):
    mass[k] += ml
    mass[k + 1] += mr
    mom[k] += pl
    mom[k + 1] += pr
    qtot[k] += el
    qtot[k + 1] += er


@njit(cache=True)
def step_arrays(x, m, up, qp, frac, cell, push, v_old, v_new, q_old, q_new, mass, mom, qtot, tau, h):
    """One step with one array per particle quantity."""
    n = v_new.shape[0]
    inv_h = 1.0 / h
    count = x.shape[0]
    for lo in range(0, count, BLOCK):
        hi = min(lo + BLOCK, count)
        last = -1
        vn0 = vn1 = vo0 = vo1 = qn0 = qn1 = qo0 = qo1 = 0.0
        for p in range(lo, hi):
            k = cell[p]
            if k != last:
                vn0, vn1, vo0, vo1 = v_new[k], v_new[k + 1], v_old[k], v_old[k + 1]
                qn0, qn1, qo0, qo1 = q_new[k], q_new[k + 1], q_old[k], q_old[k + 1]
                last = k
            up[p], qp[p] = _take(frac[p], up[p], qp[p], vn0, vn1, vo0, vo1, qn0, qn1, qo0, qo1)
            push[p - lo] = up[p]
        for p in range(lo, hi):
            x[p] = x[p] + tau * push[p - lo]
        for p in range(lo, hi):
            cell[p], frac[p] = _weigh(x[p], inv_h, n)
    last = cell[0]
    ml = mr = pl = pr = el = er = 0.0
    for p in range(count):  # sums held while consecutive particles share a cell pair
        k = cell[p]
        if k != last:
            _add(mass, mom, qtot, last, ml, mr, pl, pr, el, er)
            ml = mr = pl = pr = el = er = 0.0
            last = k
        a = m[p] * frac[p]
        b = m[p] * (1.0 - frac[p])
        ml += a
        mr += b
        pl += a * up[p]
        pr += b * up[p]
        el += a * qp[p]
        er += b * qp[p]
    _add(mass, mom, qtot, last, ml, mr, pl, pr, el, er)


@njit(cache=True)
def step_rows(P, push, v_old, v_new, q_old, q_new, mass, mom, qtot, tau, h):
    """The same step with a particle's quantities in one row of ``P`` (columns :data:`FIELDS`)."""
    n = v_new.shape[0]
    inv_h = 1.0 / h
    count = P.shape[0]
    for lo in range(0, count, BLOCK):
        hi = min(lo + BLOCK, count)
        last = -1
        vn0 = vn1 = vo0 = vo1 = qn0 = qn1 = qo0 = qo1 = 0.0
        for p in range(lo, hi):
            k = int(P[p, 5])
            if k != last:
                vn0, vn1, vo0, vo1 = v_new[k], v_new[k + 1], v_old[k], v_old[k + 1]
                qn0, qn1, qo0, qo1 = q_new[k], q_new[k + 1], q_old[k], q_old[k + 1]
                last = k
            P[p, 2], P[p, 3] = _take(P[p, 4], P[p, 2], P[p, 3], vn0, vn1, vo0, vo1, qn0, qn1, qo0, qo1)
            push[p - lo] = P[p, 2]
        for p in range(lo, hi):
            P[p, 0] = P[p, 0] + tau * push[p - lo]
        for p in range(lo, hi):
            c, w = _weigh(P[p, 0], inv_h, n)
            P[p, 5] = c
            P[p, 4] = w
    last = int(P[0, 5])
    ml = mr = pl = pr = el = er = 0.0
    for p in range(count):
        k = int(P[p, 5])
        if k != last:
            _add(mass, mom, qtot, last, ml, mr, pl, pr, el, er)
            ml = mr = pl = pr = el = er = 0.0
            last = k
        a = P[p, 1] * P[p, 4]
        b = P[p, 1] * (1.0 - P[p, 4])
        ml += a
        mr += b
        pl += a * P[p, 2]
        pr += b * P[p, 2]
        el += a * P[p, 3]
        er += b * P[p, 3]
    _add(mass, mom, qtot, last, ml, mr, pl, pr, el, er)


def case(count, seed=0):
    """Particles at 8 a cell in the unit interval, ordered, with smooth grid values; returns the
    arguments of :func:`step_arrays` and of :func:`step_rows` (the same data in each layout)."""
    rng = np.random.default_rng(seed)
    n = count // PPC
    h = 1.0 / n
    x = np.sort(rng.uniform(0.5 * h, 1.0 - 0.5 * h, count))
    m = rng.uniform(1.0, 2.0, count)
    up = rng.normal(size=count) * 1e-3
    qp = rng.uniform(1.0, 2.0, count)
    cell = np.empty(count, dtype=np.int64)
    frac = np.empty(count)
    for p in range(count):  # set-up, not timed
        cell[p], frac[p] = _weigh(x[p], 1.0 / h, n)
    centres = (np.arange(n) + 0.5) * h
    grid = [np.sin(2 * np.pi * centres), np.sin(2 * np.pi * centres + 0.1), 1 + centres, 1 + 1.01 * centres]
    tau = 1e-9  # small steps: the particles keep their order and cells, so every call does the same work

    def fresh_grid():
        return [g.copy() for g in grid] + [np.zeros(n) for _ in range(3)]

    arrays = (x.copy(), m.copy(), up.copy(), qp.copy(), frac.copy(), cell.copy(), np.zeros(BLOCK), *fresh_grid())
    rows = np.column_stack([x, m, up, qp, frac, cell.astype(np.float64)])
    return arrays + (tau, h), (rows, np.zeros(BLOCK), *fresh_grid(), tau, h)


def main(rounds: int = 9, out: Path = Path("results/bench/layout.json")) -> dict:
    cases = [(count, *case(count)) for count in SIZES]
    for _, a, r in cases:  # compile (or load) and touch every page
        step_arrays(*a)
        step_rows(*r)
    ns = np.zeros((rounds, len(SIZES), 2))
    for i in range(rounds):  # the layouts and sizes in turn, round after round
        for j, (count, a, r) in enumerate(cases):
            calls = max(1, 2_000_000 // count)
            for k, (fn, args) in enumerate(((step_arrays, a), (step_rows, r))):
                t0 = time.perf_counter()
                for _ in range(calls):
                    fn(*args)
                ns[i, j, k] = (time.perf_counter() - t0) / (calls * count) * 1e9
    med = np.median(ns, axis=0)
    exponent = [1.0 + float(np.polyfit(np.log(SIZES), np.log(med[:, k]), 1)[0]) for k in range(2)]
    result = {
        "particles": list(SIZES),
        "ns_per_particle_step": {"arrays": med[:, 0].round(3).tolist(), "rows": med[:, 1].round(3).tolist()},
        "cost_exponent": {"arrays": round(exponent[0], 3), "rows": round(exponent[1], 3)},
        "rounds": rounds,
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1) + "\n")
    print("particles      arrays ns   rows ns")
    for count, (a, r) in zip(SIZES, med):
        print(f"{count:>9}   {a:10.2f} {r:9.2f}")
    print(f"cost exponent {exponent[0]:10.3f} {exponent[1]:9.3f}   (written to {out})")
    return result


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 9)
