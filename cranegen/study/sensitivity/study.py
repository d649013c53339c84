"""Sobol indices of every cell of Tables 2–4 over the assumed parameters, grown until they are sure enough.

``cranegen sensitivity SPEC -o DIR``.  A cell is the paper's δ (eq. (7),
``(X_variant − X_lumped)/X_variant · 100 %``) of one indicator (Table 2
``E_max``, 3 ``Ē``, 4 ``Ê``), load mass, rigid load model and phase.  The
inputs are the assumed parameters of the robustness study
(:data:`cranegen.study.robustness.study.UNCERTAIN`, 17 for the paper's
crane), each uniform within ``default·(1 ± spread)``; a changed hang depth
or load size keeps the three loads' centres equally deep
(:func:`~cranegen.study.robustness.study.lengths`).

Sampling and analysis are SALib's: Saltelli's scheme on a scrambled Sobol
sequence (``SALib.sample.sobol``), ``N·(D+2)`` points for ``D`` parameters
(``N·(2D+2)`` with S2), and per cell the first-order index S1 and the total
index ST with bootstrap confidence intervals (``SALib.analyze.sobol``).  A
sample point is run with every load model at every mass — one run per
model and mass, through the sweep engine on Dask
(:func:`cranegen.study.sweep.run.run_sweep`) into ``DIR/runs/`` — so every δ
compares a rigid load with the lumped mass under the same assumptions.

**Growth.** The first round has ``N = n_start``; ``N`` doubles until, in
every cell, the ``top`` (5) largest ST have a confidence half-width
``≤ half_width`` (0.05), or ``N`` reaches ``n_max``.  The Sobol points of
``N`` are the first of ``2N`` (same seed), so a round adds runs and reruns
none; and as every run is a row of ``DIR/runs/`` under its ``run_id``, an
interrupted study started again continues where it stopped.

A sample point at which a run diverged has no δ; the analysis drops its
whole Saltelli block (its ``D+2`` rows), which SALib needs complete.

Written into ``DIR``: ``sensitivity.csv`` (every cell and parameter: S1,
S1_conf, ST, ST_conf; S2 in ``sensitivity_s2.csv``), ``sensitivity.json``
(rounds, criterion, per-run cost and the estimate of a default study),
``sensitivity.md``, and the figures ``sensitivity_phase<p>.png`` (bars of
ST per parameter) and ``sensitivity_heatmap.png`` (ST over parameters ×
cells).
"""

from __future__ import annotations

import math
import statistics
from pathlib import Path

import numpy as np

from ...errors import NumericalFailure
from ...files import csv_text, write_atomic, write_json
from ..robustness.plan import REFERENCE, TABLES, Study, parameter_defaults, plan_of_points, variant_point
from ..sweep.store import indicator_value, read_rows
from ..cycle.indicators import relative_deviation
from .plan import SensitivitySpec

CSV_COLUMNS = ("table", "mass_kg", "variant", "phase", "parameter", "S1", "S1_conf", "ST", "ST_conf")


def problem(spec: SensitivitySpec) -> dict:
    """SALib's problem: the parameters and their ranges ``default·(1 ± spread)``."""
    defaults = parameter_defaults(spec.machine)
    return {"num_vars": len(spec.parameters), "names": list(spec.parameters),
            "bounds": [[defaults[n] * (1 - spec.spread), defaults[n] * (1 + spec.spread)] for n in spec.parameters]}


def sample(spec: SensitivitySpec, n: int) -> np.ndarray:
    """The Saltelli points of base size ``n`` (rows), those of ``n`` the first of ``2n``."""
    from SALib.sample import sobol

    return sobol.sample(problem(spec), n, calc_second_order=spec.second_order, seed=spec.seed)


def block(spec: SensitivitySpec) -> int:
    """Rows per base sample: D + 2, or 2D + 2 with S2."""
    d = len(spec.parameters)
    return 2 * d + 2 if spec.second_order else d + 2


def study_plan(spec: SensitivitySpec, points: np.ndarray) -> Study:
    """Every point with every load model at every mass: key ``(row, variant, mass)``."""
    defaults = parameter_defaults(spec.machine)
    runs = []
    for i, row in enumerate(points):
        values = dict(zip(spec.parameters, (float(x) for x in row)))
        for v in spec.variants:
            for m in spec.masses:
                runs.append(((i, v, m), v, {**variant_point(v, values, defaults), "load_mass": m,
                                            "step": spec.steps[v]}))
    return plan_of_points("sensitivity", spec.base, spec.variants, runs)


def cells(spec: SensitivitySpec) -> list[tuple]:
    """``(table, mass, variant, phase)`` of every cell (phase numbered from 1)."""
    return [(t, m, v, p) for t in TABLES for m in spec.masses for v in spec.variants if v != REFERENCE
            for p in range(1, len(spec.machine.phase_names) + 1)]


def cell_outputs(spec: SensitivitySpec, study: Study, rows: dict, n_points: int) -> dict:
    """Cell -> δ (%) at every point (NaN where a run of that point failed)."""
    out = {}
    for cell in cells(spec):
        table, m, v, p = cell
        key, phase = TABLES[table], spec.machine.phase_names[p - 1]
        y = np.full(n_points, np.nan)
        for i in range(n_points):
            a = indicator_value(rows.get(study.ids.get((i, v, m))), key, phase)
            ref = indicator_value(rows.get(study.ids.get((i, REFERENCE, m))), key, phase)
            if math.isfinite(a) and math.isfinite(ref) and a != 0:
                y[i] = relative_deviation(a, ref)
        out[cell] = y
    return out


def analyse(spec: SensitivitySpec, y: np.ndarray) -> dict | None:
    """S1, ST (and S2) with confidence half-widths of one cell; None if it has no variance or too few points."""
    from SALib.analyze import sobol

    b = block(spec)
    blocks = y.reshape(-1, b)
    whole = blocks[np.all(np.isfinite(blocks), axis=1)]  # Saltelli's estimators need each block complete
    if len(whole) < 2 or not np.var(whole) > 0:
        return None
    res = sobol.analyze(problem(spec), whole.ravel(), calc_second_order=spec.second_order,
                        num_resamples=spec.resamples, conf_level=spec.confidence, seed=spec.seed)
    out = {k: np.asarray(res[k], dtype=float) for k in ("S1", "S1_conf", "ST", "ST_conf")}
    if spec.second_order:
        out["S2"], out["S2_conf"] = np.asarray(res["S2"], dtype=float), np.asarray(res["S2_conf"], dtype=float)
    out["n_used"] = len(whole)
    return out


def top_half_width(spec: SensitivitySpec, result: dict) -> float:
    """The largest ST confidence half-width among the cell's ``top`` largest ST."""
    order = np.argsort(-np.nan_to_num(result["ST"], nan=-np.inf))[:spec.top]
    conf = result["ST_conf"][order]
    return float(np.max(conf)) if np.all(np.isfinite(conf)) else math.inf


def sensitivity(out: str | Path, spec: SensitivitySpec, *, workers: int | None = None,
                scheduler: str | None = None, client=None, progress: bool = True, log=print) -> dict:
    """Run the study into ``out`` (resumable) and write the tables and figures (module docstring).

    Returns the summary written to ``sensitivity.json``.
    """
    from ..sweep.run import dask_client, run_sweep

    out = Path(out)
    n = spec.n_start
    rounds = []
    with dask_client(workers, scheduler, client) as cluster:
        while True:
            points = sample(spec, n)
            study = study_plan(spec, points)
            log(f"sensitivity: N = {n}: {len(points)} points x {len(spec.variants)} models x {len(spec.masses)} "
                f"masses = {len(study.plan.runs)} runs")
            swept = run_sweep(study.plan, out / "runs", client=cluster, progress=progress, log=log, label="sensitivity")
            rows = read_rows(out / "runs")
            outputs = cell_outputs(spec, study, rows, len(points))
            results = {c: analyse(spec, y) for c, y in outputs.items()}
            widths = [top_half_width(spec, r) for r in results.values() if r is not None]
            worst = max(widths) if widths else math.inf
            met = bool(widths) and worst <= spec.half_width
            rounds.append({"N": n, "points": len(points), "runs": len(study.plan.runs),
                           "ran_now": swept["executed"], "failed_runs": swept["diverged"] + swept.get("timeout", 0),
                           "cells_analysed": len(widths), "cells_without_variance": len(results) - len(widths),
                           "worst_top_half_width": worst, "criterion_met": met})
            log(f"sensitivity: N = {n}: worst ST half-width of the top {spec.top} over {len(widths)} cells "
                f"{worst:.3f} (target {spec.half_width:g}){'; met' if met else ''}")
            if met or n >= spec.n_max:
                break
            n *= 2
    if not widths:
        raise NumericalFailure("sensitivity: no cell could be analysed (every sample point lost a run, or no "
                               "cell varies)")
    summary = {
        "parameters": spec.parameters, "spread": spec.spread, "masses_kg": list(spec.masses),
        "steps_s": spec.steps, "half_width_target": spec.half_width, "top": spec.top,
        "confidence": spec.confidence, "resamples": spec.resamples, "second_order": spec.second_order,
        "seed": spec.seed, "N": n, "criterion_met": rounds[-1]["criterion_met"], "rounds": rounds,
        "cost": run_cost(rows, study), "cells": len(results),
    }
    summary["default_study_estimate"] = estimate(summary["cost"], len(spec.parameters), spec)
    files = write_results(out, spec, results, summary)
    summary["files"] = sorted(files)
    write_json(out / "sensitivity.json", summary)
    return summary


def run_cost(rows: dict, study: Study) -> dict:
    """Median wall time of one run per load model (s, on one worker) over this study's rows."""
    walls: dict = {}
    for (i, v, m), rid in study.ids.items():
        r = rows.get(rid)
        if r is not None and r.get("status") == "ok" and r.get("wall_time_s") is not None:
            walls.setdefault(v, []).append(float(r["wall_time_s"]))
    return {v: {"median_s": statistics.median(w), "runs": len(w)} for v, w in walls.items()}


def estimate(cost: dict, d: int, spec: SensitivitySpec, cores: int = 2) -> dict:
    """Wall time of the study at each N from ``n_start`` to ``n_max`` on ``cores`` workers, from ``cost``."""
    per_point = sum(c["median_s"] for c in cost.values()) * len(spec.masses)  # every model at every mass
    out = {}
    n = spec.n_start
    while n <= spec.n_max:
        points = n * (2 * d + 2 if spec.second_order else d + 2)
        out[str(n)] = {"points": points, "runs": points * len(cost) * len(spec.masses),
                       "wall_s_on_%d_cores" % cores: points * per_point / cores}
        n *= 2
    return out


def write_results(out: Path, spec: SensitivitySpec, results: dict, summary: dict) -> dict:
    rows = []
    for (table, m, v, p), r in results.items():
        for k, name in enumerate(spec.parameters):
            rows.append({"table": table, "mass_kg": m, "variant": v, "phase": p, "parameter": name,
                         **{c: (float(r[c][k]) if r is not None else math.nan) for c in CSV_COLUMNS[5:]}})
    files = {"sensitivity.csv": write_atomic(out / "sensitivity.csv", csv_text(rows, CSV_COLUMNS))}
    if spec.second_order:
        s2 = []
        for (table, m, v, p), r in results.items():
            if r is None:
                continue
            for a in range(len(spec.parameters)):
                for b in range(a + 1, len(spec.parameters)):
                    s2.append({"table": table, "mass_kg": m, "variant": v, "phase": p,
                               "parameter": spec.parameters[a], "parameter_2": spec.parameters[b],
                               "S2": float(r["S2"][a, b]), "S2_conf": float(r["S2_conf"][a, b])})
        cols = ("table", "mass_kg", "variant", "phase", "parameter", "parameter_2", "S2", "S2_conf")
        files["sensitivity_s2.csv"] = write_atomic(out / "sensitivity_s2.csv", csv_text(s2, cols))
    write_atomic(out / "sensitivity.md", markdown(spec, results, summary))
    files["sensitivity.md"] = out / "sensitivity.md"
    from .figures import draw_heatmap, draw_phase_bars

    for p in range(1, len(spec.machine.phase_names) + 1):
        files[f"sensitivity_phase{p}.png"] = draw_phase_bars(out / f"sensitivity_phase{p}.png", spec, results, p)
    files["sensitivity_heatmap.png"] = draw_heatmap(out / "sensitivity_heatmap.png", spec, results)
    return files


def markdown(spec: SensitivitySpec, results: dict, summary: dict) -> str:
    last = summary["rounds"][-1]
    lines = ["# Sobol sensitivity of the load-model deviations δ", "",
             f"{len(spec.parameters)} assumed parameters within ±{100 * spec.spread:g} % of their defaults; "
             f"N = {summary['N']} base samples ({last['points']} points, {last['runs']} runs); criterion: the "
             f"top {spec.top} ST of every cell with a {100 * spec.confidence:g} % confidence half-width ≤ "
             f"{spec.half_width:g} — {'met' if summary['criterion_met'] else '**not met**'} (worst "
             f"{last['worst_top_half_width']:.3f}).", "",
             "## The three largest ST per cell", "",
             "| table | mass, kg | model | phase | ST (± half-width) |", "| ---: | ---: | :--- | ---: | :--- |"]
    for (table, m, v, p), r in results.items():
        if r is None:
            lines.append(f"| {table} | {m:g} | {v} | {p} | no variance |")
            continue
        order = np.argsort(-r["ST"])[:3]
        lines.append(f"| {table} | {m:g} | {v} | {p} | " + ", ".join(
            f"{spec.parameters[k]} {r['ST'][k]:.2f} ± {r['ST_conf'][k]:.2f}" for k in order) + " |")
    return "\n".join(lines) + "\n"
