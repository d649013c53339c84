"""``cranegen fmu``: the parser of the command and its handler (docs/fmu.md)."""

from __future__ import annotations

import time
from pathlib import Path

from ..errors import UserError
from ..generated import VARIANTS  # data only: no CasADi, no SymPy
from .options import _common, _machine, _model_options, _print_json, _say


def fmu_parser(sub) -> None:
    """Add ``cranegen fmu VARIANT [--model FILE | --generated DIR] -o FILE.fmu`` to the subparsers ``sub``."""
    f = sub.add_parser("fmu", help="an FMI 2.0 Co-Simulation FMU of one load variant (linux64 binary and "
                                    "its C sources)")
    f.add_argument("variant", help=f"load variant: {', '.join(VARIANTS)} for the built-in crane")
    _model_options(f)
    f.add_argument("-o", "--out", type=Path, required=True, metavar="FILE.fmu", help="the FMU to write")
    f.add_argument("--native", action="store_true",
                   help="build the library for this machine's CPU (-march=native; runs only on CPUs with its "
                        "instruction set). The portable default already runs an x86-64-v3 copy of the step "
                        "where the CPU has AVX2, as fast on this machine (docs/fmu.md); the numbers are the same")
    _common(f)


def _fmu_path(value: Path) -> Path:
    if value.suffix != ".fmu":
        raise UserError(f"cranegen fmu -o {value}: an FMU file name ends in .fmu (e.g. -o {value.stem or 'crane'}.fmu)")
    if value.is_dir():
        raise UserError(f"cranegen fmu -o {value}: is a folder; -o names the .fmu file to write")
    if value.parent != Path("") and value.parent.exists() and not value.parent.is_dir():
        raise UserError(f"cranegen fmu -o {value}: {value.parent} is a file, not a folder")
    return value


def cmd_fmu(args) -> int:
    if args.model is not None and args.generated is not None:
        raise UserError("cranegen fmu: give --model FILE or --generated DIR, not both")
    out = _fmu_path(args.out)
    machine = _machine(args)
    from ..study.fmu import build_fmu

    out.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    info = build_fmu(machine.module(args.variant), out, portable=not args.native)
    info["seconds"] = time.perf_counter() - t0
    if args.json:
        _print_json(info)
    else:
        _say(args, f"{out}: {args.variant}, {info['variables']} variables, {info['bytes'] / 1e3:.0f} kB "
                   f"({info['seconds']:.1f} s)")
    return 0
