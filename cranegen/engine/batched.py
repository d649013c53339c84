"""Many runs of one variant at once: statics one by one, then RK4 over the lanes of the batched block.

The generated ``<variant>_batch.c`` (:mod:`cranegen.codegen.batch_lanes`) advances
``BATCH_LANES`` runs side by side — the same model, each run its own
parameters — and every lane computes exactly what the single block
computes for that run.  :func:`~cranegen.engine.run.run_many` gives, for each
parameter vector, the :class:`~cranegen.engine.integrate.Run` that
:func:`~cranegen.engine.run.run` gives (the same rows, status and failure
text), so a caller may use either.

A group of lanes runs for the longest of its runs' end times; a run whose
end comes first keeps only its own rows (the steps after its end change no
row of it).  A lane that diverges keeps its rows up to and including the
offending one, as a single run does, and the block carries on with the
others; empty lanes (fewer runs than lanes) repeat a run and are dropped.
``wall_time`` of each run is its share of its group's wall time.
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING

import numpy as np

from ..errors import NumericalFailure
from .integrate import BLOCK_SECONDS, Run, RunStatus, diagnose, timed_out_text
from .statics import solve_statics

if TYPE_CHECKING:
    from .run import Stop


def batch_lanes(module) -> int:
    """Runs the module's batched block advances at once (0: none, e.g. without a C compiler)."""
    return int(getattr(module.compiled.load(), "batch_lanes", 0))


def _lanes_run(module, ps: list[np.ndarray], step: float, record_interval: float, t_ends: list[float],
               stop: Stop) -> list:
    """Statics, then RK4 from rest, for every parameter vector of ``ps``, ``batch_lanes(module)`` at a time.

    The batched run of :func:`cranegen.engine.run.run_many`, whose docstring gives the arguments
    (``t_ends`` the grids' end times); ``stop.timeout`` is each group of lanes' wall-clock limit.
    """
    lanes = batch_lanes(module)
    if lanes < 1:
        raise ValueError(f"{module.VARIANT}: the generated code has no batched block")
    h, rec = float(step), float(record_interval)
    results: list = [None] * len(ps)
    started = []  # (index, statics, x0, y0, wall of the statics)
    n = len(module.COORDINATES)
    for i, p in enumerate(ps):
        w0 = time.perf_counter()
        try:
            st = solve_statics(module, p)
        except NumericalFailure as err:
            results[i] = err
            continue
        x0 = np.concatenate([st.q, np.zeros(n), [0.0, 0.0]])
        started.append((i, st, x0, module.outputs(x0, 0.0, p), time.perf_counter() - w0))
    for g in range(0, len(started), lanes):
        group = started[g:g + lanes]
        runs = _advance_group(module, [ps[i] for i, *_ in group], [x0 for _, _, x0, _, _ in group], h, rec,
                              [t_ends[i] for i, *_ in group], stop, lanes)
        for (i, st, x0, y0, w_statics), (rows_x, rows_y, done, status, failure, wall) in zip(group, runs):
            phi = module.OUTPUT_SLICES["Phi"]
            results[i] = Run(
                variant=module.VARIANT, step=h, t=np.arange(done + 1) * rec,
                X=np.vstack([x0[None, :], *rows_x]), Y=np.vstack([y0[None, :], *rows_y]),
                state_names=list(module.STATE), output_names=list(module.OUTPUTS),
                output_units=list(module.OUTPUT_UNITS), coordinate_units=list(module.COORDINATE_UNITS),
                statics=st.report(module.COORDINATES), wall_time=w_statics + wall, status=status, failure=failure,
                phi_columns=(phi[0], phi[1]),
                extra={"backend": module.compiled.backend.name, "substeps": round(rec / h),
                       "steps": done * round(rec / h), "lanes": lanes, "runs_in_group": len(group)},
            )
    return results


def _advance_group(module, ps, x0s, h, rec, t_ends, stop, lanes):
    """Step up to ``lanes`` runs together; per run ``(rows_x, rows_y, done, status, failure, wall share)``."""
    backend = module.compiled.backend
    k_real = len(ps)
    pad = [k_real - 1] * (lanes - k_real)  # empty lanes repeat the last run
    order = list(range(k_real)) + pad
    x = np.ascontiguousarray(np.stack([x0s[j] for j in order], axis=1))
    P = np.ascontiguousarray(np.stack([np.asarray(ps[j], dtype=float) for j in order], axis=1))
    substeps = round(rec / h)
    n_totals = [int(math.ceil(t / rec - 1e-6)) for t in t_ends]
    n_max = max(n_totals)
    per_block = max(1, int(round(BLOCK_SECONDS / rec)))
    nx, ny = len(module.STATE), len(module.OUTPUTS)
    phi = slice(*module.OUTPUT_SLICES["Phi"])
    state = [{"x": [], "y": [], "done": 0, "status": RunStatus.COMPLETE, "failure": None, "active": True}
             for _ in range(k_real)]
    t_start = time.perf_counter()
    deadline, max_residual = stop.deadline_from(t_start), stop.max_residual
    done = 0
    try:
        while done < n_max and any(s["active"] for s in state):
            k = min(per_block, n_max - done)
            X = np.empty((k, nx, lanes))
            Y = np.empty((k, ny, lanes))
            got = np.empty(lanes, dtype=np.int64)
            backend.rk4_batch(x, 0.0, done * substeps, h, substeps, k, P, max_residual, X, Y, got)
            for j, s in enumerate(state):
                if not s["active"]:
                    continue
                keep = min(k, n_totals[j] - done)  # the run's own end may fall inside this block
                g = int(got[j])
                if g < keep:  # diverged at interval g: keep its row, as the single block does
                    s["x"].append(X[:g + 1, :, j].copy())
                    s["y"].append(Y[:g + 1, :, j].copy())
                    s["done"] = done + g + 1
                    s["status"] = RunStatus.DIVERGED
                    s["failure"] = diagnose(X[g, :, j], Y[g, :, j], list(module.STATE), list(module.OUTPUTS), phi,
                                            s["done"] * rec, max_residual)
                    s["active"] = False
                    continue
                s["x"].append(X[:keep, :, j].copy())
                s["y"].append(Y[:keep, :, j].copy())
                s["done"] = done + keep
                if s["done"] >= n_totals[j]:
                    s["active"] = False
            done += k
            if deadline is not None and time.perf_counter() > deadline:
                for s in state:
                    if s["active"]:
                        s["status"], s["failure"], s["active"] = (RunStatus.TIMED_OUT, timed_out_text(s["done"] * rec),
                                                                  False)
    except KeyboardInterrupt:
        for s in state:
            if s["active"]:
                s["status"] = RunStatus.INTERRUPTED
                s["failure"] = f"interrupted by the user at t = {s['done'] * rec:.3f} s"
    wall = (time.perf_counter() - t_start) / k_real
    return [(s["x"], s["y"], s["done"], s["status"], s["failure"], wall) for s in state]
