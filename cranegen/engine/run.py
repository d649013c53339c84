"""The engine's one way to run: :func:`run` (one run) and :func:`run_many` (many through the batched block).

A run is statics, then classical RK4 at a constant step h, recorded on a
grid: the state ``x = [q; q̇; W_constraint; W_dissipated]`` and the outputs at
``t_k = t0 + k · record_interval``, ``k = 0 … ⌈(t_end − t0) / record_interval⌉``
(:class:`Grid`), until the end, a :class:`Stop` condition or Ctrl-C
(docs/spec.md §6–7).  What drives the crane is the caller's choice of keyword:

* no ``reference``: the drive law of the parameters, stepped by the generated
  compiled block (:mod:`.integrate`), optionally with parameter ``pieces``
  (a gust series) and a ``watch`` on the output rows (tipping);
* ``reference``: a drive reference given as data (``u = [r; ṙ; r̈]`` of every
  drive at any times), stepped over ``rhs_driven`` (:mod:`.driven`);
* :func:`run_many`: many parameter vectors of one variant side by side in
  the generated batched block (:mod:`.batched`), each lane the same rows as
  :func:`run` of it, bit for bit.

Every path returns the same :class:`~.integrate.Run` record.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from .batched import _lanes_run
from .driven import _driven_run
from .integrate import Run, _law_run


@dataclass(frozen=True)
class Grid:
    """Where a run is stepped and recorded (s).

    Attributes
    ----------
    step : RK4 step h (s); must divide ``record_interval``
    record_interval : spacing of the recorded samples (s)
    t_end : end time (s); the grid covers it: ``intervals = ⌈(t_end − t0) / record_interval − 10⁻⁶⌉``
    t0 : start time (s); only a driven run (a ``reference``) may start later than 0
    """

    step: float
    record_interval: float
    t_end: float
    t0: float = 0.0

    @property
    def substeps(self) -> int:
        """RK4 steps per recording interval, ``record_interval / step`` rounded."""
        return round(float(self.record_interval) / float(self.step))

    @property
    def intervals(self) -> int:
        """Recording intervals from ``t0`` to ``t_end`` (the last covers ``t_end``)."""
        return int(math.ceil((self.t_end - self.t0) / float(self.record_interval) - 1e-6))


@dataclass(frozen=True)
class Stop:
    """When a run stops before its end.

    Attributes
    ----------
    max_residual : a constraint residual above this stops the run as DIVERGED (m or rad)
    deadline : ``time.perf_counter()`` after which the run stops as TIMED_OUT (checked between blocks)
    timeout : wall-clock seconds the run may take from its start (for :func:`run_many`: each group
        of lanes), then TIMED_OUT as at a deadline
    watch : ``watch(Y) -> (row, reason) | None`` on each block's output rows: the run stops as TIPPED
        at the first row it names, keeping the rows up to it (a law run of :func:`run` only)
    """

    max_residual: float = math.inf
    deadline: float | None = None
    timeout: float | None = None
    watch: Callable | None = None

    def deadline_from(self, start: float) -> float | None:
        """The earlier of ``deadline`` and ``start + timeout`` (``time.perf_counter()`` s), or None."""
        ends = [t for t in (self.deadline, None if self.timeout is None else start + self.timeout) if t is not None]
        return min(ends) if ends else None


def run(module, p: np.ndarray, grid: Grid, stop: Stop = Stop(), *, initial: dict | None = None,
        x0: np.ndarray | None = None, q0: np.ndarray | None = None,
        reference: Callable[[np.ndarray], np.ndarray] | None = None,
        pieces: list[tuple[int, np.ndarray]] | None = None, progress=False, stepper=None) -> Run:
    """Statics (unless ``x0`` is given), then RK4 on ``grid`` until its end or ``stop``.

    Parameters
    ----------
    module : generated variant module
    p : parameter vector (SI), e.g. ``module.parameters(load_mass=2000.0)``; the statics solve its
        drive law at t = 0 (with a ``reference``, its drive starts must equal the reference's at ``t0``)
    grid : step, recording interval, end and start time (:class:`Grid`)
    stop : residual bound, deadline or timeout, watch (:class:`Stop`)
    initial : {coordinate: (offset, velocity)} (SI) applied to the equilibrium before the first step
        (:func:`cranegen.engine.initial.initial_state`); default: start at rest
    x0 : start state ``[q; q̇; W; W]`` instead of the statics (a driven run only)
    q0 : the statics' starting coordinates (default the model's guess; a load chart's slewed pose)
    reference : times (any shape, s) -> ``u = [r; ṙ; r̈]`` of every drive, shape
        ``(*times.shape, 3 × n_drives)`` (SI): the drives follow it (``rhs_driven``) instead of the law
    pieces : ``[(k, p_k), ...]`` with ``k >= 1`` increasing: from recording interval ``k`` on the
        parameters are ``p_k`` (a gust series' wind pieces; a law run only)
    progress : show a progress bar on stderr (when it is a terminal); or a callable
        ``(total, label) -> bar`` that makes it (the study's timed lines off a terminal)
    stepper : a :class:`~.driven.DrivenStepper` to step a driven run with (default: the compiled
        loop on the C back end, a stepper's CasADi graph without a compiler)

    Returns
    -------
    Run
        With ``status`` COMPLETE, DIVERGED (``failure`` names the time and the quantity; the
        offending row is kept), INTERRUPTED (Ctrl-C), TIMED_OUT or TIPPED.

    Raises
    ------
    NumericalFailure
        The statics did not converge (before t = 0: no time series).
    ValueError
        Options that belong to the other kind of run (module docstring).
    """
    deadline = stop.deadline_from(time.perf_counter())
    if reference is not None:
        if pieces:
            raise ValueError("run: parameter pieces need the law (the driven units take one wind)")
        return _driven_run(module, p, reference, grid, stop.max_residual, deadline, stop.watch,
                           initial=initial, x0=x0, q0=q0, progress=progress, stepper=stepper)
    if x0 is not None or stepper is not None or grid.t0 != 0.0:
        raise ValueError("run: x0, stepper and t0 ≠ 0 are for a driven run (give a reference)")
    return _law_run(module, p, grid, stop.max_residual, deadline, stop.watch,
                    initial=initial, q0=q0, pieces=pieces, progress=progress)


def run_many(module, ps: Sequence[np.ndarray], grids: Sequence[Grid], stop: Stop = Stop()) -> list:
    """Statics, then RK4 from rest, for every parameter vector of ``ps``, the batched block's lanes at a time.

    Parameters
    ----------
    module : generated variant module (with ``BATCH_UNIT``)
    ps : parameter vectors (SI), one per run
    grids : one :class:`Grid` per run: the same step and recording interval, t0 = 0, each its own end
    stop : residual bound and timeout (each group of lanes); no watch

    Returns
    -------
    list
        Per run, in order: a :class:`~.integrate.Run` equal to :func:`run`'s of it, or the
        :class:`~cranegen.errors.NumericalFailure` its statics raised.
    """
    if len(grids) != len(ps):
        raise ValueError(f"run_many: {len(ps)} parameter vectors but {len(grids)} grids")
    if not ps:
        return []
    if len({(g.step, g.record_interval, g.t0) for g in grids}) > 1 or any(g.t0 != 0.0 for g in grids):
        raise ValueError("run_many: the grids must share step and record_interval and start at t0 = 0")
    if stop.watch is not None:
        raise ValueError("run_many: the batched block takes no watch")
    return _lanes_run(module, list(ps), grids[0].step, grids[0].record_interval, [g.t_end for g in grids],
                      stop)
