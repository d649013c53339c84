"""The dynamic margin of a load chart's grid point: the smallest margin through a motion from its pose.

From the static equilibrium at the grid point (the column at ``ψ1``, the
telescope at ``z4``, the load ``m`` hanging at rest) the drives of one phase of
the work cycle (``motion.phase``, default the rotation) move by their stroke
in the scenario — the slewing drive from ``ψ1`` to ``ψ1 + (ψ_end − ψ_start)``,
e.g. −90° for the default rotation — over the phase's duration ``T`` with the
scenario's drive law, starting at ``t = 0``; every other drive holds its
grid-point stroke.  The run goes on for :data:`AFTER_S` after the drives stop
(the load swings out when the slewing stops), and the dynamic margin is

``μ_dyn(m) = min_t μ(t)`` (−; :func:`cranegen.study.cycle.stability.margins`),

0 if the start equilibrium does not stand on three pads or the run does not
complete (tipped: the engine stops it at the first sample on fewer than three
pads with ``μ < 1``; diverged).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import NumericalFailure, UserError
from ..cycle.stability import margins, tipping_watch
from .chart import Point, _guess, _parameters, upright

#: the run goes on this long after the motion's drives stop (s): over a swing period of the load (≈ 2.6 s on
#: the outrigger example's 1.6 m rope)
AFTER_S = 3.0


@dataclass(frozen=True)
class Motion:
    """A load chart's motion: the phase whose drives move, the RK4 step, the recording and the residual bound."""

    phase: str
    step: float  # s
    record_interval: float  # s
    max_residual: float  # m or rad
    after: float = AFTER_S  # s


def motion_of(machine, variant: str, phase: str) -> Motion:
    """The :class:`Motion` of ``phase`` with the machine's default scenario's step and recording."""
    from ..cycle.scenario import default_scenario

    sc = default_scenario(machine)
    module = machine.module(variant)
    phases = sorted({r["phase"] for r in module.DRIVE_RECORDS.values()})
    if phase not in phases:
        raise UserError(f"--dynamic: no drive moves in phase {phase!r} (allowed: {', '.join(phases)})")
    return Motion(phase, sc.step(variant), sc.record_interval, sc.max_residual)


def motion_parameters(module, base_p: np.ndarray, point: Point, mass: float, motion: Motion) -> tuple:
    """``(p, T)``: the run's parameter vector and the motion's duration T (s) (module docstring)."""
    p = _parameters(module, base_p, point, mass)
    names = list(module.PARAMETERS)

    def at(name):
        return names.index(name)

    moving = [d for d, r in module.DRIVE_RECORDS.items() if r["phase"] == motion.phase]
    T = base_p[at(f"{moving[0]}_t_end")] - base_p[at(f"{moving[0]}_t_start")]
    for d, rec in module.DRIVE_RECORDS.items():
        start = p[at(f"{d}_start")]
        end = start + (base_p[at(f"{d}_end")] - base_p[at(f"{d}_start")] if d in moving else 0.0)
        low, high = rec["limits"] or (-np.inf, np.inf)
        if not low <= end <= high:
            raise UserError(f"--dynamic {motion.phase}: drive {d} would end at {end:g} outside its limits "
                            f"[{low:g}, {high:g}] from the grid point {point} (allowed: a grid within them)")
        p[at(f"{d}_end")] = end
        p[at(f"{d}_t_start")], p[at(f"{d}_t_end")] = 0.0, T
    return p, float(T)


def dynamic_margin(module, base_p: np.ndarray, point: Point, mass: float, motion: Motion) -> tuple[float, float]:
    """``(μ_dyn, r)``: the smallest margin through ``motion`` and the start radius (m) (module docstring)."""
    from ... import engine

    p, T = motion_parameters(module, base_p, point, mass, motion)
    try:
        run = engine.run(module, p, engine.Grid(motion.step, motion.record_interval, T + motion.after),
                         engine.Stop(max_residual=motion.max_residual, watch=tipping_watch(module.OUTPUTS)),
                         q0=_guess(module, point, p))
    except NumericalFailure:
        return 0.0, float("nan")
    coords = list(module.COORDINATES)
    r = float(np.hypot(run.X[0, coords.index("load_x")], run.X[0, coords.index("load_y")]))
    m = margins(list(module.OUTPUTS), run.Y)
    if m["contacts"][0] < 3 or not upright(module, run.Y[0]) or run.status is not engine.RunStatus.COMPLETE:
        return 0.0, r
    return float(m["margin"].min()), r
