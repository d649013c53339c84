"""The whole-cycle check of ``cranegen optimize all``: each profile set run through the whole work cycle.

A phase's design is judged on its own move (:mod:`~cranegen.study.antisway.phase`); in the cycle the next
move begins a fraction of a pendulum period after one ends, so what a move leaves is carried into the
next.  Here every profile set whose moves do not overlap (cycloidal, optimized, robust; a shaped move is
half a period or a period longer than its window and runs into the next one) drives the whole cycle on
every evaluated model (:func:`~cranegen.study.cycle.simulation.simulate`, at the scenario's step), and
after each move the residual swing is measured as in the design:

``E_res = mean over [t_end, t_end + min(1 s, gap)] of E_mech(x(t)) − E_mech(x_eq,k)`` (J),

``x_eq,k`` the hanging equilibrium with the drives where the cycle holds them after move ``k``, ``gap``
the quiet time until the next move begins.  Between moves every drive holds, so ``E_mech`` changes only by
damping: the measure does not depend on where in its period the load is when a phase ends.
"""

from __future__ import annotations

import numpy as np

from ...errors import UserError
from ..cycle.simulation import simulate
from .phase import OBSERVE_S, phase_setup

CYCLE_COLUMNS = ("profile", "evaluated_model", "phase", "window_start_s", "window_end_s", "residual_energy_J",
                 "ratio_to_cycloidal", "within_cycloid")


def cycle_sets(studies) -> dict:
    """``{profile name: {drive: Profile}}`` of the names every phase has and whose moves, in cycle order,
    each end before the next begins."""
    names = [n for n in studies[0].profiles if all(n in st.profiles for st in studies)]
    out = {}
    for name in names:
        moves = sorted((st.profiles[name] for st in studies), key=lambda p: p.t_start)
        if all(a.t_end <= b.t_start + 1e-9 for a, b in zip(moves, moves[1:])):
            out[name] = {p.drive: p for p in moves}
    return out


def whole_cycle(studies, variants, scenario, log=lambda text: None) -> list[dict]:
    """Rows of ``cycle.csv``: per profile set, model and phase the residual after the phase's move in a run
    of the whole cycle (module docstring); ``ratio_to_cycloidal`` to the cycloidal set's on the same model
    and phase, ``within_cycloid`` whether it is no larger."""
    sets = cycle_sets(studies)
    if "cycloidal" not in sets:
        raise UserError("the whole-cycle check needs the cycloidal profiles of every phase")
    rows = []
    for variant in variants:
        setups = sorted((phase_setup(variant, st.phase, scenario) for st in studies), key=lambda s: s.t_start)
        base = {}
        for name, profiles in sorted(sets.items(), key=lambda kv: kv[0] != "cycloidal"):  # the base first
            run = simulate(variant, scenario, drives=profiles)
            if not run.complete:
                raise UserError(f"the whole cycle with the {name} profiles on {variant}: {run.failure}")
            E = run.column("E_mechanical")
            starts = sorted(p.t_start for p in profiles.values())
            said = []
            for s in setups:
                t_end = profiles[s.drive].t_end
                later = [t for t in starts if t > t_end - 1e-9]
                stop = min(t_end + OBSERVE_S, later[0] if later else run.t[-1])
                seen = (run.t >= t_end - 1e-9) & (run.t <= stop + 1e-9)
                res = float(np.mean(E[seen]) - s.E_eq)
                if name == "cycloidal":
                    base[s.phase] = res
                ratio = res / base[s.phase] if base[s.phase] else float("nan")
                rows.append({"profile": name, "evaluated_model": variant, "phase": s.phase, "window_start_s": t_end,
                             "window_end_s": stop, "residual_energy_J": res, "ratio_to_cycloidal": ratio,
                             "within_cycloid": bool(res <= base[s.phase])})
                said.append(f"{s.phase} {res:.4g} J")
            log(f"  whole cycle, {name:<10} on {variant:<7}: " + ", ".join(said))
    return rows
