"""Commands of the many-run studies: ``calibrate``, ``sweep``, ``robustness``, ``model-form``, ``sensitivity``, ``optimize``."""

from __future__ import annotations

import sys

from ..errors import INTERNAL_ERROR_EXIT, NumericalFailure, UserError
from ..files import writable_dir
from .options import _keeps, _machine, _print_json, _progress, _say, _scenario


def cmd_calibrate(args) -> int:
    from ..study.calibration.calibrate import calibrate

    machine = _machine(args)
    sc = _scenario(args, machine)
    if args.out.exists() and not args.out.is_dir():
        raise UserError(f"-o/--out {str(args.out)!r} is a file; calibrate writes a folder of results "
                        f"(e.g. {str(args.out.with_suffix(''))!r})")
    writable_dir(args.out, "-o/--out")
    if args.write_model is not None:
        writable_dir(args.write_model.parent, f"--write-model {str(args.write_model)!r}: its folder")
    log = (lambda *a: None) if (args.quiet or args.json) else (lambda *a: print(*a, flush=True))
    emphasis = {}
    for name, value in args.emphasis:
        if name not in ("E_max", "E_mean", "E_dev") or not value > 0:
            raise UserError(f"--emphasis {name}={value:g}: give E_max, E_mean or E_dev = a weight > 0")
        emphasis[name] = value
    _keeps(args, f"the runs of every finished batch are in {args.out / 'evaluations.jsonl'}; the same command "
                 f"reuses them")
    result = calibrate(args.out, sc, targets=args.targets, emphasis=emphasis,
                       causal=not args.joint_only, samples=args.samples, starts=args.starts,
                       iterations=args.iterations, rounds=args.rounds, seed=args.seed, band_fits=args.band_fits,
                       workers=args.workers, scheduler=args.scheduler, log=log, progress=_progress(args))
    if args.write_model is not None:
        from ..files import write_atomic
        from ..model.calibrated import calibrated_model_text
        from ..model.file.fields import NOMINAL_MODEL
        from ..model.file.reader import builtin_path

        names = {rec["key"]: name for name, rec in machine.drives.items()}
        text = calibrated_model_text(builtin_path(NOMINAL_MODEL).read_text(), result["scenario"], names)
        write_atomic(args.write_model, text)
        log(f"calibrate: wrote the calibrated model {args.write_model}")
    if args.json:
        _print_json({k: v for k, v in result.items() if k not in ("prediction_band", "band_fits")})
    return 0


def cmd_sweep(args) -> int:
    machine = _machine(args)
    from ..study.sweep.run import format_summary, run_sweep

    from ..study.sweep.run import check_cluster, cluster_options

    quiet = args.quiet or args.json
    options = cluster_options(args.cluster_option)
    check_cluster(args.cluster, options, args.cluster_jobs)  # before anything is created
    _keeps(args, lambda: f"the runs finished so far are in {args.out}/runs.parquet and runs.csv; the same command "
                         f"runs only the missing ones" if args.out.is_dir() else "nothing was written yet")
    # the sweep file is read before -o/--out is created: a bad file leaves no folder behind
    s = run_sweep(args.spec, args.out, workers=args.workers, scheduler=args.scheduler,
                  cluster=args.cluster, cluster_options=options, jobs=args.cluster_jobs,
                  keep_timeseries=args.keep_timeseries, progress=not quiet, machine=machine,
                  run_timeout=args.run_timeout)
    if args.json:
        _print_json(s)
    _say(args, format_summary(s))
    if s["internal_errors"]:
        print(f"cranegen: internal error in {s['internal_errors']} runs (not recorded; first: {s['errors'][0]})",
              file=sys.stderr)
        return INTERNAL_ERROR_EXIT
    if s["missing"]:
        print(f"cranegen: {s['missing']} runs have no result ({'; '.join(s['errors']) or 'lost'}); "
              f"run the same command again to retry them", file=sys.stderr)
        return NumericalFailure.exit_code
    return 0


def cmd_robustness(args) -> int:
    from ..study.robustness.study import check_tornado_parameters, robustness

    machine = _machine(args)
    sc = _scenario(args, machine)
    check_tornado_parameters(args.tornado_parameters, machine)  # before -o/--out is made
    if args.scheduler is not None:  # a typo must not leave a folder behind
        from ..study.sweep.run import scheduler_address

        scheduler_address(args.scheduler)
    writable_dir(args.out, "-o/--out")
    quiet = args.quiet or args.json
    _keeps(args, f"each study's finished runs are in {args.out}/<study>/runs.parquet (timing, parameters, tornado); "
                 f"the same command runs only the missing ones")
    s = robustness(args.out, sc, samples=args.samples, seed=args.seed, max_kept=args.timing_samples,
                   tornado_parameters=args.tornado_parameters, workers=args.workers, scheduler=args.scheduler, progress=not quiet,
                   log=(lambda *a: None) if quiet else (lambda text: print(text, file=sys.stderr)))
    if args.json:
        _print_json(s)
        return 0
    held = sum(c["holds"] for c in s["conclusions"])
    _say(args, f"calibration: worst error {s['calibration']['worst_error_percent']:.2f} % over the paper's lumped "
               f"numbers, {s['timings_kept']} equally good fits run; {held} of {len(s['conclusions'])} "
               f"conclusions of the nominal tables hold over the whole range")
    _say(args, f"wrote {', '.join(s['files'])}, robustness.md and robustness.json to {args.out}/")
    return 0


def cmd_model_form(args) -> int:
    from ..study.modelform.alternatives import by_name
    from ..study.modelform.study import check_machine, model_form

    machine = _machine(args)
    sc = _scenario(args, machine)
    check_machine(machine)
    chosen = by_name(args.alternatives)  # before -o/--out is made: a typo leaves no folder behind
    if args.scheduler is not None:
        from ..study.sweep.run import scheduler_address

        scheduler_address(args.scheduler)
    writable_dir(args.out, "-o/--out")
    quiet = args.quiet or args.json
    _keeps(args, f"the finished runs are in {args.out}/runs/runs.parquet and the refits in {args.out}/refit/; "
                 f"the same command runs only the missing ones")
    s = model_form(args.out, args.alternatives, sc, workers=args.workers, scheduler=args.scheduler,
                   progress=not quiet, log=(lambda *a: None) if quiet else (lambda text: print(text, file=sys.stderr)))
    if args.json:
        _print_json({name: {k: v for k, v in r.items() if k in ("lumped_worst_error", "signs", "within", "goal",
                                                                  "mass_spread", "mass_invariant")}
                     for name, r in s.items() if name != "_files"})
        return 0
    for alt in chosen:
        r = s[alt.name]
        _say(args, f"{alt.name}: signs {r['signs'][1000.0]}/7, within 5 points {r['within'][1000.0]}/7 at 1000 kg; "
                   f"lumped worst {100 * r['lumped_worst_error']:.1f} %; mass spread {r['mass_spread']:.1f} points")
    _say(args, f"wrote {', '.join(s['_files'])}")
    return 0


def cmd_sensitivity(args) -> int:
    from ..study.sensitivity.plan import load_spec, with_budget

    spec = load_spec(args.spec, _machine(args), args.method)  # every mistake of the file before anything is created
    spec = with_budget(spec, args.samples, args.max_samples)  # ... and of the budget options
    if args.compare is not None:
        if spec.method != "pce":
            raise UserError(f"sensitivity: --compare is for --method pce (it puts a Saltelli study beside the "
                            f"surrogate); this study's method is {spec.method}")
        from ..study.sensitivity.compare import read_saltelli

        read_saltelli(args.compare, spec)
    if args.scheduler is not None:
        from ..study.sweep.run import scheduler_address

        scheduler_address(args.scheduler)
    writable_dir(args.out, "-o/--out")
    quiet = args.quiet or args.json
    _keeps(args, f"the finished runs are in {args.out / 'runs'}/runs.parquet; the same command continues the study")
    kw = dict(workers=args.workers, scheduler=args.scheduler, progress=not quiet,
              log=(lambda *a: None) if quiet else (lambda text: print(text, file=sys.stderr)))
    if spec.method == "pce":
        from ..study.sensitivity.pce_study import pce_sensitivity

        s = pce_sensitivity(args.out, spec, compare=args.compare, **kw)
    else:
        from ..study.sensitivity.study import sensitivity

        s = sensitivity(args.out, spec, **kw)
    if args.json:
        _print_json(s)
        return 0
    last = s["rounds"][-1]
    if spec.method == "pce":
        _say(args, f"sensitivity (pce): N = {s['N']} ({last['runs']} runs), {s['cells']} cells, "
                   f"{last['cells_good']} with Q² >= {s['q2_target']:g} ({100 * last['good_share']:.0f} %); their "
                   f"top-{s['top']} ST half-width at most {last['worst_top_half_width_good']:.3f} (target "
                   f"{s['half_width_target']:g}): {'met' if s['criterion_met'] and s['share_met'] else 'not met'}")
    else:
        _say(args, f"sensitivity: N = {s['N']} ({last['runs']} runs), {s['cells']} cells; ST half-width of the top "
                   f"{s['top']} at most {last['worst_top_half_width']:.3f} (target {s['half_width_target']:g}): "
                   f"{'met' if s['criterion_met'] else 'not met at n_max'}")
    _say(args, f"wrote {', '.join(s['files'])} and sensitivity.json to {args.out}/")
    return 0


def cmd_optimize(args) -> int:
    quiet = args.quiet or args.json
    log = (lambda *a: None) if quiet else (lambda text: print(text, file=sys.stderr, flush=True))
    design = tuple(v.strip() for v in args.design.split(","))
    if len(set(design)) != len(design):
        raise UserError(f"optimize: --design {args.design!r} names a load model twice")
    if args.bound is not None and args.objective != "time":
        raise UserError("optimize: --bound is for --objective time")
    if args.model is not None and not args.model.exists():  # a mistake is one line, without the line below
        raise UserError(f"model file {str(args.model)!r} does not exist")
    chained = args.phase_start == "cycle"
    if chained and args.sensitivity:
        raise UserError("optimize: --sensitivity: the sensitivity curves are of a move from rest; with "
                        "--phase-start cycle give --sensitivity 0 or leave it out")
    sensitivity = (0 if chained else 7) if args.sensitivity is None else args.sensitivity
    # a first line at once, before the model and CasADi are loaded (1-3 s) and the first solve ends (seconds
    # to minutes): what is designed on which models, and where the results go.  On stdout, as report's: an
    # input found wrong once the model is read is still one line on stderr.
    robust = len(design) > 1 or args.uncertain
    _say(args, f"optimize: {'every drive phase' if args.phase == 'all' else args.phase}: design on {design[0]}"
        + (f", robust over {','.join(design)}" + (f" x {', '.join(args.uncertain)}" if args.uncertain else "")
           if robust else "")
        + f"; profiles run on {', '.join(args.evaluate) if args.evaluate else 'every load model'}; "
          f"{'each phase from where the cycle leaves the crane; ' if chained else ''}"
          f"results to {args.out}/; loading {args.model or args.generated or 'the built-in crane'}", flush=True)
    from ..study.antisway import optimize as antisway
    from ..study.antisway.report import write_study

    machine = _machine(args)
    phases = antisway.drive_phases(machine)
    if args.phase != "all" and args.phase not in phases:
        raise UserError(f"optimize: unknown phase {args.phase!r} (allowed: {', '.join(phases)}, all)")
    for v in [*design, *(args.evaluate or [])]:
        if v not in machine.variants:
            raise UserError(f"optimize: unknown load model {v!r} (allowed: {', '.join(machine.variants)})")
    uncertain = [antisway.parse_uncertain(u) for u in args.uncertain]
    sc = _scenario(args, machine)
    step = sc.checked_step(args.design_step, "--design-step")
    for name, _d in uncertain:
        for v in design:
            if name not in machine.module(v).PARAMETERS:
                raise UserError(f"optimize: --uncertain {name}: the {v} model has no parameter {name!r}")
    out = writable_dir(args.out, "-o/--out")
    _keeps(args, f"nothing new: optimize writes {out}/ once every phase is done, and starts over when run again")
    todo = phases if args.phase == "all" else (args.phase,)
    evaluate_on = tuple(args.evaluate or machine.variants)
    studies = []
    chains = {} if chained else None  # profile name -> {drive: the profile of each phase done}
    for k, ph in enumerate(todo, 1):
        if len(todo) > 1:
            log(f"optimize: phase {k}/{len(todo)}: {ph}")
        st = antisway.study_phase(ph, design, evaluate_on, sc, args.objective, args.bound, args.max_iter, log,
                                  start=args.start, uncertain=uncertain, step=step,
                                  sensitivity_points=sensitivity, progress=_progress(args), chains=chains)
        studies.append(st)
        if chained:
            for name, prof in st.profiles.items():
                chains.setdefault(name, {})[prof.drive] = prof
    cycle = None
    if args.phase == "all":
        log(f"optimize: the whole cycle with each profile set on {', '.join(evaluate_on)}")
        cycle = antisway.whole_cycle(studies, evaluate_on, sc, log)
    log(f"optimize: writing the tables and figures to {out}/")
    summary = write_study(studies, out, {"scenario": sc.source, "objective": args.objective, "start": args.start,
                                         "phase_start": args.phase_start}, sc.machine, cycle=cycle)
    if args.json:
        _print_json(summary)
        return 0
    for r in summary["table"]:
        if r["profile"] in ("optimized", "robust"):
            _say(args, f"{r['phase']:<12} {r['profile']:<9} on {r['evaluated_model']:<7}: "
                       f"{r['ratio_to_cycloidal'] * 100:8.3g} % of the cycloid's residual energy "
                       f"({r['residual_energy_J']:.4g} J) [{r['solver_status']}]")
    _say(args, f"wrote {', '.join(summary['files'])} to {out}/")
    return 0
