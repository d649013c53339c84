"""Commands about the model itself: ``build``, ``describe``, ``scenario``."""

from __future__ import annotations

import sys
import time

from ..errors import UserError
from ..files import writable_dir
from .options import _check_variant, _machine, _print_json, _say


def cmd_build(args) -> int:
    from ..codegen import build as b

    if args.model is not None and args.out is None:
        raise UserError(f"cranegen build --model {args.model}: say where the package goes with -o DIR "
                        f"(generated/ holds the built-in crane only)")
    if args.model is not None:
        from ..model.file.reader import read_model_file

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
    from ..model.describe import describe, format_text
    from ..model.file.reader import read_model_file

    if args.model is not None and args.generated is not None:
        raise UserError("give --model FILE or --generated DIR, not both")
    path = args.model
    if args.generated is not None:
        from ..engine.variant import import_package
        from ..model.file.reader import package_model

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


def cmd_scenario(args) -> int:
    machine = _machine(args)
    from ..study.cycle.scenario import default_scenario, load_scenario

    if args.check:
        load_scenario(args.check, machine)
        _say(args, f"{args.check}: valid")
        return 0
    sys.stdout.write(default_scenario(machine).to_toml())
    return 0
