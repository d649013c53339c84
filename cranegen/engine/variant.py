"""The functions of a generated module, bound to a back end on first use.

A generated module (``cranegen.generated.<variant>``) is data — names,
units, slices, drives, phases, parameters — plus one last line that hands
its namespace to :func:`bind_module`.  That gives it ``mass_matrix``,
``dynamics``, ``accelerations``, … and ``rk4_block``, evaluated by the
back end of :mod:`cranegen.engine.backends` (compiled C, or CasADi's virtual
machine without a compiler), chosen on the first call.  The engine reads the
module's declarations only, never the model that produced it.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import sys
from pathlib import Path

import numpy as np

from ..errors import GeneratedCodeMismatch, UserError


class CompiledVariant:
    """The functions of one generated module; ``backend`` is chosen on the first :meth:`load`."""

    def __init__(self, namespace: dict):
        self.ns = namespace
        self.variant = namespace["VARIANT"]
        self.dir = Path(namespace["__file__"]).resolve().parent
        self.parameter_names = tuple(namespace["PARAMETERS"])
        self.defaults = np.array([v[0] for v in namespace["PARAMETERS"].values()], dtype=float)
        self.nx = len(namespace["STATE"])
        self.ny = len(namespace["OUTPUTS"])
        self.backend = None  # a CBackend or CasadiBackend after load()

    # -- loading ---------------------------------------------------------------
    def _verify_sources(self) -> None:
        for fname, want in self.ns["SOURCE_SHA256"].items():
            path = self.dir / fname
            if not path.exists():
                raise GeneratedCodeMismatch(f"generated file {path.name} is missing: run `cranegen build`")
            if hashlib.sha256(path.read_bytes()).hexdigest() != want:
                raise GeneratedCodeMismatch(
                    f"generated file {path.name} does not match {self.variant}.py: run `cranegen build`")

    def load(self):
        """Choose and open the back end (compiling the C on first use); return it."""
        if self.backend is None:
            from .backends import open_backend  # imports CasADi: only when something is evaluated

            self._verify_sources()
            self.backend = open_backend(self.ns, self.dir)
        return self.backend

    def function(self, role: str):
        """The ``casadi.Function`` of ``role`` (one of ``FUNCTIONS``)."""
        return self.load().functions[role]

    # -- parameters ------------------------------------------------------------
    def parameters(self, p=None, **overrides) -> np.ndarray:
        """The parameter vector: defaults, then ``p`` (vector or mapping), then keywords."""
        out = self.defaults.copy()
        if p is not None:
            if isinstance(p, dict):
                overrides = {**p, **overrides}
            else:
                arr = np.asarray(p, dtype=float).ravel()
                if arr.shape != out.shape:
                    raise ValueError(f"parameter vector has {arr.size} entries, expected {out.size}")
                out = arr.copy()
        for name, value in overrides.items():
            try:
                out[self.parameter_names.index(name)] = float(value)
            except ValueError:
                raise KeyError(f"unknown parameter {name!r} of variant {self.variant}") from None
        return out

    def call(self, role: str, *args):
        res = self.function(role)(*args)
        res = res if isinstance(res, (list, tuple)) else [res]
        out = [np.array(r.full()) for r in res]
        return [o.ravel() if o.shape[1] == 1 else o for o in out]

    # -- time stepping ---------------------------------------------------------
    def rk4_block(self, x: np.ndarray, t0: float, step0: int, h: float, substeps: int, n_out: int,
                  p: np.ndarray, max_residual: float = np.inf):
        """Advance ``x`` in place by ``n_out`` intervals of ``substeps`` RK4 steps of ``h`` (s).

        Returns ``(n_done, X, Y)``: intervals completed, and the state and
        outputs after each interval (rows).  ``n_done < n_out`` means the
        state became non-finite or a constraint residual exceeded
        ``max_residual`` during interval ``n_done`` (whose row is written).
        """
        backend = self.load()
        X = np.empty((n_out, self.nx))
        Y = np.empty((n_out, self.ny))
        p = np.ascontiguousarray(p, dtype=float)
        n = backend.rk4_block(x, t0, step0, h, substeps, n_out, p, max_residual, X, Y)
        return n, X, Y


def bind_module(namespace: dict) -> None:
    """Give a generated module its functions (called on the module's last line)."""
    cv = CompiledVariant(namespace)
    namespace["compiled"] = cv

    def parameters(p=None, **overrides):
        """Parameter vector from defaults, an optional vector or mapping, and keywords (SI)."""
        return cv.parameters(p, **overrides)

    def mass_matrix(q, p=None):
        """Mass matrix ``M(q)`` (n×n), ``M_jk = Σ_i tr(T_i,j H_i T_i,kᵀ)``."""
        return cv.call("mass_matrix", q, cv.parameters(p))[0]

    def dynamics(q, qd, t, p=None):
        """``(M, f, C, d)`` of the paper's block system ``M q̈ + Cᵀλ = f``, ``C q̈ = d``."""
        return tuple(cv.call("dynamics", q, qd, t, cv.parameters(p)))

    def accelerations(q, qd, t, p=None):
        """``(q̈, λj, λd)`` by the structured solve of the block system."""
        return tuple(cv.call("accelerations", q, qd, t, cv.parameters(p)))

    def coriolis(q, qd, p=None):
        """``(e, Q)``: Coriolis/gyroscopic/centrifugal terms and applied forces, ``f = Q − e``."""
        return tuple(cv.call("coriolis", q, qd, cv.parameters(p)))

    def constraints(q, qd, t, p=None):
        """``(Φ, Φ̇)``: cut-joint and drive residuals and their rates."""
        return tuple(cv.call("constraints", q, qd, t, cv.parameters(p)))

    def drive_reference(t, p=None):
        """``(r, ṙ, r̈)`` of the model's drives (``DRIVES``, in order) at time ``t`` (s)."""
        return tuple(cv.call("drive_reference", t, cv.parameters(p)))

    def energy(q, qd, p=None):
        """``(E_kinetic, E_load)`` in J."""
        return tuple(float(v[0]) for v in cv.call("energy", q, qd, cv.parameters(p)))

    def outputs(x, t, p=None):
        """The recorded quantities ``OUTPUTS`` at state ``x`` and time ``t``."""
        return cv.call("outputs", x, t, cv.parameters(p))[0]

    def statics(z, p=None):
        """``(residual, jacobian)`` of the statics equations in ``z = [q; λ]``."""
        return tuple(cv.call("statics", z, cv.parameters(p)))

    for fn in (parameters, mass_matrix, dynamics, accelerations, coriolis, constraints, drive_reference,
               energy, outputs, statics):
        fn.__module__ = namespace["__name__"]
        namespace[fn.__name__] = fn
    namespace["rk4_block"] = cv.rk4_block
    namespace["function"] = cv.function


BUILTIN_PACKAGE = "cranegen.generated"


def import_package(directory: str | Path | None = None):
    """The generated package in ``directory`` (default: ``cranegen.generated``), its modules imported.

    A package built with ``cranegen build --model FILE -o DIR`` is imported
    under a private name derived from its absolute path, so that two
    packages never meet in ``sys.modules``; its modules are attributes of the
    returned package (``pkg.lumped``).  A UserError says what is missing.
    Which package a run uses is always said by the caller: there is no
    process-wide "active" package.
    """
    if directory is None:
        pkg = importlib.import_module(BUILTIN_PACKAGE)
    else:
        folder = Path(directory).resolve()
        init = folder / "__init__.py"
        if not folder.is_dir():
            raise UserError(f"generated package {str(directory)!r} does not exist; build one with "
                            f"`cranegen build --model FILE -o {directory}`")
        if not init.is_file():
            raise UserError(f"{str(directory)!r} is not a generated package (it has no __init__.py); build one "
                            f"with `cranegen build --model FILE -o {directory}`")
        name = "cranegen_package_" + hashlib.sha256(str(folder).encode()).hexdigest()[:16]
        pkg = sys.modules.get(name)
        if pkg is None:
            spec = importlib.util.spec_from_file_location(name, init, submodule_search_locations=[str(folder)])
            pkg = importlib.util.module_from_spec(spec)
            sys.modules[name] = pkg
            try:
                spec.loader.exec_module(pkg)
            except BaseException:
                del sys.modules[name]
                raise
        if not isinstance(getattr(pkg, "VARIANTS", None), tuple):
            raise UserError(f"{str(directory)!r} is not a generated package (its __init__.py declares no "
                            f"VARIANTS); build one with `cranegen build --model FILE -o {directory}`")
    for variant in pkg.VARIANTS:
        _import_variant(pkg.__name__, variant)
    return pkg


def variants(package=None) -> tuple[str, ...]:
    """The variants of ``package`` (an imported generated package; default: the built-in one)."""
    return tuple((package or importlib.import_module(BUILTIN_PACKAGE)).VARIANTS)


def _import_variant(package: str, variant: str):
    try:
        return importlib.import_module(f"{package}.{variant}")
    except ImportError as err:
        raise UserError(f"no generated code for variant {variant!r} ({err}); run `cranegen build`") from None


def load_variant(variant: str, package=None):
    """The generated module of ``variant`` in ``package`` (default: the built-in one); a UserError names
    the allowed ones."""
    package = package or importlib.import_module(BUILTIN_PACKAGE)
    allowed = variants(package)
    if variant not in allowed:
        raise UserError(f"unknown variant {variant!r} (allowed: {', '.join(allowed)})")
    return _import_variant(package.__name__, variant)
