"""Commands that draw runs and models: ``animate``, ``view``, ``plot``."""

from __future__ import annotations

from pathlib import Path

from ..errors import UserError
from ..files import writable_dir
from .options import _print_json, _say


def _package_model_file(folder: Path | None) -> Path | None:
    """The model file a package was built from (None: the built-in crane's)."""
    if folder is None:
        return None
    copy = Path(folder) / "model.toml"  # what `cranegen build --model FILE -o DIR` copies beside the code
    return copy if copy.is_file() else None


def _run_drawings(args, runs) -> list[dict]:
    """The drawing of each run's variant, at its parameters, from the model of --model/--generated (or the built-in)."""
    from ..engine.variant import import_package
    from ..packages import resolve
    from ..model.drawing import drawing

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
    from ..study.view.runs import read_run

    if args.out.suffix.lower() != ".html":
        raise UserError(f"cranegen animate -o {args.out}: the output is one HTML file (allowed: a name ending .html)")
    writable_dir(args.out.parent if str(args.out.parent) else Path("."), "-o/--out folder")
    runs = [read_run(r) for r in args.runs]
    drawings = _run_drawings(args, runs)
    from ..study.view.scenes import animate

    info = animate(runs, drawings, args.out, fps=args.fps)
    if args.json:
        _print_json(info)
    _say(args, f"wrote {info['html']} ({info['bytes'] / 1e6:.1f} MB, {info['frames']} frames at {info['fps']:g} "
               f"per simulated second; open it in a browser, offline)")
    return 0


def cmd_view(args) -> int:
    from ..engine.statics import solve_statics
    from ..engine.variant import import_package
    from ..packages import resolve
    from ..model.drawing import drawing
    from ..model.file.reader import builtin_names, builtin_path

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
    from ..study.view.scenes import view

    info = view(drawings, qs, out, out.with_suffix(".png"), f"{name}: {', '.join(chosen)} at static equilibrium")
    if args.json:
        _print_json(info)
    _say(args, f"wrote {info['html']} and {info['png']}")
    return 0


def cmd_plot(args) -> int:
    from ..study.view.runs import read_run

    runs = [read_run(r) for r in args.runs]
    out = writable_dir(args.out or runs[0].folder, "-o/--out")
    from ..study.view.figures import plot_runs

    files = plot_runs(runs, out, args.signal, None if args.signal else _run_drawings(args, runs))
    if args.json:
        _print_json({"files": [str(f) for f in files]})
    _say(args, "wrote " + ", ".join(str(f) for f in files))
    return 0
