"""What ``cranegen model-form`` writes: the deviations, the statements met, and one table to read them by.

* ``deviations.csv``: alternative, variant, indicator, phase, mass (kg), δ (%, eq. (7));
* ``statements.csv``: alternative, statement, mass, the paper's δ, ours, sign agrees, points apart;
* ``lumped.csv``: alternative, target, the lumped row's relative error against the paper;
* ``summary.json``: everything above per alternative, with the counts;
* ``model-form.md``: the table of alternatives against the statements (at 1000 kg, and the counts at
  2000 kg), their lumped fit and their largest mass dependence, then every alternative's δ table.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

from ...files import write_atomic, write_json
from ..calibration.targets import MASSES
from ..cycle.indicators import INDICATOR_KEYS
from .statements import GOAL, MASS_POINTS, MASS_STATEMENT, STATEMENTS, WITHIN

SYMBOL = {"E_max": "E_max", "E_mean": "Ē", "E_dev": "Ê"}


def _csv(path: Path, header: list[str], rows: list[list]) -> Path:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for row in rows:
        w.writerow([repr(x) if isinstance(x, float) else x for x in row])
    write_atomic(path, buf.getvalue())
    return path


def _pct(x: float, digits: int = 1) -> str:
    return "—" if not math.isfinite(x) else f"{x:+.{digits}f}"


def statements_table(alternatives, results: dict) -> str:
    """Markdown: one row per alternative, a column per statement (our δ at 1000 kg, ✓ where met)."""
    m = MASSES[0]
    head = ["alternative", *[s.words for s in STATEMENTS], "signs (1000 / 2000 kg)",
            f"within {WITHIN:g} pts", "lumped worst", "mass spread (pts)"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines.append("| **paper** | " + " | ".join(_pct(s.paper) for s in STATEMENTS) + " | 7 | 7 | — | ≈ 0 |")
    for alt in alternatives:
        r = results[alt.name]
        cells = []
        for s, sc in zip(STATEMENTS, r["statements"][m]):
            mark = " ✓" if sc["within"] else (" ±" if sc["sign"] else "")
            cells.append(_pct(sc["delta"]) + mark)
        variant, ind, phase = r["mass_spread_cell"] or ("", "", "")
        lines.append(f"| `{alt.name}` | " + " | ".join(cells)
                     + f" | {r['signs'][MASSES[0]]} / {r['signs'][MASSES[1]]}"
                     + f" | {r['within'][MASSES[0]]} / {r['within'][MASSES[1]]}"
                     + f" | {100 * r['lumped_worst_error']:.1f} %"
                     + f" | {r['mass_spread']:.1f} ({variant} {SYMBOL.get(ind, ind)} {phase}) |")
    lines.append("")
    lines.append(f"✓: the sign agrees and our δ is within {WITHIN:g} points of the paper's; ±: the sign agrees only. "
                 f"\"{MASS_STATEMENT}\": met where the mass spread, the largest |δ(1000 kg) − δ(2000 kg)| over "
                 f"every cell, is at most {MASS_POINTS:g} points. Goal: within {GOAL:g} points.")
    return "\n".join(lines) + "\n"


def mass_cells(result: dict, n: int = 5) -> list[tuple[float, tuple]]:
    """The ``n`` cells ``(variant, indicator, phase)`` whose δ differs most between the two masses, with the
    difference (points), largest first."""
    m1, m2 = MASSES
    spreads = [(abs(d - result["deltas"][(v, k, ph, m2)]), (v, k, ph))
               for (v, k, ph, m), d in result["deltas"].items() if m == m1 and math.isfinite(d)]
    return sorted(spreads, key=lambda s: (-s[0], s[1]))[:n]


def mass_table(alternatives, results: dict) -> str:
    """Markdown: per alternative the five cells that move most with the load mass."""
    lines = ["| alternative | the five cells that move most between 1000 and 2000 kg (points) |", "|---|---|"]
    for alt in alternatives:
        cells = ", ".join(f"{v} {SYMBOL[k]} {ph} {s:.2f}" for s, (v, k, ph) in mass_cells(results[alt.name]))
        lines.append(f"| `{alt.name}` | {cells} |")
    return "\n".join(lines) + "\n"


def delta_table(name: str, result: dict, machine) -> str:
    """Markdown: the alternative's δ (%) of every cell, rows (variant, indicator, mass), columns phases."""
    phases = machine.phase_names
    lines = [f"#### `{name}`", "", "| variant | indicator | mass | " + " | ".join(phases) + " |",
             "|---|---|---|" + "---|" * len(phases)]
    variants = sorted({k[0] for k in result["deltas"]}, key=lambda v: machine.variants.index(v))
    for variant in variants:
        for key in INDICATOR_KEYS:
            for mass in MASSES:
                row = [_pct(result["deltas"][(variant, key, phase, mass)]) for phase in phases]
                lines.append(f"| {variant} | {SYMBOL[key]} | {mass:g} | " + " | ".join(row) + " |")
    return "\n".join(lines) + "\n"


def write_results(out: Path, alternatives, results: dict, machine) -> list[Path]:
    """Write the study's files into ``out`` (see the module's docstring); return their paths."""
    dev_rows, st_rows, lumped_rows = [], [], []
    for alt in alternatives:
        r = results[alt.name]
        for (variant, key, phase, mass), d in sorted(r["deltas"].items(), key=lambda kv: (
                machine.variants.index(kv[0][0]), INDICATOR_KEYS.index(kv[0][1]),
                machine.phase_names.index(kv[0][2]), kv[0][3])):
            dev_rows.append([alt.name, variant, key, phase, mass, d])
        for mass in MASSES:
            for s, sc in zip(STATEMENTS, r["statements"][mass]):
                st_rows.append([alt.name, s.key, mass, s.paper, sc["delta"], sc["sign"], sc["points"]])
        for target, e in r["lumped_errors"].items():
            lumped_rows.append([alt.name, target, e])
    files = [
        _csv(out / "deviations.csv", ["alternative", "variant", "indicator", "phase", "mass_kg", "delta_pct"], dev_rows),
        _csv(out / "statements.csv", ["alternative", "statement", "mass_kg", "paper_pct", "model_pct", "sign_agrees",
                                      "points_apart"], st_rows),
        _csv(out / "lumped.csv", ["alternative", "target", "relative_error"], lumped_rows),
    ]
    summary = {alt.name: {"title": alt.title, "argument": alt.argument,
                          "lumped_worst_error": results[alt.name]["lumped_worst_error"],
                          "signs": results[alt.name]["signs"], "within": results[alt.name]["within"],
                          "goal": results[alt.name]["goal"], "mass_spread": results[alt.name]["mass_spread"],
                          "mass_spread_cell": list(results[alt.name]["mass_spread_cell"]),
                          **({"refit": results[alt.name]["refit"]} if "refit" in results[alt.name] else {})}
               for alt in alternatives}
    files.append(write_json(out / "summary.json", summary))
    text = ["# Model-form study: the alternatives against the paper's Discussion", "",
            statements_table(alternatives, results), "## What moves with the load mass", "",
            mass_table(alternatives, results), "## Every deviation, per alternative", "",
            "δ = (X_variant − X_lumped)/X_variant · 100 % (eq. (7)), %.", ""]
    text += [delta_table(alt.name, results[alt.name], machine) for alt in alternatives]
    write_atomic(out / "model-form.md", "\n".join(text))
    files.append(out / "model-form.md")
    return files
