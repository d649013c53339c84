"""Step-size study: how the indicators change with the RK4 step.

The default cycle is run at each step (default 1e-3, 5e-4, 2e-4, 1e-4,
5e-5 s); every indicator is compared with the finest step's value.  RK4's
global error falls as h⁴, so the differences should shrink by about 16× per
halving once the step resolves the fastest motion (the rope's axial
vibration, ~14 Hz for the lumped mass, much faster for the slings' rotation
coupling of the rigid loads).
"""

from __future__ import annotations

import csv
import io
import math
import textwrap
from pathlib import Path

from ...files import write_atomic, write_json
from .indicators import INDICATOR_KEYS as KEYS
from .scenario import Scenario
from .simulation import simulate


def convergence_study(variant: str, scenario: Scenario, steps=(1e-3, 5e-4, 2e-4, 1e-4, 5e-5), log=print) -> dict:
    rows = []
    for h in steps:
        run = simulate(variant, scenario, step=h)
        rows.append({
            "step_s": h, "complete": run.complete, "failure": run.failure, "wall_time_s": run.wall_time,
            "phases": run.indicators() if run.complete else [],
            "max_constraint_residual": run.audit()["max_constraint_residual"],
        })
        log(f"  h = {h:g} s: {'ok' if run.complete else run.failure} in {run.wall_time:.1f} s")
    finest = min((r for r in rows if r["complete"]), key=lambda r: r["step_s"], default=None)
    for r in rows:
        r["relative_change_percent"] = None
        if finest and r["complete"]:
            r["relative_change_percent"] = [
                {k: 100 * (a[k] - b[k]) / b[k] if b[k] else None for k in KEYS}
                for a, b in zip(r["phases"], finest["phases"])]
    return {"variant": variant, "mass_kg": scenario.mass_of(variant), "reference_step_s": finest["step_s"] if finest else None,
            "rows": rows}


#: the widest line :func:`format_study` writes (a terminal of 100 columns shows it unwrapped)
WIDTH = 100
_CELL = 10  # one phase's column: a signed %.2e and a space


def format_study(study: dict, width: int = WIDTH) -> str:
    """The study as text no wider than ``width``: per step one row per indicator, the phases as columns.

    The phases are columns ``p1``, ``p2``, … (their names in a legend line); a machine with more phases
    than fit beside each other gets several blocks of columns, so no line is wider than ``width``.
    """
    wrap = lambda text, indent="": textwrap.wrap(text, width, subsequent_indent=indent) or [""]  # noqa: E731
    if study["reference_step_s"] is None:
        lines = wrap(f"Step-size study, {study['variant']}, {study['mass_kg']:g} kg: every step failed")
        for r in study["rows"]:
            lines += wrap(f"{r['step_s']:>8g} failed: {r['failure']}", " " * 9)
        return "\n".join(lines)
    finest = next(r for r in study["rows"] if r["step_s"] == study["reference_step_s"])
    names = [ph["name"] for ph in finest["phases"]]
    lines = wrap(f"Step-size study, {study['variant']}, {study['mass_kg']:g} kg: change of each indicator "
                 f"against h = {study['reference_step_s']:g} s, %")
    prefix = f"{'h, s':>8} {'wall, s':>8}  {'indicator':<9}"
    per_block = max(1, (width - len(prefix)) // _CELL)
    for first in range(0, len(names), per_block):
        phases = range(first, min(first + per_block, len(names)))
        lines.append(prefix + "".join(f"{'p' + str(p + 1):>{_CELL}}" for p in phases))
        for r in study["rows"]:
            if not r["complete"]:
                lines += wrap(f"{r['step_s']:>8g} failed: {r['failure']}", " " * 9)
                continue
            for n, key in enumerate(KEYS):
                lead = f"{r['step_s']:>8g} {r['wall_time_s']:>8.2f}" if n == 0 else " " * 17
                cells = []
                for p in phases:
                    change = r["relative_change_percent"][p][key]
                    cells.append(f"{change:>{_CELL}.2e}" if change is not None else f"{'n/a':>{_CELL}}")
                lines.append(f"{lead}  {key:<9}" + "".join(cells))
    legend = "phases:"  # "p3 lowering" is never split across lines
    for p, name in enumerate(names, 1):
        item = f" p{p} {name}" + ("," if p < len(names) else "")
        if len(legend) + len(item) > width:
            lines.append(legend)
            legend = " " * 7
        legend += item
    lines.append(legend)
    lines.append("Absolute values at the finest step, kJ:")
    for ph in finest["phases"]:
        lines.append(f"  {ph['phase']} {ph['name']:<12} E_max {ph['E_max'] / 1e3:.5f}  E_mean {ph['E_mean'] / 1e3:.5f}"
                     f"  E_dev {ph['E_dev'] / 1e3:.5f}")
    return "\n".join(lines)


CSV_COLUMNS = ("step_s", "wall_time_s", "complete", "failure", "phase", "name", "E_max", "E_mean", "E_dev",
               "change_E_max_percent", "change_E_mean_percent", "change_E_dev_percent", "max_constraint_residual")


def write_study(study: dict, out: Path) -> list[Path]:
    """``convergence.csv`` (one row per step and phase; a failed step one row, its failure) and
    ``convergence.json`` (the whole study) in the folder ``out``; indicators in J, changes in %."""
    def cell(v):
        if v is None:
            return ""
        if isinstance(v, float):
            return repr(v) if math.isfinite(v) else ""
        return str(v)

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for r in study["rows"]:
        common = [r["step_s"], r["wall_time_s"], r["complete"], r["failure"] or ""]
        if not r["complete"]:
            w.writerow([cell(v) for v in common] + [""] * 8 + [cell(r["max_constraint_residual"])])
            continue
        for ph, ch in zip(r["phases"], r["relative_change_percent"]):
            w.writerow([cell(v) for v in (*common, ph["phase"], ph["name"], *(ph[k] for k in KEYS),
                                          *(ch[k] for k in KEYS), r["max_constraint_residual"])])
    return [write_atomic(Path(out) / "convergence.csv", buf.getvalue()),
            write_json(Path(out) / "convergence.json", study)]
