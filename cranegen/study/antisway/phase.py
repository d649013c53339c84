"""One phase of the cycle as the anti-sway design sees it: its setup, a profile's run, the residual swing.

The setup is the statics at the phase start, the drive and its window; a
profile's run gives its residual swing energy."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ... import engine
from ...engine.driven import DrivenStepper, law_reference, stage_times
from ...engine.statics import solve_statics
from ...errors import UserError
from ..cycle import profiles as dp
from ..cycle.hang_depth import with_slings
from ..cycle.machine import Machine
from ..cycle.scenario import Scenario
from ..cycle.run_inputs import run_parameters


OBSERVE_S = 1.0  # the residual energy is averaged over this time after the move, s
HORIZON_S = 5.0  # the load's position error is followed this long after the move, s
LIMIT_FACTOR = 2.0  # default velocity and acceleration limits: this times the cycloid's peaks


def drive_phases(machine: Machine) -> tuple[str, ...]:
    """The phases in which a drive of ``machine`` moves, in cycle order."""
    moving = {rec["phase"] for rec in machine.drives.values()}
    return tuple(ph for ph in machine.phase_names if ph in moving)


# -- one phase on one model --------------------------------------------------------

@dataclass
class PhaseSetup:
    """A phase's move on one load model: where it starts, where it must come to rest (SI)."""

    module: object
    phase: str
    drive: str
    p: np.ndarray
    step: float
    record_interval: float
    t_start: float
    t_end: float
    start: float
    end: float
    held: dict  # drive -> position held during the phase (the moving drive: its start)
    x_start: np.ndarray
    x_eq: np.ndarray
    E_eq: float
    load_eq: np.ndarray  # the load's position at rest after the move, m
    limits: tuple[float, float]  # max |r_dot|, max |r_ddot|
    stroke_limits: tuple[float, float] | None
    drive_names: list = field(default_factory=list)
    earlier: tuple = ()  # the drives of the phases before this one (done when it begins)
    initial: dict = field(default_factory=dict)  # the scenario's [initial] of the cycle's start, for chain_start

    @property
    def variant(self) -> str:
        return self.module.VARIANT

    @property
    def duration(self) -> float:
        return self.t_end - self.t_start

    def reference(self, profile: dp.Profile):
        """``u = [r; ṙ; r̈]`` of every drive at given times: the others held, this one on ``profile``."""
        nd = len(self.drive_names)
        base = np.concatenate([[self.held[d] for d in self.drive_names], np.zeros(2 * nd)])
        k = self.drive_names.index(self.drive)

        def reference(times):
            t = np.asarray(times, dtype=float)
            u = np.broadcast_to(base, (*t.shape, 3 * nd)).copy()
            u[..., k], u[..., nd + k], u[..., 2 * nd + k] = profile.evaluate(t)
            return u

        return reference


def _phase_drive(phase: str, machine: Machine) -> str:
    names = [name for name, rec in machine.drives.items() if rec["phase"] == phase]
    if not names:
        raise UserError(f"phase {phase!r} moves no drive (allowed: {', '.join(drive_phases(machine))})")
    return names[0]


def phase_setup(variant: str, phase: str, scenario: Scenario, parameters: dict | None = None,
                step: float | None = None) -> PhaseSetup:
    """Equilibria before and after the move of ``phase`` for load model ``variant`` of the scenario's machine.

    ``parameters``: runtime parameters set last (SI; e.g. ``{"hang_depth": 1.2 * nominal}``, a sample of an
    uncertain parameter; a hang depth moves the box's slings with it,
    :func:`~cranegen.study.cycle.hang_depth.with_slings`, or the box's pendulum would not change);
    ``step``: the RK4 step of the setup's runs (s; default the scenario's for the variant; it must divide
    the recording interval).
    """
    machine = scenario.machine
    module = machine.module(variant)
    if parameters:
        parameters = with_slings(module.PARAMETERS, dict(zip(module.PARAMETERS, run_parameters(module, scenario))),
                                 parameters)
    p = run_parameters(module, scenario, parameters)
    names = list(module.DRIVE_RECORDS)
    windows = {n: (a, b) for n, a, b in scenario.windows}
    drive = _phase_drive(phase, machine)
    P = list(module.PARAMETERS)
    val = lambda key: float(p[P.index(key)])
    # the move's window: the phase window less the drive's rests ([motion]); the phase window itself where
    # the drive has none
    t0, t1 = val(f"{drive}_t_start"), val(f"{drive}_t_end")
    earlier = tuple(d for d in names if windows[module.DRIVE_RECORDS[d]["phase"]][1] <= windows[phase][0] + 1e-12)
    held = {d: val(f"{d}_end") if d in earlier else val(f"{d}_start") for d in names}
    p_start = p.copy()
    for d in names:  # the statics read the drives at t = 0: put every one where this phase finds it
        p_start[P.index(f"{d}_start")] = held[d]
        p_start[P.index(f"{d}_t_start")], p_start[P.index(f"{d}_t_end")] = 1.0, 2.0
    p_end = p_start.copy()
    p_end[P.index(f"{drive}_start")] = val(f"{drive}_end")
    n = len(module.COORDINATES)
    q_start = _statics_by_continuation(module, p, p_start, [P.index(f"{d}_start") for d in names])
    x_start = np.concatenate([q_start, np.zeros(n + 2)])
    q_end = _statics_by_continuation(module, p_start, p_end, [P.index(f"{drive}_start")], q0=q_start)
    x_eq = np.concatenate([q_end, np.zeros(n + 2)])
    E_eq = float(module.compiled.function("mechanical_energy")(x_eq, p)[0])
    load = [module.COORDINATES.index(c) for c in module.LOAD_COORDINATES[:3]]
    start, end = val(f"{drive}_start"), val(f"{drive}_end")
    T = t1 - t0
    lim = scenario.drive_limits(drive)
    if lim is None:  # the cycloid's peaks: 2Δ/T and 2πΔ/T²
        lim = (LIMIT_FACTOR * 2 * abs(end - start) / T, LIMIT_FACTOR * 2 * math.pi * abs(end - start) / T**2)
    h = scenario.step(variant) if step is None else scenario.checked_step(step, "--design-step")
    return PhaseSetup(module=module, phase=phase, drive=drive, p=p, step=h,
                      record_interval=scenario.record_interval, t_start=t0, t_end=t1, start=start, end=end,
                      held=held, x_start=x_start, x_eq=x_eq, E_eq=E_eq, load_eq=x_eq[load],
                      limits=lim, stroke_limits=module.DRIVE_RECORDS[drive]["limits"], drive_names=names,
                      earlier=earlier, initial=scenario.initial_for(variant))


def _statics_by_continuation(module, p_from: np.ndarray, p_to: np.ndarray, moved: list, steps: int = 8,
                             q0: np.ndarray | None = None):
    """The equilibrium at ``p_to``, reached from the cycle's start by moving the drives in ``steps`` steps.

    Newton from the model's initial guess converges near the cycle's start
    configuration only; each step starts from the previous equilibrium.
    """
    q = q0
    for a in np.linspace(0.0, 1.0, steps + 1)[1 if q0 is not None or np.allclose(p_from[moved], p_to[moved]) else 0:]:
        pa = p_to.copy()
        pa[moved] = (1 - a) * p_from[moved] + a * p_to[moved]
        q = solve_statics(module, pa, q0=q).q
    return q


# -- the phase inside the cycle ------------------------------------------------------

def chained_reference(setup: PhaseSetup, profiles: dict):
    """``u = [r; ṙ; r̈]`` of every drive at given times in the cycle up to and through ``setup``'s phase.

    A drive with a profile in ``profiles`` (``{drive: Profile}``: earlier phases' and possibly this
    phase's) follows it; a drive of an earlier phase without one follows the scenario's law (which holds
    its end stroke once its window is over); the others (this phase's drive without a profile, the later
    phases') hold where the phase finds them, their start stroke, so that nothing after the phase moves
    while its residual is observed.
    """
    law = law_reference(setup.module, setup.p)
    names, nd = setup.drive_names, len(setup.drive_names)

    def reference(times):
        t = np.asarray(times, dtype=float)
        u = law(t)
        for k, d in enumerate(names):
            if d in profiles:
                r, rd, rdd = profiles[d].evaluate(t)
            elif d in setup.earlier:
                continue
            else:
                r, rd, rdd = setup.held[d], 0.0, 0.0
            u[..., k], u[..., nd + k], u[..., 2 * nd + k] = r, rd, rdd
        return u

    return reference


def chain_start(setup: PhaseSetup, earlier: dict, step: float | None = None) -> PhaseSetup:
    """``setup`` with ``x_start`` the state in which the cycle reaches the move's start.

    The cycle runs from its start (the statics of the cycle's first instant and the scenario's
    ``[initial]``, as :func:`~cranegen.study.cycle.simulation.simulate` starts it) to ``t_start`` with
    the drives of ``earlier`` (``{drive: Profile}``) on their profiles and the rest as
    :func:`chained_reference` moves them: the swing the earlier phases leave is what this phase's move
    starts from.  RK4 at the largest step ≤ ``step`` (default: the setup's) that ends exactly at
    ``t_start``.  The drive-work integrals are zeroed (they count from the phase's start, as at rest).
    """
    h = setup.step if step is None else float(step)
    x = setup.x_start
    if setup.t_start > 1e-12 or setup.initial:
        n = max(1, int(math.ceil(setup.t_start / h - 1e-9)))
        hh = setup.t_start / n if setup.t_start > 1e-12 else h
        run = engine.run(setup.module, setup.p, engine.Grid(hh, max(setup.t_start, hh), setup.t_start),
                         reference=chained_reference(setup, earlier), initial=setup.initial)
        if not run.complete:
            raise UserError(f"the cycle up to {setup.phase} on {setup.variant}: {run.failure}")
        x = np.array(run.X[-1], dtype=float)
        x[2 * len(setup.module.COORDINATES):] = 0.0
    return replace(setup, x_start=x)


# -- evaluating a profile ----------------------------------------------------------

@dataclass
class Evaluation:
    """A profile run on one model: the residual energy and the load's position error after the move."""

    profile: str
    variant: str
    move_end: float
    residual_energy_J: float
    max_position_error_m: float
    t: np.ndarray
    E_load: np.ndarray
    E_res: np.ndarray
    audit: dict


def evaluate(setup: PhaseSetup, profile: dp.Profile, name: str, horizon: float = HORIZON_S,
             observe: float = OBSERVE_S, earlier: dict | None = None) -> Evaluation:
    """Run ``profile`` on ``setup``'s model from its start state (rest, or the cycle's with
    :func:`chain_start`) to ``horizon`` s after the move.

    ``earlier``: the earlier phases' profiles (``{drive: Profile}``) of a chained setup; one that is still
    moving when the phase begins (a shaped move is longer than its window) goes on moving
    (:func:`chained_reference`), and the residual is observed once every move has ended.
    """
    module = setup.module
    reference, move_end = setup.reference(profile), profile.t_end
    if earlier:
        reference = chained_reference(setup, {**earlier, setup.drive: profile})
        move_end = max(move_end, *(prof.t_end for prof in earlier.values()))
    grid = engine.Grid(setup.step, setup.record_interval, move_end + max(horizon, observe), t0=setup.t_start)
    run = engine.run(module, setup.p, grid, reference=reference, x0=setup.x_start)
    if not run.complete:
        raise UserError(f"{name} profile on {module.VARIANT}: {run.failure}")
    E_res = run.column("E_mechanical") - setup.E_eq
    after = run.t >= move_end - 1e-9
    obs = after & (run.t <= move_end + observe + 1e-9)
    seen = after & (run.t <= move_end + horizon + 1e-9)
    load = [run.state_names.index(c) for c in module.LOAD_COORDINATES[:3]]
    err = np.linalg.norm(run.X[:, load] - setup.load_eq, axis=1)
    return Evaluation(profile=name, variant=module.VARIANT, move_end=move_end,
                      residual_energy_J=float(np.mean(E_res[obs])), max_position_error_m=float(np.max(err[seen])),
                      t=run.t, E_load=run.column("E_load"), E_res=E_res, audit=run.audit())


# -- the optimisation ----------------------------------------------------------------

def _observed_columns(setup: PhaseSetup, move: float, observe: float) -> tuple[int, list[int]]:
    """Steps ``N`` of a run from the phase's start to ``observe`` s after a move of ``move`` s, and the
    columns of its states (state after step j at ``t_start + (j+1) h``) on the recording grid from the
    move's end to ``observe`` s after it."""
    h = setup.step
    rec = int(round(setup.record_interval / h)) if setup.record_interval >= h else 1
    N = int(math.ceil((move + observe) / h - 1e-9))
    N = int(math.ceil(N / rec) * rec)
    t_after = np.arange(1, N + 1) * h
    cols = [j for j in range(rec - 1, N, rec) if move - 1e-9 <= t_after[j] <= move + observe + 1e-9]
    return N, cols


def residual_energy(setup: PhaseSetup, profile: dp.Profile, stepper: DrivenStepper | None = None,
                    observe: float = OBSERVE_S) -> float:
    """The figure of merit of :func:`evaluate` (mean residual energy over ``observe`` s after the move, J),
    computed in one compiled call (no recording): what the sensitivity curves evaluate many times."""
    stepper = stepper or DrivenStepper(setup.module)
    N, cols = _observed_columns(setup, profile.t_end - setup.t_start, observe)
    u = setup.reference(profile)(stage_times(setup.module, setup.t_start, setup.step, N))  # (N, 4, nu)
    U = np.ascontiguousarray(u.transpose(2, 0, 1).reshape(stepper.nu, 4 * N))
    X = np.asarray(stepper.steps(N)(setup.x_start, U, setup.step, setup.p))
    if not np.isfinite(X).all():
        return math.nan
    E = np.asarray(stepper.energy.map(len(cols))(X[:, cols], setup.p)[0]).ravel()  # output 0: E_mech
    return float(np.mean(E) - setup.E_eq)
