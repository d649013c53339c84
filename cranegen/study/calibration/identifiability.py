"""What the paper's numbers pin down, and how far the predictions move between equally good fits.

*Fits*: every full cycle the search evaluated whose figure of merit (the
worst relative error, or with an emphasis its weighted counterpart
:meth:`~.search.Problem.merit`) is within ``tolerance`` (default 1
percentage point) of the best.  For each
unknown, the spread of its value over the fits says whether the targets
pin it: a value that ranges over much of its interval among equally good
fits is not determined by them.  A local measure complements it: with the
Jacobian ``J`` of the log-ratio residuals in the unknowns at the best fit,
the standard deviation of each unknown under independent 1 % errors of the
targets is ``σ_k = 0.01 √((JᵀJ)⁺)_kk`` (pseudo-inverse: a direction the
targets do not see has no bound).

*Prediction band*: for a spread-out subset of the fits (farthest-point
selection in the unit cube of the unknowns, from the best), the sphere and
the box are run through each fit's cycle, and every cell of Tables 2–4 —
eq. (7), ``δX = (X_variant − X_lumped)/X_variant · 100 %`` — gets its
minimum, median and maximum over those fits.
"""

from __future__ import annotations

import numpy as np

from ..cycle.indicators import relative_deviation

INDICATORS = ("E_max", "E_mean", "E_dev")


def near_best(problem, tolerance: float = 0.01) -> list[tuple[dict, np.ndarray]]:
    """The fits: distinct evaluated points within ``tolerance`` of the best worst error, best first."""
    best = problem.merit(problem.best()[1])
    seen, out = set(), []
    for values, err in sorted(problem.history, key=lambda h: problem.merit(h[1])):
        key = tuple(sorted(values.items()))
        if problem.merit(err) <= best + tolerance and key not in seen:
            seen.add(key)
            out.append((values, err))
    return out


def local_std(problem, values: dict, jac) -> np.ndarray:
    """σ of each unknown (its own unit) under independent 1 % target errors, from ``jac`` (unit-cube columns)."""
    JtJ = jac.T @ jac
    cov = np.linalg.pinv(JtJ, rcond=1e-10, hermitian=True)
    span = np.array([k.high - k.low for k in problem.space.unknowns])
    with np.errstate(invalid="ignore"):
        sigma = 0.01 * np.sqrt(np.clip(np.diag(cov), 0, None)) * span
    # an unknown with weight in a direction J does not see (the null space) has no bound: say so, not 0
    w, V = np.linalg.eigh(JtJ)
    null = V[:, w < 1e-10 * max(float(np.max(w)), 1e-300)]
    unbounded = np.any(np.abs(null) > 0.1, axis=1) if null.size else np.zeros(len(span), bool)
    return np.where(unbounded, np.inf, sigma)


def spreads(problem, fits, sigma) -> list[dict]:
    """One row per unknown: best value, range, min/median/max over the fits, σ, and whether it is pinned."""
    best = fits[0][0]
    rows = []
    for k, u in enumerate(problem.space.unknowns):
        vals = np.array([f[0][u.name] for f in fits])
        width = float(np.max(vals) - np.min(vals))
        rows.append({"unknown": u.name, "unit": u.unit, "value": best[u.name], "low": u.low, "high": u.high,
                     "fits_min": float(np.min(vals)), "fits_median": float(np.median(vals)),
                     "fits_max": float(np.max(vals)), "local_sigma": float(sigma[k]),
                     # pinned: the equally good fits and the local σ both stay within a tenth of the range
                     "pinned": bool(width <= 0.1 * (u.high - u.low) and sigma[k] <= 0.1 * (u.high - u.low)),
                     "why_range": u.why})
    return rows


def spread_out(space, fits, n: int) -> list[dict]:
    """Up to ``n`` of the fits, farthest-point first from the best, in the unit cube."""
    pts = np.array([space.to_unit(f[0]) for f in fits])
    chosen = [0]
    dist = np.linalg.norm(pts - pts[0], axis=1)
    while len(chosen) < min(n, len(fits)):
        i = int(np.argmax(dist))
        if dist[i] == 0:
            break
        chosen.append(i)
        dist = np.minimum(dist, np.linalg.norm(pts - pts[i], axis=1))
    return [fits[i][0] for i in chosen]


def prediction_band(evaluator, problem, fits: list[dict], variants, masses, log) -> list[dict]:
    """δ (eq. 7, %) of every variant × indicator × mass × phase cell over ``fits``: best, min, median, max."""
    cells: dict[tuple, list] = {}
    ref = evaluator(fits, masses)
    for variant in variants:
        log(f"  prediction band: {variant} through {len(fits)} fits x {len(masses)} masses")
        runs = evaluator(fits, masses, variant=variant)
        for lumped, other in zip(ref, runs):
            for mi, mass in enumerate(masses):
                for a, b in zip(lumped[mi] if lumped else [], other[mi] if other else []):
                    for ind in INDICATORS:
                        cells.setdefault((variant, ind, mass, a["phase"]), []).append(
                            relative_deviation(b[ind], a[ind]))
    rows = []
    for (variant, ind, mass, phase), vals in sorted(cells.items()):
        v = np.array(vals, dtype=float)
        rows.append({"variant": variant, "indicator": ind, "mass_kg": mass, "phase": phase,
                     "delta_best_percent": float(v[0]), "delta_min_percent": float(np.nanmin(v)),
                     "delta_median_percent": float(np.nanmedian(v)), "delta_max_percent": float(np.nanmax(v)),
                     "fits": int(np.sum(np.isfinite(v)))})
    return rows
