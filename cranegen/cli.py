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
    s.add_argument("-o", "--out", type=Path, metavar="DIR",
                   help="output folder (default results/<model>/<variant>_<mass>kg)")
    s.add_argument("--plot", action="store_true", help="also draw DIR/signals.png (as `cranegen plot DIR`)")
    _keep_options(s)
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
    r.add_argument("-o", "--out", type=Path, metavar="DIR",
                   help="output folder (default results/<model>/, e.g. results/paper-crane/)")
    r.add_argument("--workers", "--jobs", dest="jobs", type=_count(), metavar="N",
                   help="parallel runs, at least 1 (default: number of cores; --jobs is the old spelling)")
    r.add_argument("--masses", type=_positive("kg"), nargs="+", metavar="KG",
                   help="load masses to run, kg (default 1000 2000: the paper's)")
    r.add_argument("--variants", nargs="+", metavar="VARIANT", help="load variants to run (default: every one)")
    _keep_options(r)
    _common(r)

    cm = sub.add_parser("compare", help="Tables 2-4 (eq. (7) deviations) between any runs, against a reference "
                                         "you name")
    cm.add_argument("runs", nargs="+", metavar="[LABEL=]DIR",
                    help="run folders (cranegen simulate -o DIR, or a report's runs/<case>); LABEL names a run "
                         "(default: its load variant)")
    cm.add_argument("--reference", required=True, metavar="LABEL",
                    help="the run (label) the deviations are taken from, in each load-mass group")
    cm.add_argument("--any-cycle", action="store_true",
                    help="compare runs of different cycles (phase windows, law, strokes) anyway")
    cm.add_argument("-o", "--out", type=Path, metavar="DIR", help="also write table2-4.csv and tables.md here")
    _common(cm)

    sc = sub.add_parser("scenario", help="the default scenario as TOML, to start a file from")
    what = sc.add_mutually_exclusive_group(required=True)
    what.add_argument("--print-default", action="store_true", help="write the default scenario to stdout")
    what.add_argument("--check", type=Path, metavar="FILE", help="validate a scenario file")
    _model_options(sc)
    _common(sc, json_flag=False)

    c = sub.add_parser("calibrate", help="fit the cycle's unknowns to the paper's lumped-mass numbers (Tables 2-4)")
    _scenario_options(c)
    _model_options(c)
    c.add_argument("--targets", metavar="LIST", default="all",
                   help="which of the paper's 30 numbers: comma-separated filters E_max|E_mean|E_dev, 1000|2000, "
                        "p1..p5 or phase names (default all)")
    c.add_argument("--samples", type=_count(), default=128, metavar="N",
                   help="Sobol cycles of the space-filling stage (default 128)")
    c.add_argument("--starts", type=_count(), default=3, metavar="N",
                   help="least-squares refinements, from the committed calibration and the best samples (default 3)")
    c.add_argument("--iterations", type=_count(), default=15, metavar="N",
                   help="least-squares evaluations per pass (default 15)")
    c.add_argument("--rounds", type=_count(), default=3, metavar="N",
                   help="joint passes: the first unweighted, then towards the worst error (default 3)")
    c.add_argument("--band-fits", type=_count(), default=8, metavar="N",
                   help="fits the sphere and box are run through for the prediction band (default 8)")
    c.add_argument("--seed", type=int, default=1, help="seed of the Sobol sample (default 1)")
    c.add_argument("--emphasis", type=_assignment, action="append", default=[], metavar="INDICATOR=W",
                   help="start the joint pass with weight W on the targets of E_max, E_mean or E_dev (default 1)")
    c.add_argument("--joint-only", action="store_true",
                   help="refine the starts jointly only, without the causal pass (e.g. from a good calibration)")
    c.add_argument("--workers", "--jobs", dest="workers", type=_count(), metavar="N",
                   help="workers of the local dask cluster (default: one per core; 1: in this process)")
    c.add_argument("--scheduler", metavar="ADDRESS", help="a running dask scheduler instead of a local cluster")
    c.add_argument("--write-model", type=Path, metavar="FILE",
                   help="also write the calibrated model file for the best fit (cranegen/spec/models/"
                        "paper-crane-calibrated.toml makes it the default; then `cranegen build`)")
    c.add_argument("-o", "--out", type=Path, default=Path("results/calibration"), metavar="DIR",
                   help="output folder; a rerun into it reuses its runs (default results/calibration)")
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
    rb.add_argument("--seed", type=_count(minimum=0), default=1, metavar="N", help="random seed (default 1)")
    where = rb.add_mutually_exclusive_group()
    where.add_argument("--workers", type=_count(), metavar="N",
                       help="worker processes of the local cluster, at least 1 (default: number of cores)")
    where.add_argument("--scheduler", metavar="ADDRESS", help="a running dask scheduler, e.g. tcp://host:8786")
    _scenario_options(rb)
    _common(rb)
    _see_parsers(sub)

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
        if run.failure.startswith("interrupted"):
            print(f"cranegen: {run.failure}; {kept}", file=sys.stderr)
            return 130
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
               f"of the constraint work")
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
    from .study.view.runs import read_run
    from .study.view.signals import plot_runs

    run = read_run(out)
    files = plot_runs([run], out, None, _run_drawings(args, [run]))
    _say(args, "wrote " + ", ".join(map(str, files)))


def _default_results(module) -> Path:
    """``results/<model>`` for a generated module: runs of different model files never overwrite each other."""
    return Path("results") / str(module.MODEL_NAME)


def _report_cases(args, allowed: tuple[str, ...]) -> tuple[tuple[str, ...] | None, tuple[float, ...]]:
    """The report's variants and masses: --variants/--masses, checked; a scenario's own mass is run or refused."""
    from .files import read_toml

    for v in args.variants or ():
        if v not in allowed:
            import difflib

            close = difflib.get_close_matches(v, allowed, n=1)
            raise UserError(f"cranegen report: argument --variants: unknown variant {v!r}"
                            f"{f'; did you mean {close[0]!r}?' if close else ''} (allowed: {', '.join(allowed)})")
    masses = tuple(args.masses) if args.masses else (1000.0, 2000.0)
    if args.scenario is not None:
        load = read_toml(args.scenario, "scenario file").get("load", {})
        mass = load.get("mass_kg") if isinstance(load, dict) else None
        if isinstance(mass, (int, float)) and float(mass) not in masses:
            raise UserError(f"cranegen report: {args.scenario} sets load.mass_kg = {mass:g}, but the report runs "
                            f"{' and '.join(f'{m:g}' for m in masses)} kg ("
                            f"{'--masses' if args.masses else 'the paper’s masses'}); give --masses {mass:g} "
                            f"(or --masses {mass:g} {2 * mass:g} for the mass ratio) to run it")
    return (tuple(dict.fromkeys(args.variants)) if args.variants else None), tuple(dict.fromkeys(masses))


def cmd_report(args) -> int:
    machine = _machine(args)
    sc = _scenario(args, machine)
    variants, masses = _report_cases(args, machine.variants)
    args.out = args.out or _default_results(machine.module(machine.variants[0]))
    writable_dir(args.out, "-o/--out")
    from .study.paper.report import run_report  # after the checks: it imports matplotlib

    t0 = time.perf_counter()
    s = run_report(args.out, sc, jobs=args.jobs, variants=variants, masses=masses, keep=_kept(args),
                   log=lambda text: _say(args, text))
    wall = time.perf_counter() - t0
    if args.json:
        _print_json({"out": str(args.out), "wall_time_s": wall, "files": s["files"]})
    files = [Path(f) for f in s["files"]]
    _say(args, f"\nwrote in {wall:.1f} s:\n  tables   " + ", ".join(str(f) for f in files if f.suffix in (".csv", ".md"))
         + "\n  figures  " + ", ".join(str(f) for f in files if f.suffix == ".png")
         + f"\n  runs     {args.out / 'runs'}/<variant>_<mass>kg/\n  summary  {args.out / 'summary.json'}")
    return 0


def cmd_compare(args) -> int:
    from .study.paper import compare, tables

    runs = compare.labelled(args.runs)
    compare.check_same_cycle(runs, args.any_cycle)
    records = compare.table_records([(label, s) for label, _f, s in runs], args.reference)
    if args.out is not None:
        writable_dir(args.out, "-o/--out")
        written = tables.write_tables(records, args.out, reference=args.reference)
    if args.json:
        _print_json({"records": records, "files": [str(p) for p in written] if args.out is not None else []})
    _say(args, tables.format_tables_text(records, reference=args.reference))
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
    result = calibrate(args.out, machine, scenario=sc, targets=args.targets, emphasis=emphasis,
                       causal=not args.joint_only, samples=args.samples, starts=args.starts,
                       iterations=args.iterations, rounds=args.rounds, seed=args.seed, band_fits=args.band_fits,
                       workers=args.workers, scheduler=args.scheduler, log=log)
    if args.write_model is not None:
        from .files import write_atomic
        from .spec.calibrated import calibrated_model_text
        from .spec.model_file import NOMINAL_MODEL, builtin_path

        names = {rec["key"]: name for name, rec in machine.drives.items()}
        text = calibrated_model_text(builtin_path(NOMINAL_MODEL).read_text(), result["scenario"], names)
        write_atomic(args.write_model, text)
        log(f"calibrate: wrote the calibrated model {args.write_model}")
    if args.json:
        _print_json({k: v for k, v in result.items() if k not in ("prediction_band", "band_fits")})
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
    s = robustness(args.out, sc, samples=args.samples, seed=args.seed,
                   workers=args.workers, scheduler=args.scheduler, progress=not quiet,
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


# ---------------------------------------------------------------------------
# Seeing runs (issue 22): animate, view, plot
# ---------------------------------------------------------------------------

def _keep_options(parser) -> None:
    """--keep FORMAT / --no-timeseries: which time-series files a run writes beside its summary.json."""
    keep = parser.add_mutually_exclusive_group()
    keep.add_argument("--keep", choices=("csv", "npz"), action="append", metavar="FORMAT",
                      help="time-series files to write: csv, npz (repeatable; default both)")
    keep.add_argument("--no-timeseries", action="store_true", help="write no time series, only summary.json")


def _kept(args) -> tuple[str, ...]:
    return () if args.no_timeseries else tuple(dict.fromkeys(args.keep)) if args.keep else ("csv", "npz")


def _see_parsers(sub) -> None:
    an = sub.add_parser("animate", help="the crane in motion: recorded runs overlaid in one offline HTML page")
    an.add_argument("runs", nargs="+", type=Path, metavar="RUN",
                    help="run folders (cranegen simulate -o DIR, or a report's runs/<case>)")
    an.add_argument("-o", "--out", type=Path, required=True, metavar="FILE.html", help="the HTML file to write")
    an.add_argument("--fps", type=_positive("frames per simulated second"), default=10.0, metavar="N",
                    help="frames per simulated second (default 10; the file grows with it)")
    _model_options(an)
    _common(an)
    vw = sub.add_parser("view", help="a model's geometry at its static equilibrium: HTML (names on hover) and PNG")
    vw.add_argument("model_file", nargs="?", metavar="MODEL",
                    help="a model file, or the name of a shipped one (default: the paper's crane)")
    vw.add_argument("--generated", type=Path, metavar="DIR",
                    help="a package written by `cranegen build --model FILE -o DIR` instead of MODEL")
    vw.add_argument("--variant", action="append", metavar="VARIANT",
                    help="a load variant to draw, repeatable (default: every variant, overlaid)")
    vw.add_argument("-o", "--out", type=Path, metavar="FILE.html",
                    help="the HTML file; the PNG goes beside it (default results/<model>/view.html)")
    _common(vw)
    pl = sub.add_parser("plot", help="figures of a run: load kinetic energy, sway, tensions, support and drive "
                                     "forces, with the phases shaded")
    pl.add_argument("runs", nargs="+", type=Path, metavar="RUN", help="run folders, overlaid")
    pl.add_argument("--signal", action="append", metavar="NAME",
                    help="plot these recorded columns instead (repeatable; names in docs/outputs.md)")
    pl.add_argument("-o", "--out", type=Path, metavar="DIR",
                    help="folder for the PNG files (default: the first run's folder)")
    _model_options(pl)
    _common(pl)


def _package_model_file(folder: Path | None) -> Path | None:
    """The model file a package was built from (None: the built-in crane's)."""
    if folder is None:
        return None
    copy = Path(folder) / "model.toml"  # what `cranegen build --model FILE -o DIR` copies beside the code
    return copy if copy.is_file() else None


def _run_drawings(args, runs) -> list[dict]:
    """The drawing of each run's variant, at its parameters, from the model of --model/--generated (or the built-in)."""
    from .engine.variant import import_package
    from .packages import resolve
    from .spec.drawing import drawing

    folder = resolve(args.model, args.generated, log=lambda text: _say(args, text))
    pkg = import_package(folder)
    model_file = _package_model_file(folder) if args.model is None else args.model
    out = []
    for run in runs:
        if run.variant not in pkg.VARIANTS:
            raise UserError(f"{run.folder}: a run of variant {run.variant!r}, which the model has not "
                            f"(its variants: {', '.join(pkg.VARIANTS)}); give the run's --model/--generated")
        recorded = (run.summary.get("model") or {}).get("fingerprint")
        module = getattr(pkg, run.variant)
        if recorded is not None and recorded != module.MODEL_FINGERPRINT:
            raise UserError(f"{run.folder}: made by model {run.summary['model'].get('name')!r} "
                            f"(fingerprint {recorded[:12]}…), not by {module.MODEL_NAME!r} "
                            f"({module.MODEL_FINGERPRINT[:12]}…); give the run's --model FILE or --generated DIR")
        out.append(drawing(model_file, run.variant, run.summary.get("parameters")
                           or (run.summary.get("scenario") or {}).get("parameters")))
    return out


def cmd_animate(args) -> int:
    from .study.view.runs import read_run

    if args.out.suffix.lower() != ".html":
        raise UserError(f"cranegen animate -o {args.out}: the output is one HTML file (allowed: a name ending .html)")
    writable_dir(args.out.parent if str(args.out.parent) else Path("."), "-o/--out folder")
    runs = [read_run(r) for r in args.runs]
    drawings = _run_drawings(args, runs)
    from .study.view.pictures import animate

    info = animate(runs, drawings, args.out, fps=args.fps)
    if args.json:
        _print_json(info)
    _say(args, f"wrote {info['html']} ({info['bytes'] / 1e6:.1f} MB, {info['frames']} frames at {info['fps']:g} "
               f"per simulated second; open it in a browser, offline)")
    return 0


def cmd_view(args) -> int:
    from .engine.statics import solve_statics
    from .engine.variant import import_package
    from .packages import resolve
    from .spec.drawing import drawing
    from .spec.model_file import builtin_names, builtin_path

    model_file = args.model_file
    if model_file is not None and args.generated is not None:
        raise UserError("cranegen view: give MODEL or --generated DIR, not both")
    if model_file is not None and model_file in builtin_names():
        model_file = builtin_path(model_file)
    elif model_file is not None and not Path(model_file).is_file():
        raise UserError(f"cranegen view: model file {model_file!r} does not exist "
                        f"(allowed: a model file, or a shipped model: {', '.join(builtin_names())})")
    folder = resolve(model_file, args.generated, log=lambda text: _say(args, text))
    if args.generated is not None:
        model_file = _package_model_file(folder)
    pkg = import_package(folder)
    chosen = args.variant or list(pkg.VARIANTS)
    for v in chosen:
        if v not in pkg.VARIANTS:
            raise UserError(f"cranegen view: argument --variant: unknown variant {v!r} "
                            f"(allowed: {', '.join(pkg.VARIANTS)})")
    name = getattr(pkg, chosen[0]).MODEL_NAME
    out = args.out or Path("results") / name / "view.html"
    if out.suffix.lower() != ".html":
        raise UserError(f"cranegen view -o {out}: the output is one HTML file (allowed: a name ending .html)")
    writable_dir(out.parent if str(out.parent) else Path("."), "-o/--out folder")
    drawings, qs = [], []
    for v in chosen:
        module = getattr(pkg, v)
        qs.append(solve_statics(module, module.parameters()).q)
        drawings.append(drawing(model_file, v))
    from .study.view.pictures import view

    info = view(drawings, qs, out, out.with_suffix(".png"), f"{name}: {', '.join(chosen)} at static equilibrium")
    if args.json:
        _print_json(info)
    _say(args, f"wrote {info['html']} and {info['png']}")
    return 0


def cmd_plot(args) -> int:
    from .study.view.runs import read_run

    runs = [read_run(r) for r in args.runs]
    out = writable_dir(args.out or runs[0].folder, "-o/--out")
    from .study.view.signals import plot_runs

    files = plot_runs(runs, out, args.signal, None if args.signal else _run_drawings(args, runs))
    if args.json:
        _print_json({"files": [str(f) for f in files]})
    _say(args, "wrote " + ", ".join(str(f) for f in files))
    return 0


COMMANDS = {"build": cmd_build, "describe": cmd_describe, "simulate": cmd_simulate, "report": cmd_report,
            "scenario": cmd_scenario, "calibrate": cmd_calibrate, "convergence": cmd_convergence,
            "sweep": cmd_sweep, "robustness": cmd_robustness, "optimize": cmd_optimize, "compare": cmd_compare,
            "animate": cmd_animate, "view": cmd_view, "plot": cmd_plot, "sensitivity": cmd_sensitivity}


def _silence_stdout() -> None:
    """After a broken pipe (``cranegen ... | head``), send the rest of stdout nowhere.

    Otherwise Python's final flush fails again and prints "Exception ignored".
    """
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # stdout is not a file (e.g. captured in tests)
        pass


def _sigterm_as_interrupt():
    """Make SIGTERM (a scheduler's or a container's stop) end a command as Ctrl-C does: results kept, exit 130.

    Only in the process that runs the command: a worker forked from it (a
    process pool) is stopped by SIGTERM as usual.  Returns the previous
    handler (None where signals cannot be set: not the main thread).
    """
    import signal

    owner = os.getpid()

    def handler(signum, frame):
        if os.getpid() != owner:
            signal.signal(signal.SIGTERM, signal.SIG_DFL)
            os.kill(os.getpid(), signal.SIGTERM)
            return
        raise KeyboardInterrupt("SIGTERM")

    try:
        return signal.signal(signal.SIGTERM, handler)
    except ValueError:
        return None


def main(argv=None) -> int:
    """Run the command line ``argv`` (default ``sys.argv[1:]``); return the exit code.

    Every failure ends here as one message on stderr and its exit code
    (see the module docstring); a traceback only for an internal error
    with ``CRANEGEN_DEBUG=1``.
    """
    previous = _sigterm_as_interrupt()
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
        print("cranegen: interrupted (Ctrl-C or SIGTERM); the files written before it are kept; "
              "run the same command again to redo it (a sweep goes on where it stopped)", file=sys.stderr)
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
    finally:
        if previous is not None:  # main() called from a script or a test leaves the handler as it was
            import signal

            signal.signal(signal.SIGTERM, previous)
