"""Calibrate the phase durations to the paper's lumped-mass maxima (spec section 9).

Only the five phase *durations* are tuned (the phases stay contiguous from
t = 0); masses, sizes, stiffnesses, strokes and everything else keep their
spec values.  The target is the paper's lumped-mass 1000 kg row of E_max.

The phases are coupled — the swing a phase leaves behind adds to the next
phase's energy — so the durations are searched jointly:

1. a global search: a Latin-hypercube sample of the box
   ``[0.4, 2.5] ×`` the spec's first-guess durations;
2. a local refinement: Nelder–Mead from the best few points, on the sum of
   squared log-ratios ``Σ_k ln²(E_k / E_k*)`` (smooth), reporting the worst
   phase ``max_k |E_k/E_k* − 1|``.

Each evaluation is a full lumped-mass run (~0.5 s compiled); evaluations are
spread over the cores.
"""

from __future__ import annotations

import json
import math
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from .scenario import PHASE_NAMES, Scenario

TARGET_KJ = (1.661, 0.106, 1.907, 2.805, 0.227)  # paper, lumped mass 1000 kg, E_max per phase
FIRST_GUESS = (2.1, 2.5, 3.9, 8.3, 8.0)  # spec section 7 windows as durations, s
BOX = (0.4, 2.5)  # search box as factors of the first guess

_SCENARIO: Scenario | None = None


def windows_from_durations(durations) -> dict:
    t, out = 0.0, {}
    for name, d in zip(PHASE_NAMES, durations):
        out[name] = [round(t, 6), round(t + float(d), 6)]
        t += float(d)
    return out


def _init(scenario_data, source):
    global _SCENARIO
    _SCENARIO = Scenario(scenario_data, source)


def evaluate(durations) -> list[float]:
    """E_max per phase (kJ) of the lumped mass for these durations (s)."""
    from .simulate import simulate

    sc = _SCENARIO.with_changes({"cycle": windows_from_durations(durations), "load": {"mass_kg": 1000.0}},
                                "calibration")
    run = simulate("lumped", sc)
    phases = run.indicators() if run.complete else []
    if len(phases) != len(TARGET_KJ):
        return [math.nan] * len(TARGET_KJ)
    return [ph["E_max"] / 1e3 for ph in phases]


def errors(emax) -> np.ndarray:
    return np.array(emax) / np.array(TARGET_KJ) - 1.0


def smooth_objective(emax) -> float:
    e = np.array(emax)
    if not np.all(np.isfinite(e)) or np.any(e <= 0):
        return math.inf
    return float(np.sum(np.log(e / np.array(TARGET_KJ)) ** 2))


def _latin_hypercube(n: int, dim: int, rng) -> np.ndarray:
    u = (rng.permuted(np.tile(np.arange(n), (dim, 1)), axis=1).T + rng.random((n, dim))) / n
    return u


class _Evaluator:
    """Evaluate batches of durations in parallel, remembering every result."""

    def __init__(self, pool):
        self.pool = pool
        self.history: list[tuple[list, list]] = []

    def __call__(self, batch) -> list[list[float]]:
        batch = [list(map(float, b)) for b in batch]
        results = list(self.pool.map(evaluate, batch)) if self.pool else [evaluate(b) for b in batch]
        self.history += list(zip(batch, results))
        return results


def nelder_mead(f_batch, x0: np.ndarray, scale: np.ndarray, iterations: int, lower, upper):
    """Minimise with Nelder–Mead (reflection 1, expansion 2, contraction ½, shrink ½).

    ``f_batch`` evaluates a list of points at once (the shrink step and the
    initial simplex use that to run in parallel).
    """
    dim = len(x0)
    clip = lambda x: np.clip(x, lower, upper)
    simplex = [clip(x0)] + [clip(x0 + scale[i] * np.eye(dim)[i]) for i in range(dim)]
    values = [smooth_objective(e) for e in f_batch(simplex)]
    for _ in range(iterations):
        order = np.argsort(values)
        simplex = [simplex[i] for i in order]
        values = [values[i] for i in order]
        centroid = np.mean(simplex[:-1], axis=0)
        xr = clip(centroid + (centroid - simplex[-1]))
        fr = smooth_objective(f_batch([xr])[0])
        if fr < values[0]:
            xe = clip(centroid + 2 * (centroid - simplex[-1]))
            fe = smooth_objective(f_batch([xe])[0])
            simplex[-1], values[-1] = (xe, fe) if fe < fr else (xr, fr)
        elif fr < values[-2]:
            simplex[-1], values[-1] = xr, fr
        else:
            xc = clip(centroid + 0.5 * (simplex[-1] - centroid))
            fc = smooth_objective(f_batch([xc])[0])
            if fc < values[-1]:
                simplex[-1], values[-1] = xc, fc
            else:
                simplex = [simplex[0]] + [simplex[0] + 0.5 * (x - simplex[0]) for x in simplex[1:]]
                values = [values[0]] + [smooth_objective(e) for e in f_batch(simplex[1:])]
        if max(values) - min(values) < 1e-10:
            break
    best = int(np.argmin(values))
    return simplex[best], values[best]


def calibrate(scenario: Scenario, budget: int = 400, seed: int = 1, starts: int = 3, local_iterations: int = 120,
              out: Path | None = None, jobs: int | None = None, log=print) -> dict:
    """Search the durations; write and return the result (durations, errors, history size)."""
    rng = np.random.default_rng(seed)
    guess = np.array(FIRST_GUESS)
    lower, upper = guess * BOX[0], guess * BOX[1]
    jobs = jobs or os.cpu_count() or 1
    from .simulate import load_variant

    load_variant("lumped")._compiled.load()  # compile before the workers start
    pool = ProcessPoolExecutor(jobs, initializer=_init, initargs=(scenario.data, scenario.source)) if jobs > 1 else None
    if pool is None:
        _init(scenario.data, scenario.source)
    try:
        f = _Evaluator(pool)
        samples = lower + _latin_hypercube(budget, 5, rng) * (upper - lower)
        log(f"global search: {budget} lumped runs over durations in [{BOX[0]}, {BOX[1]}] x first guess ...")
        f([guess] + list(samples))
        ranked = sorted(f.history, key=lambda h: smooth_objective(h[1]))
        best_x, best_v = None, math.inf
        for k, (x0, e0) in enumerate(ranked[:starts]):
            log(f"local refinement {k + 1}/{starts} from worst error {np.max(np.abs(errors(e0))) * 100:.1f} %")
            x, v = nelder_mead(f, np.array(x0), 0.05 * np.array(x0), local_iterations, lower, upper)
            if v < best_v:
                best_x, best_v = x, v
    finally:
        if pool:
            pool.shutdown()
    # the best point by the reported criterion (worst phase), among everything evaluated
    finite = [(x, e) for x, e in f.history if np.all(np.isfinite(e))]
    x_best, _ = min(finite, key=lambda h: np.max(np.abs(errors(h[1]))))
    # windows on the 1 ms recording grid; the reported errors are of these rounded durations
    x_best = [round(float(d), 3) for d in x_best]
    _init(scenario.data, scenario.source)
    e_best = evaluate(x_best)
    err = errors(e_best)
    result = {
        "tuned": "the five phase durations only (phases contiguous from t = 0)",
        "target_E_max_kJ": list(TARGET_KJ),
        "first_guess_durations_s": list(FIRST_GUESS),
        "durations_s": x_best,
        "windows_s": windows_from_durations(x_best),
        "E_max_kJ": [round(e, 5) for e in e_best],
        "error_percent": [round(100 * e, 3) for e in err],
        "worst_error_percent": round(100 * float(np.max(np.abs(err))), 3),
        "within_5_percent": bool(np.max(np.abs(err)) <= 0.05),
        "evaluations": len(f.history),
        "seed": seed,
        "budget": budget,
    }
    log(json.dumps({k: result[k] for k in ("durations_s", "E_max_kJ", "error_percent")}, indent=None))
    if out:
        out = Path(out)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(result, indent=2))
        log(f"wrote {out}")
    return result
