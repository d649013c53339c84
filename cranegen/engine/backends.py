"""The two ways of evaluating a generated unit: compiled C, or CasADi's own virtual machine.

* :class:`CBackend` — the variant's C sources compiled into the content-keyed
  cache (:mod:`cranegen.engine.compiler`), the units a run needs at once and in
  parallel, the inspection unit on first use.  Single calls go through
  ``casadi.external`` on the library; the RK4 block is called through
  ``ctypes``, so a whole block of steps costs one call.  A cached library
  that fails to load (truncated, corrupt) is rebuilt once.
* :class:`CasadiBackend` — with no C compiler: the same functions,
  serialized by CasADi and evaluated by its virtual machine (slower, same
  numbers), with RK4 written over them in CasADi.

The serialized functions are not shipped (they are 5–6 MB per variant): on
first need they are regenerated into the cache, keyed by the model
fingerprint, the C source and the CasADi version.  That one step runs the
code generator (SymPy), lazily and only without a C compiler — the single
place where the engine reaches back into :mod:`cranegen.codegen`, allowed by
``tests/test_layers.py``.

Both back ends offer ``name``, ``functions`` (role → ``casadi.Function``),
``differentiable`` (a role whose reverse derivative is available to CasADi's
automatic differentiation) and ``rk4_block`` with the same arguments and
results.
"""

from __future__ import annotations

import ctypes
import hashlib
import sys
from pathlib import Path

import casadi as ca
import numpy as np

from ..files import write_atomic
from . import compiler as cc

_P_DOUBLE = ctypes.POINTER(ctypes.c_double)


def _as_ptr(a: np.ndarray):
    return a.ctypes.data_as(_P_DOUBLE)


#: the roles a run needs: the units holding them are compiled when the back end opens
RUN_ROLES = ("rhs", "outputs", "statics")
#: roles a run calls a few times (the statics solve, inspection): a unit holding only these is
#: compiled without optimisation (:data:`cranegen.engine.compiler.OPTIMIZATION_LEVELS`)
COLD_ROLES = ("statics", "mass_matrix", "dynamics", "coriolis", "constraints", "accelerations", "energy")


def optimization_of(roles) -> str:
    """The optimisation level of a unit holding ``roles``: "-O0" if all are :data:`COLD_ROLES`, else "-O2"."""
    return "-O0" if set(roles) <= set(COLD_ROLES) else "-O2"


class _CompiledUnit:
    """One translation unit of a variant: its C file, compiled and loaded on first use."""

    def __init__(self, c_file: Path, variant: str, roles: tuple[str, ...]):
        self.c_file, self.variant, self.roles = c_file, variant, tuple(roles)
        self.optimization = optimization_of(self.roles)
        self.library = None  # ctypes.CDLL once loaded
        self.path = None
        self.functions: dict = {}

    def open(self, lib_path: Path | None = None) -> None:
        """Load the library (compiling it if not cached); a corrupt cache entry is rebuilt once."""
        if self.library is not None:
            return
        lib_path = lib_path or cc.compile_library(self.c_file, optimization=self.optimization)  # or CompilerUnavailable
        for attempt in (0, 1):
            try:
                library = ctypes.CDLL(str(lib_path))
                self.functions = {r: ca.external(f"{self.variant}_{r}", str(lib_path)) for r in self.roles}
                break
            except (OSError, RuntimeError):
                if attempt:
                    raise
                # corrupt or truncated cache entry: rebuild it, do not crash
                lib_path = cc.compile_library(self.c_file, force=True, optimization=self.optimization)
        self.library, self.path = library, lib_path


class _LazyFunctions(dict):
    """role -> ``casadi.Function``; a role of a unit not yet compiled compiles it on first access."""

    def __init__(self, units: list[_CompiledUnit]):
        super().__init__()
        self._unit_of = {}
        for u in units:  # a role held twice (the adjoint unit's) is served by its first unit
            for role in u.roles:
                self._unit_of.setdefault(role, u)

    def __missing__(self, role):
        unit = self._unit_of[role]  # KeyError for a role the module does not have
        unit.open()
        self.update(unit.functions)
        return unit.functions[role]

    def __contains__(self, role):
        return role in self._unit_of

    def __iter__(self):
        return iter(self._unit_of)

    def __len__(self):
        return len(self._unit_of)

    def keys(self):
        return self._unit_of.keys()


class CBackend:
    """The generated C of one variant, compiled and loaded.

    The variant's C comes in translation units (``C_UNITS`` of the module):
    those that a run needs (:data:`RUN_ROLES`) are compiled together, in
    parallel, when the back end opens; the inspection unit (mass matrix,
    dynamics, ...) when one of its functions is first called.

    Parameters
    ----------
    directory : the folder of the generated module
    variant : its name (the prefix of every exported symbol)
    units : C file name -> the roles it holds (``C_UNITS``); the first holds the RK4 block
    """

    name = "c"

    def __init__(self, directory: Path, variant: str, units: dict, adjoint_unit: str | None = None,
                 batch_unit: str | None = None):
        self._batch_file = Path(directory) / batch_unit if batch_unit else None
        self._batch = None  # the batched RK4 block once compiled (ctypes function)
        self.variant = variant
        self.units = [_CompiledUnit(Path(directory) / f, variant, roles) for f, roles in units.items()
                      if f != adjoint_unit]
        self._adjoint = _CompiledUnit(Path(directory) / adjoint_unit, variant, units[adjoint_unit]) \
            if adjoint_unit else None
        eager = [u for u in self.units if set(u.roles) & set(RUN_ROLES)]
        for unit, path in zip(eager, cc.compile_libraries([u.c_file for u in eager],
                                                          [u.optimization for u in eager])):
            unit.open(path)
        self.functions = _LazyFunctions(self.units)
        for u in eager:
            self.functions.update(u.functions)
        hot = self.units[0]
        fn = getattr(hot.library, f"{variant}_rk4_block")
        fn.restype = ctypes.c_longlong
        fn.argtypes = [_P_DOUBLE, ctypes.c_double, ctypes.c_longlong, ctypes.c_double, ctypes.c_longlong,
                       ctypes.c_longlong, _P_DOUBLE, ctypes.c_double, _P_DOUBLE, _P_DOUBLE]
        self._rk4 = fn

    @property
    def batch_lanes(self) -> int:
        """Runs the batched block advances at once (0: the module has no batched unit)."""
        return self._open_batch()[1] if self._batch_file is not None else 0

    def _open_batch(self):
        if self._batch is None:  # compiled on first use: a single run never waits for it
            library = ctypes.CDLL(str(cc.compile_library(self._batch_file, optimization="-O2")))
            fn = getattr(library, f"{self.variant}_rk4_batch")
            fn.restype = ctypes.c_longlong
            fn.argtypes = [_P_DOUBLE, ctypes.c_double, ctypes.c_longlong, ctypes.c_double, ctypes.c_longlong,
                           ctypes.c_longlong, _P_DOUBLE, ctypes.c_double, _P_DOUBLE, _P_DOUBLE,
                           ctypes.POINTER(ctypes.c_longlong)]
            self._batch = (library, int(getattr(library, f"{self.variant}_batch_lanes")()), fn)
        return self._batch

    def rk4_batch(self, x, t0, step0, h, substeps, n_out, p, max_residual, X, Y, got) -> int:
        """The batched RK4 block (``templates/rk4_batch.in.c``): lanes side by side in the last axis.

        ``x`` (nx, lanes) in place, ``p`` (np, lanes), ``X`` (n_out, nx, lanes), ``Y`` (n_out, ny, lanes),
        ``got`` (lanes,) int64: the intervals each lane completed.  Returns the intervals written.
        """
        _, lanes, fn = self._open_batch()
        for a in (x, p, X, Y, got):
            assert a.flags.c_contiguous and a.shape[-1] == lanes
        return int(fn(_as_ptr(x), t0, step0, h, substeps, n_out, _as_ptr(p), max_residual, _as_ptr(X), _as_ptr(Y),
                      got.ctypes.data_as(ctypes.POINTER(ctypes.c_longlong))))

    def library_of(self, role: str) -> ctypes.CDLL:
        """The loaded library (``ctypes``) of the unit that serves ``role``, compiled on first use: its
        exported ``<variant>_<role>`` is what a compiled loop calls (:mod:`cranegen.engine.driven`)."""
        self.functions[role]  # opens the unit (KeyError for a role the module does not have)
        return self.functions._unit_of[role].library

    def differentiable(self, role: str) -> ca.Function:
        """``role`` from the adjoint unit: a ``casadi.Function`` whose reverse mode is compiled code.

        The unit is compiled on first use (it is the largest: each function
        with its adjoint, ``adj1_<name>``, which ``casadi.external`` finds by
        name and uses for reverse-mode differentiation).
        """
        if self._adjoint is None or role not in self._adjoint.roles:
            raise KeyError(f"the generated module has no differentiable {role!r}")
        self._adjoint.open()
        return self._adjoint.functions[role]

    def rk4_block(self, x, t0, step0, h, substeps, n_out, p, max_residual, X, Y) -> int:
        """Run the compiled RK4 block (see ``templates/rk4_block.in.c``); fills ``X``, ``Y`` in place."""
        assert x.flags.c_contiguous and x.dtype == np.float64
        return int(self._rk4(_as_ptr(x), t0, step0, h, substeps, n_out, _as_ptr(p), max_residual,
                             _as_ptr(X), _as_ptr(Y)))


def serialized_cache_path(namespace: dict) -> Path:
    """Where the serialized functions of a generated module are cached.

    The key covers the model (its fingerprint), the generated C (which the
    functions must equal) and the CasADi version (the serialization format).
    """
    h = hashlib.sha256()
    for part in (namespace["MODEL_FINGERPRINT"], *sorted(namespace["SOURCE_SHA256"].values()), ca.__version__):
        h.update(part.encode())
    return cc.cache_dir() / f"{namespace['VARIANT']}-{h.hexdigest()[:24]}.casadi"


def _serialized_text(namespace: dict) -> str:
    path = serialized_cache_path(namespace)
    if path.is_file():
        return path.read_text()
    # The one reach back into the generator: only without a C compiler, once per cache.
    from ..codegen.build import package_model, serialized_functions

    folder = Path(namespace["__file__"]).resolve().parent
    text = serialized_functions(namespace["VARIANT"], package_model(folder), namespace["MODEL_FINGERPRINT"])
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, text)
    return text


class CasadiBackend:
    """The variant's functions evaluated by CasADi's virtual machine.

    Parameters
    ----------
    functions : role → ``casadi.Function`` (the serialized functions, in ``FUNCTIONS`` order)
    phi : slice of the constraint residuals Φ among the outputs
    stage_offset : the module's ``RK4_STAGE_OFFSET``: the first and last RK4 stages sit this fraction of
        the step inside it, as in its C block
    """

    name = "casadi"
    batch_lanes = 0  # no batched block: many runs are stepped one at a time

    def __init__(self, functions: dict, phi: slice, stage_offset: float):
        self.functions = functions
        self._phi = phi
        self._edge = stage_offset
        self._step = None

    @classmethod
    def for_module(cls, namespace: dict) -> "CasadiBackend":
        """The serialized functions of a generated module, from the cache or regenerated into it."""
        fns = ca.StringDeserializer(_serialized_text(namespace).strip()).unpack()
        start, stop = namespace["OUTPUT_SLICES"]["Phi"]
        return cls(dict(zip(namespace["FUNCTIONS"], fns)), slice(start, stop), namespace["RK4_STAGE_OFFSET"])

    def differentiable(self, role: str) -> ca.Function:
        """``role`` itself: CasADi differentiates its own expression graph."""
        return self.functions[role]

    def _rk4_step(self, nx: int, n_p: int) -> ca.Function:
        """One classical RK4 step ``x + h/6 (k1 + 2 k2 + 2 k3 + k4)`` over the ``rhs`` function.

        ``t1`` and ``t4`` are the times of the first and the last stage, the right
        limit of the step's start and the left limit of its end (the module's
        ``RK4_STAGE_OFFSET``, as in the C block, ``templates/rk4_block.in.c``).
        """
        if self._step is None:
            rhs = self.functions["rhs"]
            xs, ts, hs, t1, t4, ps = (ca.MX.sym("x", nx), ca.MX.sym("t"), ca.MX.sym("h"), ca.MX.sym("t1"),
                                      ca.MX.sym("t4"), ca.MX.sym("p", n_p))
            k1 = rhs(xs, t1, ps)
            k2 = rhs(xs + hs / 2 * k1, ts + hs / 2, ps)
            k3 = rhs(xs + hs / 2 * k2, ts + hs / 2, ps)
            k4 = rhs(xs + hs * k3, t4, ps)
            self._step = ca.Function("rk4", [xs, ts, hs, t1, t4, ps],
                                     [xs + hs / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
        return self._step

    def rk4_block(self, x, t0, step0, h, substeps, n_out, p, max_residual, X, Y) -> int:
        """The same stepping as the C block, in CasADi (time from integers, no accumulated rounding)."""
        step = self._rk4_step(x.size, p.size)
        outputs = self.functions["outputs"]
        for i in range(n_out):
            for s in range(substeps):
                t = t0 + (step0 + i * substeps + s) * h
                t_first = t + self._edge * h
                t_last = t0 + (step0 + i * substeps + s + 1) * h - self._edge * h
                x[:] = np.asarray(step(x, t, h, t_first, t_last, p)).ravel()
            X[i] = x
            Y[i] = np.asarray(outputs(x, t0 + (step0 + (i + 1) * substeps) * h, p)).ravel()
            if not np.all(np.isfinite(x)) or not np.all(np.abs(Y[i, self._phi]) <= max_residual):
                return i
        return n_out


def open_backend(namespace: dict, directory: Path):
    """The C back end if a compiler is available, else the CasADi one with a one-line warning."""
    try:
        return CBackend(directory, namespace["VARIANT"], namespace["C_UNITS"], namespace.get("ADJOINT_UNIT"),
                        namespace.get("BATCH_UNIT"))
    except cc.CompilerUnavailable:
        print(f"cranegen: no C compiler found (set CC); evaluating {namespace['VARIANT']} with CasADi's own "
              f"virtual machine (slower, same results)", file=sys.stderr)
        return CasadiBackend.for_module(namespace)
