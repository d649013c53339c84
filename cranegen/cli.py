"""The ``cranegen`` command line.

Exit codes: 0 success, 1 ``build --check`` found differences, 2 bad input
(the message says what, where, and what is allowed), 3 numerical failure
(results up to that moment are kept), 130 interrupted (likewise), 70 an
internal error (a bug: one line, the traceback with ``CRANEGEN_DEBUG=1``).

Every input is checked before any long computation starts: options by
argparse types, the scenario by :func:`cranegen.study.cycle.scenario.validate`,
output folders by creating them and writing a probe file.  So a bad input
costs a second, not a whole run, and never ends in a traceback.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import shlex
import signal
import sys
import time
from pathlib import Path

from . import __version__
from .errors import INTERNAL_ERROR_EXIT, NumericalFailure, UserError, did_you_mean
from .generated import VARIANTS  # data only: no CasADi, no SymPy
from .files import to_json, writable_dir


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error as a UserError (exit code 2, no traceback)."""

    def error(self, message):
        hint = ""
        m = re.match(r"argument (\S+): expected one argument", message)
        if m:
            # argparse reads "-1e-3" as an option, not as a negative value
            opt = m.group(1).split("/")[-1]
            hint = f"; a value that starts with '-' must be attached: write {opt}=VALUE"
        m = re.search(r"invalid choice: '([^']*)' \(choose from (.*)\)", message)
        if m:  # a mistyped command: name the closest one
            hint = did_you_mean(m.group(1), re.findall(r"'([^']*)'", m.group(2)))
        raise UserError(f"{self.prog}: {message}{hint} (see `{self.prog} --help`)")


def _common(parser, json_flag=True):
    parser.add_argument("-q", "--quiet", action="store_true", help="print only errors (and --json output)")
    if json_flag:
        parser.add_argument("--json", action="store_true", help="print a machine-readable JSON result")


def _check_variant(args, allowed) -> None:
    """The variant argument against the variants of the package the command runs."""
    value = getattr(args, "variant", None)
    if value is not None and value not in allowed:
        raise UserError(f"cranegen {args.command}: argument variant: unknown variant {value!r}"
                        f"{did_you_mean(value, allowed)} "
                        f"(allowed: {', '.join(allowed)})")


def _model_options(parser, generated=True):
    parser.add_argument("--model", type=Path, metavar="FILE",
                        help="a model file (see docs/model-format.md; default: the paper's crane)")
    if generated:
        parser.add_argument("--generated", type=Path, metavar="DIR",
                            help="a package written by `cranegen build --model FILE -o DIR`")


def _machine(args):
    """The machine the command runs: the package of --model/--generated, else the built-in crane;
    the variant argument checked against its variants."""
    from .packages import resolve
    from .study.cycle.machine import Machine

    folder = resolve(getattr(args, "model", None), getattr(args, "generated", None),
                     log=lambda text: _say(args, text))
    machine = Machine.load(folder)
    _check_variant(args, machine.variants)
    return machine


def _positive(unit: str):
    """argparse type: a finite number > 0 in ``unit`` (argparse prefixes the option's name)."""
    def parse(value: str) -> float:
        try:
            v = float(value)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number in {unit}, got {value!r}") from None
        if not math.isfinite(v) or v <= 0:
            raise argparse.ArgumentTypeError(f"must be a finite number > 0 ({unit}), got {value!r}")
        return v

    return parse


def _count(minimum: int = 1):
    """argparse type: a whole number >= ``minimum``."""
    def parse(value: str) -> int:
        try:
            v = int(value)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {value!r}") from None
        if v < minimum:
            raise argparse.ArgumentTypeError(f"must be at least {minimum}, got {v}")
        return v

    return parse


def _assignment(value: str) -> tuple[str, float]:
    name, sep, num = value.partition("=")
    name = name.strip()
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"--set expects NAME=VALUE (e.g. --set outrigger_kz=2e6), got {value!r}")
    try:
        # nan and inf parse here on purpose: the scenario check rejects them with the parameter's name
        return name, float(num)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--set {name}: the value must be a number in SI units, got {num!r}") \
            from None


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="cranegen", description="Derive, compile and simulate the dynamics of a knuckle-boom crane "
                                             "with three load models (Materials 2022, 15, 8156).",
                epilog="Exit codes: 0 ok, 1 build --check found differences, 2 bad input, 3 numerical failure "
                       "(partial results kept), 130 interrupted, 70 internal error.")
    p.add_argument("--version", action="version", version=f"cranegen {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    b = sub.add_parser("build", help="regenerate generated/, or build a model file into a package (derive, lower, "
                                     "emit)")
    b.add_argument("--check", action="store_true", help="build into a temporary folder and fail if anything differs")
    b.add_argument("-o", "--out", type=Path, metavar="DIR",
                   help="output folder (default: the project's generated/; required with --model)")
    _model_options(b, generated=False)
    _common(b)

    d = sub.add_parser("describe", help="print the kinematic tree, supports, ropes, cut joints and drives")
    d.add_argument("variant", help=f"load variant: {', '.join(VARIANTS)} for the built-in crane")
    _model_options(d)
    _common(d)

    s = sub.add_parser("simulate", help="statics, then the work cycle with RK4; writes timeseries and summary")
    s.add_argument("variant", help=f"load variant: {', '.join(VARIANTS)} for the built-in crane")
    _model_options(s)
    s.add_argument("--mass", type=_positive("kg"), metavar="KG", help="load mass in kg (default: the model's, 1000 for the paper's crane)")
    _scenario_options(s)
    s.add_argument("--step", type=_positive("s"), metavar="H", help="RK4 step in s (default 1e-3 lumped, 1e-4 rigid)")
    s.add_argument("--drives", type=Path, metavar="FILE",
                   help="drive profile file (JSON, as `cranegen optimize` writes): its drives follow it, the "
                        "others the scenario's law")
    s.add_argument("-o", "--out", type=Path, metavar="DIR", help="output folder (default results/<variant>_<mass>kg)")
    _common(s)

    op = sub.add_parser("optimize", help="anti-sway drive profiles: optimise a phase's drive on one load model "
                                         "(CasADi + IPOPT), compare with cycloidal, ZV and ZVD on every model")
    op.add_argument("phase", help="lifting, telescoping, lowering, rotation, or all (each in turn)")
    op.add_argument("--design", default="lumped", metavar="VARIANT",
                    help="load model the profile is optimised on (default lumped)")
    op.add_argument("--evaluate", nargs="+", metavar="VARIANT",
                    help="load models every profile is run on (default: all variants)")
    op.add_argument("--objective", choices=("residual", "time"), default="residual",
                    help="residual: least residual swing energy in the scenario's window (default); time: the "
                         "shortest window whose residual is at most --bound")
    op.add_argument("--bound", type=_positive("J"), metavar="J",
                    help="with --objective time: residual energy allowed, J (default 1 %% of the cycloid's)")
    op.add_argument("--max-iter", type=_count(), default=40, metavar="N",
                    help="IPOPT iterations, at most (default 40: the residual reaches its floor in 20-50)")
    _scenario_options(op)
    op.add_argument("-o", "--out", type=Path, required=True, metavar="DIR", help="output folder")
    _common(op)

    r = sub.add_parser("report", help="the six cases of the paper: tables 2-4 and figures 3-8")
    _model_options(r)
    _scenario_options(r)
    r.add_argument("-o", "--out", type=Path, default=Path("results"), metavar="DIR",
                   help="output folder (default results/)")
    r.add_argument("--jobs", type=_count(), metavar="N", help="parallel runs, at least 1 (default: number of cores)")
    _common(r)

    sc = sub.add_parser("scenario", help="the default scenario as TOML, to start a file from")
    what = sc.add_mutually_exclusive_group(required=True)
    what.add_argument("--print-default", action="store_true", help="write the default scenario to stdout")
    what.add_argument("--check", type=Path, metavar="FILE", help="validate a scenario file")
    _model_options(sc)
    _common(sc, json_flag=False)

    c = sub.add_parser("calibrate", help="tune the phase durations to the paper's lumped 1000 kg maxima")
    _scenario_options(c)
    c.add_argument("--grid", type=_count(minimum=2), default=61, metavar="N",
                   help="durations tried per phase in the global beam search, at least 2 (default 61)")
    c.add_argument("--beam", type=_count(), default=10, metavar="N",
                   help="best phase prefixes kept from phase to phase, at least 1 (default 10)")
    c.add_argument("--jobs", type=_count(), metavar="N",
                   help="workers of the local dask cluster, at least 1 (default: number of cores; 1: no cluster)")
    c.add_argument("--scheduler", metavar="ADDRESS", help="a running dask scheduler instead of a local cluster")
    c.add_argument("--timing", action="store_true",
                   help="tune the whole timing: durations, rest gaps between phases and the drive law "
                        "(a Latin hypercube per law, then Nelder-Mead), instead of the durations only")
    c.add_argument("--samples", type=_count(), default=100, metavar="N",
                   help="with --timing: timings tried per drive law before the local search (default 100)")
    c.add_argument("-o", "--out", type=Path, default=Path("results/calibration.json"), metavar="FILE",
                   help="result file (default results/calibration.json)")
    _common(c)

    cv = sub.add_parser("convergence", help="indicators at h = 1e-3 ... 5e-5: which step does a question need")
    cv.add_argument("variant", help=f"load variant: {', '.join(VARIANTS)} for the built-in crane")
    _model_options(cv)
    cv.add_argument("--mass", type=_positive("kg"), metavar="KG", help="load mass in kg (default: the model's, 1000 for the paper's crane)")
    cv.add_argument("--steps", type=_positive("s"), nargs="+", metavar="H", default=[1e-3, 5e-4, 2e-4, 1e-4, 5e-5],
                    help="steps in s (default 1e-3 5e-4 2e-4 1e-4 5e-5)")
    _scenario_options(cv)
    _common(cv)

    sw = sub.add_parser("sweep", help="many runs from a sweep file on a dask cluster; results in DIR/runs.parquet")
    sw.add_argument("spec", type=Path, metavar="SPEC.toml", help="sweep file (see docs/sweep.md)")
    sw.add_argument("-o", "--out", type=Path, required=True, metavar="DIR",
                    help="results folder; a second sweep into it runs only the runs it does not hold")
    where = sw.add_mutually_exclusive_group()
    where.add_argument("--workers", type=_count(), metavar="N",
                       help="worker processes of the local cluster, at least 1 (default: number of cores)")
    where.add_argument("--scheduler", metavar="ADDRESS", help="a running dask scheduler, e.g. tcp://host:8786")
    where.add_argument("--cluster", choices=["slurm"],
                       help="start the workers in batch jobs (dask-jobqueue): --cluster-jobs N, --cluster-option ...")
    sw.add_argument("--cluster-option", action="append", metavar="NAME=VALUE",
                    help="a keyword of the jobs (dask_jobqueue.SLURMCluster), repeatable: queue=debug, cores=4, "
                         "processes=4, memory=8GB, walltime=02:00:00, account=...")
    sw.add_argument("--cluster-jobs", type=_count(), metavar="N", help="batch jobs to start with --cluster (default 1)")
    sw.add_argument("--keep-timeseries", action="store_true", help="also write DIR/timeseries/<run_id>.npz per run")
    sw.add_argument("--run-timeout", type=_positive("s"), metavar="S",
                    help="wall-clock seconds a run may take; it then stops as 'timeout' and a rerun retries it")
    _model_options(sw)
    _common(sw)

    rb = sub.add_parser("robustness", help="how far the deviations of Tables 2-4 move under the timing and the "
                                           "assumed parameters (sweeps on dask)")
    rb.add_argument("-o", "--out", type=Path, required=True, metavar="DIR",
                    help="results folder (one resumable sweep per study inside it)")
    rb.add_argument("--samples", type=_count(minimum=2), default=200, metavar="N",
                    help="Latin-hypercube samples of the assumed parameters, at least 2 (default 200)")
    rb.add_argument("--timing-samples", type=_count(), default=100, metavar="N",
                    help="timings tried per drive law, at least 1 (default 100)")
    rb.add_argument("--seed", type=_count(minimum=0), default=1, metavar="N", help="random seed (default 1)")
    where = rb.add_mutually_exclusive_group()
    where.add_argument("--workers", type=_count(), metavar="N",
                       help="worker processes of the local cluster, at least 1 (default: number of cores)")
    where.add_argument("--scheduler", metavar="ADDRESS", help="a running dask scheduler, e.g. tcp://host:8786")
    _scenario_options(rb)
    _common(rb)

    se = sub.add_parser("sensitivity", help="Sobol indices of every cell of Tables 2-4 over the assumed parameters "
                                            "(SALib, sweeps on dask; resumable)")
    se.add_argument("spec", type=Path, metavar="SPEC.toml", nargs="?",
                    help="sensitivity file (see docs/sensitivity.md; default: every default)")
    se.add_argument("-o", "--out", type=Path, required=True, metavar="DIR",
                    help="results folder; the same command again continues the study in it")
    where = se.add_mutually_exclusive_group()
    where.add_argument("--workers", type=_count(), metavar="N",
                       help="worker processes of the local cluster, at least 1 (default: number of cores)")
    where.add_argument("--scheduler", metavar="ADDRESS", help="a running dask scheduler, e.g. tcp://host:8786")
    _model_options(se)
    _common(se)
    return p


def _scenario_options(parser):
    parser.add_argument("--scenario", type=Path, metavar="FILE",
                        help="TOML scenario file (see `cranegen scenario --print-default`)")
    parser.add_argument("--set", type=_assignment, action="append", default=[], metavar="NAME=VALUE",
                        help="override a runtime parameter (SI), repeatable; e.g. --set outrigger_kz=2e6")


def _scenario(args, machine):
    """The scenario of a command for ``machine``: the file (or the default), then --mass and --set on top."""
    from .study.cycle.scenario import default_scenario, load_scenario

    sc = load_scenario(args.scenario, machine) if args.scenario else default_scenario(machine)
    changes, options = {}, []
    if getattr(args, "mass", None) is not None:
        changes["load"] = {"mass_kg": args.mass}
        options.append("--mass")
    if args.set:
        changes["parameters"] = dict(args.set)
        options.append("--set")
    # the label is where an error message points: the option the value came from
    return sc.with_changes(changes, "/".join(options)) if changes else sc


def _print_json(obj) -> None:
    print(to_json(obj))


def _say(args, *text):
    if not getattr(args, "quiet", False) and not getattr(args, "json", False):
        print(*text)


def cmd_build(args) -> int:
    from .codegen import build as b

    if args.model is not None and args.out is None:
        raise UserError(f"cranegen build --model {args.model}: say where the package goes with -o DIR "
                        f"(generated/ holds the built-in crane only)")
    if args.model is not None:
        from .spec.model_file import read_model_file

        read_model_file(args.model)  # a bad file is reported before anything is written
    if args.check:
        t0 = time.perf_counter()
        differ = b.check(args.out, args.model)
        if args.json:
            _print_json({"up_to_date": not differ, "differ": differ, "seconds": time.perf_counter() - t0})
        if differ:
            again = f"cranegen build --model {args.model} -o {args.out}" if args.model else "cranegen build"
            print(f"cranegen build --check: generated code is out of date; these files differ from a fresh build: "
                  f"{', '.join(differ)}. Run `{again}`{'' if args.model else ' and commit generated/'}.",
                  file=sys.stderr)
            return 1
        _say(args, f"{args.out or 'generated/'} is up to date ({time.perf_counter() - t0:.1f} s)")
        return 0
    if args.out is not None:
        writable_dir(args.out, "-o/--out")
    t0 = time.perf_counter()
    timings = b.build(args.out, args.model, progress=lambda v, t: _say(
        args, f"  {v:<7} derive {t['derive']:.2f} s, lower {t['lower']:.2f} s, emit {t['emit']:.2f} s"))
    total = time.perf_counter() - t0
    if args.json:
        _print_json({"seconds": total, "timings": timings})
    _say(args, f"built {', '.join(timings)} into {args.out or b.default_output_dir()} in {total:.1f} s")
    return 0


def cmd_describe(args) -> int:
    from .spec.describe import describe, format_text
    from .spec.model_file import read_model_file

    if args.model is not None and args.generated is not None:
        raise UserError("give --model FILE or --generated DIR, not both")
    path = args.model
    if args.generated is not None:
        from .engine.variant import import_package
        from .spec.model_file import package_model

        import_package(args.generated)  # a folder that is no package is reported as such
        path = package_model(args.generated)
    model_file = read_model_file(path)
    _check_variant(args, model_file.variants)
    desc = describe(model_file.model(args.variant))
    if args.json:
        _print_json(desc)
    else:
        print(format_text(desc))
    return 0


def _simulate_json(summary: dict, out: Path) -> dict:
    keys = ("variant", "mass_kg", "step_s", "complete", "failure", "simulated_s", "wall_time_s", "audit", "phases")
    return {k: summary[k] for k in keys} | {"out": str(out)}


def cmd_simulate(args) -> int:
    machine = _machine(args)
    from .study.cycle.results import write_run
    from .study.cycle.simulation import simulate

    sc = _scenario(args, machine)
    sc.check_parameters_for(args.variant)
    step = sc.checked_step(args.step, "--step") if args.step is not None else None
    out = writable_dir(args.out or Path("results") / f"{args.variant}_{sc.mass:g}kg", "-o/--out")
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
        if run.failure.startswith("interrupted"):
            print(f"cranegen: {run.failure}; {kept}", file=sys.stderr)
            return 130
        raise NumericalFailure(f"{args.variant}, h = {run.step:g} s: {run.failure}; {kept}", partial_output=out)
    s = write_run(run, out)
    if args.json:
        _print_json(_simulate_json(s, out))
        return 0
    st = s["statics"]
    _say(args, f"{args.variant}, {sc.mass:g} kg, h = {run.step:g} s: {s['rk4_steps']} RK4 steps in "
               f"{run.wall_time:.2f} s ({run.extra['backend']})")
    _say(args, f"statics: {st['iterations']} Newton iterations, scaled residual {st['residual_norm_scaled']:.1e}, "
               f"base sag {st['base_sag_m'] * 1e3:.2f} mm, tensions "
               + ", ".join(f"{k} {v:.1f} N" for k, v in st["rope_tensions_N"].items()))
    a = s["audit"]
    _say(args, f"audit: max |Phi| {a['max_constraint_residual']:.1e}, energy balance {a['energy_balance_relative']:.1e} "
               f"of the constraint work")
    _say(args, "phase          E_max kJ  E_mean kJ  E_dev kJ")
    for ph in s["phases"]:
        _say(args, f"{ph['phase']} {ph['name']:<12} {ph['E_max'] / 1e3:8.4f} {ph['E_mean'] / 1e3:10.4f} "
                   f"{ph['E_dev'] / 1e3:9.4f}")
    _say(args, f"wrote {out}/timeseries.csv, timeseries.npz, summary.json")
    return 0


def cmd_report(args) -> int:
    sc = _scenario(args, _machine(args))
    writable_dir(args.out, "-o/--out")
    from .study.paper.report import run_report  # after the checks: it imports matplotlib

    t0 = time.perf_counter()
    s = run_report(args.out, sc, jobs=args.jobs, log=lambda text: _say(args, text))
    wall = time.perf_counter() - t0
    if args.json:
        _print_json({"out": str(args.out), "wall_time_s": wall, "files": s["files"]})
    _say(args, f"\nwrote tables and figures to {args.out}/ in {wall:.1f} s")
    return 0


def cmd_scenario(args) -> int:
    machine = _machine(args)
    from .study.cycle.scenario import default_scenario, load_scenario

    if args.check:
        load_scenario(args.check, machine)
        _say(args, f"{args.check}: valid")
        return 0
    sys.stdout.write(default_scenario(machine).to_toml())
    return 0


def cmd_calibrate(args) -> int:
    from .study.paper.calibrate import calibrate

    sc = _scenario(args, _machine(args))
    if args.out.is_dir():
        raise UserError(f"-o/--out {str(args.out)!r} is a folder; calibrate writes one JSON file "
                        f"(e.g. {str(args.out / 'calibration.json')!r})")
    writable_dir(args.out.parent, f"-o/--out {str(args.out)!r}: its folder")
    if args.timing:
        from .study.paper.calibrate import calibrate_timing

        result = calibrate_timing(sc, samples=args.samples, out=args.out, jobs=args.jobs, scheduler=args.scheduler,
                                  log=(lambda *a: None) if (args.quiet or args.json) else print)
        if args.json:
            _print_json({k: v for k, v in result.items() if k != "history"})
        return 0
    from .study.paper.calibrate import committed_durations

    seeds = [d for d in [committed_durations()] if d]
    result = calibrate(sc, grid=args.grid, beam=args.beam, jobs=args.jobs, out=args.out, seeds=seeds,
                       scheduler=args.scheduler,
                       log=(lambda *a: None) if (args.quiet or args.json) else print)
    if args.json:
        _print_json(result)
    return 0


def cmd_convergence(args) -> int:
    machine = _machine(args)
    from .study.paper.convergence import convergence_study, format_study

    sc = _scenario(args, machine)
    sc.check_parameters_for(args.variant)
    steps = [sc.checked_step(h, "--steps") for h in args.steps]
    study = convergence_study(args.variant, sc, steps, log=(lambda *a: None) if args.quiet or args.json else
                              (lambda text: print(text, file=sys.stderr)))
    if study["reference_step_s"] is None:  # nothing to compare against: every step failed
        raise NumericalFailure("every step failed: " + "; ".join(f"h = {r['step_s']:g} s: {r['failure']}"
                                                                 for r in study["rows"]))
    if args.json:
        _print_json(study)
    else:
        print(format_study(study))
    return 0


def cmd_sweep(args) -> int:
    machine = _machine(args)
    from .study.sweep.run import Terminated, format_summary, run_sweep

    from .study.sweep.run import check_cluster, cluster_options

    quiet = args.quiet or args.json
    options = cluster_options(args.cluster_option)
    check_cluster(args.cluster, options, args.cluster_jobs)  # before anything is created
    try:  # the sweep file is read before -o/--out is created: a bad file leaves no folder behind
        s = run_sweep(args.spec, args.out, workers=args.workers, scheduler=args.scheduler,
                      cluster=args.cluster, cluster_options=options, jobs=args.cluster_jobs,
                      keep_timeseries=args.keep_timeseries, progress=not quiet, machine=machine,
                      run_timeout=args.run_timeout)
    except KeyboardInterrupt as err:  # Ctrl-C, or SIGTERM (Terminated)
        if args.out.is_dir():
            what = "terminated (SIGTERM)" if isinstance(err, Terminated) else "interrupted"
            print(f"cranegen: {what}; the runs finished so far are in {args.out}/runs.parquet and runs.csv; "
                  f"resume with: {shlex.join(['cranegen', *args.argv])}", file=sys.stderr)
        if isinstance(err, Terminated):
            return 128 + signal.SIGTERM  # what a shell reports for a process ended by SIGTERM
        raise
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
    from .study.robustness.study import robustness

    sc = _scenario(args, _machine(args))
    if args.scheduler is not None:  # a typo must not leave a folder behind
        from .study.sweep.run import scheduler_address

        scheduler_address(args.scheduler)
    writable_dir(args.out, "-o/--out")
    quiet = args.quiet or args.json
    s = robustness(args.out, sc, samples=args.samples, timing_samples=args.timing_samples, seed=args.seed,
                   workers=args.workers, scheduler=args.scheduler, progress=not quiet,
                   log=(lambda *a: None) if quiet else (lambda text: print(text, file=sys.stderr)))
    if args.json:
        _print_json(s)
        return 0
    held = sum(c["holds"] for c in s["conclusions"])
    _say(args, f"best timing: worst phase error {s['best_timing']['worst_error_percent']:.2f} % "
               f"({s['best_timing']['law']}), {s['timings_kept']} timings kept; {held} of {len(s['conclusions'])} "
               f"conclusions of the nominal tables hold over the whole range")
    _say(args, f"wrote {', '.join(s['files'])}, robustness.md and robustness.json to {args.out}/")
    return 0


def cmd_sensitivity(args) -> int:
    from .study.sensitivity.spec import load_spec
    from .study.sensitivity.study import sensitivity

    spec = load_spec(args.spec, _machine(args))  # every mistake of the file before anything is created
    if args.scheduler is not None:
        from .study.sweep.run import scheduler_address

        scheduler_address(args.scheduler)
    writable_dir(args.out, "-o/--out")
    quiet = args.quiet or args.json
    s = sensitivity(args.out, spec, workers=args.workers, scheduler=args.scheduler, progress=not quiet,
                    log=(lambda *a: None) if quiet else (lambda text: print(text, file=sys.stderr)))
    if args.json:
        _print_json(s)
        return 0
    last = s["rounds"][-1]
    _say(args, f"sensitivity: N = {s['N']} ({last['runs']} runs), {s['cells']} cells; ST half-width of the top "
               f"{s['top']} at most {last['worst_top_half_width']:.3f} (target {s['half_width_target']:g}): "
               f"{'met' if s['criterion_met'] else 'not met at n_max'}")
    _say(args, f"wrote {', '.join(s['files'])} and sensitivity.json to {args.out}/")
    return 0


def cmd_optimize(args) -> int:
    from .study.antisway import optimize as antisway
    from .study.antisway.report import write_study

    machine = _machine(args)
    phases = antisway.drive_phases(machine)
    if args.phase != "all" and args.phase not in phases:
        raise UserError(f"optimize: unknown phase {args.phase!r} (allowed: {', '.join(phases)}, all)")
    for v in [args.design, *(args.evaluate or [])]:
        if v not in machine.variants:
            raise UserError(f"optimize: unknown load model {v!r} (allowed: {', '.join(machine.variants)})")
    if args.bound is not None and args.objective != "time":
        raise UserError("optimize: --bound is for --objective time")
    sc = _scenario(args, machine)
    out = writable_dir(args.out, "-o/--out")
    quiet = args.quiet or args.json
    log = (lambda *a: None) if quiet else (lambda text: print(text, file=sys.stderr))
    studies = [antisway.study_phase(ph, args.design, tuple(args.evaluate or machine.variants), sc, args.objective,
                                    args.bound, args.max_iter, log)
               for ph in (phases if args.phase == "all" else (args.phase,))]
    summary = write_study(studies, out, {"scenario": sc.source, "objective": args.objective})
    if args.json:
        _print_json(summary)
        return 0
    for r in summary["table"]:
        if r["profile"] == "optimized":
            _say(args, f"{r['phase']:<12} on {r['evaluated_model']:<7}: {r['ratio_to_cycloidal'] * 100:8.3g} % of the "
                       f"cycloid's residual energy ({r['residual_energy_J']:.4g} J)")
    _say(args, f"wrote {', '.join(summary['files'])} to {out}/")
    return 0


COMMANDS = {"build": cmd_build, "describe": cmd_describe, "simulate": cmd_simulate, "report": cmd_report,
            "scenario": cmd_scenario, "calibrate": cmd_calibrate, "convergence": cmd_convergence,
            "sweep": cmd_sweep, "robustness": cmd_robustness, "optimize": cmd_optimize,
            "sensitivity": cmd_sensitivity}


def _silence_stdout() -> None:
    """After a broken pipe (``cranegen ... | head``), send the rest of stdout nowhere.

    Otherwise Python's final flush fails again and prints "Exception ignored".
    """
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # stdout is not a file (e.g. captured in tests)
        pass


def main(argv=None) -> int:
    """Run the command line ``argv`` (default ``sys.argv[1:]``); return the exit code.

    Every failure ends here as one message on stderr and its exit code
    (see the module docstring); a traceback only for an internal error
    with ``CRANEGEN_DEBUG=1``.
    """
    try:
        args = build_parser().parse_args(argv)
        args.argv = list(sys.argv[1:] if argv is None else argv)  # to tell a user how to resume
        if not args.command:
            raise UserError(f"say which command to run: {', '.join(COMMANDS)} (see `cranegen --help`)")
        return COMMANDS[args.command](args)
    except UserError as err:  # GeneratedCodeMismatch is one too
        print(f"cranegen: error: {err}", file=sys.stderr)
        return UserError.exit_code
    except NumericalFailure as err:
        print(f"cranegen: numerical failure: {err}", file=sys.stderr)
        return NumericalFailure.exit_code
    except KeyboardInterrupt:
        print("cranegen: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        _silence_stdout()
        return 0
    except OSError as err:
        # a file or folder the command needed: name it and the reason
        name = f" {err.filename!r}" if err.filename else ""
        print(f"cranegen: error: cannot use{name}: {err.strerror or err}", file=sys.stderr)
        return 2
    except Exception as err:  # noqa: BLE001 - the last line of defence against a traceback
        if os.environ.get("CRANEGEN_DEBUG"):
            raise
        print(f"cranegen: internal error: {type(err).__name__}: {err}\n"
              f"  This is a bug in cranegen, not in your input. Rerun with CRANEGEN_DEBUG=1 for the traceback "
              f"and report it.", file=sys.stderr)
        return INTERNAL_ERROR_EXIT
