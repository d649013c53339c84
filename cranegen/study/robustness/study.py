"""How far the load-model deviations δ of Tables 2–4 move under what the paper does not tell.

``cranegen robustness -o DIR`` runs three studies on the sweep engine
(:func:`cranegen.study.sweep.run.run_sweep`, Dask), each a sweep of its own under
``DIR/<study>/`` (resumable like any sweep), and condenses them:

* **timing** — the cycles that fit the paper's lumped rows equally well:
  the calibration's spread-out fits within one point of its best worst error
  (``band_fits`` of ``calibration.json``, :mod:`cranegen.study.calibration.calibrate`),
  each run with every variant at both masses.  Where the calibration left an
  unknown free, this is how far the predictions move with it.
* **parameters** — the numbers the spec had to assume: rope and sling EA,
  damping and lengths, the load sizes, the supports' stiffness and damping,
  each within ±20 % (:data:`UNCERTAIN`, :data:`SPREAD`), a Latin hypercube of
  ``samples`` points around the calibrated cycle; every point runs every
  variant at both masses, so each δ compares a rigid load with the lumped
  mass under the same assumptions.
* **tornado** — each uncertain parameter alone at −20 % and +20 %
  (1000 kg), to say which one moves δ most.

δ is the paper's eq. (7), ``(X_variant − X_lumped)/X_variant · 100 %``, for
``E_max`` (Table 2), ``Ē`` (Table 3) and ``Ê`` (Table 4).  Written:
``robustness.csv`` (every cell: min, median, max of δ over both studies),
``robustness_timing.csv``, ``robustness_parameters.csv`` (the same per
study), ``tornado.csv``, ``robustness.md`` (which qualitative conclusions of
the nominal tables hold over the whole range) and the figures
``robustness_table2.png`` … ``robustness_table4.png`` and ``tornado.png``.
"""

from __future__ import annotations

import math
import statistics
from pathlib import Path

import numpy as np

from ...errors import UserError
from ...files import csv_text, write_atomic, write_json
from ..calibration.targets import MASSES
from ..cycle.machine import Machine
from ..cycle.indicators import relative_deviation
from ..cycle.scenario import Scenario
from ..sweep.store import indicator_value, read_rows
from ..sweep.plan import latin_hypercube
from .plan import (REFERENCE, SPREAD, TABLES, Study, parameter_defaults, plan_of_points, uncertain_parameters,
                   variant_point)

MAX_KEPT = 30  # at most this many of the calibration's fits run every variant
CSV_COLUMNS = ("table", "mass_kg", "variant", "phase", "delta_min", "delta_median", "delta_max", "n")


# -- the three studies ----------------------------------------------------------------------

def timing_cases_study(base: Scenario, fits: list[dict]) -> Study:
    """Every variant at both masses through each of ``fits`` (scenario changes, as the calibration
    records them in ``band_fits``), key ``(fit, variant, mass)``."""
    machine = base.machine
    study = plan_of_points("timing", base, machine.variants, [])
    for k, changes in enumerate(fits):
        fit_base = base.with_changes(changes, f"calibration fit {k}")
        one = plan_of_points("timing", fit_base, machine.variants,
                    [((k, v, m), v, {"load_mass": m}) for v in machine.variants for m in MASSES])
        study.ids.update(one.ids)
        study.plan.runs += [r for r in one.plan.runs if r.run_id not in {x.run_id for x in study.plan.runs}]
        study.plan.expanded += one.plan.expanded
    return study


def parameter_study(base: Scenario, samples: int, seed: int) -> Study:
    machine = base.machine
    defaults = parameter_defaults(machine)
    names = uncertain_parameters(machine)
    ranges = {n: (defaults[n] * (1 - SPREAD), defaults[n] * (1 + SPREAD)) for n in names}
    # the nominal point (every default) first: the δ the conclusions are read from
    points = [(("nominal", v, m), v, {"load_mass": m}) for v in machine.variants for m in MASSES]
    for k, point in enumerate(latin_hypercube(ranges, samples, seed)):
        for v in machine.variants:
            for m in MASSES:
                points.append(((k, v, m), v, {**variant_point(v, point, defaults), "load_mass": m}))
    return plan_of_points("parameters", base, machine.variants, points)


def tornado_study(base: Scenario, names=None) -> Study:
    machine = base.machine
    defaults = parameter_defaults(machine)
    points = []
    for v in machine.variants:
        points.append(((("nominal", 1.0), v, MASSES[0]), v, {"load_mass": MASSES[0]}))
    for n in names or uncertain_parameters(machine):
        for factor in (1 - SPREAD, 1 + SPREAD):
            for v in machine.variants:
                point = variant_point(v, {n: defaults[n] * factor}, defaults)
                points.append((((n, factor), v, MASSES[0]), v, {**point, "load_mass": MASSES[0]}))
    return plan_of_points("tornado", base, machine.variants, points)


def _fit_changes(space, values: dict) -> dict:
    """A calibration fit (values of the unknowns) as scenario changes."""
    return space.changes(space.clip(values))


# -- reading results ------------------------------------------------------------------------

def _delta(study: Study, rows: dict, sample, variant: str, mass: float, key: str, phase: str) -> float:
    """δ (%) of ``variant`` against the lumped mass at one sample, mass and phase (NaN if either failed)."""
    a = indicator_value(rows.get(study.ids.get((sample, variant, mass))), key, phase)
    ref = indicator_value(rows.get(study.ids.get((sample, REFERENCE, mass))), key, phase)
    return relative_deviation(a, ref) if math.isfinite(a) and math.isfinite(ref) and a != 0 else math.nan


def deltas(study: Study, rows: dict, samples) -> dict:
    """``{(table, mass, variant, phase): [δ per sample]}`` (%) for every non-reference variant."""
    machine = study.machine
    out: dict = {}
    for table, key in TABLES.items():
        for m in MASSES:
            for v in machine.variants:
                if v == REFERENCE:
                    continue
                for p, phase in enumerate(machine.phase_names, 1):
                    vals = [_delta(study, rows, s, v, m, key, phase) for s in samples]
                    out[(table, m, v, p)] = [d for d in vals if math.isfinite(d)]
    return out


def summary_rows(cells: dict) -> list[dict]:
    rows = []
    for (table, m, v, p), vals in cells.items():
        rows.append({"table": table, "mass_kg": m, "variant": v, "phase": p,
                     "delta_min": min(vals) if vals else math.nan,
                     "delta_median": statistics.median(vals) if vals else math.nan,
                     "delta_max": max(vals) if vals else math.nan, "n": len(vals)})
    return rows


def write_csv(path: Path, rows: list[dict], columns=CSV_COLUMNS) -> Path:
    return write_atomic(path, csv_text(rows, columns))


# -- the command ----------------------------------------------------------------------------

def check_tornado_parameters(names, machine: Machine) -> tuple[str, ...] | None:
    """``names`` (None: every uncertain parameter) checked against the machine's uncertain parameters.

    Raises
    ------
    UserError
        A name the study does not vary, with the closest one and the allowed names.
    """
    if names is None:
        return None
    from ...errors import did_you_mean

    allowed = uncertain_parameters(machine)
    for n in names:
        if n not in allowed:
            raise UserError(f"robustness --tornado-parameters: {n!r} is not one of the assumed parameters"
                            f"{did_you_mean(n, allowed)} (allowed: {', '.join(allowed)})")
    return tuple(dict.fromkeys(names))


def plan(base: Scenario, fits: list[dict], samples: int, seed: int, tornado_parameters=None) -> dict[str, Study]:
    """The three studies' sweep plans, in the order they run: ``{"timing", "parameters", "tornado"}``.

    Their runs are what the budget options set: ``len(fits)`` × variants × masses (timing),
    (``samples`` + 1) × variants × masses (parameters), (1 + 2 × parameters) × variants (tornado).
    """
    return {"timing": timing_cases_study(base, fits),
            "parameters": parameter_study(base, samples, seed),
            "tornado": tornado_study(base, tornado_parameters)}


def robustness(out: str | Path, scenario: Scenario, samples: int = 200, seed: int = 1, workers: int | None = None, scheduler: str | None = None,
               client=None, tornado_parameters=None, max_kept: int = MAX_KEPT, progress: bool = True,
               log=print) -> dict:
    """Run the three studies of the scenario's machine into ``out`` and write the tables, the figures and
    the conclusions.

    Parameters
    ----------
    samples : Latin-hypercube points of the parameter study (each runs every variant at both masses)
    max_kept : the calibration's fits the timing study runs, at most (``--timing-samples``)
    tornado_parameters : the parameters varied one at a time (default: every uncertain one)
    """
    out = Path(out)
    machine = scenario.machine
    base = scenario
    if REFERENCE not in machine.variants or len(machine.variants) < 2:
        raise UserError(f"robustness compares load models with the lumped mass: the model needs a variant "
                        f"{REFERENCE!r} and at least one other (it has {', '.join(machine.variants)})")
    from ..sweep.run import dask_client

    from ..calibration.unknowns import Space

    space = Space(machine)
    with dask_client(workers, scheduler, client) as cluster:  # one cluster for the four sweeps
        sweep = dict(client=cluster, progress=progress, log=log)
        record, fits = _committed_fits(space, max_kept)
        studies = plan(base, fits, samples, seed, check_tornado_parameters(tornado_parameters, machine))
        _run_studies(studies, out, record, fits, samples, tornado_parameters, machine, sweep, log)
    return _write_results(out, studies, record, fits, samples, tornado_parameters, machine)


def _committed_fits(space, max_kept: int) -> tuple[dict, list[dict]]:
    """The committed calibration's record and its spread-out fits (at most ``max_kept``), as scenario
    changes; a UserError if it has none."""
    from ..calibration.calibrate import committed

    record = committed()
    fits = [_fit_changes(space, v) for v in record["band_fits"]] if record else []
    if not fits:
        raise UserError("robustness: the committed calibration (cranegen/study/calibration/calibration.json) has no "
                        "fits to run; rerun `cranegen calibrate`")
    return record, fits[:max_kept]


def _run_studies(studies: dict, out: Path, record: dict, fits: list, samples: int, tornado_parameters,
                 machine: Machine, sweep: dict, log) -> None:
    """The three sweeps (timing, parameters, tornado) into ``out``'s folders of those names, the budget
    logged up front; ``sweep`` the keywords of :func:`~cranegen.study.sweep.run.run_sweep`."""
    from ..sweep.run import run_sweep

    timing, params, tornado = studies["timing"], studies["parameters"], studies["tornado"]
    # the budget up front, each part with the option that sets it: a user sees what a small run costs
    log(f"robustness: {sum(len(s.plan.runs) for s in studies.values())} runs — timing "
        f"{len(timing.plan.runs)} (--timing-samples), parameters {len(params.plan.runs)} (--samples), "
        f"tornado {len(tornado.plan.runs)} (--tornado-parameters)")
    log(f"robustness 1/3: {len(fits)} of the calibration's spread-out fits within "
        f"{100 * record['tolerance']:g} point(s) of its best ({100 * record['worst_error']:.2f} %), every "
        f"variant at {', '.join(f'{m:g}' for m in MASSES)} kg")
    run_sweep(timing.plan, out / "timing", label="robustness 1/3 timing", **sweep)
    log(f"robustness 2/3: {samples} samples of {len(uncertain_parameters(machine))} parameters within "
        f"±{100 * SPREAD:g} %, every variant at both masses")
    run_sweep(params.plan, out / "parameters", label="robustness 2/3 parameters", **sweep)
    log(f"robustness 3/3: {len(tornado_parameters or uncertain_parameters(machine))} parameter(s) one at a "
        f"time, ±{100 * SPREAD:g} %, {MASSES[0]:g} kg")
    run_sweep(tornado.plan, out / "tornado", label="robustness 3/3 tornado", **sweep)


def _write_results(out: Path, studies: dict, record: dict, fits: list, samples: int, tornado_parameters,
                   machine: Machine) -> dict:
    """The δ of every run, the tables (CSV), ``robustness.json`` and ``.md`` with the conclusions checked,
    and the figures; returns the summary (``files``: the tables' and figures' names)."""
    timing, params, tornado = studies["timing"], studies["parameters"], studies["tornado"]
    d_timing = deltas(timing, read_rows(out / "timing"), range(len(fits)))
    d_params = deltas(params, read_rows(out / "parameters"), range(samples))
    d_all = {k: d_timing[k] + d_params[k] for k in d_timing}
    nominal = deltas(params, read_rows(out / "parameters"), ["nominal"])
    files = {
        "robustness.csv": write_csv(out / "robustness.csv", summary_rows(d_all)),
        "robustness_timing.csv": write_csv(out / "robustness_timing.csv", summary_rows(d_timing)),
        "robustness_parameters.csv": write_csv(out / "robustness_parameters.csv", summary_rows(d_params)),
    }
    tor = tornado_rows(tornado, read_rows(out / "tornado"), tornado_parameters or uncertain_parameters(machine))
    files["tornado.csv"] = write_csv(out / "tornado.csv", tor, TORNADO_COLUMNS)
    conclusions = check_conclusions(nominal, d_all, params, read_rows(out / "parameters"), range(samples))
    summary = {
        "calibration": {"worst_error_percent": round(100 * record["worst_error"], 3),
                        "tolerance_points": 100 * record["tolerance"], "fits_within_tolerance":
                        record["fits_within_tolerance"]},
        "timings_kept": len(fits),
        "parameter_samples": samples, "parameters": uncertain_parameters(machine), "spread": SPREAD,
        "conclusions": conclusions,
    }
    write_json(out / "robustness.json", summary)
    write_atomic(out / "robustness.md", markdown(summary, d_timing, d_params, nominal, machine))
    from .figures import draw_ranges, draw_tornado

    for t in TABLES:
        files[f"robustness_table{t}.png"] = draw_ranges(out / f"robustness_table{t}.png", t, d_timing, d_params,
                                                        nominal, machine=machine, masses=MASSES,
                                                        reference=REFERENCE, spread=SPREAD)
    files["tornado.png"] = draw_tornado(out / "tornado.png", tor, machine=machine, masses=MASSES,
                                        reference=REFERENCE)
    summary["files"] = sorted(files)
    return summary


TORNADO_COLUMNS = ("parameter", "variant", "phase", "delta_low", "delta_nominal", "delta_high", "swing")


def tornado_rows(study: Study, rows: dict, names) -> list[dict]:
    """Per parameter and rigid variant, the phase where δ(E_max) swings most between −20 % and +20 %."""
    machine = study.machine
    out = []
    nominal = deltas(study, rows, [("nominal", 1.0)])
    for n in names:
        lo = deltas(study, rows, [(n, 1 - SPREAD)])
        hi = deltas(study, rows, [(n, 1 + SPREAD)])
        for v in machine.variants:
            own = machine.module(v).PARAMETERS.keys() | machine.module(REFERENCE).PARAMETERS.keys()
            if v == REFERENCE or (n not in own and n != "hang_depth"):
                continue  # the parameter changes neither this load nor the lumped reference
            best = None
            for p in range(1, len(machine.phase_names) + 1):
                key = (2, MASSES[0], v, p)
                if not (lo[key] and hi[key] and nominal[key]):
                    continue
                swing = abs(hi[key][0] - lo[key][0])
                if best is None or swing > best["swing"]:
                    best = {"parameter": n, "variant": v, "phase": p, "delta_low": lo[key][0],
                            "delta_nominal": nominal[key][0], "delta_high": hi[key][0], "swing": swing}
            if best is not None:
                out.append(best)
    return sorted(out, key=lambda r: (r["variant"], -r["swing"]))


def check_conclusions(nominal: dict, cells: dict, params: Study, rows: dict, samples) -> list[dict]:
    """Which statements the nominal tables make still hold over every run of the studies."""
    machine = params.machine
    out = []
    rigid = [v for v in machine.variants if v != REFERENCE]
    # 1. the sign of δ in every cell
    for (table, m, v, p), vals in sorted(cells.items()):
        nom = nominal.get((table, m, v, p)) or []
        if not nom or not vals or abs(nom[0]) < 0.5:
            continue  # a nominal |δ| below 0.5 % makes no claim about its sign
        holds = all(np.sign(x) == np.sign(nom[0]) for x in vals)
        out.append({"statement": f"Table {table}, {m:g} kg, {v}, phase {p}: δ is "
                                 f"{'positive' if nom[0] > 0 else 'negative'} ({nom[0]:+.2f} %)",
                    "holds": bool(holds), "range": [min(vals), max(vals)], "n": len(vals)})
    # 2. the box deviates more than the sphere (same sample, same mass)
    if {"sphere", "box"} <= set(rigid):
        for table, key in TABLES.items():
            for p, phase in enumerate(machine.phase_names, 1):
                nom_s, nom_b = nominal.get((table, MASSES[0], "sphere", p)), nominal.get((table, MASSES[0], "box", p))
                if not nom_s or not nom_b or max(abs(nom_s[0]), abs(nom_b[0])) < 0.5:
                    continue  # below 0.5 % both: no claim about which is larger
                claim = abs(nom_b[0]) > abs(nom_s[0])
                per = []
                for s in samples:
                    for m in MASSES:
                        ds = _delta(params, rows, s, "sphere", m, key, phase)
                        db = _delta(params, rows, s, "box", m, key, phase)
                        if math.isfinite(ds) and math.isfinite(db):
                            per.append((abs(db) > abs(ds)) == claim)
                out.append({"statement": f"Table {table}, phase {p}: the box deviates "
                                         f"{'more' if claim else 'less'} than the sphere",
                            "holds": bool(per) and all(per), "fraction": sum(per) / len(per) if per else math.nan,
                            "n": len(per)})
    # 3. δ hardly depends on the load mass (|δ(2000 kg) − δ(1000 kg)| ≤ 1 pp, same sample, every phase)
    for table, key in TABLES.items():
        for v in rigid:
            changes = []
            for s in samples:
                for phase in machine.phase_names:
                    a, b = (_delta(params, rows, s, v, m, key, phase) for m in MASSES)
                    if math.isfinite(a) and math.isfinite(b):
                        changes.append(abs(b - a))
            if changes:
                out.append({"statement": f"Table {table}, {v}: δ changes by at most 1 percentage point from "
                                         f"{MASSES[0]:g} to {MASSES[1]:g} kg", "holds": bool(max(changes) <= 1.0),
                            "largest_change_pp": max(changes), "n": len(changes)})
    return out


def markdown(summary: dict, d_timing: dict, d_params: dict, nominal: dict, machine: Machine) -> str:
    lines = ["# Robustness of the load-model deviations δ", "",
             f"δ = (X_variant − X_lumped)/X_variant · 100 % (eq. (7)), over the timing study "
             f"({summary['timings_kept']} spread-out fits of the calibration, within "
             f"{summary['calibration']['tolerance_points']:g} point(s) of its best worst error over the paper's "
             f"lumped numbers, {summary['calibration']['worst_error_percent']:.2f} %) and "
             f"{summary['parameter_samples']} samples of {len(summary['parameters'])} assumed parameters within "
             f"±{100 * SPREAD:g} % around the calibrated cycle; the nominal δ is the default scenario's.", ""]
    lines += ["## δ per cell: nominal [min, max] over both studies, %", ""]
    for table in TABLES:
        lines += [f"**Table {table}** ({TABLES[table]})", "",
                  "| mass, kg | model | " + " | ".join(f"{p} {n}" for p, n in enumerate(machine.phase_names, 1)) + " |",
                  "| ---: | :--- |" + " ---: |" * len(machine.phase_names)]
        for m in MASSES:
            for v in machine.variants:
                if v == REFERENCE:
                    continue
                cells = []
                for p in range(1, len(machine.phase_names) + 1):
                    vals = d_timing[(table, m, v, p)] + d_params[(table, m, v, p)]
                    nom = nominal.get((table, m, v, p)) or [math.nan]
                    cells.append(f"{nom[0]:+.2f} [{min(vals):+.2f}, {max(vals):+.2f}]" if vals else "–")
                lines.append(f"| {m:g} | {v} | " + " | ".join(cells) + " |")
        lines.append("")
    lines += ["## Conclusions of the nominal tables, over the whole range", "",
              "| statement | holds | over |", "| :--- | :---: | :--- |"]
    for c in summary["conclusions"]:
        over = (f"δ in [{c['range'][0]:+.2f}, {c['range'][1]:+.2f}] %" if "range" in c else
                f"{100 * c['fraction']:.0f} % of {c['n']} sample pairs" if "fraction" in c else
                f"largest change {c['largest_change_pp']:.2f} pp")
        lines.append(f"| {c['statement']} | {'yes' if c['holds'] else '**no**'} | {over} |")
    return "\n".join(lines) + "\n"
