"""Commands that run the work cycle: ``simulate``, ``report``, ``compare``, ``convergence``."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from ..errors import NumericalFailure, Terminated, UserError, did_you_mean
from ..files import writable_dir
from .options import _default_results, _keeps, _kept, _progress, _machine, _print_json, _say, _scenario
from .view_commands import _run_drawings


def _simulate_json(summary: dict, out: Path) -> dict:
    keys = ("variant", "mass_kg", "step_s", "complete", "failure", "simulated_s", "wall_time_s", "audit", "phases")
    return {k: summary[k] for k in keys} | {"out": str(out)}


def cmd_simulate(args) -> int:
    machine = _machine(args)
    from ..engine.integrate import RunStatus
    from ..study.cycle.results import write_run
    from ..study.cycle.simulation import simulate

    sc = _scenario(args, machine)
    if args.plot and "npz" not in _kept(args):
        raise UserError("cranegen simulate --plot draws from timeseries.npz: drop --no-timeseries, or add --keep npz")
    sc.check_parameters_for(args.variant)
    step = sc.checked_step(args.step, "--step") if args.step is not None else None
    out = writable_dir(args.out or _default_results(machine.module(args.variant))
                       / f"{args.variant}_{sc.mass_of(args.variant):g}kg", "-o/--out")
    try:
        run = simulate(args.variant, sc, step=step, progress=not args.quiet and not args.json, drives=args.drives)
    except NumericalFailure as err:
        # the statics come before t = 0: there is no time series to keep
        raise NumericalFailure(f"at t = 0 s (static equilibrium, before the first step): {err}; "
                               f"no results were written") from None
    if not run.complete:
        s = write_run(run, out)
        if args.json:
            _print_json(_simulate_json(s, out))
        kept = (f"the results up to t = {run.t[-1]:.3f} s ({len(run.t)} samples) are in {out}/ "
                f"(timeseries.csv, timeseries.npz, summary.json)")
        if run.status is RunStatus.INTERRUPTED:  # the engine kept the run; main() says how to resume
            _keeps(args, f"{kept}; a simulate starts again from t = 0")
            raise Terminated() if run.failure.startswith("terminated") else KeyboardInterrupt()
        raise NumericalFailure(f"{args.variant}, h = {run.step:g} s: {run.failure}; {kept}", partial_output=out)
    s = write_run(run, out, _kept(args))  # a failed run above keeps every file: they are what explains it
    if args.json:
        _print_json(_simulate_json(s, out))
        return 0
    st = s["statics"]
    _say(args, f"{args.variant}, {sc.mass_of(args.variant):g} kg, h = {run.step:g} s: {s['rk4_steps']} RK4 steps in "
               f"{run.wall_time:.2f} s ({run.extra['backend']})")
    _say(args, f"statics: {st['iterations']} Newton iterations, scaled residual {st['residual_norm_scaled']:.1e}, "
               f"base sag {st['base_sag_m'] * 1e3:.2f} mm, tensions "
               + ", ".join(f"{k} {v:.1f} N" for k, v in st["rope_tensions_N"].items()))
    a = s["audit"]
    _say(args, f"audit: max |Phi| {a['max_constraint_residual']:.1e}, energy balance {a['energy_balance_relative']:.1e} "
               f"of its largest term")
    if "stability" in s:  # a machine on one-sided pads (docs/stability.md)
        b = s["stability"]
        lifts = ", ".join(f"{p} {len(v)}x" for p, v in b["lift_off_s"].items() if v) or "none"
        _say(args, f"stability: margin {b['margin_at_rest']:.3f} at rest, min {b['margin_min']:.3f} at "
                   f"t = {b['margin_min_t_s']:.3f} s about {b['margin_min_line']}; pad lift-offs: {lifts}")
    _say(args, "phase          E_max kJ  E_mean kJ  E_dev kJ")
    for ph in s["phases"]:
        _say(args, f"{ph['phase']} {ph['name']:<12} {ph['E_max'] / 1e3:8.4f} {ph['E_mean'] / 1e3:10.4f} "
                   f"{ph['E_dev'] / 1e3:9.4f}")
    written = [f"timeseries.{f}" for f in _kept(args)] + ["summary.json"]
    _say(args, f"wrote {out}/" + ", ".join(written))
    if args.plot:
        _plot_after_simulate(args, out)
    return 0


def _plot_after_simulate(args, out: Path) -> None:
    """``simulate --plot``: the run's signals.png, drawn with the model the run used."""
    from ..study.view.runs import read_run
    from ..study.view.figures import plot_runs

    run = read_run(out)
    files = plot_runs([run], out, None, _run_drawings(args, [run]))
    _say(args, "wrote " + ", ".join(map(str, files)))


def _report_cases(args, sc) -> tuple[tuple[str, ...] | None, tuple[float, ...]]:
    """The report's variants and masses: --variants/--masses, checked against the scenario ``sc`` (already
    read: its file is parsed once); a mass the scenario file sets is run or refused."""
    allowed = sc.machine.variants
    for v in args.variants or ():
        if v not in allowed:
            raise UserError(f"cranegen report: argument --variants: unknown variant {v!r}"
                            f"{did_you_mean(v, allowed)} (allowed: {', '.join(allowed)})")
    from ..study.calibration.targets import MASSES  # the paper's

    masses = tuple(args.masses) if args.masses else MASSES
    if sc.mass_given:  # report has no --mass: the scenario file set it
        mass = sc.mass
        if mass not in masses:
            raise UserError(f"cranegen report: {args.scenario} sets load.mass_kg = {mass:g}, but the report runs "
                            f"{' and '.join(f'{m:g}' for m in masses)} kg ("
                            f"{'--masses' if args.masses else 'the paper’s masses'}); give --masses {mass:g} "
                            f"(or --masses {mass:g} {2 * mass:g} for the mass ratio) to run it")
    return (tuple(dict.fromkeys(args.variants)) if args.variants else None), tuple(dict.fromkeys(masses))


def cmd_report(args) -> int:
    # a first line at once: loading the model and numpy takes 1 s, 3 s on a busy machine, and a report should
    # say within 2 s that it has started (the plan line with its runs follows once the model is read)
    _say(args, f"report: loading {args.model or args.generated or 'the built-in crane'}", flush=True)
    machine = _machine(args)
    sc = _scenario(args, machine)
    variants, masses = _report_cases(args, sc)
    args.out = args.out or _default_results(machine.module(machine.variants[0]))
    writable_dir(args.out, "-o/--out")
    from ..study.paper.report import run_report  # after the checks (it imports the simulation)

    _keeps(args, f"the runs finished so far are in {args.out / 'runs'}/ (their time series and summary.json); "
                 f"the tables and figures are made at the end, from every run, so the command runs each case again")
    t0 = time.perf_counter()
    s = run_report(args.out, sc, jobs=args.workers, variants=variants, masses=masses, keep=_kept(args),
                   log=lambda text: _say(args, text), progress=_progress(args))
    wall = time.perf_counter() - t0
    if args.json:
        _print_json({"out": str(args.out), "wall_time_s": wall, "files": s["files"]})
    files = [Path(f) for f in s["files"]]
    _say(args, f"\nwrote in {wall:.1f} s:\n  tables   " + ", ".join(str(f) for f in files if f.suffix in (".csv", ".md"))
         + "\n  figures  " + ", ".join(str(f) for f in files if f.suffix == ".png")
         + f"\n  runs     {args.out / 'runs'}/<variant>_<mass>kg/\n  summary  {args.out / 'summary.json'}")
    return 0


def cmd_compare(args) -> int:
    from ..study.cycle.machine import builtin_machine
    from ..study.paper import compare, tables

    machine = builtin_machine()  # the figures and tables name the built-in crane's variants and phases
    runs = compare.labelled(args.runs)
    compare.check_same_cycle(runs, args.any_cycle)
    if args.reference is None:
        args.reference = compare.default_reference(runs)
        _say(args, f"reference: {args.reference!r} (allowed: --reference LABEL to name another)")
    records = compare.table_records([(label, s) for label, _f, s in runs], args.reference)
    if args.out is not None:
        writable_dir(args.out, "-o/--out")
        written = tables.write_tables(records, args.out, machine, reference=args.reference)
        written += compare.write_figures(runs, records, args.reference, args.out, machine,
                                         log=lambda text: _say(args, text))
    if args.json:
        _print_json({"records": records, "files": [str(p) for p in written] if args.out is not None else []})
    _say(args, tables.format_tables_text(records, machine, reference=args.reference))
    return 0


def cmd_convergence(args) -> int:
    machine = _machine(args)
    from ..study.cycle.convergence import convergence_study, format_study, write_study

    sc = _scenario(args, machine)
    sc.check_parameters_for(args.variant)
    steps = [sc.checked_step(h, "--steps") for h in args.steps]
    if args.out is not None:  # before the runs: a folder that cannot be written costs a second, not the study
        writable_dir(args.out, "-o/--out")
    _keeps(args, "nothing (the table is written when every step has run)")
    study = convergence_study(args.variant, sc, steps, log=(lambda *a: None) if args.quiet or args.json else
                              (lambda text: print(text, file=sys.stderr)))
    if study["reference_step_s"] is None:  # nothing to compare against: every step failed
        raise NumericalFailure("every step failed: " + "; ".join(f"h = {r['step_s']:g} s: {r['failure']}"
                                                                 for r in study["rows"]))
    files = [str(p) for p in write_study(study, args.out)] if args.out is not None else []
    if args.json:
        _print_json(study | {"files": files})
    else:
        print(format_study(study))
        if files:
            _say(args, "wrote " + ", ".join(files))
    return 0
