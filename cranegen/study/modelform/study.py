"""``cranegen model-form``: every structural alternative run, its lumped row against the paper, its deviations
against the paper's Discussion.

For each alternative (:mod:`.alternatives`) the default scenario is changed by its rule; an alternative
that changes the lumped mass's own run (the base) first has its lumped row fitted again by the
calibration's quick mode (one joint least-squares pass from the default's cycle, the same unknowns, the
column's and the telescope's strokes the paper's).  Then every load model runs at both of the paper's masses
on the sweep engine (Dask, one store for the whole study, resumable: a rerun into the same folder runs only
what is missing), and the study writes per alternative the lumped row's worst error over the paper's 30
numbers, the deviations δ of eq. (7) of every cell, how they meet the paper's statements
(:mod:`.statements`), and the largest difference of δ between the two masses.
"""

from __future__ import annotations

import math
from pathlib import Path

from ...errors import UserError
from ..calibration.targets import MASSES, all_targets
from ..cycle.indicators import INDICATOR_KEYS, relative_deviation
from ..cycle.machine import Machine
from ..cycle.scenario import Scenario
from ..sweep.plan import SweepPlan, build_run, classify
from ..sweep.store import indicator_value, read_rows
from .alternatives import Alternative, by_name
from .statements import MASS_POINTS, STATEMENTS, mass_spread, score

REFERENCE = "lumped"


def check_machine(machine: Machine) -> None:
    """The study's rules act on the paper crane's three loads and its hang parameters; say what is missing."""
    table = machine.parameter_table()
    missing = [n for n in ("hang_depth", "hang_offset", "sling_length") if n not in table]
    if missing or not {REFERENCE, "sphere", "box"} <= set(machine.variants):
        raise UserError(f"model-form: {machine.name} is not the calibrated paper crane: the rules need the "
                        f"variants lumped, sphere and box and the parameters hang_depth, hang_offset and "
                        f"sling_length (missing: {', '.join(missing) or 'a variant'}); run it on the default model")


def alternative_scenario(base: Scenario, alternative: Alternative) -> Scenario:
    """The default scenario with ``alternative``'s rule applied (before any refit)."""
    return base.with_changes(alternative.scenario_changes(base.machine.parameter_defaults()),
                             f"model-form alternative {alternative.name}")


def refit(scenario: Scenario, alternative: Alternative, out: Path, client, log) -> tuple[Scenario, dict]:
    """The lumped row fitted again under ``alternative`` (quick mode from the scenario's cycle): the
    scenario with the fitted cycle, and the calibration's record."""
    from ..calibration.calibrate import calibrate

    log(f"model-form: {alternative.name} changes the lumped mass's run: its lumped row is fitted again")
    record = calibrate(out / "refit" / alternative.name, scenario, samples=1, starts=1, rounds=1,
                       iterations=10, band_fits=1, causal=False, emphasis={"E_max": 12.0}, client=client,
                       log=lambda line: log("  " + line))
    return scenario.with_changes(record["scenario"], f"model-form alternative {alternative.name} (refit)"), record


def plan(scenarios: dict[str, Scenario]) -> tuple[SweepPlan, dict]:
    """One sweep plan of every alternative's runs: ``(plan, ids)``, ids ``(alternative, variant, mass) →
    run_id`` (alternatives that leave a run unchanged share it: the store runs it once)."""
    first = next(iter(scenarios.values()))
    machine = first.machine
    variants = tuple(machine.variants)
    quantity = classify("load_mass", variants, "model-form", machine)
    whole = SweepPlan(Path("model-form"), variants, first, [quantity], [], 0)
    ids, seen = {}, set()
    for name, scenario in scenarios.items():
        one = SweepPlan(Path(f"model-form-{name}"), variants, scenario, [quantity], [], 0)
        for variant in variants:
            for mass in MASSES:
                run = build_run(one, variant, {"load_mass": mass})
                if run.status == "bad_input":
                    raise UserError(f"model-form: alternative {name}: {run.message}")
                ids[(name, variant, mass)] = run.run_id
                whole.expanded += 1
                if run.run_id not in seen:
                    seen.add(run.run_id)
                    whole.runs.append(run)
    return whole, ids


def evaluate(name: str, ids: dict, rows: dict, machine: Machine) -> dict:
    """One alternative's results: the lumped fit, every δ, the statements met, the mass spread."""
    phases = machine.phase_names
    value = lambda variant, key, phase, mass: indicator_value(rows.get(ids[(name, variant, mass)]), key, phase)  # noqa: E731
    errors = {t.key: value(REFERENCE, t.indicator, phases[t.phase - 1], t.mass) / t.value - 1.0
              for t in all_targets()}
    deltas = {}
    for variant in (v for v in machine.variants if v != REFERENCE):
        for key in INDICATOR_KEYS:
            for phase in phases:
                for mass in MASSES:
                    a, ref = value(variant, key, phase, mass), value(REFERENCE, key, phase, mass)
                    deltas[(variant, key, phase, mass)] = (relative_deviation(a, ref)
                                                           if math.isfinite(a) and math.isfinite(ref) and a
                                                           else math.nan)
    statements = {mass: [score(s, deltas[(s.variant, s.indicator, s.phase, mass)]) for s in STATEMENTS]
                  for mass in MASSES}
    spread, where = mass_spread(deltas, MASSES)
    return {"lumped_worst_error": max(abs(e) for e in errors.values()), "lumped_errors": errors,
            "deltas": deltas, "statements": statements, "mass_spread": spread, "mass_spread_cell": where,
            "signs": {m: sum(s["sign"] for s in statements[m]) for m in MASSES},
            "within": {m: sum(s["within"] for s in statements[m]) for m in MASSES},
            "goal": {m: sum(s["goal"] for s in statements[m]) for m in MASSES},
            "mass_invariant": spread <= MASS_POINTS}


def model_form(out: str | Path, alternatives: str | None, scenario: Scenario,
               workers: int | None = None, scheduler: str | None = None, client=None, progress: bool = True,
               log=print) -> dict:
    """Run the model-form study into ``out`` and write its tables (see the module's docstring).

    Parameters
    ----------
    out : output folder; a rerun into it reuses every run and refit it holds
    alternatives : comma-separated names (default: all of :data:`.alternatives.ALTERNATIVES`)
    scenario : the default the rules are applied to (the command line's: the built-in crane's default scenario)
    workers, scheduler, client : where the runs go (the sweep's ``dask_client``)

    Returns
    -------
    dict
        ``{alternative: results}`` as :func:`evaluate` gives them, and ``"_files"``.
    """
    from ..sweep.run import dask_client, run_sweep
    from .report import write_results

    chosen = by_name(alternatives)
    base = scenario
    check_machine(base.machine)
    out = Path(out)
    scenarios, refits = {}, {}
    with dask_client(workers, scheduler, client) as cluster:
        for alt in chosen:
            scenarios[alt.name] = alternative_scenario(base, alt)
            if alt.refit:
                scenarios[alt.name], refits[alt.name] = refit(scenarios[alt.name], alt, out, cluster, log)
        sweep, ids = plan(scenarios)
        log(f"model-form: {len(chosen)} alternatives, {len(sweep.runs)} distinct runs "
            f"({len(base.machine.variants)} load models x {len(MASSES)} masses each)")
        run_sweep(sweep, out / "runs", client=cluster, progress=progress, log=log, label="model-form")
    rows = read_rows(out / "runs")
    results = {alt.name: evaluate(alt.name, ids, rows, base.machine) for alt in chosen}
    for name, record in refits.items():
        results[name]["refit"] = {"worst_error": record["worst_error"], "values": record["values"]}
    files = write_results(out, chosen, results, base.machine)
    log("model-form: " + ", ".join(str(f) for f in files))
    return {**results, "_files": [str(f) for f in files]}
