"""RK4 with the drive reference as data: runs of any drive profile.

The generated ``rhs_driven(x, u, p)`` is ``rhs`` with the drive reference
``u = [r; ṙ; r̈]`` (every drive, SI) as an input instead of the law of the
parameters.  Here it is stepped with the same classical RK4 as the compiled
block,

``x_{k+1} = x_k + h/6 (k1 + 2 k2 + 2 k3 + k4)``,

with the four stages at ``t_k + εh``, ``t_k + h/2`` (twice) and
``t_{k+1} − εh`` (ε the generated module's ``RK4_STAGE_OFFSET``), so a profile whose
acceleration jumps at a step boundary costs no order — the same stage times as
the law's runs, and with the same reference a driven run equals a law run to
rounding.

A run of a profile (:func:`cranegen.engine.run.run` with a ``reference``, ``simulate --drives``) on the C
back end is stepped by a compiled loop (``driven_block.c`` beside this file,
compiled into the engine's cache): the reference at every stage time of a
block of steps is computed once, vectorised (the profiles in numpy, the law's
drives by the generated ``drive_reference`` in C), and the loop calls the
generated ``rhs_driven`` and ``outputs_driven`` through function pointers —
the same operations as the CasADi graph below, so the same numbers to
rounding, at the speed of the law's compiled block (:class:`CompiledDriven`).

The optimiser's steps are one CasADi graph (``mapaccum`` over a block of steps,
:class:`DrivenStepper`): evaluated with numbers it is a run (the path without
a C compiler); evaluated on symbols (the optimiser's coefficients) CasADi
differentiates it, in reverse mode through the compiled adjoints of the
adjoint unit (:meth:`DrivenStepper.differentiable`).

Everything here reads the generated module's declarations only.
"""

from __future__ import annotations

import ctypes
import functools
import time
from pathlib import Path
from typing import TYPE_CHECKING, Callable

import numpy as np

from .initial import initial_state
from .integrate import BLOCK_SECONDS, Run, _progress_bar, record_blocks
from .statics import solve_statics

if TYPE_CHECKING:
    from .run import Grid

BLOCK_STEPS = 2000  # steps per CasADi call of a run: progress and Ctrl-C granularity


def stage_fractions(module) -> tuple[float, float, float, float]:
    """The four RK4 stage times of a step as fractions of h from its start: ``(ε, 1/2, 1/2, 1 − ε)``,
    ε the module's ``RK4_STAGE_OFFSET`` (the stages of its compiled block)."""
    edge = module.RK4_STAGE_OFFSET
    return (edge, 0.5, 0.5, 1.0 - edge)


def stage_times(module, t0: float, h: float, n: int, first: int = 0) -> np.ndarray:
    """``(n, 4)`` stage times (s) of steps ``first … first+n−1`` from ``t0`` (time from integers), at
    :func:`stage_fractions` of ``module``'s step."""
    k = np.arange(first, first + n, dtype=float)[:, None]
    return t0 + (k + np.asarray(stage_fractions(module))[None, :]) * h


class DrivenStepper:
    """RK4 steps over ``rhs_driven`` of one generated module.

    Parameters
    ----------
    module : generated variant module
    differentiable : take ``rhs_driven`` from the adjoint unit, so that CasADi's
        reverse mode runs compiled adjoints (the optimiser); otherwise from the
        driven unit (runs of a profile)
    """

    def __init__(self, module, differentiable: bool = False):
        import casadi as ca

        backend = module.compiled.load()
        self.module = module
        self.rhs = backend.differentiable("rhs_driven") if differentiable else backend.functions["rhs_driven"]
        self.energy = (backend.differentiable("mechanical_energy") if differentiable
                       else backend.functions["mechanical_energy"])
        self._backend = backend
        self.nx, self.nu, self.np = self.rhs.size1_in(0), self.rhs.size1_in(1), self.rhs.size1_in(2)
        x, U, h, p = ca.MX.sym("x", self.nx), ca.MX.sym("U", self.nu, 4), ca.MX.sym("h"), ca.MX.sym("p", self.np)
        k1 = self.rhs(x, U[:, 0], p)
        k2 = self.rhs(x + h / 2 * k1, U[:, 1], p)
        k3 = self.rhs(x + h / 2 * k2, U[:, 2], p)
        k4 = self.rhs(x + h * k3, U[:, 3], p)
        self.step = ca.Function("rk4_driven", [x, U, h, p], [x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)],
                                ["x", "U", "h", "p"], ["x_next"])
        self._blocks: dict[int, object] = {}
        self._recorded: dict[int, object] = {}

    def steps(self, n: int):
        """``F(x0, U, h, p) -> X``: ``n`` steps; ``U`` is ``nu × 4n`` (the stages of each step side by
        side), ``X`` is ``nx × n`` (the state after each step)."""
        if n not in self._blocks:
            self._blocks[n] = self.step.mapaccum(f"rk4_driven_{n}", n)
        return self._blocks[n]

    @property
    def outputs(self):
        """``outputs_driven`` (from the driven unit, compiled on first use: the optimiser needs none)."""
        return self._backend.functions["outputs_driven"]

    def recorded(self, n: int):
        """``outputs_driven`` over ``n`` states side by side (``nx × n`` states, ``nu × n`` references)."""
        if n not in self._recorded:
            self._recorded[n] = self.outputs.map(n)
        return self._recorded[n]


_P = ctypes.c_void_p
_INT = ctypes.c_longlong


@functools.lru_cache(maxsize=None)
def _helper_library():
    """The compiled ``driven_block.c`` (one library for every variant, cached by content)."""
    from . import compiler as cc

    lib = ctypes.CDLL(str(cc.compile_library(Path(__file__).with_name("driven_block.c"))))
    lib.cranegen_reference_many.restype = ctypes.c_int
    lib.cranegen_reference_many.argtypes = [_P, _P, _P, _P, _P, _P, _INT, _P, _INT, _P]
    lib.cranegen_rk4_driven.restype = _INT
    lib.cranegen_rk4_driven.argtypes = [_P, _P, _P, _P, _P, _P, _INT, _INT, _INT, _INT, _INT, _P, _P,
                                        ctypes.c_double, _INT, _INT, _P, _P, ctypes.c_double, _P, _P]
    return lib


def _ptr(a: np.ndarray) -> int:
    return a.ctypes.data


class CompiledDriven:
    """The compiled stepping of ``rhs_driven`` over the driven unit of a C back end (``driven_block.c``).

    Holds the unit's function pointers and one CasADi work area (not for use by two threads at once).
    """

    ROLES = ("rhs_driven", "outputs_driven", "drive_reference")

    def __init__(self, module):
        backend = module.compiled.load()
        lib = backend.library_of("rhs_driven")  # compiles the driven unit on first use
        v = module.VARIANT
        self.module = module
        self.nx, self.ny = len(module.STATE), len(module.OUTPUTS)
        self.nd = len(module.DRIVE_RECORDS)
        self.nu = 3 * self.nd
        self.phi = slice(*module.OUTPUT_SLICES["Phi"])
        self._fn = {r: ctypes.cast(getattr(lib, f"{v}_{r}"), ctypes.c_void_p).value for r in self.ROLES}
        sizes = []
        for r in self.ROLES:
            work = getattr(lib, f"{v}_{r}_work")
            work.restype = ctypes.c_int
            sz = [_INT() for _ in range(4)]
            if work(*map(ctypes.byref, sz)):
                raise RuntimeError(f"{v}_{r}_work failed")
            sizes.append([z.value for z in sz])
        n_arg, n_res, n_iw, n_w = (max(3, *col) for col in zip(*sizes))
        self._arg, self._res = (ctypes.c_void_p * n_arg)(), (ctypes.c_void_p * n_res)()
        self._iw, self._w = np.zeros(n_iw, dtype=np.int64), np.zeros(n_w)
        self._lib = _helper_library()

    def _work(self):
        return ctypes.addressof(self._arg), ctypes.addressof(self._res), _ptr(self._iw), _ptr(self._w)

    def law(self, times: np.ndarray, p: np.ndarray) -> np.ndarray:
        """The generated ``drive_reference(t, p)`` at ``times`` (any shape): ``(*shape, 3 × n_drives)``."""
        t = np.ascontiguousarray(np.asarray(times, dtype=float).ravel())
        p = np.ascontiguousarray(p, dtype=float)
        u = np.empty((t.size, self.nu))
        if self._lib.cranegen_reference_many(self._fn["drive_reference"], *self._work(), _ptr(t), t.size, _ptr(p),
                                             self.nd, _ptr(u)):
            raise RuntimeError(f"{self.module.VARIANT}_drive_reference failed")
        return u.reshape(*np.shape(times), self.nu)

    def steps(self, x: np.ndarray, U: np.ndarray, h: float, substeps: int, p: np.ndarray, U_rec: np.ndarray,
              max_residual: float) -> tuple[int, np.ndarray, np.ndarray]:
        """``len(U_rec)`` intervals of ``substeps`` RK4 steps from ``x`` (in place).

        ``U``: ``(n_steps, 4, nu)`` the reference at every stage; ``U_rec``: ``(n_out, nu)`` at the end
        of every interval.  Returns ``(got, X, Y)`` as the law's compiled block.
        """
        n_out = len(U_rec)
        assert x.flags.c_contiguous and x.dtype == np.float64 and U.shape == (n_out * substeps, 4, self.nu)
        U = np.ascontiguousarray(U, dtype=float)
        U_rec = np.ascontiguousarray(U_rec, dtype=float)
        p = np.ascontiguousarray(p, dtype=float)
        X, Y = np.empty((n_out, self.nx)), np.empty((n_out, self.ny))
        got = self._lib.cranegen_rk4_driven(self._fn["rhs_driven"], self._fn["outputs_driven"], *self._work(),
                                            self.nx, self.nu, self.ny, self.phi.start, self.phi.stop - self.phi.start,
                                            _ptr(x), _ptr(U), float(h), substeps, n_out, _ptr(p), _ptr(U_rec),
                                            float(max_residual), _ptr(X), _ptr(Y))
        if got < 0:
            raise MemoryError("cranegen_rk4_driven: out of memory")
        return int(got), X, Y


def compiled_driven(module) -> CompiledDriven | None:
    """:class:`CompiledDriven` of ``module``, or None on the CasADi back end (no C compiler)."""
    backend = module.compiled.load()
    return CompiledDriven(module) if getattr(backend, "name", "") == "c" else None


def _driven_run(module, p: np.ndarray, reference: Callable[[np.ndarray], np.ndarray], grid: Grid,
                max_residual: float, deadline: float | None, watch: Callable | None, *,
                initial: dict | None, x0: np.ndarray | None, q0: np.ndarray | None, progress,
                stepper: DrivenStepper | None) -> Run:
    """Statics (unless ``x0`` is given), then RK4 of ``rhs_driven`` along ``reference`` on ``grid``.

    The driven run of :func:`cranegen.engine.run.run`, whose docstring gives the arguments; recorded
    at ``t0 + k × record_interval``.
    """
    h, rec, t0 = float(grid.step), float(grid.record_interval), grid.t0
    substeps, n_total = grid.substeps, grid.intervals
    wall0 = time.perf_counter()
    fast = compiled_driven(module) if stepper is None else None
    stepper = stepper or (None if fast else DrivenStepper(module))
    statics = {}
    if x0 is None:
        st = solve_statics(module, p, q0=q0)
        x = initial_state(module, p, st.q, initial or {})
        statics = st.report(module.COORDINATES)
    else:
        x = np.array(x0, dtype=float)
    phi = slice(*module.OUTPUT_SLICES["Phi"])
    out_names = list(module.OUTPUTS)
    outputs = stepper.outputs if stepper else module.compiled.load().functions["outputs_driven"]
    y0 = np.asarray(outputs(x, reference(np.array(t0)), p)).ravel()
    # the compiled loop takes the law block's 0.25 s of simulated time per call; the CasADi graph 2000 steps
    per_block = max(1, (BLOCK_STEPS // substeps) if fast is None else int(round(BLOCK_SECONDS / rec)))
    bar = _progress_bar(n_total, f"{module.VARIANT} driven h={h:g}s", progress)
    current = np.ascontiguousarray(x, dtype=float).copy()

    def advance(done: int, k: int):
        nonlocal current
        n_steps = k * substeps
        T = stage_times(module, t0, h, n_steps, first=done * substeps)  # (n_steps, 4)
        U = reference(T)  # (n_steps, 4, nu)
        U_rec = reference(t0 + (done + 1 + np.arange(k)) * rec)  # (k, nu): at the recorded times
        if fast is not None:
            return fast.steps(current, U, h, substeps, p, U_rec, max_residual)  # current in place
        U = np.ascontiguousarray(U.transpose(2, 0, 1).reshape(stepper.nu, 4 * n_steps))
        X = np.asarray(stepper.steps(n_steps)(current, U, h, p))[:, substeps - 1::substeps].T  # (k, nx)
        Y = np.asarray(stepper.recorded(k)(X.T, U_rec.T, p)).T
        ok = np.isfinite(X).all(axis=1) & (np.abs(Y[:, phi]) <= max_residual).all(axis=1)
        current = X[-1].copy()
        return (k if ok.all() else int(np.argmin(ok))), X, Y

    rows_x, rows_y, done, status, failure = record_blocks(advance, n_total, per_block, lambda i: t0 + i * rec, module,
                                                          max_residual, bar, deadline, watch)
    rows_x.insert(0, x[None, :])
    rows_y.insert(0, y0[None, :])
    return Run(
        variant=module.VARIANT, step=h, t=t0 + np.arange(done + 1) * rec, X=np.vstack(rows_x),
        Y=np.vstack(rows_y), state_names=list(module.STATE), output_names=out_names,
        output_units=list(module.OUTPUT_UNITS), coordinate_units=list(module.COORDINATE_UNITS), statics=statics,
        wall_time=time.perf_counter() - wall0, status=status, failure=failure, phi_columns=(phi.start, phi.stop),
        extra={"backend": module.compiled.backend.name, "substeps": substeps, "steps": done * substeps,
               "drives": "driven", "stepping": "compiled loop" if fast is not None else "casadi graph"},
    )


def law_reference(module, p: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
    """The reference of the parameters' drive law, as :func:`cranegen.engine.run.run` takes it.

    It evaluates the generated ``drive_reference(t, p)``; with it a driven run
    reproduces a run of the law.
    """
    fast = compiled_driven(module)
    if fast is not None:  # the generated function in a compiled loop over the times
        p = np.array(p, dtype=float)
        return lambda times: fast.law(times, p)
    fn = module.compiled.function("drive_reference")

    def reference(times: np.ndarray) -> np.ndarray:
        t = np.asarray(times, dtype=float)
        flat = t.ravel()
        r, rd, rdd = (np.asarray(a) for a in fn.map(flat.size)(flat[None, :], p))
        return np.concatenate([r, rd, rdd], axis=0).T.reshape(*t.shape, -1)

    return reference
