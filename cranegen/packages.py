"""Which generated package a command or a script runs: built-in, a folder, or a model file.

* ``cranegen.load()`` — the built-in crane (``cranegen.generated``);
* ``cranegen.load("DIR")`` — a package written by ``cranegen build --model FILE -o DIR``;
* ``cranegen.load("FILE.toml")`` — a model file, built on first use into the
  cache (``$CRANEGEN_CACHE/packages/<name>-<hash>``) and reused while the
  file, its base, the tool versions and the generator's own sources are unchanged.

Each returns the package with its modules as attributes (``pkg.lumped``).
The command line's ``--model FILE`` and ``--generated DIR`` go through
:func:`resolve`; the study runs the package's
:class:`~cranegen.study.cycle.machine.Machine` (``Machine.load(folder)``).  This module
sits with the command line, above every layer: it is the one place that
may both build (codegen) and run (engine).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
from pathlib import Path

from . import __version__
from .errors import UserError


def _generator_digest() -> bytes:
    """sha256 of the generator's own sources (model, codegen, templates): a changed generator is another package."""
    root = Path(__file__).resolve().parent
    from .codegen.emit import TEMPLATES

    h = hashlib.sha256()
    files = sorted([*(root / "model").rglob("*.py"), *(root / "model").rglob("*.toml"), *(root / "codegen").rglob("*.py"),
                    *Path(TEMPLATES).glob("*.in.*")])
    for f in files:
        h.update(f.name.encode() + b"\0" + f.read_bytes())
    return h.digest()


def _model_digest(model_path: Path) -> tuple[str, str]:
    """The model's name, and a sha256 over the file, the file it extends (if any), the tool versions and the
    generator's sources.  Reading the file checks it: a bad file is a UserError before anything is built."""
    import casadi
    import sympy

    from .model.file.reader import extended_file, read_model_file

    name = read_model_file(model_path).name
    h = hashlib.sha256()
    for part in (__version__, sympy.__version__, casadi.__version__):
        h.update(part.encode() + b"\0")
    h.update(_generator_digest())
    h.update(model_path.read_bytes())
    base = extended_file(model_path)
    if base is not None:
        h.update(b"\0extends\0" + base.read_bytes())
    return name, h.hexdigest()[:16]


def package_for_model(model_path: str | Path, log=None) -> Path:
    """The folder of the package built from ``model_path``: from the cache, or built into it now."""
    from .codegen.build import build
    from .engine.compiler import cache_dir

    model_path = Path(model_path)
    name, digest = _model_digest(model_path)
    folder = cache_dir() / "packages" / f"{name}-{digest}"
    if (folder / "__init__.py").is_file():
        return folder
    folder.parent.mkdir(parents=True, exist_ok=True)
    if log:
        log(f"building {model_path} into {folder} (once per model file)")
    tmp = Path(tempfile.mkdtemp(prefix=".build-", dir=folder.parent))
    try:
        build(tmp, model_path)
        try:
            os.replace(tmp, folder)  # atomic: a half-built package is never seen
        except OSError:  # another process published it first
            if not (folder / "__init__.py").is_file():
                raise
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return folder


def resolve(model: str | Path | None = None, generated: str | Path | None = None, log=None) -> Path | None:
    """The package folder for ``--model FILE`` or ``--generated DIR`` (None: the built-in package)."""
    if model is not None and generated is not None:
        raise UserError("give --model FILE or --generated DIR, not both")
    if model is not None:
        return package_for_model(model, log)
    if generated is not None:
        return Path(generated)
    return None


def load(path: str | Path | None = None):
    """The generated package of ``path``: None (built-in), a package folder, or a model file (``.toml``).

    Examples
    --------
    >>> pkg = cranegen.load("my-crane")          # doctest: +SKIP
    >>> pkg.VARIANTS, pkg.lumped.mass_matrix(pkg.lumped.INITIAL_GUESS)   # doctest: +SKIP
    """
    from .engine.variant import import_package

    if path is not None and Path(path).is_file():
        return import_package(package_for_model(path))
    if path is not None and str(path).endswith(".toml"):
        raise UserError(f"model file {str(path)!r} does not exist")
    return import_package(path)

