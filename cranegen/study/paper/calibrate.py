"""Calibrate the phase durations to the paper's lumped-mass maxima (docs/spec.md §9).

Only the five phase *durations* are tuned (the phases stay contiguous from
t = 0); masses, sizes, stiffnesses, strokes and everything else keep their
spec values.  The target is the paper's lumped-mass 1000 kg row of E_max.

The phases are coupled — the swing a phase leaves behind adds to the next
phase's energy — so the durations are searched jointly:

1. a global search over the box ``[0.25, 4] ×`` the spec's first-guess
   durations.  It uses causality: the motion up to the end of phase k, and so
   ``E_max`` of phases 1…k, depends only on the durations of phases 1…k.  A
   beam search therefore grids the duration of phase k for each of the best
   ``beam`` prefixes found so far, simulating only up to the end of phase k,
   and keeps a spread-out set of the prefixes whose worst error over phases
   1…k is within 5 % (or the best ones, if too few are); the rotation phase
   looks one phase ahead at the swing it leaves.
   (Adjusting one duration at a time and cycling does not converge, because
   a later phase's energy depends on every earlier duration; the beam never
   revisits an earlier phase, and keeps several prefixes alive because the
   best prefix need not lead to the best cycle.)
   Beside it, a Latin-hypercube sample of full cycles over the same box:
   the beam fixes the early phases first and so never keeps a trade-off
   (a few per cent worse early, much better late); the sample does.
2. a joint local refinement: Nelder–Mead over all five durations on the
   worst phase error ``max_k |E_k/E_k* − 1|``, from the best few cycles of
   either search.

Every evaluation is cached (``calibration-cache.json`` beside the result,
keyed by the scenario and the generated code), so a repeated or interrupted
calibration does not redo runs.
A full lumped-mass run takes ~0.5 s compiled; evaluations run on all cores.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
from pathlib import Path

import numpy as np

from ...files import write_atomic, write_json
from ..cycle.machine import Machine, machine_of
from ..cycle.scenario import Scenario

# The committed calibration ships inside the package (docs/calibration.md describes it).
COMMITTED = Path(__file__).resolve().parent / "calibration.json"
TARGET_KJ = (1.661, 0.106, 1.907, 2.805, 0.227)  # paper, lumped mass 1000 kg, E_max per phase
FIRST_GUESS = (2.1, 2.5, 3.9, 8.3, 8.0)  # docs/spec.md §7 windows as durations, s
BOX = (0.25, 4.0)  # search box as factors of the first guess

_SCENARIO: Scenario | None = None


def committed_durations() -> list | None:
    """Durations of the committed calibration (``cranegen/study/paper/calibration.json``), or None if unreadable."""
    try:
        return json.loads(COMMITTED.read_text())["durations_s"]
    except (OSError, ValueError, KeyError):
        return None


def windows_from_durations(durations, machine: Machine | None = None) -> dict:
    t, out = 0.0, {}
    for name, d in zip(machine_of(machine).phase_names, durations):
        out[name] = [round(t, 6), round(t + float(d), 6)]
        t += float(d)
    return out


def _init(scenario_data, source, machine: Machine | None = None):
    global _SCENARIO
    _SCENARIO = Scenario(scenario_data, source, machine)


def evaluate_in(scenario_data: dict, source: str, durations, machine: Machine | None = None) -> list[float]:
    """:func:`evaluate` under the scenario ``scenario_data`` (a task of a dask worker: plain data in and out)."""
    _init(scenario_data, source, machine)
    return evaluate(durations)


class _DaskPool:
    """``map`` over a dask cluster: the calibration's runs go to the sweep's engine."""

    def __init__(self, client, scenario: Scenario):
        self.client, self.scenario = client, scenario

    def map(self, fn, items):
        assert fn is evaluate
        items = list(items)
        if not items:
            return []
        n = len(items)
        futures = self.client.map(evaluate_in, [self.scenario.data] * n, [self.scenario.source] * n, items,
                                  [self.scenario.machine] * n, pure=False)
        return self.client.gather(futures)


def evaluate(durations) -> list[float]:
    """E_max per phase (kJ) of the lumped mass for these durations (s).

    With fewer than five durations, the run stops at the end of the last
    given phase and only those phases are returned (the later windows are
    placeholders that the truncated run never reaches).
    """
    from ..cycle.simulation import simulate

    k = len(durations)
    full = list(durations) + list(FIRST_GUESS[k:])
    sc = _SCENARIO.with_changes({"cycle": windows_from_durations(full, _SCENARIO.machine), "load": {"mass_kg": 1000.0}},
                                "calibration")
    run = simulate("lumped", sc, t_end=sum(float(d) for d in durations))
    phases = run.indicators()[:k] if run.complete else []
    if len(phases) != k:
        return [math.nan] * k
    return [ph["E_max"] / 1e3 for ph in phases]


def errors(emax) -> np.ndarray:
    return np.array(emax) / np.array(TARGET_KJ[: len(emax)]) - 1.0


def worst(emax) -> float:
    e = errors(emax)
    return float(np.max(np.abs(e))) if np.all(np.isfinite(e)) else math.inf


def smooth_objective(emax) -> float:
    e = np.array(emax)
    if not np.all(np.isfinite(e)) or np.any(e <= 0):
        return math.inf
    return float(np.sum(np.log(e / np.array(TARGET_KJ)) ** 2))


def _diverse(ranked, beam: int, score, scale, tolerance: float = 0.05) -> list:
    """``beam`` candidates: those meeting ``tolerance``, spread out; else the best.

    Prefixes with equal errors can leave the load swinging in very different
    phases, and that decides whether the later phases can meet their
    targets.  So every candidate within the tolerance counts as good, and the
    beam takes the best of them, then repeatedly the good candidate farthest
    (in durations scaled by the first guess) from those already taken.  If
    fewer than ``beam`` are good, the rest of the beam is the best of the others.
    """
    good = [cr for cr in ranked if score(cr[1]) <= tolerance]
    if len(good) <= beam:
        return good + [cr for cr in ranked if score(cr[1]) > tolerance][: beam - len(good)]
    pts = np.array([np.array(c) / scale[: len(c)] for c, _ in good])
    chosen = [0]
    dist = np.linalg.norm(pts - pts[0], axis=1)
    while len(chosen) < beam:
        i = int(np.argmax(dist))
        chosen.append(i)
        dist = np.minimum(dist, np.linalg.norm(pts - pts[i], axis=1))
    return [good[i] for i in chosen]


def _latin_hypercube(n: int, dim: int, rng) -> np.ndarray:
    """``n`` points in [0, 1)^dim, one in each of n slices along every axis."""
    return (rng.permuted(np.tile(np.arange(n), (dim, 1)), axis=1).T + rng.random((n, dim))) / n


def _lookahead_score(res) -> float:
    """Worst error of phases 1…4, or the swinging maximum's excess over its target."""
    if not np.all(np.isfinite(res)):
        return math.inf
    return max(worst(res[:-1]), res[-1] / TARGET_KJ[-1] - 1.0)


def beam_search(f_batch, lower, upper, grid: int, beam: int, log=print) -> list[tuple[list, list]]:
    """Global search of the duration box, phase by phase (see module docstring).

    Returns the final beam: ``(durations, E_max)`` pairs, best first.
    """
    prefixes: list[list[float]] = [[]]
    kept: list[tuple[list, list]] = []
    n = len(TARGET_KJ)
    for k in range(n):
        # The swinging phase's maximum is the swing the rotation leaves behind,
        # and it can only grow with the window (a max over a longer window).
        # So rotation candidates are run on with the shortest swinging window
        # of the box: if even that maximum is above the target the candidate
        # is hopeless; if below, a longer window can still reach the target.
        tail = [float(lower[k + 1])] if k == n - 2 else []
        values = np.linspace(lower[k], upper[k], grid)
        candidates = [p + [round(float(v), 3)] for p in prefixes for v in values]
        score = _lookahead_score if tail else worst
        results = f_batch([c + tail for c in candidates])
        ranked = sorted(zip(candidates, results), key=lambda cr: score(cr[1]))
        # refine: a finer grid around the last duration of each kept prefix
        step = (values[1] - values[0]) / 2
        fine = [c[:-1] + [round(float(np.clip(c[-1] + step * s, lower[k], upper[k])), 3)]
                for c, _ in ranked[:beam] for s in (-0.75, -0.5, -0.25, 0.25, 0.5, 0.75)]
        ranked = sorted(ranked + list(zip(fine, f_batch([c + tail for c in fine]))), key=lambda cr: score(cr[1]))
        kept = _diverse(ranked, beam, score, np.array(FIRST_GUESS))
        prefixes = [c for c, _ in kept]
        log(f"  phase {k + 1}: {len(candidates) + len(fine)} runs, best score over phases "
            f"1-{k + 1 + len(tail)}: {100 * score(kept[0][1]):.2f} %")
    return kept


class _Evaluator:
    """Evaluate batches of durations in parallel, remembering every result.

    Results are also kept in a cache file keyed by the scenario and the
    generated code, so an interrupted or repeated calibration does not redo
    runs (they are deterministic).
    """

    def __init__(self, pool, cache_file: Path | None, key: str):
        self.pool = pool
        self.history: list[tuple[list, list]] = []
        self.cache_file, self.key = cache_file, key
        self.cache: dict = {}
        if cache_file and cache_file.exists():
            try:
                stored = json.loads(cache_file.read_text())
                self.cache = stored.get("runs", {}) if stored.get("key") == key else {}
            except (OSError, ValueError):
                self.cache = {}

    def __call__(self, batch) -> list[list[float]]:
        batch = [[round(float(v), 6) for v in b] for b in batch]
        todo = [b for b in batch if json.dumps(b) not in self.cache]
        fresh = list(self.pool.map(evaluate, todo)) if self.pool else [evaluate(b) for b in todo]
        for b, r in zip(todo, fresh):
            self.cache[json.dumps(b)] = r
        if todo:
            self.save()
        results = [self.cache[json.dumps(b)] for b in batch]
        self.history += list(zip(batch, results))
        return results

    def save(self) -> None:
        if self.cache_file:
            write_atomic(self.cache_file, json.dumps({"key": self.key, "runs": self.cache}))


def nelder_mead(f_batch, x0: np.ndarray, scale: np.ndarray, iterations: int, lower, upper, objective=None):
    """Minimise ``objective(E_max)`` (default :func:`smooth_objective`) by Nelder–Mead.

    Reflection 1, expansion 2, contraction ½, shrink ½; points are clipped
    to the box ``[lower, upper]``.

    ``f_batch`` evaluates a list of points at once (the shrink step and the
    initial simplex use that to run in parallel).
    """
    dim = len(x0)
    cost = objective or smooth_objective
    clip = lambda x: np.clip(x, lower, upper)
    simplex = [clip(x0)] + [clip(x0 + scale[i] * np.eye(dim)[i]) for i in range(dim)]
    values = [cost(e) for e in f_batch(simplex)]
    for _ in range(iterations):
        order = np.argsort(values)
        simplex = [simplex[i] for i in order]
        values = [values[i] for i in order]
        centroid = np.mean(simplex[:-1], axis=0)
        xr = clip(centroid + (centroid - simplex[-1]))
        fr = cost(f_batch([xr])[0])
        if fr < values[0]:
            xe = clip(centroid + 2 * (centroid - simplex[-1]))
            fe = cost(f_batch([xe])[0])
            simplex[-1], values[-1] = (xe, fe) if fe < fr else (xr, fr)
        elif fr < values[-2]:
            simplex[-1], values[-1] = xr, fr
        else:
            xc = clip(centroid + 0.5 * (simplex[-1] - centroid))
            fc = cost(f_batch([xc])[0])
            if fc < values[-1]:
                simplex[-1], values[-1] = xc, fc
            else:
                simplex = [simplex[0]] + [simplex[0] + 0.5 * (x - simplex[0]) for x in simplex[1:]]
                values = [values[0]] + [cost(e) for e in f_batch(simplex[1:])]
        if max(values) - min(values) < 1e-10:
            break
    best = int(np.argmin(values))
    return simplex[best], values[best]


def calibrate(scenario: Scenario, grid: int = 61, beam: int = 10, samples: int = 300, seed: int = 1,
              starts: int = 3, local_iterations: int = 100, out: Path | None = None, jobs: int | None = None,
              seeds=None, log=print, scheduler: str | None = None, client=None) -> dict:
    """Search the durations; write and return the result (durations, errors, evaluations).

    Global stage: the causal beam search, plus a Latin-hypercube sample of
    ``samples`` full cycles over the same box (it finds trade-offs between
    phases that the beam, which fixes the early phases first, does not keep).
    Local stage: Nelder–Mead on the worst phase error from the ``starts``
    best cycles found by either.  ``seeds`` (durations, e.g. the committed
    calibration) join the candidates, so a re-run can only improve on them.
    """
    guess = np.array(FIRST_GUESS)
    lower, upper = guess * BOX[0], guess * BOX[1]
    from ..sweep.run import dask_client

    lumped = scenario.machine.module("lumped")
    lumped.compiled.load()  # compile before the workers start
    _init(scenario.data, scenario.source, scenario.machine)
    # the runs go to the sweep's engine: a local dask cluster of ``jobs`` workers (default: one per core),
    # or ``scheduler``/``client``; ``jobs=1`` runs them in this process
    stack = contextlib.ExitStack()
    pool = None
    if jobs != 1 or scheduler or client:
        pool = _DaskPool(stack.enter_context(dask_client(jobs, scheduler, client)), scenario)
    with stack:
        key = hashlib.sha256(json.dumps([scenario.data, lumped.SOURCE_SHA256], sort_keys=True).encode()).hexdigest()
        cache_file = Path(out).with_name("calibration-cache.json") if out else None
        f = _Evaluator(pool, cache_file, key)
        log(f"global search: durations in [{BOX[0]}, {BOX[1]}] x {list(FIRST_GUESS)} s, grid {grid}, beam {beam}")
        beam_search(f, lower, upper, grid, beam, log)
        log(f"global search: {samples} Latin-hypercube cycles over the same box")
        rng = np.random.default_rng(seed)
        f([list(guess)] + [list(map(float, x)) for x in seeds or []] +
          [list(np.round(x, 3)) for x in lower + _latin_hypercube(samples, 5, rng) * (upper - lower)])
        full = sorted({json.dumps(x): (x, e) for x, e in f.history
                       if len(e) == len(TARGET_KJ) and np.all(np.isfinite(e))}.values(), key=lambda h: worst(h[1]))
        for k, (x0, e0) in enumerate(full[:starts]):
            log(f"local refinement {k + 1}/{starts} from worst error {100 * worst(e0):.2f} %")
            nelder_mead(f, np.array(x0), 0.03 * np.array(x0), local_iterations, lower, upper, objective=worst)
    # the best point by the reported criterion (worst phase), among everything evaluated
    full = [(x, e) for x, e in f.history if len(e) == len(TARGET_KJ) and np.all(np.isfinite(e))]
    x_best, _ = min(full, key=lambda h: worst(h[1]))
    # windows on the 1 ms recording grid; the reported errors are of these rounded durations
    x_best = [round(float(d), 3) for d in x_best]
    _init(scenario.data, scenario.source, scenario.machine)
    e_best = evaluate(x_best)
    err = errors(e_best)
    result = {
        "tuned": "the five phase durations only (phases contiguous from t = 0)",
        "target_E_max_kJ": list(TARGET_KJ),
        "first_guess_durations_s": list(FIRST_GUESS),
        "durations_s": x_best,
        "windows_s": windows_from_durations(x_best, scenario.machine),
        "E_max_kJ": [float(e) for e in e_best],
        "error_percent": [round(100 * e, 3) for e in err],
        "worst_error_percent": round(100 * float(np.max(np.abs(err))), 3),
        "within_5_percent": bool(np.max(np.abs(err)) <= 0.05),
        "evaluations": len(f.history),
        "search": {"box_factors": list(BOX), "grid": grid, "beam": beam, "latin_hypercube_samples": samples,
                   "seed": seed, "local_starts": starts, "local_iterations": local_iterations,
                   "local_objective": "worst phase error max_k |E_k/E_k* - 1|"},
    }
    log(json.dumps({k: result[k] for k in ("durations_s", "E_max_kJ", "error_percent")}, indent=None))
    if out:
        out = Path(out)
        out.parent.mkdir(parents=True, exist_ok=True)
        write_json(out, result)
        log(f"wrote {out}")
    return result


# -- the extended timing: durations, rest gaps and the drive law ---------------------------------

GAP_BOUNDS = (0.0, 2.0)  # rest gaps between phases, s


def windows_from_timing(x, machine: Machine | None = None) -> dict:
    """Phase windows from ``x = [d_1 … d_5, g_1 … g_4]``: durations and the rest gaps between phases (s)."""
    phase_names = machine_of(machine).phase_names
    n = len(phase_names)
    out, t = {}, 0.0
    for k, name in enumerate(phase_names):
        a = t + (float(x[n + k - 1]) if k > 0 else 0.0)
        b = a + float(x[k])
        out[name] = [round(a, 3), round(b, 3)]
        t = b
    return out


def timing_vector(windows: dict, machine: Machine | None = None) -> list[float]:
    """The inverse of :func:`windows_from_timing`."""
    w = [windows[name] for name in machine_of(machine).phase_names]
    return [b - a for a, b in w] + [w[k][0] - w[k - 1][1] for k in range(1, len(w))]


def evaluate_timing_in(scenario_data: dict, source: str, x, law: str, machine: Machine | None = None) -> list[float]:
    """E_max per phase (kJ) of the lumped mass, 1000 kg, for the timing ``x`` with drive law ``law``."""
    from ..cycle.simulation import simulate

    sc = Scenario(scenario_data, source, machine).with_changes(
        {"cycle": {**windows_from_timing(x, machine), "law": law}, "load": {"mass_kg": 1000.0}}, "calibration")
    run = simulate("lumped", sc)
    phases = run.indicators() if run.complete else []
    return [ph["E_max"] / 1e3 for ph in phases] if len(phases) == len(TARGET_KJ) else [math.nan] * len(TARGET_KJ)


def refine_timing(scenario: Scenario, starts: list[tuple[dict, str]], iterations: int = 150, client=None,
                  log=print) -> dict:
    """Nelder–Mead on the worst phase error over durations and rest gaps, from each ``(windows, law)``.

    The law stays that of each start (it is a choice among three, not a
    number).  Runs go to ``client`` (a dask client) or this process.
    Returns the best ``{"windows_s", "law", "E_max_kJ", "error_percent", "worst_error_percent",
    "evaluations"}`` found, starts included, and under ``"history"`` every evaluated
    ``(windows, law, E_max)``.
    """
    machine = scenario.machine
    n_phases = len(machine.phase_names)
    guess = np.array(FIRST_GUESS)
    lower = np.concatenate([guess * BOX[0], np.full(n_phases - 1, GAP_BOUNDS[0])])
    upper = np.concatenate([guess * BOX[1], np.full(n_phases - 1, GAP_BOUNDS[1])])
    best, evaluations, history = None, 0, []
    for k, (windows, law) in enumerate(starts):
        def f_batch(batch, law=law):
            nonlocal evaluations
            xs = [[round(float(v), 3) for v in x] for x in batch]
            evaluations += len(xs)
            if client is None:
                out = [evaluate_timing_in(scenario.data, scenario.source, x, law, machine) for x in xs]
            else:
                n = len(xs)
                out = client.gather(client.map(evaluate_timing_in, [scenario.data] * n, [scenario.source] * n, xs,
                                               [law] * n, [machine] * n, pure=False))
            history.extend((windows_from_timing(x, machine), law, e) for x, e in zip(xs, out))
            return out

        x0 = np.array(timing_vector(windows, machine))
        scale = np.concatenate([0.03 * x0[:n_phases], np.full(n_phases - 1, 0.1)])
        x, _value = nelder_mead(f_batch, x0, scale, iterations, lower, upper, objective=worst)
        x = [round(float(v), 3) for v in x]
        e = f_batch([x])[0]  # the errors of the windows as rounded to the 1 ms grid
        log(f"timing refinement {k + 1}/{len(starts)} ({law}): worst error {100 * worst(e):.2f} %")
        if best is None or worst(e) < worst(best[1]):
            best = (list(x), e, law)
    x, e, law = best
    err = errors(e)
    return {"windows_s": windows_from_timing(x, machine), "law": law, "E_max_kJ": [float(v) for v in e],
            "error_percent": [round(100 * v, 3) for v in err],
            "worst_error_percent": round(100 * float(np.max(np.abs(err))), 3), "evaluations": evaluations,
            "history": history}


#: peak over mean speed of a drive law over its window (cycloidal 2, harmonic π/2, quintic 15/8)
PEAK_OVER_MEAN = {"cycloidal": 2.0, "harmonic": math.pi / 2, "polynomial5": 15 / 8}
LOCAL_SPREAD = (0.95, 1.05)  # the close neighbourhood of a law's timing, as factors
LOCAL_MAX_GAP_S = 0.25
WIDE_SPREAD = (0.8, 1.25)  # phase durations as factors of the calibrated ones
WIDE_MAX_GAP_S = 1.0


def timing_candidates(base: Scenario, samples: int, seed: int, laws, driven_phases) -> list[dict]:
    """The base timing, then for each drive law ``samples`` timings: durations and rest gaps.

    A law's durations start from the base ones scaled to the same peak drive
    speed (:data:`PEAK_OVER_MEAN`: a harmonic window is π/4 of a cycloidal
    one; a phase without a drive keeps its length).  Half of each law's
    samples are a Latin hypercube close to that (durations ×
    :data:`LOCAL_SPREAD`, gaps up to :data:`LOCAL_MAX_GAP_S`), half a wide one
    (× :data:`WIDE_SPREAD`, gaps up to :data:`WIDE_MAX_GAP_S`).
    """
    from ..sweep.spec import latin_hypercube

    phase_names = base.machine.phase_names
    nominal = [b - a for _n, a, b in base.windows]
    law0 = base.data["cycle"]["law"]
    out = [{"cycle": {n: list(base.data["cycle"][n]) for n in phase_names}, "law": law0}]
    for law_index, law in enumerate(laws):
        ratio = PEAK_OVER_MEAN.get(law, 2.0) / PEAK_OVER_MEAN.get(law0, 2.0)
        scale = [ratio if name in driven_phases else 1.0 for name in phase_names]
        for part, (spread, max_gap, n) in enumerate(((LOCAL_SPREAD, LOCAL_MAX_GAP_S, samples - samples // 2),
                                                     (WIDE_SPREAD, WIDE_MAX_GAP_S, samples // 2))):
            if n <= 0:
                continue
            ranges = {f"d{k}": spread for k in range(len(nominal))}
            ranges.update({f"g{k}": (0.0, max_gap) for k in range(len(nominal) - 1)})
            for point in latin_hypercube(ranges, n, seed + 10 * law_index + part):
                durations = [nominal[k] * scale[k] * point[f"d{k}"] for k in range(len(nominal))]
                gaps = [point[f"g{k}"] for k in range(len(nominal) - 1)]
                out.append({"cycle": windows_from_timing(durations + gaps, base.machine), "law": law})
    return out


def calibrate_timing(scenario: Scenario, samples: int = 100, seed: int = 1, iterations: int = 150,
                     out: Path | None = None, jobs: int | None = None, scheduler: str | None = None, client=None,
                     log=print) -> dict:
    """The timing freedoms beyond the durations: rest gaps between phases and the drive law.

    For each drive law, :func:`timing_candidates` (``samples`` timings), then
    Nelder–Mead on the worst phase error over durations and gaps
    (:func:`refine_timing`) from that law's best candidate.  All runs go to
    the sweep's engine (a local dask cluster, ``scheduler`` or ``client``).
    Writes and returns the best timing with its errors.
    """
    from ..sweep.run import dask_client

    machine = scenario.machine
    machine.module("lumped").compiled.load()
    driven = {rec["phase"] for rec in machine.drives.values()}
    cands = timing_candidates(scenario, samples, seed, machine.drive_laws, driven)
    with dask_client(jobs, scheduler, client) as c:
        log(f"timing search: {len(cands)} timings ({samples} per law, durations, rest gaps and law)")
        n = len(cands)
        xs = [timing_vector(cand["cycle"], machine) for cand in cands]
        emax = c.gather(c.map(evaluate_timing_in, [scenario.data] * n, [scenario.source] * n, xs,
                              [cand["law"] for cand in cands], [machine] * n, pure=False))
        starts = []
        for law in machine.drive_laws:
            idx = [k for k, cand in enumerate(cands) if cand["law"] == law]
            if idx:
                k = min(idx, key=lambda i: worst(emax[i]))
                log(f"  best {law}: worst error {100 * worst(emax[k]):.2f} %")
                starts.append((cands[k]["cycle"], law))
        best = refine_timing(scenario, starts, iterations, client=c, log=log)
    history = best.pop("history")
    result = {
        "tuned": "the timing only: phase durations, rest gaps between the phases, and the drive law",
        "target_E_max_kJ": list(TARGET_KJ),
        **best,
        "within_5_percent": bool(best["worst_error_percent"] <= 5.0),
        "evaluations": best["evaluations"] + len(cands),
        "search": {"samples_per_law": samples, "seed": seed, "local_iterations": iterations,
                   "local_objective": "worst phase error max_k |E_k/E_k* - 1|", "gap_bounds_s": list(GAP_BOUNDS),
                   "duration_bounds": f"{list(BOX)} x {list(FIRST_GUESS)} s"},
    }
    result["history"] = history
    log(f"best timing: {result['law']}, worst error {result['worst_error_percent']:.2f} %, windows {result['windows_s']}")
    if out:
        write_json(Path(out), {k: v for k, v in result.items() if k != "history"})
        log(f"wrote {out}")
    return result
