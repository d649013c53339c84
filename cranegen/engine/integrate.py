"""The law's run behind :func:`cranegen.engine.run`, and the record every run returns (docs/spec.md §6–7).

The law's run (:func:`_law_run`) is statics, then the compiled RK4 block at a
constant step.  The state ``x = [q; q̇; W_constraint; W_dissipated]`` starts from the static
equilibrium at rest, or from it moved by a scenario's ``[initial]``
offsets and velocities (:mod:`.initial`).  The compiled RK4 block advances it in recording
intervals (``substeps = interval / h`` steps each) and returns the state and
the recorded outputs at the end of every interval, so every variant is
recorded on the same grid whatever its step.

A run that diverges (non-finite state, or a constraint residual above
``max_residual``) stops, names the time and the quantity, and keeps
everything computed until then; so does one interrupted by Ctrl-C.

:class:`Run` is what every path of :func:`cranegen.engine.run` and
:func:`~cranegen.engine.run.run_many` returns, and :func:`record_blocks` the
block loop the law's and the driven run share.  Everything here reads the
generated module's declarations only.
"""

from __future__ import annotations

import enum
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..errors import Terminated
from .initial import initial_state
from .statics import solve_statics

if TYPE_CHECKING:
    from .run import Grid

BLOCK_SECONDS = 0.25  # simulated time per compiled call: progress and Ctrl-C granularity


class RunStatus(enum.Enum):
    """How a run ended."""

    COMPLETE = "complete"  # reached its end time
    DIVERGED = "diverged"  # the state became non-finite or a constraint residual exceeded its bound
    INTERRUPTED = "interrupted"  # Ctrl-C
    TIMED_OUT = "timed_out"  # stopped at its wall-clock deadline (a sweep's per-run timeout)
    TIPPED = "tipped"  # the base tipped over its pads (a watch of the study layer said so: docs/stability.md)


@dataclass
class Run:
    """Recorded results of one simulation (rows on the recording grid, SI units)."""

    variant: str
    step: float
    t: np.ndarray
    X: np.ndarray
    Y: np.ndarray
    state_names: list
    output_names: list
    output_units: list
    coordinate_units: list
    statics: dict
    wall_time: float
    status: RunStatus
    failure: str | None = None
    extra: dict = field(default_factory=dict)
    phi_columns: tuple[int, int] = (0, 0)  # [start, stop) of the constraint residuals among the outputs

    @property
    def complete(self) -> bool:
        return self.status is RunStatus.COMPLETE

    def column(self, name: str) -> np.ndarray:
        if name in self.output_names:
            return self.Y[:, self.output_names.index(name)]
        return self.X[:, self.state_names.index(name)]

    @property
    def load_energy(self) -> np.ndarray:
        """Kinetic energy of the load (J) on the recording grid."""
        return self.column("E_load")

    def audit(self) -> dict:
        """Constraint and energy audit over the recorded samples.

        Energy balance: ``E_mech(t) − E_mech(0) = W_constraint(t) − W_dissipated(t)``
        (J), both works integrated by RK4 with the state.  Its largest violation
        is also given relative to the balance's largest term,

        ``energy_balance_relative = max|E − E(0) − W_c + W_d| / max(max|E − E(0)|, max|W_c|, max|W_d|)``,

        a scale that is not zero whenever anything moved: a run without
        constraint work (a free swing, the crane at rest) is measured against
        its change of energy or its dissipation, not against a work of
        rounding size.  A run in which all three stay zero balances exactly
        (0, not 0/0).
        """
        E = self.column("E_mechanical")
        W_c, W_d = self.column("W_constraint"), self.column("W_dissipated")
        balance = E - E[0] - (W_c - W_d)
        worst = float(np.max(np.abs(balance)))
        constraint_work = float(np.max(np.abs(W_c)))
        # |balance| ≤ |ΔE| + |W_c| + |W_d|, so scale = 0 means every term, the balance too, is exactly 0
        scale = max(float(np.max(np.abs(E - E[0]))), constraint_work, float(np.max(np.abs(W_d))))
        return {
            "max_constraint_residual": float(np.max(np.abs(self.Y[:, slice(*self.phi_columns)]))),
            "energy_balance_max_abs_J": worst,
            "energy_balance_relative": worst / scale if scale > 0 else 0.0,
            "energy_balance_scale_J": scale,
            "constraint_work_max_abs_J": constraint_work,
            "dissipated_J": float(W_d[-1]),
        }


def _law_run(module, p: np.ndarray, grid: Grid, max_residual: float, deadline: float | None,
             watch: Callable | None, *, initial: dict | None, q0: np.ndarray | None,
             pieces: list[tuple[int, np.ndarray]] | None, progress) -> Run:
    """Statics, then the compiled RK4 block of the law from rest (or ``initial``) on ``grid``.

    The law's run of :func:`cranegen.engine.run.run`, whose docstring gives the arguments; one
    compiled call per block of :data:`BLOCK_SECONDS`, and per parameter piece inside a block.
    """
    h, rec = float(grid.step), float(grid.record_interval)
    substeps, n_total = grid.substeps, grid.intervals
    wall0 = time.perf_counter()
    st = solve_statics(module, p, q0=q0)
    x0 = initial_state(module, p, st.q, initial or {})
    y0 = module.outputs(x0, 0.0, p)
    out_names = list(module.OUTPUTS)
    phi = slice(*module.OUTPUT_SLICES["Phi"])
    per_block = max(1, int(round(BLOCK_SECONDS / rec)))
    bar = _progress_bar(n_total, f"{module.VARIANT} h={h:g}s", progress)
    x = x0.copy()

    # the parameters of interval i: p until the first piece, then each piece's from its first interval
    starts = [0] + [k for k, _p in pieces or ()]
    params = [p] + [np.asarray(pk, dtype=float) for _k, pk in pieces or ()]
    if any(b <= a for a, b in zip(starts, starts[1:])):
        raise ValueError(f"pieces must start at increasing recording intervals >= 1, got {starts[1:]}")

    def advance(done: int, k: int):
        if len(starts) == 1:
            return module.rk4_block(x, 0.0, done * substeps, h, substeps, k, p, max_residual)  # x in place
        # one compiled call per piece inside [done, done + k): a call holds its parameters throughout
        got_all, Xs, Ys = 0, [], []
        while got_all < k:
            i = done + got_all
            j = max(n for n, a in enumerate(starts) if a <= i)
            span = min(k - got_all, (starts[j + 1] - i) if j + 1 < len(starts) else k)
            got, X, Y = module.rk4_block(x, 0.0, i * substeps, h, substeps, span, params[j], max_residual)
            Xs.append(X[:got + 1] if got < span else X)
            Ys.append(Y[:got + 1] if got < span else Y)
            got_all += got
            if got < span:  # diverged: the offending row follows the good ones, as from one call
                break
        return got_all, np.vstack(Xs), np.vstack(Ys)

    rows_x, rows_y, done, status, failure = record_blocks(advance, n_total, per_block, lambda i: i * rec, module,
                                                          max_residual, bar, deadline, watch)
    rows_x.insert(0, x0[None, :])
    rows_y.insert(0, y0[None, :])
    wall = time.perf_counter() - wall0
    return Run(
        variant=module.VARIANT, step=h, t=np.arange(done + 1) * rec, X=np.vstack(rows_x), Y=np.vstack(rows_y),
        state_names=list(module.STATE), output_names=out_names, output_units=list(module.OUTPUT_UNITS),
        coordinate_units=list(module.COORDINATE_UNITS), statics=st.report(module.COORDINATES),
        wall_time=wall, status=status, failure=failure, phi_columns=(phi.start, phi.stop),
        extra={"backend": module.compiled.backend.name, "substeps": substeps, "steps": done * substeps},
    )


def record_blocks(advance: Callable, n_total: int, per_block: int, time_of: Callable[[int], float], module,
                  max_residual: float, bar=None, deadline: float | None = None, watch: Callable | None = None
                  ) -> tuple[list, list, int, RunStatus, str | None]:
    """Record ``n_total`` intervals, ``per_block`` at a time, until done, diverged or Ctrl-C.

    ``advance(done, k) -> (got, X, Y)`` advances ``k`` recording intervals
    after the ``done`` recorded so far and returns the state and output rows
    (``got < k``: row ``got`` is non-finite or its constraint residual exceeds
    ``max_residual``); ``time_of(i)`` is the time of record ``i`` (s).
    Returns the rows of every block (without the start row), the number of
    intervals recorded (a diverged run keeps its offending row: it shows what
    went wrong), the status and the failure's text.
    """
    phi = slice(*module.OUTPUT_SLICES["Phi"])
    rows_x, rows_y = [], []
    done, failure, status = 0, None, RunStatus.COMPLETE
    try:
        while done < n_total:
            k = min(per_block, n_total - done)
            got, X, Y = advance(done, k)
            stop = watch(Y[:got]) if watch is not None and got else None
            if stop is not None:  # keep the rows up to the one it names, then stop with its reason
                row, reason = stop
                rows_x.append(X[:row + 1])
                rows_y.append(Y[:row + 1])
                done += row + 1
                status, failure = RunStatus.TIPPED, f"{reason} at t = {time_of(done):.3f} s"
                break
            rows_x.append(X[:got])
            rows_y.append(Y[:got])
            done += got
            if bar:
                bar.update(got)
            if got < k:
                failure = diagnose(X[got], Y[got], list(module.STATE), list(module.OUTPUTS), phi, time_of(done + 1),
                                    max_residual)
                status = RunStatus.DIVERGED
                rows_x.append(X[got:got + 1])
                rows_y.append(Y[got:got + 1])
                done += 1
                break
            if deadline is not None and done < n_total and time.perf_counter() > deadline:
                status = RunStatus.TIMED_OUT
                failure = timed_out_text(time_of(done))
                break
    except KeyboardInterrupt as err:
        status = RunStatus.INTERRUPTED
        # the command line tells Ctrl-C from SIGTERM by this text's start (its message and exit code differ)
        what = "terminated (SIGTERM)" if isinstance(err, Terminated) else "interrupted by the user"
        failure = f"{what} at t = {time_of(done):.3f} s"
    finally:
        if bar:
            bar.close()
    return rows_x, rows_y, done, status, failure


def timed_out_text(t: float) -> str:
    """The failure text of a run stopped at its deadline at simulated time ``t`` (s)."""
    return f"stopped by the per-run time limit at t = {t:.3f} s"


def diagnose(x, y, state_names, out_names, phi: slice, t, limit) -> str:
    bad = [n for n, v in zip(state_names, x) if not np.isfinite(v)]
    if bad:
        return f"the state became non-finite at t = {t:.3f} s ({', '.join(bad[:5])})"
    residuals = list(zip(out_names[phi], y[phi]))
    worst = max(residuals, key=lambda nv: abs(nv[1]) if np.isfinite(nv[1]) else np.inf)
    return (f"the constraint residual {worst[0]} = {worst[1]:.3e} exceeded max_constraint_residual "
            f"{limit:g} at t = {t:.3f} s")


def _progress_bar(total: int, label: str, progress=True):
    """A bar with ``update(n)`` and ``close()`` over ``total`` recorded intervals, or None.

    ``progress`` False: none; a callable: what it makes of ``(total, label)`` (the study layer's own
    progress, which this layer cannot import); True: a tqdm bar when stderr is a terminal.
    """
    if not progress:
        return None
    if callable(progress):
        return progress(total, label)
    if not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=label, unit="ms", unit_scale=False, leave=False, file=sys.stderr)
