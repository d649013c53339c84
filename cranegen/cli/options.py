"""Options, argument types and small helpers shared by the commands of :mod:`cranegen.cli`."""

from __future__ import annotations

import argparse
import math
import re
import sys
from pathlib import Path

from ..errors import UserError, did_you_mean
from ..files import to_json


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


class _OldSpelling(argparse.Action):
    """An old option name kept for one release: it sets the new option's value and says so on stderr.

    Hidden from ``--help`` (``help=argparse.SUPPRESS``), so the help shows one spelling per option.
    """

    def __init__(self, option_strings, dest, new: str = "", **kwargs):
        self.new = new
        super().__init__(option_strings, dest, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        print(f"cranegen: {option_string} is the old spelling of {self.new}, kept for one release; "
              f"write {self.new} {values}", file=sys.stderr)
        setattr(namespace, self.dest, values)


def _workers_option(parser, what: str) -> None:
    """``--workers N`` (at least 1) on ``parser`` or a mutually exclusive group; ``--jobs`` is its old spelling.

    Every command that runs work in parallel takes the same option: ``what`` says what a worker is there.
    """
    parser.add_argument("--workers", type=_count(), metavar="N", dest="workers", help=what)
    parser.add_argument("--jobs", type=_count(), metavar="N", dest="workers", action=_OldSpelling, new="--workers",
                        help=argparse.SUPPRESS)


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
    from ..packages import resolve
    from ..study.cycle.machine import Machine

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


def _power_of_two(low: int = 2, high: int = 2 ** 20):
    """argparse type: a power of 2 from ``low`` to ``high`` (a Sobol sample's size: it balances at 2^k points)."""
    def parse(value: str) -> int:
        try:
            v = int(value)
        except ValueError:
            v = None
        if v is None or not low <= v <= high or v & (v - 1):
            raise argparse.ArgumentTypeError(f"must be a power of 2 from {low} to {high} (Sobol samples balance at "
                                             f"2^k points: 2, 4, 8, ...), got {value!r}")
        return v

    return parse


#: endings of the files cranegen writes or reads: an -o DIR that ends so is a file name given by mistake
FILE_SUFFIXES = (".csv", ".json", ".jsonl", ".md", ".png", ".html", ".parquet", ".npz", ".toml", ".txt")


def _folder(value: str) -> Path:
    """argparse type of ``-o DIR``: a folder; a new path ending like a file (``results.json``) is refused.

    ``-o`` is a folder on every command (``calibrate -o`` once took a file): writing a folder called
    ``calibration.json`` would be a silent surprise.  An existing folder of any name is accepted; an
    existing file is left to :func:`cranegen.files.writable_dir`, whose message names it as a file.
    """
    path = Path(value)
    if path.suffix.lower() in FILE_SUFFIXES and not path.exists():  # an existing file: writable_dir says so
        raise argparse.ArgumentTypeError(f"{value!r} names a file ({path.suffix}); -o/--out takes a folder, "
                                         f"the command writes its files inside it (e.g. {str(path.with_suffix(''))!r})")
    return path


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


def _scenario_options(parser):
    parser.add_argument("--scenario", type=Path, metavar="FILE",
                        help="TOML scenario file (see `cranegen scenario --print-default`)")
    parser.add_argument("--set", type=_assignment, action="append", default=[], metavar="NAME=VALUE",
                        help="override a runtime parameter (SI), repeatable; e.g. --set outrigger_kz=2e6")


def _scenario(args, machine):
    """The scenario of a command for ``machine``: the file (or the default), then --mass and --set on top."""
    from ..study.cycle.scenario import default_scenario, load_scenario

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


def _say(args, *text, flush: bool = False):
    if not getattr(args, "quiet", False) and not getattr(args, "json", False):
        print(*text, flush=flush)


def _progress(args) -> bool:
    """Whether a command shows progress on stderr: not with ``-q`` or ``--json`` (a bar, or timed lines off a terminal)."""
    return not getattr(args, "quiet", False) and not getattr(args, "json", False)


def _keeps(args, kept) -> None:
    """What an interrupt of this command leaves behind, for the one interrupt message of :func:`cranegen.cli.main`.

    ``kept``: the text, or a function that returns it (called after the work stopped: it may look at the disk).
    """
    args.kept = kept


def _keep_options(parser) -> None:
    """--keep FORMAT / --no-timeseries: which time-series files a run writes beside its summary.json."""
    keep = parser.add_mutually_exclusive_group()
    keep.add_argument("--keep", choices=("csv", "npz"), action="append", metavar="FORMAT",
                      help="time-series files to write: csv, npz (repeatable; default both)")
    keep.add_argument("--no-timeseries", action="store_true", help="write no time series, only summary.json")


def _kept(args) -> tuple[str, ...]:
    return () if args.no_timeseries else tuple(dict.fromkeys(args.keep)) if args.keep else ("csv", "npz")


def _default_results(module) -> Path:
    """``results/<model>`` for a generated module: runs of different model files never overwrite each other."""
    return Path("results") / str(module.MODEL_NAME)
