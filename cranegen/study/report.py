"""The study: six cases (three load variants × 1000 kg and 2000 kg) → Tables 2–4, Figs. 3–8.

The independent runs go to a process pool sized to the machine's cores.
Everything in the tables except the lumped-mass 1000 kg maxima (the
calibration target of the phase windows) is a prediction of the model.
"""

from __future__ import annotations

import json
import os
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from ..errors import NumericalFailure
from ..spec.model import VARIANTS
from . import indicators as ind
from . import plots, tables
from .scenario import Scenario, default_scenario
from ..engine.integrate import _json_default, load_variant, simulate, writable_dir, write_run

MASSES = (1000.0, 2000.0)


def _run_case(args):
    variant, mass, scenario_data, source, out_dir, step = args
    scenario = Scenario(scenario_data, source).with_changes({"load": {"mass_kg": mass}}, "report")
    run = simulate(variant, scenario, step=step)
    case_dir = Path(out_dir) / "runs" / f"{variant}_{int(mass)}kg"
    s = write_run(run, case_dir)
    drives = {}
    for dr, (coord, _idx, _phase, unit) in load_variant(variant, check_model=False).DRIVES.items():
        drives[dr] = (run.column(coord), unit)
    return {"variant": variant, "mass": mass, "t": run.t, "E": run.load_energy, "summary": s, "drives": drives,
            "complete": run.complete, "failure": run.failure}


def run_report(out_dir="results", scenario: Scenario | None = None, jobs: int | None = None,
               variants=VARIANTS, masses=MASSES, step: float | None = None, log=print) -> dict:
    """Run every case and write tables, figures and ``summary.json`` into ``out_dir``."""
    scenario = scenario or default_scenario()
    out_dir = writable_dir(Path(out_dir), "output folder")
    for v in variants:  # compile (or fetch from the cache) before forking
        load_variant(v)._compiled.load()
    jobs = jobs or os.cpu_count() or 1
    # the longest runs first, so the pool finishes together
    cases = sorted(((v, m) for v in variants for m in masses), key=lambda c: c[0] == "lumped")
    t0 = time.perf_counter()
    args = [(v, m, scenario.data, scenario.source, str(out_dir), step) for v, m in cases]
    if jobs > 1:
        with ProcessPoolExecutor(max_workers=min(jobs, len(args))) as pool:
            results = list(pool.map(_run_case, args))
    else:
        results = [_run_case(a) for a in args]
    wall = time.perf_counter() - t0
    failed = [r for r in results if not r["complete"]]
    if failed:
        msg = "; ".join(f"{r['variant']} {r['mass']:g} kg: {r['failure']}" for r in failed)
        raise NumericalFailure(f"report incomplete: {msg} (partial runs in {out_dir / 'runs'})")
    by = {(r["variant"], r["mass"]): r for r in results}

    records = []
    for mass in masses:
        per_variant = {v: by[(v, mass)]["summary"]["phases"] for v in variants}
        compared = ind.compare_to_reference(per_variant) if "lumped" in variants else per_variant
        for v in variants:
            for row in compared[v]:
                records.append({"mass_kg": mass, "variant": v, **row})
    written = [str(p) for p in tables.write_tables(records, out_dir)]
    windows = scenario.windows
    ref = by[(variants[0], masses[0])]
    t = ref["t"]
    deg = 180 / np.pi
    labels = {"d1": ("column rotation ψ1", "deg", deg), "d2": ("cylinder 1 stroke z6", "m", 1.0),
              "d3": ("cylinder 2 stroke z8", "m", 1.0), "d4": ("telescope extension z4", "m", 1.0)}
    drives = {k: (ref["drives"][k][0] * labels[k][2], labels[k][1], labels[k][0]) for k in ref["drives"]}
    figs = [plots.plot_drives(t, drives, windows, out_dir / "fig3_drives.png")]
    for mass in masses:
        energies = {v: by[(v, mass)]["E"] for v in variants}
        name = "fig4_kinetic_energy.png" if mass == masses[0] else f"fig4_kinetic_energy_{int(mass)}kg.png"
        figs.append(plots.plot_kinetic_energy(t, energies, windows, out_dir / name,
                                              title=f"Kinetic energy of the load, {mass:g} kg"))
    lump = by[("lumped", masses[0])] if "lumped" in variants else ref
    lump_ind = lump["summary"]["phases"]
    figs.append(plots.plot_mean_illustration(lump["t"], lump["E"], windows, lump_ind, out_dir / "fig5_mean.png"))
    figs.append(plots.plot_deviation_illustration(lump["t"], lump["E"], windows, lump_ind,
                                                  out_dir / "fig6_deviation.png"))
    figs.append(plots.plot_per_phase(records, "E_mean", out_dir / "fig7_mean_per_phase.png",
                                     "Integral mean of the load kinetic energy per phase"))
    figs.append(plots.plot_per_phase(records, "E_dev", out_dir / "fig8_deviation_per_phase.png",
                                     "Average deviation from the integral mean per phase"))

    ratios = {}
    if len(masses) == 2:
        for v in variants:
            a, b = by[(v, masses[0])]["summary"]["phases"], by[(v, masses[1])]["summary"]["phases"]
            ratios[v] = [{"phase": x["phase"], **{k: (y[k] / x[k] if x[k] else None) for k in ind.INDICATOR_KEYS}}
                         for x, y in zip(a, b)]
    summary = {
        "scenario": scenario.data,
        "masses_kg": list(masses),
        "variants": list(variants),
        "records": records,
        "mass_ratio_2000_over_1000": ratios,
        "runs": {f"{v}_{int(m)}kg": {k: by[(v, m)]["summary"][k] for k in
                                     ("wall_time_s", "step_s", "rk4_steps", "audit", "statics", "backend")}
                 for v, m in cases},
        "wall_time_s": wall,
        "jobs": jobs,
        "files": written + [str(f) for f in figs],
    }
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2, default=_json_default))
    log(tables.format_tables_text(records))
    return summary

