"""``cranegen build``: describe → derive → lower → emit (→ compile on first use).

::

    model   = build_model(variant)     # stage 1: the crane and load as data
    deriv   = derive(model)            # stage 2: SymPy Lagrange equations
    funcs   = FunctionSet(deriv)       # stage 3: CasADi functions, registered
    emit(funcs, out_dir)               # stage 4: C, serialized functions, module
    compile_library(c_file)            # stage 5: at first import, cached

``check`` builds into a temporary directory and compares byte by byte.
"""

from __future__ import annotations

import filecmp
import tempfile
import time
from pathlib import Path

from .derive import derive
from .emit import emit, emit_package_init
from .functions import FunctionSet
from ..spec.model import VARIANTS, build_model

REPO_GENERATED = Path(__file__).resolve().parents[2] / "generated"


def default_output_dir() -> Path:
    """The ``generated/`` folder of the source tree (or the installed package)."""
    if REPO_GENERATED.is_dir():
        return REPO_GENERATED
    from .. import generated  # installed: the package maps generated/ to cranegen.generated

    return Path(generated.__file__).parent


def build(out_dir: Path | None = None, variants=VARIANTS, progress=None) -> dict:
    """Regenerate ``out_dir``; return timings in seconds per stage and variant."""
    out_dir = Path(out_dir) if out_dir else default_output_dir()
    timings: dict = {}
    for variant in variants:
        t0 = time.perf_counter()
        model = build_model(variant)  # stage 1
        t1 = time.perf_counter()
        deriv = derive(model)  # stage 2
        t2 = time.perf_counter()
        funcs = FunctionSet(deriv)  # stage 3
        t3 = time.perf_counter()
        emit(funcs, out_dir)  # stage 4
        t4 = time.perf_counter()
        timings[variant] = {"describe": t1 - t0, "derive": t2 - t1, "lower": t3 - t2, "emit": t4 - t3}
        if progress:
            progress(variant, timings[variant])
    emit_package_init(out_dir, list(VARIANTS))
    return timings


def generated_files(directory: Path) -> list[str]:
    return sorted(p.name for p in Path(directory).iterdir()
                  if p.is_file() and not p.name.startswith(".") and p.suffix in (".py", ".c", ".casadi"))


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
