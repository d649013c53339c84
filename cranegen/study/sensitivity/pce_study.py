"""``cranegen sensitivity --method pce``: Sobol indices of every cell from a polynomial-chaos surrogate.

One space-filling design of the assumed parameters — a scrambled Sobol'
sequence (``scipy.stats.qmc.Sobol``), each parameter uniform within
``default·(1 ± spread)`` — is run with every load model at every mass on the
sweep engine (:func:`cranegen.study.sweep.run.run_sweep`, into
``DIR/runs/``, resumable), exactly as the Saltelli study runs its points.
Every run gives all 60 cells at once; per cell a sparse PCE is fitted
(:mod:`.pce`: LARS, degree by leave-one-out Q²), whose coefficients give S1
and ST, and bootstrap refits their intervals.

**Growth.** N (points) starts at ``n_start`` (128) and doubles — the first
N points of the sequence are those of 2N, so a round reruns nothing — until
every cell whose surrogate is good (Q² ≥ ``q2``, 0.95) has its ``top`` (5)
largest ST within a half-width ``half_width`` (0.05) and at least ``q2_share``
(80 %) of the cells are good, or N reaches ``n_max``.

**Poor cells.** A cell whose Q² stays below ``q2`` keeps its indices, marked
``good = false``; with ``--compare`` (a Saltelli study's folder or
``sensitivity.csv``) the Saltelli estimate stands beside it in the tables,
and the share of that study's top-5 entries whose interval holds the PCE
index is reported.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ...errors import NumericalFailure
from ...files import csv_text, write_atomic, write_json
from .compare import agreement, read_saltelli
from .plan import SensitivitySpec
from ..sweep.store import read_rows
from ..robustness.plan import REFERENCE, parameter_defaults
from .study import cell_outputs, cells, problem, run_cost, study_plan

CELL_COLUMNS = ("table", "mass_kg", "variant", "phase", "q2", "degree", "terms", "good", "top_half_width", "n_used")


def bounds(spec: SensitivitySpec) -> tuple[np.ndarray, np.ndarray]:
    """The parameters' uniform ranges ``default·(1 ± spread)`` (lower, upper)."""
    lower, upper = np.array(problem(spec)["bounds"], dtype=float).T
    return lower, upper


def design(spec: SensitivitySpec, n: int) -> np.ndarray:
    """The first ``n`` points of the scrambled Sobol' sequence of ``spec.seed``, in the parameters' units
    (those of ``n`` are the first of ``2n``)."""
    from scipy.stats import qmc

    lo, hi = bounds(spec)
    return qmc.scale(qmc.Sobol(len(spec.parameters), scramble=True, seed=spec.seed).random(n), lo, hi)


def top_half_width(spec: SensitivitySpec, result: dict) -> float:
    """The largest ST half-width among the cell's ``top`` largest ST."""
    order = np.argsort(-np.nan_to_num(result["ST"], nan=-np.inf))[:spec.top]
    conf = result["ST_conf"][order]
    return float(np.max(conf)) if np.all(np.isfinite(conf)) else math.inf


def cell_inputs(spec: SensitivitySpec) -> dict[str, list[int]]:
    """Per rigid load model, the indices (into ``spec.parameters``) of the parameters its cells' runs read.

    A cell's δ compares a run of its model with the reference's at the same point, so a parameter that
    neither run reads (the box's size for the sphere, the sphere's radius for the box) has no effect on it:
    its S1 and ST are 0, exactly.  It is found as the runs' content says it: a parameter is read by the
    cells of ``v`` if moving it alone from its default changes the run of ``v`` or of the reference
    (:func:`~cranegen.study.sweep.plan.build_run` keys a run by what it runs).
    """
    defaults = parameter_defaults(spec.machine)
    nominal = np.array([[defaults[n] for n in spec.parameters]])

    def run_ids(point: np.ndarray, variant: str) -> set:
        study = study_plan(spec, point)
        return {study.ids[(0, v, m)] for v in (variant, REFERENCE) for m in spec.masses}

    out = {}
    for v in spec.variants:
        if v == REFERENCE:
            continue
        at_default = run_ids(nominal, v)
        moved = []
        for j in range(len(spec.parameters)):
            point = nominal.copy()
            point[0, j] *= 1 + spec.spread
            if run_ids(point, v) != at_default:
                moved.append(j)
        out[v] = moved
    return out


def _on_inputs(x, y, lo, hi, inputs: list[int], d: int, kw: dict) -> dict | None:
    """:func:`.pce.analyse` of ``y`` over the columns ``inputs`` of ``x``, its indices spread back over all
    ``d`` parameters (0, with a zero half-width, for those the cell does not read)."""
    from .pce import analyse

    if not inputs:  # the cell reads none of the parameters: nothing of its δ is theirs
        return None
    r = analyse(x[:, inputs], y, lo[inputs], hi[inputs], **kw)
    if r is None:
        return None
    for key in ("S1", "ST", "S1_conf", "ST_conf"):
        full = np.zeros(d)
        full[inputs] = r[key]
        r[key] = full
    return r


def fit_cells(spec: SensitivitySpec, x: np.ndarray, outputs: dict, cluster=None) -> dict:
    """Cell -> :func:`.pce.analyse` of its δ over the design ``x``, on the parameters the cell reads
    (:func:`cell_inputs`), on the Dask cluster's workers if given."""
    lo, hi = bounds(spec)
    kw = dict(degrees=tuple(range(1, spec.degree + 1)), q_norm=spec.q_norm, resamples=spec.resamples,
              confidence=spec.confidence, seed=spec.seed)
    inputs = cell_inputs(spec)
    keys = list(outputs)
    d = x.shape[1]
    if cluster is None:
        return {c: _on_inputs(x, outputs[c], lo, hi, inputs[c[2]], d, kw) for c in keys}
    xs = cluster.scatter(x, broadcast=True)
    futures = [cluster.submit(_on_inputs, xs, outputs[c], lo, hi, inputs[c[2]], d, kw, pure=False) for c in keys]
    return dict(zip(keys, cluster.gather(futures)))


def judge(spec: SensitivitySpec, results: dict) -> dict:
    """The round's verdict: good cells (Q² ≥ q2), their worst top half-width, and whether N may stop."""
    good = {c: r for c, r in results.items() if r is not None and r["q2"] >= spec.q2_min}
    widths = [top_half_width(spec, r) for r in good.values()]
    analysed = sum(r is not None for r in results.values())
    share = len(good) / len(results) if results else 0.0
    worst = max(widths) if widths else math.inf
    met = bool(widths) and worst <= spec.half_width
    return {"cells_analysed": analysed, "cells_without_variance": len(results) - analysed,
            "cells_good": len(good), "good_share": share, "worst_top_half_width_good": worst,
            "worst_q2": min((r["q2"] for r in results.values() if r is not None), default=math.nan),
            "criterion_met": met, "share_met": share >= spec.q2_share}


def pce_sensitivity(out: str | Path, spec: SensitivitySpec, *, workers: int | None = None,
                    scheduler: str | None = None, client=None, progress: bool = True, log=print,
                    compare: Path | None = None) -> dict:
    """Run the PCE study into ``out`` (resumable) and write its tables and figures (module docstring).

    Returns the summary written to ``sensitivity.json``.
    """
    import time

    from ..sweep.run import dask_client, run_sweep

    out = Path(out)
    saltelli = read_saltelli(compare, spec) if compare is not None else None
    n, rounds, started = spec.n_start, [], time.monotonic()
    with dask_client(workers, scheduler, client) as cluster:
        while True:
            x = design(spec, n)
            study = study_plan(spec, x)
            log(f"sensitivity (pce): N = {n}: {n} points x {len(spec.variants)} models x {len(spec.masses)} masses "
                f"= {len(study.plan.runs)} runs")
            swept = run_sweep(study.plan, out / "runs", client=cluster, progress=progress, log=log, label="sensitivity")
            rows = read_rows(out / "runs")
            t_fit = time.monotonic()
            results = fit_cells(spec, x, cell_outputs(spec, study, rows, n), cluster)
            verdict = judge(spec, results)
            rounds.append({"N": n, "points": n, "runs": len(study.plan.runs), "ran_now": swept["executed"],
                           "failed_runs": swept["diverged"] + swept.get("timeout", 0),
                           "fit_wall_s": time.monotonic() - t_fit, **verdict})
            log(f"sensitivity (pce): N = {n}: {verdict['cells_good']} of {len(results)} cells with Q² >= "
                f"{spec.q2_min:g} (worst Q² {verdict['worst_q2']:.3f}); their worst top-{spec.top} ST half-width "
                f"{verdict['worst_top_half_width_good']:.3f} (target {spec.half_width:g})"
                f"{'; met' if verdict['criterion_met'] and verdict['share_met'] else ''}")
            if (verdict["criterion_met"] and verdict["share_met"]) or n >= spec.n_max:
                break
            n *= 2
    if not verdict["cells_analysed"]:
        raise NumericalFailure("sensitivity: no cell could be analysed (every point lost a run, or no cell varies)")
    last = rounds[-1]
    summary = {
        "method": "pce", "parameters": spec.parameters, "spread": spec.spread, "masses_kg": list(spec.masses),
        "steps_s": spec.steps, "half_width_target": spec.half_width, "top": spec.top, "q2_target": spec.q2_min,
        "q2_share_goal": spec.q2_share, "degree_max": spec.degree, "q_norm": spec.q_norm,
        "confidence": spec.confidence, "resamples": spec.resamples, "seed": spec.seed, "N": n,
        "criterion_met": last["criterion_met"], "share_met": last["share_met"], "rounds": rounds,
        "wall_s": time.monotonic() - started, "cost": run_cost(rows, study), "cells": len(results),
    }
    if saltelli is not None:
        summary["saltelli"] = {"source": str(compare), **agreement(spec, results, saltelli)}
    files = write_pce_results(out, spec, results, summary, saltelli)
    summary["files"] = sorted(files)
    write_json(out / "sensitivity.json", summary)
    return summary


def write_pce_results(out: Path, spec: SensitivitySpec, results: dict, summary: dict, saltelli: dict | None) -> dict:
    """``sensitivity.csv`` (per parameter), ``sensitivity_cells.csv`` (per cell), the markdown and figures."""
    from .figures import draw_heatmap, draw_phase_bars
    from .pce_report import markdown, parameter_rows

    rows, columns = parameter_rows(spec, results, saltelli)
    for cell, r in results.items():  # the figures draw the Saltelli estimate beside a poor cell's
        s = (saltelli or {}).get(cell)
        if r is not None and s is not None:
            r["saltelli_ST"], r["saltelli_ST_conf"] = s["ST"], s["ST_conf"]
    files = {"sensitivity.csv": write_atomic(out / "sensitivity.csv", csv_text(rows, columns))}
    per_cell = []
    for (table, m, v, p), r in results.items():
        per_cell.append({"table": table, "mass_kg": m, "variant": v, "phase": p,
                         **({k: math.nan for k in CELL_COLUMNS[4:]} if r is None else {
                             "q2": float(r["q2"]), "degree": r["degree"], "terms": r["terms"],
                             "good": str(r["q2"] >= spec.q2_min).lower(), "top_half_width": top_half_width(spec, r),
                             "n_used": r["n_used"]})})
    files["sensitivity_cells.csv"] = write_atomic(out / "sensitivity_cells.csv", csv_text(per_cell, CELL_COLUMNS))
    files["sensitivity.md"] = write_atomic(out / "sensitivity.md", markdown(spec, results, summary, saltelli))
    for p in range(1, len(spec.machine.phase_names) + 1):
        files[f"sensitivity_phase{p}.png"] = draw_phase_bars(out / f"sensitivity_phase{p}.png", spec, results, p)
    files["sensitivity_heatmap.png"] = draw_heatmap(out / "sensitivity_heatmap.png", spec, results)
    return files


__all__ = ["bounds", "design", "fit_cells", "judge", "pce_sensitivity", "cells"]
