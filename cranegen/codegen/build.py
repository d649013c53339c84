"""``cranegen build``: describe → derive → lower → emit (→ compile on first use).

::

    model   = build_model(variant)     # stage 1: the crane and load as data
    deriv   = derive(model)            # stage 2: SymPy Lagrange equations
    funcs   = FunctionSet(deriv)       # stage 3: CasADi functions, registered
    emit(funcs, out_dir)               # stage 4: C and the Python module
    compile_library(c_file)            # stage 5: at first import, cached

``check`` builds into a temporary directory and compares byte by byte.
:func:`serialized_functions` runs stages 1–3 for one variant and returns the
functions in CasADi's text serialization, for evaluation without a compiler.
"""

from __future__ import annotations

import filecmp
import tempfile
import time
from pathlib import Path

from ..errors import UserError
from ..spec.crane import VARIANTS, build_model
from .derive import derive
from .emit import emit, emit_package_init, serialized
from .functions import FunctionSet

REPO_GENERATED = Path(__file__).resolve().parents[2] / "generated"
GENERATED_SUFFIXES = (".py", ".c")


def default_output_dir() -> Path:
    """The ``generated/`` folder of the source tree.

    An installed package has none; writing into site-packages would change
    an installation behind the package manager's back, so that is an error.
    """
    if REPO_GENERATED.is_dir():
        return REPO_GENERATED
    raise UserError("cranegen build: no source tree's generated/ folder here (installed package); "
                    "pass -o DIR to write the generated code into DIR")


def function_set(variant: str) -> FunctionSet:
    """Stages 1–3 for one variant: the registered CasADi functions."""
    return FunctionSet(derive(build_model(variant)))


def serialized_functions(variant: str) -> str:
    """The registered functions of ``variant`` in CasADi's text serialization.

    The functions are packed by ``casadi.StringSerializer`` in the order of
    the generated module's ``FUNCTIONS``, followed by a newline; unpack with
    ``casadi.StringDeserializer(text.strip()).unpack()``.  Deterministic: the
    same model and tool versions give the same text.  Takes a few seconds.
    """
    if variant not in VARIANTS:
        raise UserError(f"unknown load variant {variant!r}; choose one of {', '.join(VARIANTS)}")
    return serialized(function_set(variant))


def build(out_dir: Path | None = None, variants=VARIANTS, progress=None) -> dict:
    """Regenerate ``out_dir``; return timings in seconds per stage and variant."""
    out_dir = Path(out_dir) if out_dir else default_output_dir()
    timings: dict = {}
    for variant in variants:
        t0 = time.perf_counter()
        model = build_model(variant)  # stage 1: the machine as data
        t1 = time.perf_counter()
        deriv = derive(model)  # stage 2: SymPy equations of motion
        t2 = time.perf_counter()
        funcs = FunctionSet(deriv)  # stage 3: lowered to CasADi and registered
        t3 = time.perf_counter()
        emit(funcs, out_dir)  # stage 4: <variant>.c and <variant>.py
        t4 = time.perf_counter()
        timings[variant] = {"describe": t1 - t0, "derive": t2 - t1, "lower": t3 - t2, "emit": t4 - t3}
        if progress:
            progress(variant, timings[variant])
    emit_package_init(out_dir, list(VARIANTS))
    return timings


def generated_files(directory: Path) -> list[str]:
    """The generated files in ``directory``: every ``*.py`` and ``*.c``, sorted."""
    return sorted(p.name for p in Path(directory).iterdir()
                  if p.is_file() and not p.name.startswith(".") and p.suffix in GENERATED_SUFFIXES)


def check(out_dir: Path | None = None) -> list[str]:
    """Files that differ between ``out_dir`` and a fresh build (empty: up to date)."""
    out_dir = Path(out_dir) if out_dir else default_output_dir()
    with tempfile.TemporaryDirectory(prefix="cranegen-check-") as tmp:
        build(Path(tmp))
        fresh, have = generated_files(Path(tmp)), generated_files(out_dir) if out_dir.is_dir() else []
        differ = sorted(set(fresh) ^ set(have))
        for name in sorted(set(fresh) & set(have)):
            if not filecmp.cmp(Path(tmp) / name, out_dir / name, shallow=False):
                differ.append(name)
    return sorted(differ)
