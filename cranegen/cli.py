"""The ``cranegen`` command line.

Exit codes: 0 success, 1 ``build --check`` found differences, 2 bad input
(the message says what, where, and what is allowed), 3 numerical failure
(results up to that moment are kept), 130 interrupted.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

from . import __version__
from .errors import NumericalFailure, UserError
from .model import VARIANTS


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error as a UserError (exit code 2, no traceback)."""

    def error(self, message):
        raise UserError(f"{self.prog}: {message} (see `{self.prog} --help`)")


def _common(parser, json_flag=True):
    parser.add_argument("-q", "--quiet", action="store_true", help="print only errors (and --json output)")
    if json_flag:
        parser.add_argument("--json", action="store_true", help="print a machine-readable JSON result")


def _variant(value: str) -> str:
    if value not in VARIANTS:
        import difflib

        close = difflib.get_close_matches(value, VARIANTS, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise argparse.ArgumentTypeError(f"unknown variant {value!r}{hint} (allowed: {', '.join(VARIANTS)})")
    return value


def _positive(what: str):
    def parse(value: str) -> float:
        try:
            v = float(value)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{what} must be a number, got {value!r}") from None
        if not math.isfinite(v) or v <= 0:
            raise argparse.ArgumentTypeError(f"{what} must be a finite number > 0, got {value!r}")
        return v

    return parse


def _assignment(value: str) -> tuple[str, float]:
    name, sep, num = value.partition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"--set expects NAME=VALUE, got {value!r}")
    try:
        return name.strip(), float(num)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--set {name}: value must be a number, got {num!r}") from None


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="cranegen", description="Derive, compile and simulate the dynamics of a knuckle-boom crane "
                                             "with three load models (Materials 2022, 15, 8156).")
    p.add_argument("--version", action="version", version=f"cranegen {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    b = sub.add_parser("build", help="regenerate generated/ (derive, lower, emit)")
    b.add_argument("--check", action="store_true", help="build into a temporary folder and fail if anything differs")
    b.add_argument("--out", type=Path, help="output folder (default: the project's generated/)")
    _common(b)

    d = sub.add_parser("describe", help="print the kinematic tree, supports, ropes, cut joints and drives")
    d.add_argument("variant", type=_variant, help=f"load variant: {', '.join(VARIANTS)}")
    _common(d)

    s = sub.add_parser("simulate", help="statics, then the work cycle with RK4; writes timeseries and summary")
    s.add_argument("variant", type=_variant, help=f"load variant: {', '.join(VARIANTS)}")
    s.add_argument("--mass", type=_positive("--mass"), help="load mass in kg (default 1000)")
    _scenario_options(s)
    s.add_argument("--step", type=_positive("--step"), help="RK4 step in s (default 1e-3 lumped, 1e-4 rigid)")
    s.add_argument("-o", "--out", type=Path, help="output folder (default results/<variant>_<mass>kg)")
    _common(s)

    r = sub.add_parser("report", help="the six cases of the paper: tables 2-4 and figures 3-8")
    _scenario_options(r)
    r.add_argument("-o", "--out", type=Path, default=Path("results"), help="output folder (default results/)")
    r.add_argument("--jobs", type=int, help="parallel runs (default: number of cores)")
    _common(r)

    sc = sub.add_parser("scenario", help="the default scenario as TOML, to start a file from")
    sc.add_argument("--print-default", action="store_true", help="write the default scenario to stdout")
    sc.add_argument("--check", type=Path, metavar="FILE", help="validate a scenario file")

    c = sub.add_parser("calibrate", help="tune the phase durations to the paper's lumped 1000 kg maxima")
    _scenario_options(c)
    c.add_argument("--budget", type=int, default=400, help="simulations for the global search (default 400)")
    c.add_argument("--seed", type=int, default=1, help="random seed of the global search")
    c.add_argument("-o", "--out", type=Path, default=Path("results/calibration.json"), help="result file")
    _common(c)

    cv = sub.add_parser("convergence", help="indicators at h = 1e-3 ... 5e-5: which step does a question need")
    cv.add_argument("variant", type=_variant, help=f"load variant: {', '.join(VARIANTS)}")
    cv.add_argument("--mass", type=_positive("--mass"), help="load mass in kg (default 1000)")
    cv.add_argument("--steps", type=_positive("--steps"), nargs="+", default=[1e-3, 5e-4, 2e-4, 1e-4, 5e-5],
                    help="steps in s (default 1e-3 5e-4 2e-4 1e-4 5e-5)")
    _scenario_options(cv)
    _common(cv)
    return p


def _scenario_options(parser):
    parser.add_argument("--scenario", type=Path, help="TOML scenario file (see `cranegen scenario --print-default`)")
    parser.add_argument("--set", type=_assignment, action="append", default=[], metavar="NAME=VALUE",
                        help="override a runtime parameter (SI), repeatable; e.g. --set outrigger_kz=2e6")


def _scenario(args):
    from .runtime.scenario import default_scenario, load_scenario

    sc = load_scenario(args.scenario) if args.scenario else default_scenario()
    changes = {}
    if getattr(args, "mass", None) is not None:
        changes["load"] = {"mass_kg": args.mass}
    if args.set:
        changes["parameters"] = dict(args.set)
    return sc.with_changes(changes, "command line") if changes else sc


def _say(args, *text):
    if not getattr(args, "quiet", False) and not getattr(args, "json", False):
        print(*text)


def cmd_build(args) -> int:
    from . import build as b

    if args.check:
        t0 = time.perf_counter()
        differ = b.check(args.out)
        if args.json:
            print(json.dumps({"up_to_date": not differ, "differ": differ, "seconds": time.perf_counter() - t0}))
        if differ:
            print(f"cranegen build --check: generated code is out of date; these files differ from a fresh build: "
                  f"{', '.join(differ)}. Run `cranegen build` and commit generated/.", file=sys.stderr)
            return 1
        _say(args, f"generated/ is up to date ({time.perf_counter() - t0:.1f} s)")
        return 0
    t0 = time.perf_counter()
    timings = b.build(args.out, progress=lambda v, t: _say(
        args, f"  {v:<7} derive {t['derive']:.2f} s, lower {t['lower']:.2f} s, emit {t['emit']:.2f} s"))
    total = time.perf_counter() - t0
    if args.json:
        print(json.dumps({"seconds": total, "timings": timings}))
    _say(args, f"built {', '.join(VARIANTS)} into {args.out or b.default_output_dir()} in {total:.1f} s")
    return 0


def cmd_describe(args) -> int:
    from .describe import describe, format_text
    from .model import build_model

    desc = describe(build_model(args.variant))
    print(json.dumps(desc, indent=2) if args.json else format_text(desc))
    return 0


def _write_partial_and_fail(run, out):
    from .runtime.simulate import write_run

    write_run(run, out)
    raise NumericalFailure(f"{run.failure}; results up to t = {run.t[-1]:.3f} s are in {out}")


def cmd_simulate(args) -> int:
    from .runtime.simulate import simulate, write_run

    sc = _scenario(args)
    out = args.out or Path("results") / f"{args.variant}_{sc.mass:g}kg"
    run = simulate(args.variant, sc, step=args.step, progress=not args.quiet and not args.json)
    if not run.complete:
        if run.failure.startswith("interrupted"):
            write_run(run, out)
            print(f"cranegen: {run.failure}; results so far are in {out}", file=sys.stderr)
            return 130
        _write_partial_and_fail(run, out)
    s = write_run(run, out)
    if args.json:
        print(json.dumps({k: s[k] for k in ("variant", "mass_kg", "step_s", "wall_time_s", "audit", "phases")}
                         | {"out": str(out)}, indent=2))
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
    from .runtime.report import run_report

    sc = _scenario(args)
    if args.jobs is not None and args.jobs < 1:
        raise UserError(f"--jobs must be at least 1, got {args.jobs}")
    t0 = time.perf_counter()
    s = run_report(args.out, sc, jobs=args.jobs, log=lambda text: _say(args, text))
    wall = time.perf_counter() - t0
    if args.json:
        print(json.dumps({"out": str(args.out), "wall_time_s": wall, "files": s["files"]}, indent=2))
    _say(args, f"\nwrote tables and figures to {args.out}/ in {wall:.1f} s")
    return 0


def cmd_scenario(args) -> int:
    from .runtime.scenario import default_scenario, load_scenario

    if args.check:
        load_scenario(args.check)
        print(f"{args.check}: valid")
        return 0
    if not args.print_default:
        raise UserError("cranegen scenario: say --print-default or --check FILE")
    sys.stdout.write(default_scenario().to_toml())
    return 0


def cmd_calibrate(args) -> int:
    from .runtime.calibrate import calibrate

    sc = _scenario(args)
    result = calibrate(sc, budget=args.budget, seed=args.seed, out=args.out,
                       log=(lambda *a: None) if (args.quiet or args.json) else print)
    if args.json:
        print(json.dumps(result, indent=2))
    return 0


def cmd_convergence(args) -> int:
    from .runtime.convergence import convergence_study, format_study

    sc = _scenario(args)
    study = convergence_study(args.variant, sc, args.steps, log=(lambda *a: None) if args.quiet or args.json else
                              (lambda text: print(text, file=sys.stderr)))
    print(json.dumps(study, indent=2) if args.json else format_study(study))
    return 0


COMMANDS = {"build": cmd_build, "describe": cmd_describe, "simulate": cmd_simulate, "report": cmd_report,
            "scenario": cmd_scenario, "calibrate": cmd_calibrate, "convergence": cmd_convergence}


def main(argv=None) -> int:
    from .runtime.compiled import GeneratedCodeMismatch

    try:
        args = build_parser().parse_args(argv)
        if not args.command:
            build_parser().print_help()
            return 2
        return COMMANDS[args.command](args)
    except UserError as err:
        print(f"cranegen: error: {err}", file=sys.stderr)
        return 2
    except GeneratedCodeMismatch as err:
        print(f"cranegen: error: {err}", file=sys.stderr)
        return 2
    except NumericalFailure as err:
        print(f"cranegen: numerical failure: {err}", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print("cranegen: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
