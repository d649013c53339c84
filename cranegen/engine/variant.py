"""Load the generated functions of a variant: compiled C, or CasADi's own VM.

On first use the variant's C source is compiled into the content-keyed cache
(:mod:`cranegen.engine.compile`).  Single calls go through ``casadi.external`` on
that library; the RK4 block is called through ``ctypes`` so a whole block of
steps costs one call.  With no C compiler, the serialized functions shipped
beside the C are evaluated by CasADi itself, with a one-line warning: slower,
but the same numbers.

A cached library that fails to load (truncated, corrupt) is rebuilt once.
"""

from __future__ import annotations

import ctypes
import hashlib
import sys
from pathlib import Path

import casadi as ca
import numpy as np

from . import compile as cc

_P_DOUBLE = ctypes.POINTER(ctypes.c_double)


class GeneratedCodeMismatch(RuntimeError):
    """The files of a generated unit do not belong together or to the model."""


def residual_columns(names) -> list[int]:
    """Indices of the constraint residuals ``Phi_*`` (not their rates) among output names."""
    return [i for i, n in enumerate(names) if n.startswith("Phi_") and not n.startswith("Phi_dot")]


def _as_ptr(a: np.ndarray):
    return a.ctypes.data_as(_P_DOUBLE)


class CompiledVariant:
    """The functions of one generated module, evaluated in C when possible."""

    def __init__(self, namespace: dict):
        self.ns = namespace
        self.variant = namespace["VARIANT"]
        self.dir = Path(namespace["__file__"]).resolve().parent
        self.c_file = self.dir / f"{self.variant}.c"
        self.ser_file = self.dir / f"{self.variant}.casadi"
        self.parameter_names = tuple(namespace["PARAMETERS"])
        self.defaults = np.array([v[0] for v in namespace["PARAMETERS"].values()], dtype=float)
        self.nx = len(namespace["STATE"])
        self.ny = len(namespace["OUTPUTS"])
        self._functions: dict | None = None
        self._lib = None
        self.backend = None  # "c" or "casadi"

    # -- loading ---------------------------------------------------------------
    def _verify_sources(self) -> None:
        for fname, want in self.ns["SOURCE_SHA256"].items():
            path = self.dir / fname
            if not path.exists():
                raise GeneratedCodeMismatch(f"generated file {path.name} is missing: run `cranegen build`")
            if hashlib.sha256(path.read_bytes()).hexdigest() != want:
                raise GeneratedCodeMismatch(
                    f"generated file {path.name} does not match {self.variant}.py: run `cranegen build`")

    def load(self) -> None:
        if self._functions is not None:
            return
        self._verify_sources()
        roles = list(self.ns["FUNCTIONS"])
        try:
            lib_path = cc.compile_library(self.c_file)
        except cc.CompilerUnavailable:
            print(f"cranegen: no C compiler found (set CC); evaluating {self.variant} with CasADi's own "
                  f"virtual machine (slower, same results)", file=sys.stderr)
            fns = ca.StringDeserializer(self.ser_file.read_text().strip()).unpack()
            self._functions = {r: f for r, f in zip(roles, fns)}
            self.backend = "casadi"
            return
        for attempt in (0, 1):
            try:
                self._lib = ctypes.CDLL(str(lib_path))
                self._functions = {r: ca.external(f"{self.variant}_{r}", str(lib_path)) for r in roles}
                break
            except (OSError, RuntimeError):
                if attempt:
                    raise
                # corrupt or truncated cache entry: rebuild it, do not crash
                lib_path = cc.compile_library(self.c_file, force=True)
        fn = getattr(self._lib, f"{self.variant}_rk4_block")
        fn.restype = ctypes.c_longlong
        fn.argtypes = [_P_DOUBLE, ctypes.c_double, ctypes.c_longlong, ctypes.c_double, ctypes.c_longlong,
                       ctypes.c_longlong, _P_DOUBLE, ctypes.c_double, _P_DOUBLE, _P_DOUBLE]
        self._rk4 = fn
        self.backend = "c"

    def function(self, role: str) -> ca.Function:
        self.load()
        return self._functions[role]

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
        """Advance ``x`` in place by ``n_out`` intervals of ``substeps`` RK4 steps.

        Returns ``(n_done, X, Y)``: intervals completed, and the state and
        outputs after each interval (rows).  ``n_done < n_out`` means the
        state became non-finite or a constraint residual exceeded
        ``max_residual`` during interval ``n_done`` (whose row is written).
        """
        self.load()
        X = np.empty((n_out, self.nx))
        Y = np.empty((n_out, self.ny))
        p = np.ascontiguousarray(p, dtype=float)
        if self.backend == "c":
            assert x.flags.c_contiguous and x.dtype == np.float64
            n = self._rk4(_as_ptr(x), t0, step0, h, substeps, n_out, _as_ptr(p), max_residual,
                          _as_ptr(X), _as_ptr(Y))
            return int(n), X, Y
        return self._rk4_casadi(x, t0, step0, h, substeps, n_out, p, max_residual, X, Y)

    def _rk4_casadi(self, x, t0, step0, h, substeps, n_out, p, max_residual, X, Y):
        if not hasattr(self, "_step"):
            rhs = self._functions["rhs"]
            xs, ts, hs, ps = ca.MX.sym("x", self.nx), ca.MX.sym("t"), ca.MX.sym("h"), ca.MX.sym("p", p.size)
            k1 = rhs(xs, ts, ps)
            k2 = rhs(xs + hs / 2 * k1, ts + hs / 2, ps)
            k3 = rhs(xs + hs / 2 * k2, ts + hs / 2, ps)
            k4 = rhs(xs + hs * k3, ts + hs, ps)
            self._step = ca.Function("rk4", [xs, ts, hs, ps], [xs + hs / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
        outputs = self._functions["outputs"]
        phi = residual_columns(self.ns["OUTPUTS"])
        for i in range(n_out):
            for s in range(substeps):
                t = t0 + (step0 + i * substeps + s) * h
                x[:] = np.asarray(self._step(x, t, h, p)).ravel()
            X[i] = x
            Y[i] = np.asarray(outputs(x, t0 + (step0 + (i + 1) * substeps) * h, p)).ravel()
            if not np.all(np.isfinite(x)) or not np.all(np.abs(Y[i, phi]) <= max_residual):
                return i, X, Y
        return n_out, X, Y


def bind_module(namespace: dict) -> None:
    """Give a generated module its functions (called at the end of the module)."""
    cv = CompiledVariant(namespace)
    namespace["_compiled"] = cv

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
        """``(r, ṙ, r̈)`` of the drives d1..d4 at time ``t`` (s)."""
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
