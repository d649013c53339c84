"""The PCE study's tables for people: per-parameter rows (with the Saltelli estimate beside) and the markdown."""

from __future__ import annotations

import math

import numpy as np

from .plan import SensitivitySpec
from .study import CSV_COLUMNS

SALTELLI_COLUMNS = ("saltelli_S1", "saltelli_S1_conf", "saltelli_ST", "saltelli_ST_conf")


def parameter_rows(spec: SensitivitySpec, results: dict, saltelli: dict | None) -> tuple[list[dict], tuple]:
    """Rows of ``sensitivity.csv``: the Saltelli study's columns (same names, so one reader reads both),
    then the cell's Q² and whether its surrogate is good, then the Saltelli estimate if compared."""
    columns = CSV_COLUMNS + ("q2", "good") + (SALTELLI_COLUMNS if saltelli is not None else ())
    rows = []
    for cell, r in results.items():
        table, m, v, p = cell
        s = (saltelli or {}).get(cell)
        for k, name in enumerate(spec.parameters):
            row = {"table": table, "mass_kg": m, "variant": v, "phase": p, "parameter": name,
                   **{c: (float(r[c][k]) if r is not None else math.nan) for c in CSV_COLUMNS[5:]},
                   "q2": float(r["q2"]) if r is not None else math.nan,
                   "good": str(r is not None and r["q2"] >= spec.q2_min).lower()}
            if saltelli is not None:
                row.update({c: (float(s[c[9:]][k]) if s is not None else math.nan) for c in SALTELLI_COLUMNS})
            rows.append(row)
    return rows, columns


def _top(spec, r, n=3) -> str:
    order = np.argsort(-r["ST"])[:n]
    return ", ".join(f"{spec.parameters[k]} {r['ST'][k]:.2f} ± {r['ST_conf'][k]:.2f}" for k in order)


def markdown(spec: SensitivitySpec, results: dict, summary: dict, saltelli: dict | None) -> str:
    """``sensitivity.md``: the verdict, then the three largest ST of every cell with its Q² (and, for a cell
    whose surrogate is poor, the Saltelli estimate beside it)."""
    last = summary["rounds"][-1]
    lines = ["# Sobol sensitivity of the load-model deviations δ (polynomial-chaos surrogate)", "",
             f"{len(spec.parameters)} assumed parameters within ±{100 * spec.spread:g} % of their defaults; "
             f"N = {summary['N']} Sobol' points ({last['runs']} runs); per cell a sparse PCE (LARS, degree ≤ "
             f"{spec.degree} by leave-one-out Q²), S1 and ST from its coefficients, {100 * spec.confidence:g} % "
             f"bootstrap intervals ({spec.resamples} resamples).", "",
             f"- cells with Q² ≥ {spec.q2_min:g}: {last['cells_good']} of {summary['cells']} "
             f"({100 * last['good_share']:.0f} %; goal {100 * spec.q2_share:.0f} %) — "
             f"{'met' if last['share_met'] else '**not met**'}",
             f"- in those, the largest half-width of the top {spec.top} ST: {last['worst_top_half_width_good']:.3f} "
             f"(target {spec.half_width:g}) — {'met' if last['criterion_met'] else '**not met**'}"]
    if "saltelli" in summary:
        a = summary["saltelli"]
        lines.append(f"- against the Saltelli study ({a['source']}): of its top-{spec.top} entries, the PCE ST lies "
                     f"inside its interval in {100 * a['ST_inside_share']:.0f} % ({a['entries']} entries), the "
                     f"PCE S1 in {100 * a['S1_inside_share']:.0f} %; of the entries whose Saltelli ST is at least "
                     f"{spec.half_width:g} ({a.get('entries_material', 0)}), the PCE ST in "
                     f"{100 * a.get('ST_material_inside_share', math.nan):.0f} %")
    lines += ["", "## The three largest ST per cell", "",
              "| table | mass, kg | model | phase | Q² | ST (± half-width) |",
              "| ---: | ---: | :--- | ---: | ---: | :--- |"]
    for cell, r in results.items():
        table, m, v, p = cell
        if r is None:
            lines.append(f"| {table} | {m:g} | {v} | {p} | — | no variance |")
            continue
        text = _top(spec, r)
        if r["q2"] < spec.q2_min:
            text = f"**poor surrogate**: {text}"
            s = (saltelli or {}).get(cell)
            if s is not None and np.all(np.isfinite(s["ST"])):
                text += f"; Saltelli: {_top(spec, {'ST': s['ST'], 'ST_conf': s['ST_conf']})}"
        lines.append(f"| {table} | {m:g} | {v} | {p} | {r['q2']:.3f} | {text} |")
    return "\n".join(lines) + "\n"
