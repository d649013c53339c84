"""The two ways of evaluating a generated unit: compiled C, or CasADi's own virtual machine.

* :class:`CBackend` — the variant's C source compiled into the content-keyed
  cache (:mod:`cranegen.engine.compile`).  Single calls go through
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

Both back ends offer ``name``, ``functions`` (role → ``casadi.Function``)
and ``rk4_block`` with the same arguments and results.
"""

from __future__ import annotations

import ctypes
import hashlib
import sys
from pathlib import Path

import casadi as ca
import numpy as np

from ..io import write_atomic
from . import compile as cc

_P_DOUBLE = ctypes.POINTER(ctypes.c_double)


def _as_ptr(a: np.ndarray):
    return a.ctypes.data_as(_P_DOUBLE)


class CBackend:
    """The generated C of one variant, compiled and loaded.

    Parameters
    ----------
    c_file : the variant's generated C source
    variant : its name (the prefix of every exported symbol)
    roles : the function roles the module declares (``FUNCTIONS``)
    """

    name = "c"

    def __init__(self, c_file: Path, variant: str, roles):
        lib_path = cc.compile_library(c_file)  # raises CompilerUnavailable
        for attempt in (0, 1):
            try:
                self.library = ctypes.CDLL(str(lib_path))
                self.functions = {r: ca.external(f"{variant}_{r}", str(lib_path)) for r in roles}
                break
            except (OSError, RuntimeError):
                if attempt:
                    raise
                # corrupt or truncated cache entry: rebuild it, do not crash
                lib_path = cc.compile_library(c_file, force=True)
        self.library_path = lib_path
        fn = getattr(self.library, f"{variant}_rk4_block")
        fn.restype = ctypes.c_longlong
        fn.argtypes = [_P_DOUBLE, ctypes.c_double, ctypes.c_longlong, ctypes.c_double, ctypes.c_longlong,
                       ctypes.c_longlong, _P_DOUBLE, ctypes.c_double, _P_DOUBLE, _P_DOUBLE]
        self._rk4 = fn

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
    """

    name = "casadi"

    def __init__(self, functions: dict, phi: slice):
        self.functions = functions
        self._phi = phi
        self._step = None

    @classmethod
    def for_module(cls, namespace: dict) -> "CasadiBackend":
        """The serialized functions of a generated module, from the cache or regenerated into it."""
        fns = ca.StringDeserializer(_serialized_text(namespace).strip()).unpack()
        start, stop = namespace["OUTPUT_SLICES"]["Phi"]
        return cls(dict(zip(namespace["FUNCTIONS"], fns)), slice(start, stop))

    def _rk4_step(self, nx: int, n_p: int) -> ca.Function:
        """One classical RK4 step ``x + h/6 (k1 + 2 k2 + 2 k3 + k4)`` over the ``rhs`` function."""
        if self._step is None:
            rhs = self.functions["rhs"]
            xs, ts, hs, ps = ca.MX.sym("x", nx), ca.MX.sym("t"), ca.MX.sym("h"), ca.MX.sym("p", n_p)
            k1 = rhs(xs, ts, ps)
            k2 = rhs(xs + hs / 2 * k1, ts + hs / 2, ps)
            k3 = rhs(xs + hs / 2 * k2, ts + hs / 2, ps)
            k4 = rhs(xs + hs * k3, ts + hs, ps)
            self._step = ca.Function("rk4", [xs, ts, hs, ps], [xs + hs / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
        return self._step

    def rk4_block(self, x, t0, step0, h, substeps, n_out, p, max_residual, X, Y) -> int:
        """The same stepping as the C block, in CasADi (time from integers, no accumulated rounding)."""
        step = self._rk4_step(x.size, p.size)
        outputs = self.functions["outputs"]
        for i in range(n_out):
            for s in range(substeps):
                t = t0 + (step0 + i * substeps + s) * h
                x[:] = np.asarray(step(x, t, h, p)).ravel()
            X[i] = x
            Y[i] = np.asarray(outputs(x, t0 + (step0 + (i + 1) * substeps) * h, p)).ravel()
            if not np.all(np.isfinite(x)) or not np.all(np.abs(Y[i, self._phi]) <= max_residual):
                return i
        return n_out


def open_backend(namespace: dict, c_file: Path):
    """The C back end if a compiler is available, else the CasADi one with a one-line warning."""
    try:
        return CBackend(c_file, namespace["VARIANT"], list(namespace["FUNCTIONS"]))
    except cc.CompilerUnavailable:
        print(f"cranegen: no C compiler found (set CC); evaluating {namespace['VARIANT']} with CasADi's own "
              f"virtual machine (slower, same results)", file=sys.stderr)
        return CasadiBackend.for_module(namespace)
