"""Calibrate the work cycle to the paper's whole lumped-mass row (Tables 2–4, 1000 and 2000 kg).

The recipe (:func:`calibrate`), each stage one module:

1. the targets — the paper's 30 numbers or a subset (:mod:`.targets`);
2. the unknowns — timing, rests, drive ramps, stroke scales, the free swing,
   the hang depth, each in a defended range (:mod:`.unknowns`);
3. the runs — on the sweep's Dask engine, every result kept on disk so a
   rerun or a resumed run redoes nothing (:mod:`.evaluate`);
4. the search — a Sobol sample, then causal and joint least squares on
   log-ratios with Lawson's reweighting towards the worst error (:mod:`.search`);
5. identifiability — the spread of every unknown over the fits within one
   point of the best, its local σ, and the band of the sphere and box
   predictions over those fits (:mod:`.identifiability`).

Outputs in the folder ``out``: ``calibration.json`` (everything below),
``fit.csv`` (the targets, paper against model), ``unknowns.csv``,
``predictions.csv`` and ``evaluations.jsonl`` (the store of runs).
Masses, sections, the initial load position and the RK4 steps are never
moved: they are not unknowns.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import time
from pathlib import Path

from ...files import write_atomic, write_json, writable_dir
from ..cycle.scenario import Scenario
from ..cycle.progress import Progress
from . import identifiability as ident
from .evaluate import REFERENCE, Evaluator
from .search import Problem, Block, refine, rms_log, sample, worst
from .targets import MASSES, select
from .unknowns import Space

#: the committed calibration, shipped with the package (docs/calibration.md describes it)
COMMITTED = Path(__file__).resolve().parent / "calibration.json"
PREDICTED = ("sphere", "box")


def committed() -> dict | None:
    """The committed calibration's record, or None if it cannot be read."""
    try:
        return json.loads(COMMITTED.read_text())
    except (OSError, ValueError):
        return None


def calibrate(out: str | Path, scenario: Scenario, *, targets: str | None = None, samples: int = 128, starts: int = 3,
              iterations: int = 15, rounds: int = 3, seed: int = 1, band_fits: int = 8, tolerance: float = 0.01,
              workers: int | None = None, scheduler: str | None = None, client=None, seeds=(), log=print,
              emphasis: dict | None = None, causal: bool = True, progress: bool = False) -> dict:
    """Search the unknowns for the cycle that best meets ``targets``; write and return the result.

    Parameters
    ----------
    out : output folder (created); a rerun into it reuses every run it already made
    scenario : the base scenario whose cycle the unknowns replace, of the machine calibrated (whose package
        declares the unknowns' parameters); its integration settings and parameters are kept
    targets : filters of the paper's numbers (:func:`~.targets.select`; default all 30)
    samples : Sobol points of stage 1
    starts : refinements of stage 2, from the best samples and the ``seeds``
    iterations : least-squares evaluations allowed per pass
    rounds : joint passes (the first unweighted, then Lawson's reweighting)
    band_fits : fits the sphere and box are run through for the prediction band
    tolerance : "equally good": worst error within this of the best (0.01 = one point)
    workers, scheduler, client : where the runs go (the sweep's :func:`~cranegen.study.sweep.run.dask_client`;
        ``workers=1`` and no scheduler: in this process)
    seeds : starting points (values by unknown name) added to the best samples; the committed
        calibration is always one, so a rerun can only improve on it
    emphasis : starting weight of the targets of an indicator in the joint pass (e.g. ``{"E_max": 4}``;
        default 1 for every target)
    causal : run the causal pass before the joint one (off: refine the starts jointly only)
    progress : runs made so far, as a bar on stderr (a line every few seconds off a terminal); the total is
        not known in advance (the least-squares passes stop when they converge)

    Returns
    -------
    dict
        The record written to ``calibration.json``.
    """
    from ..sweep.run import dask_client

    t0 = time.perf_counter()
    base = scenario
    machine = base.machine
    space = Space(machine, base.data["parameters"])
    chosen = select(targets, machine.phase_names)
    out = writable_dir(out, "calibration output")
    for v in (REFERENCE, *PREDICTED):
        if v in machine.variants:
            machine.module(v).compiled.load()  # compile once, before the workers start
    stack = contextlib.ExitStack()
    if workers != 1 or scheduler or client:
        client = stack.enter_context(dask_client(workers, scheduler, client))
    with stack:
        bar = stack.enter_context(Progress(None, "calibrate", "run", enabled=progress, ticking=True))
        log = bar.around(log)  # the stage lines above the bar, not through it
        ev = Evaluator(space, base, client, out / "evaluations.jsonl", progress=bar)
        problem = Problem(space, chosen, ev, emphasis)
        log(f"calibrate: {len(chosen)} targets, {len(space)} unknowns; stage 1: {samples} Sobol cycles "
            f"({len(ev.cache)} runs already in {out / 'evaluations.jsonl'})")
        best, err, start_points = _search(problem, space, base, samples, seed, starts, seeds, iterations, rounds,
                                          log, causal)
        fits, unknown_rows, band_points, band = _identify(problem, ev, space, best, tolerance, band_fits, machine,
                                                          log)
        runs = ev.runs
    search = {"samples": samples, "seed": seed, "starts": len(start_points), "iterations": iterations,
              "rounds": rounds, "evaluated_cycles": len(problem.history), "runs_made": runs,
              "seconds": round(time.perf_counter() - t0, 1)}
    record = _record(problem, space, chosen, best, err, emphasis, fits, tolerance, unknown_rows, band,
                     band_points, search)
    _write_outputs(out, record, unknown_rows, band, runs, log)
    return record


def _search(problem: Problem, space: Space, base, samples: int, seed: int, starts: int, seeds, iterations: int,
            rounds: int, log, causal: bool) -> tuple:
    """Stages 1 and 2: Sobol samples, then a refinement from each start (the base scenario's cycle, the
    ``seeds`` and the best samples); ``(best values, their errors, the starts)``."""
    sample(problem, samples, seed, log)
    start_points = [space.clip(space.values_of(base))] + [space.clip(s) for s in seeds]
    ranked = sorted(problem.history, key=lambda h: worst(h[1]))
    start_points += [v for v, _e in ranked[: max(0, starts - len(start_points))]]
    # every start as a whole cycle first: the causal pass evaluates cut runs only, so without this the
    # start (the committed calibration) might never enter the history, and a rerun could end worse
    problem.evaluate(start_points)
    for k, start in enumerate(start_points, 1):
        log(f"stage 2: refinement {k}/{len(start_points)}")
        refine(problem, start, iterations, rounds, log, causal)
    best, err = problem.best()
    log(f"best: worst error {100 * worst(err):.2f} % (E_max {100 * worst(_of(problem.targets, err, 'E_max')):.2f} %), "
        f"merit {100 * problem.merit(err):.2f} %, rms log-ratio {rms_log(err):.4f}")
    return best, err, start_points


def _identify(problem: Problem, ev: Evaluator, space: Space, best: dict, tolerance: float, band_fits: int,
              machine, log) -> tuple[list, list[dict], list, list[dict]]:
    """Stage 3: the fits within ``tolerance`` of the best, each unknown's spread over them, and the
    sphere's and box's prediction band over ``band_fits`` of them; ``(fits, unknown rows, band points,
    band rows)``."""
    fits = ident.near_best(problem, tolerance)
    log(f"stage 3: {len(fits)} fits within {100 * tolerance:g} point(s) of the best")
    block = Block(problem, space.names, problem.targets, best)
    sigma = ident.local_std(problem, best, block.jac(space.to_unit(best)))
    unknown_rows = ident.spreads(problem, fits, sigma)
    band_points = ident.spread_out(space, fits, band_fits)
    predicted = [v for v in PREDICTED if v in machine.variants]
    band = ident.prediction_band(ev, problem, band_points, predicted, MASSES, log) if predicted else []
    return fits, unknown_rows, band_points, band


def _record(problem: Problem, space: Space, chosen, best: dict, err, emphasis, fits, tolerance: float,
            unknown_rows: list[dict], band: list[dict], band_points, search: dict) -> dict:
    """The record ``calibration.json`` holds: the objective, the best fit target by target, the unknowns'
    spreads, the prediction band and how the search went."""
    return {
        "what": "the cycle's unknowns fitted to the paper's lumped-mass numbers (docs/calibration.md)",
        "objective": "reported: worst |X/X* - 1|; searched: sum of w_i ln(X_i/X*_i)^2 with Lawson's weights",
        "emphasis": emphasis or {},
        "targets": [t.key for t in chosen],
        "worst_error": worst(err),
        "merit": problem.merit(err),
        "rms_log_ratio": rms_log(err),
        "values": best,
        "scenario": space.changes(best),
        "fit": [{"target": t.key, "indicator": t.indicator, "mass_kg": t.mass, "phase": t.phase,
                 "paper_J": t.value, "model_J": float(t.value * (1 + e)), "error": float(e)} for t, e in zip(chosen, err)],
        "unknowns": unknown_rows,
        "fits_within_tolerance": len(fits),
        "tolerance": tolerance,
        "prediction_band": band,
        "band_fits": band_points,
        "search": search,
    }


def _write_outputs(out: Path, record: dict, unknown_rows: list[dict], band: list[dict], runs: int, log) -> None:
    """``calibration.json`` and its tables: ``fit.csv``, ``unknowns.csv`` and (with a band) ``predictions.csv``."""
    write_json(out / "calibration.json", record)
    _write_csv(out / "fit.csv", record["fit"])
    _write_csv(out / "unknowns.csv", unknown_rows)
    if band:
        _write_csv(out / "predictions.csv", band)
    log(f"calibrate: {out / 'calibration.json'}, fit.csv, unknowns.csv, predictions.csv "
        f"({runs} runs made, {record['search']['seconds']:.0f} s)")


def _of(targets, errors, indicator: str) -> list[float]:
    return [e for t, e in zip(targets, errors) if t.indicator == indicator] or [0.0]


def _write_csv(path: Path, rows: list[dict]) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    w.writeheader()
    for row in rows:
        w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in row.items()})
    write_atomic(path, buf.getvalue())
