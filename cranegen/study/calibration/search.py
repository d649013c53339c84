"""The calibration's search: a space-filling sample, then causal and joint least squares on log-ratios.

Objective.  For the chosen targets ``X*_i`` (the paper's numbers) and the
model's ``X_i`` of a candidate, the residuals are ``r_i = ln(X_i / X*_i)``.
The *reported* figure of merit is the worst relative error
``max_i |X_i / X*_i − 1|``; the search minimises the smooth ``Σ w_i r_i²``
(log-ratios treat a number ten times too large and ten times too small
alike, and keep a 23 J mean and a 2.8 kJ peak on one footing), and turns it
towards the worst error by Lawson's reweighting: after each least-squares
pass, ``w_i ← w_i |r_i| / mean(w |r|)``, which drives the weighted
least-squares optimum towards the minimax one.

Search.
1. ``scipy.stats.qmc.Sobol`` (scrambled, seeded) samples the unit cube of the
   unknowns; every sample is a full cycle.
2. From the best few samples (and any seed points, e.g. the committed
   calibration), ``scipy.optimize.least_squares`` (trust-region reflective,
   bounds = the ranges) refines in two passes:
   a. *causal*: phase k's indicators depend only on the unknowns of phases
      1…k, so the unknowns of each driven phase are fitted to that phase's
      targets (the rotation together with the free swing it leaves), phase
      after phase, on runs cut at that phase's end;
   b. *joint*: all unknowns against all targets, with Lawson's reweighting.
   The Jacobian is by forward differences of 1 % of each range, its columns
   evaluated as one parallel batch.
Every candidate ever evaluated is kept; the result is the best by the
reported figure of merit.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import least_squares
from scipy.stats import qmc

from .evaluate import indicator_value

FD_STEP = 0.01  # forward-difference step, as a fraction of each unknown's range
FAILED = math.log(10.0)  # the residual of a run that could not be made: "ten times off"


class Problem:
    """Residuals of the chosen targets for points of the unknowns, evaluated through ``evaluator``."""

    def __init__(self, space, targets, evaluator, emphasis: dict | None = None):
        self.space, self.targets, self.ev = space, tuple(targets), evaluator
        #: the starting weight of each target in the joint pass: ``emphasis[indicator]`` (default 1)
        self.weights = np.array([float((emphasis or {}).get(t.indicator, 1.0)) for t in self.targets])
        self.masses = tuple(sorted({t.mass for t in targets}))
        self.mass_index = {m: k for k, m in enumerate(self.masses)}
        self.history: list[tuple[dict, np.ndarray]] = []  # full-cycle evaluations: (values, errors)

    def residuals(self, results, targets) -> list[np.ndarray]:
        out = []
        for res in results:
            model = np.array([indicator_value(res, self.mass_index, t) for t in targets])
            paper = np.array([t.value for t in targets])
            with np.errstate(divide="ignore", invalid="ignore"):
                r = np.log(model / paper)
            out.append(np.where(np.isfinite(r), r, FAILED))
        return out

    def evaluate(self, points: list[dict], targets=None, upto: int | None = None) -> list[np.ndarray]:
        """Log-ratio residuals of ``targets`` (default: all) at each point."""
        targets = self.targets if targets is None else targets
        results = self.ev(points, self.masses, upto=upto)
        r = self.residuals(results, targets)
        if upto is None:
            full = self.residuals(results, self.targets)
            self.history += [(p, np.expm1(x)) for p, x in zip(points, full)]
        return r

    def merit(self, errors) -> float:
        """The figure the result is chosen by: ``max_i √w_i |X_i/X*_i − 1|`` with the starting weights
        (the minimax counterpart of the weighted least squares); with no emphasis, the worst error."""
        e = np.asarray(errors, dtype=float)
        return float(np.max(np.sqrt(self.weights) * np.abs(e))) if np.all(np.isfinite(e)) else math.inf

    def best(self) -> tuple[dict, np.ndarray]:
        """The evaluated full cycle with the smallest :meth:`merit`, and its errors."""
        return min(self.history, key=lambda h: self.merit(h[1]))


def worst(errors) -> float:
    """``max |X/X* − 1|`` (inf if any is missing)."""
    e = np.asarray(errors, dtype=float)
    return float(np.max(np.abs(e))) if e.size and np.all(np.isfinite(e)) else math.inf


def rms_log(errors) -> float:
    """Root mean square of ``ln(X/X*)``: the smooth figure the search works on."""
    e = np.asarray(errors, dtype=float)
    return float(np.sqrt(np.mean(np.log1p(e) ** 2)))


def sample(problem: Problem, n: int, seed: int, log) -> None:
    """Stage 1: ``n`` scrambled Sobol points of the unit cube, each a full cycle."""
    sobol = qmc.Sobol(d=len(problem.space), scramble=True, seed=seed)
    m = max(0, int(math.ceil(math.log2(max(n, 1)))))
    units = sobol.random_base2(m)[:n]  # a power of two keeps Sobol's balance; the first n of it
    points = [problem.space.from_unit(u) for u in units]
    for k in range(0, len(points), 64):  # batches, so progress shows and a kill loses little
        problem.evaluate(points[k:k + 64])
        log(f"  sample: {min(k + 64, len(points))}/{len(points)} cycles, best worst error so far "
            f"{100 * min(worst(h[1]) for h in problem.history):.1f} %")


class Block:
    """The least-squares problem of some unknowns against some targets, others held at ``base``."""

    def __init__(self, problem: Problem, names, targets, base: dict, upto=None, weights=None):
        self.p, self.names, self.targets, self.base, self.upto = problem, list(names), list(targets), base, upto
        self.units = [problem.space.unknowns[problem.space.names.index(n)] for n in self.names]
        self.w = np.ones(len(self.targets)) if weights is None else np.asarray(weights, dtype=float)
        self._memo: dict = {}

    def point(self, u) -> dict:
        values = dict(self.base)
        for k, x in zip(self.units, u):
            values[k.name] = round(k.from_unit(float(np.clip(x, 0.0, 1.0))), 6)
        return values

    def _batch(self, us) -> list[np.ndarray]:
        keys = [tuple(np.round(u, 12)) for u in us]
        todo = [(k, u) for k, u in zip(keys, us) if k not in self._memo]
        if todo:
            r = self.p.evaluate([self.point(u) for _k, u in todo], self.targets, self.upto)
            self._memo.update({k: x for (k, _u), x in zip(todo, r)})
        return [self._memo[k] for k in keys]

    def fun(self, u) -> np.ndarray:
        return np.sqrt(self.w) * self._batch([np.asarray(u)])[0]

    def jac(self, u) -> np.ndarray:
        u = np.asarray(u, dtype=float)
        steps = [(-FD_STEP if x + FD_STEP > 1.0 else FD_STEP) for x in u]
        shifted = [u + s * np.eye(len(u))[i] for i, s in enumerate(steps)]
        r0, *rs = self._batch([u] + shifted)
        return np.sqrt(self.w)[:, None] * np.column_stack([(r - r0) / s for r, s in zip(rs, steps)])

    def solve(self, u0, max_nfev: int):
        res = least_squares(self.fun, np.clip(u0, 0.0, 1.0), jac=self.jac, bounds=(0.0, 1.0), method="trf",
                            x_scale=1.0, max_nfev=max_nfev, xtol=1e-6, ftol=1e-8, gtol=1e-8)
        return self.point(res.x), self._batch([res.x])[0]


def refine(problem: Problem, start: dict, iterations: int, rounds: int, log, causal: bool = True) -> dict:
    """Stage 2 from ``start``: the causal pass, then the joint pass with Lawson's reweighting.

    The causal pass fits the unknowns of two consecutive phases to the targets of those two phases, on
    runs cut at the second one's end, sliding from the first pair to the last (the last move with the free
    swing it leaves): a move's leftover swing is part of the next phase's energy, so each move is fitted
    together with the phase that inherits its swing.  The hang depth, which sets every swing's period,
    joins the first pair.
    """
    space, m = problem.space, problem.space.machine
    values = dict(start)
    driven = list(space.driven) if causal else []
    for k in range(len(driven)):
        phases = driven[k:k + 2] if k < len(driven) - 1 else driven[k:] + list(space.free)
        numbers = [m.phase_names.index(ph) + 1 for ph in phases]
        targets = [t for t in problem.targets if t.phase in numbers]
        names = [n for n in space.names if any(n.startswith(ph + "_") for ph in phases)]
        if k == 0 and "hang_depth_m" in space.names:
            names.append("hang_depth_m")
        if not targets or not names:
            continue
        upto = None if phases[-1] in space.free else numbers[-1]
        block = Block(problem, names, targets, values, upto=upto)
        values, _r = block.solve(space.to_unit(values)[[space.names.index(n) for n in names]], iterations)
    full = problem.evaluate([values])[0]  # the whole cycle after the causal pass (cached if the last block ran it)
    log(f"    {'causal pass' if causal else 'start'}: worst error {100 * worst(np.expm1(full)):.2f} %")
    weights = problem.weights.copy()
    for rnd in range(rounds):
        block = Block(problem, space.names, problem.targets, values, weights=weights)
        values, r = block.solve(space.to_unit(values), iterations)
        a = np.abs(r)
        weights = weights * a / max(float(np.mean(weights * a)), 1e-12)
        log(f"    joint pass {rnd + 1}/{rounds}: worst error {100 * worst(np.expm1(r)):.2f} %, "
            f"rms log-ratio {float(np.sqrt(np.mean(r ** 2))):.4f}")
    return values
