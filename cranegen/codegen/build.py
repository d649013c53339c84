"""``cranegen build``: describe → derive → lower → emit (→ compile on first use).

::

    model   = read_model_file(path).model(variant)   # stage 1: the crane and load as data
    deriv   = derive(model)            # stage 2: SymPy Lagrange equations
    funcs   = FunctionSet(deriv)       # stage 3: CasADi functions, registered
    emit(funcs, out_dir)               # stage 4: C and the Python module
    compile_library(c_file)            # stage 5: at first import, cached

The model is a model file (default: the paper's crane shipped in
``cranegen/model/models``).  A package built from any other file carries a
copy of it, ``model.toml``, so that it can be rebuilt and checked from
itself alone.  ``check`` builds into a temporary directory and compares byte
by byte.  :func:`serialized_functions` runs stages 1–3 for one variant and
returns the functions in CasADi's text serialization, for evaluation
without a compiler.
"""

from __future__ import annotations

import filecmp
import shutil
import tempfile
import time
from pathlib import Path

from ..errors import GeneratedCodeMismatch, UserError
from ..model.describe import describe, fingerprint as description_fingerprint
from ..model.file.reader import MODEL_COPY, ModelFile, builtin_path, extended_file, package_model, read_model_file
from .derive import derive
from .emit import emit, emit_package_init, serialized
from .function_registry import FunctionSet

REPO_GENERATED = Path(__file__).resolve().parents[2] / "generated"
GENERATED_SUFFIXES = (".py", ".c", ".toml")


def default_output_dir() -> Path:
    """The ``generated/`` folder of the source tree.

    An installed package has none; writing into site-packages would change
    an installation behind the package manager's back, so that is an error.
    """
    if REPO_GENERATED.is_dir():
        return REPO_GENERATED
    raise UserError("cranegen build: no source tree's generated/ folder here (installed package); "
                    "pass -o DIR to write the generated code into DIR")


def model_fingerprint(model) -> str:
    """The fingerprint a generated module of ``model`` declares (``MODEL_FINGERPRINT``)."""
    return description_fingerprint(describe(model))


def function_set(variant: str, model: ModelFile | None = None) -> FunctionSet:
    """Stages 1–3 for one variant: the registered CasADi functions."""
    model = model or read_model_file()
    return FunctionSet(derive(model.model(variant)))


def serialized_functions(variant: str, model_path: Path | None = None, fingerprint: str | None = None) -> str:
    """The registered functions of ``variant`` in CasADi's text serialization.

    The functions are packed by ``casadi.StringSerializer`` in the order of
    the generated module's ``FUNCTIONS``, followed by a newline; unpack with
    ``casadi.StringDeserializer(text.strip()).unpack()``.  Deterministic: the
    same model and tool versions give the same text.  Takes a few seconds.
    ``fingerprint``, if given, is the model fingerprint the functions must
    have (a generated module's ``MODEL_FINGERPRINT``): a model file changed
    since the build is a GeneratedCodeMismatch, not silently other numbers.
    """
    fs = function_set(variant, read_model_file(model_path))
    if fingerprint is not None and model_fingerprint(fs.D.model) != fingerprint:
        raise GeneratedCodeMismatch(f"the model file {Path(model_path or builtin_path()).name} no longer matches "
                                    f"the generated {variant}.py (it changed since the build): rebuild with "
                                    f"`cranegen build`")
    return serialized(fs)


def build(out_dir: Path | None = None, model_path: Path | None = None, variants=None, progress=None) -> dict:
    """Build the package of model file ``model_path`` (default: the built-in crane) into ``out_dir``.

    Returns timings in seconds per stage and variant.  ``variants`` builds
    a subset (default: every load variant of the file, in its order).
    """
    out_dir = Path(out_dir) if out_dir else default_output_dir()
    timings: dict = {}
    t0 = time.perf_counter()
    model = read_model_file(model_path)  # stage 1: the machine as data, checked
    read_s = time.perf_counter() - t0
    for variant in variants or model.variants:
        t0 = time.perf_counter()
        m = model.model(variant)
        t1 = time.perf_counter()
        deriv = derive(m)  # stage 2: SymPy equations of motion
        t2 = time.perf_counter()
        funcs = FunctionSet(deriv)  # stage 3: lowered to CasADi and registered
        t3 = time.perf_counter()
        emit(funcs, out_dir)  # stage 4: <variant>.c and <variant>.py
        t4 = time.perf_counter()
        timings[variant] = {"describe": read_s + t1 - t0, "derive": t2 - t1, "lower": t3 - t2, "emit": t4 - t3}
        read_s = 0.0
        if progress:
            progress(variant, timings[variant])
    copy = out_dir / MODEL_COPY
    if model_path is not None and Path(model_path).resolve() != builtin_path().resolve():
        emit_package_init(out_dir, list(model.variants), model.name)
        if Path(model_path).resolve() != copy.resolve():
            shutil.copyfile(model_path, copy)
        base = extended_file(model_path)
        if base is not None and base.parent != builtin_path().parent and base.resolve() != (out_dir / base.name).resolve():
            shutil.copyfile(base, out_dir / base.name)  # the copy's `extends` names its sibling
    else:
        emit_package_init(out_dir, list(model.variants))
        if copy.exists():
            copy.unlink()  # a package of the built-in model carries no copy
    return timings


def generated_files(directory: Path) -> list[str]:
    """The generated files in ``directory``: every ``*.py`` and ``*.c``, sorted."""
    return sorted(p.name for p in Path(directory).iterdir()
                  if p.is_file() and not p.name.startswith(".") and p.suffix in GENERATED_SUFFIXES)


def check(out_dir: Path | None = None, model_path: Path | None = None) -> list[str]:
    """Files that differ between ``out_dir`` and a fresh build (empty: up to date)."""
    out_dir = Path(out_dir) if out_dir else default_output_dir()
    with tempfile.TemporaryDirectory(prefix="cranegen-check-") as tmp:
        build(Path(tmp), model_path)
        fresh, have = generated_files(Path(tmp)), generated_files(out_dir) if out_dir.is_dir() else []
        differ = sorted(set(fresh) ^ set(have))
        for name in sorted(set(fresh) & set(have)):
            if not filecmp.cmp(Path(tmp) / name, out_dir / name, shallow=False):
                differ.append(name)
    return sorted(differ)
