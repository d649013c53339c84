"""Step-size study: how the indicators change with the RK4 step.

The default cycle is run at each step (default 1e-3, 5e-4, 2e-4, 1e-4,
5e-5 s); every indicator is compared with the finest step's value.  RK4's
global error falls as h⁴, so the differences should shrink by about 16× per
halving once the step resolves the fastest motion (the rope's axial
vibration, ~14 Hz for the lumped mass, much faster for the slings' rotation
coupling of the rigid loads).
"""

from __future__ import annotations


from ..cycle.indicators import INDICATOR_KEYS as KEYS
from ..cycle.machine import Machine, machine_of
from ..cycle.scenario import Scenario, default_scenario
from ..cycle.simulation import simulate


def convergence_study(variant: str, scenario: Scenario | None = None,
                      steps=(1e-3, 5e-4, 2e-4, 1e-4, 5e-5), log=print, machine: Machine | None = None) -> dict:
    machine = machine_of(machine, scenario)
    scenario = scenario or default_scenario(machine)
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


def format_study(study: dict) -> str:
    if study["reference_step_s"] is None:
        return "\n".join([f"Step-size study, {study['variant']}, {study['mass_kg']:g} kg: every step failed"] +
                         [f"{r['step_s']:>8g} failed: {r['failure']}" for r in study["rows"]])
    lines = [f"Step-size study, {study['variant']}, {study['mass_kg']:g} kg; change of each indicator against "
             f"h = {study['reference_step_s']:g} s, %"]
    header = f"{'h, s':>8} {'wall, s':>8} " + " ".join(f"{'ph' + str(p) + ' ' + k:>12}" for p in range(1, 6)
                                                       for k in ("Emax", "Emean", "Edev"))
    lines.append(header)
    for r in study["rows"]:
        if not r["complete"]:
            lines.append(f"{r['step_s']:>8g} failed: {r['failure']}")
            continue
        cells = []
        for ch in r["relative_change_percent"]:
            cells += [f"{ch[k]:>12.2e}" if ch[k] is not None else f"{'n/a':>12}" for k in KEYS]
        lines.append(f"{r['step_s']:>8g} {r['wall_time_s']:>8.2f} " + " ".join(cells))
    lines.append("Absolute values at the finest step, kJ:")
    finest = next(r for r in study["rows"] if r["step_s"] == study["reference_step_s"])
    for ph in finest["phases"]:
        lines.append(f"  {ph['phase']} {ph['name']:<12} E_max {ph['E_max'] / 1e3:.5f}  E_mean {ph['E_mean'] / 1e3:.5f}"
                     f"  E_dev {ph['E_dev'] / 1e3:.5f}")
    return "\n".join(lines)
