"""Anti-sway drive profiles: designed on one load model, checked on the others.

One drive phase at a time, from rest to rest: the crane starts in the static
equilibrium with every drive at the value it holds when the phase begins
(earlier phases done, later ones not begun), the phase's drive moves from its
start to its end stroke, and the other drives hold.

**Residual energy.**  After the move the machine should hang still in the
equilibrium with the drive at its end stroke, ``x_eq``.  What is left is

``E_res(t) = E_mech(x(t)) − E_mech(x_eq)``,  ``E_mech = E_kinetic + V_gravity + V_elastic`` (J),

kinetic plus potential energy relative to the hanging equilibrium (≥ 0 near
it, zero only at rest there).  The drives hold still after the move, so they do
no work on it and it only decays by damping.  The figure of merit, and the
optimiser's objective, is its mean over the second after the move ends,
:data:`OBSERVE_S`, sampled every recording interval (the design model's step).

**Profiles.**  ``cycloidal`` — the paper's law over the phase window;
``zv``, ``zvd`` — that command convolved with the zero-vibration shapers
designed from the lowest pendulum mode of the design model (linearised at the
phase's start: rope length and hook geometry there), which lengthens the move
by half a period (ZV) or one period (ZVD), as an input shaper does;
``optimized`` — a degree-5 B-spline ``s(τ)`` over the same window as the
cycloid (its acceleration a cubic B-spline with :data:`N_FREE` free
coefficients; three fixed at each end give zero velocity and acceleration
there), minimising the residual energy of the design model with IPOPT.  The
gradient is CasADi's reverse-mode automatic differentiation through every RK4
step of the generated dynamics (the compiled adjoints of the adjoint unit).

Bounds: the drive's limits (stroke), and ``|ṙ| ≤ v_max``, ``|r̈| ≤ a_max``
from the scenario's ``[drive_limits]``, by default :data:`LIMIT_FACTOR` times
the cycloid's peaks over the window.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from ...engine.driven import DrivenStepper
from ...errors import UserError
from ..cycle.progress import Progress
from ..cycle.scenario import Scenario
from ..cycle.run_inputs import run_parameters
from .cycle_check import CYCLE_COLUMNS, cycle_sets, whole_cycle
from .design import (ACCEPTABLE_ITER, ACCEPTABLE_TOL, CONSTRAINT_SAMPLES, CONVERGED, DESIGN_STEP,
    DesignProblem, EFFORT_WEIGHT, IPOPT_TOL, MAX_ITER, N_FREE, RESTARTS, ResidualProblem, SMOOTH_MAX_POWER,
    STARTS, parse_uncertain, samples)
from .phase import (Evaluation, HORIZON_S, LIMIT_FACTOR, OBSERVE_S, PhaseSetup, chain_start, chained_reference,
    drive_phases, evaluate, phase_setup, residual_energy)
from .insensitivity import (HANG_RANGE, MASS_RANGE, WIDTH_LEVEL, WIDTH_LEVELS, insensitivity_width,
    insensitivity_widths, sensitivity_curves, sensitivity_grid)
from .shapers import (EI_TOLERANCE, SHAPERS, baselines, pendulum_mode, shaper)

#: the room's public names: this module's and those of the stages it was split into (phase, shapers,
#: design, sensitivity), so that callers keep one import
__all__ = [
    "ACCEPTABLE_ITER", "ACCEPTABLE_TOL", "CONSTRAINT_SAMPLES", "CONVERGED", "DESIGN_STEP", "DesignProblem",
    "EFFORT_WEIGHT", "EI_TOLERANCE", "Evaluation", "HANG_RANGE", "HORIZON_S", "IPOPT_TOL", "LIMIT_FACTOR",
    "MASS_RANGE", "MAX_ITER", "N_FREE", "OBSERVE_S", "PROFILES", "PhaseSetup", "PhaseStudy", "RESTARTS",
    "ResidualProblem", "SHAPERS", "SMOOTH_MAX_POWER", "STARTS", "WIDTH_LEVEL", "WIDTH_LEVELS", "baselines",
    "CYCLE_COLUMNS", "chain_start", "chained_reference", "cycle_sets", "whole_cycle",
    "design_problem", "drive_phases", "evaluate", "insensitivity_width", "insensitivity_widths",
    "optimize_phase", "parse_uncertain", "pendulum_mode", "phase_setup", "residual_energy", "samples",
    "sensitivity_curves", "sensitivity_grid", "shaper", "study_phase",
]


PROFILES = ("cycloidal", *SHAPERS, "optimized", "robust")


# -- a phase's study: design, baselines, evaluation on every model ----------------------

@dataclass
class PhaseStudy:
    """Everything ``cranegen optimize`` reports for one phase."""

    phase: str
    design: str
    mode: dict
    profiles: dict  # name -> Profile
    evaluations: list  # Evaluation, for every profile on every evaluated model
    optimization: dict  # profile name (optimized, robust) -> the solve's result
    window_s: float
    sensitivity: list = field(default_factory=list)  # rows of the sensitivity curves (sensitivity_curves)
    chained: bool = False  # the phase started inside the cycle (chains), not from rest


def _with_window(scenario: Scenario, phase: str, duration: float) -> Scenario:
    t0 = dict((n, a) for n, a, _b in scenario.windows)[phase]
    return scenario.with_changes({"cycle": {phase: [t0, t0 + duration]}}, f"--objective time ({phase} window)")


def design_problem(phase: str, design: tuple[str, ...], scenario: Scenario, uncertain=(), step: float = DESIGN_STEP,
                   steppers: dict | None = None, chain: dict | None = None) -> DesignProblem:
    """The :class:`DesignProblem` of ``phase`` over the load models ``design`` × the samples of ``uncertain``
    (``[(name, δ)]``), its runs at RK4 step ``step`` (s).

    ``chain`` (``{drive: Profile}`` of earlier phases, possibly empty): every member starts where the cycle
    leaves it at the move's start, the earlier phases run on these profiles (the scenario's law where none
    is given) on that member's model and parameters (:func:`chain_start`); None: from rest."""
    import casadi as ca

    steppers = {} if steppers is None else steppers
    c = ca.MX.sym("c", N_FREE)
    members = []
    for variant in design:
        module = scenario.machine.module(variant)
        nominal = dict(zip(module.PARAMETERS, run_parameters(module, scenario)))
        for name, _d in uncertain:
            if name not in nominal:
                raise UserError(f"--uncertain {name}: {variant} has no parameter {name!r}")
        for sample in samples(list(uncertain), nominal):
            setup = phase_setup(variant, phase, scenario, parameters=sample, step=step)
            if chain is not None:
                late = [d for d, prof in chain.items() if prof.t_end > setup.t_start + 1e-9]
                if late:  # the design holds the other drives (ResidualProblem): they must be done
                    raise UserError(f"{phase}: the earlier profile of {', '.join(late)} is still moving when "
                                    f"the move starts at {setup.t_start:g} s")
                setup = chain_start(setup, chain, step)
            if variant not in steppers:
                steppers[variant] = DrivenStepper(setup.module, differentiable=True)
            m = ResidualProblem(setup, stepper=steppers[variant], c=c)
            m.sample_label = "".join(f" {k}={v:.4g}" for k, v in sample.items())
            members.append(m)
    return DesignProblem(members)


def optimize_phase(phase: str, design, scenario: Scenario,
                   objective: str = "residual", bound: float | None = None, max_iter: int = MAX_ITER,
                   log=lambda text: None, start: str = "cycloid",
                   uncertain=(), step: float = DESIGN_STEP, label: str = "optimized", progress: bool = False,
                   chain: dict | None = None):
    """The optimised spline of ``phase`` over the design models ``design`` (one name or a tuple; with
    ``uncertain``, over their samples too): least :class:`DesignProblem` objective in the scenario's
    window, or (``objective="time"``) the shortest window where every design member is left with at most
    ``bound`` J (default: 1 % of the cycloid's residual on that member in the scenario's window), found by
    bisection on the window's length.  Returns ``(setup of the first member, problem, result)``.

    ``log`` hears of each step as it begins (building the problem, each solve) and of each result;
    ``progress``: a bar of IPOPT's iterations and objective on stderr during each solve (timed lines off
    a terminal; :class:`~cranegen.study.cycle.progress.Progress`); ``chain``: the earlier phases'
    profiles the members start after (:func:`design_problem`; None: from rest)."""
    design = (design,) if isinstance(design, str) else tuple(design)
    if start not in STARTS:
        raise UserError(f"--start {start!r}: allowed are {', '.join(STARTS)}")
    steppers: dict = {}
    n_samples = len(samples(list(uncertain), {name: 1.0 for name, _d in uncertain}))
    log(f"{phase} {label}: building the design problem on {','.join(design)}"
        + (f" x {n_samples} parameter samples" if n_samples > 1 else "")
        + f" ({len(design) * n_samples} member{'s' if len(design) * n_samples > 1 else ''})")
    problem = design_problem(phase, design, scenario, uncertain, step, steppers, chain)
    mode = pendulum_mode(problem.members[0].setup) if start in ("zvd", "best") else None

    def solve(pr, what=""):
        return _solve_from_start(pr, f"{phase} {label}{what}", start, mode, max_iter, progress)

    result = solve(problem)
    log(f"{phase} {label} on {','.join(design)} ({len(problem.members)} members, start {result['start']}): worst residual "
        f"{max(result['ratios']) * 100:.4g} % of the cycloid fit's, objective {result['initial_objective']:.4g} -> "
        f"{result['objective']:.6g} in {result['iterations']} IPOPT iterations, {result['wall_s']:.1f} s "
        f"({result['status']})")
    if objective == "residual":
        return problem.members[0].setup, problem, result
    if objective != "time":
        raise UserError(f"--objective {objective!r}: allowed are residual, time")
    bounds = [0.01 * J0 if bound is None else float(bound) for J0 in problem.references]
    # a window meets the bound with a converged, feasible design only (a short window can make the limits
    # infeasible; IPOPT's last point there is no move the drive can make)
    meets = lambda r: r["converged"] and r["feasible"] and all(J <= b for J, b in zip(r["residuals_J"], bounds))
    if not meets(result):
        raise UserError(f"--objective time: even the scenario's {phase} window "
                        f"({problem.members[0].setup.duration:g} s) leaves {max(result['residuals_J']):.3g} J "
                        f"> the bound; lengthen the window or raise --bound")

    def problem_of(window: float):
        return design_problem(phase, design, _with_window(scenario, phase, window), uncertain, step, steppers, chain)

    s, pr, r, history, hi = _shortest_window(phase, scenario, problem, result, problem_of, solve, meets, log)
    r = {**r, "bounds_J": bounds, "window_search": history, "phase_window_s": hi}
    return s, pr, r


def _solve_from_start(pr, name: str, start: str, mode, max_iter: int, progress: bool) -> dict:
    """The solve of design problem ``pr`` from ``start``; ``best``: from both starts, the lower objective
    (where the limits are active the problem has more than one local minimum: lifting in 0.65 of a
    period).  ``name`` names the progress bar; ``mode`` is the pendulum mode a ZVD start shapes."""
    tried = []
    for kind in (("cycloid", "zvd") if start == "best" else (start,)):
        with Progress(None, name + (f" from {kind}" if start == "best" else ""), "iteration", enabled=progress,
                      failures=False) as bar:
            def told(f, bar=bar):
                bar.note(f"objective {f:.4g}")
                bar.update()

            r = pr.solve(pr.start(kind, mode), max_iter=max_iter, on_iteration=told)
        r["start"] = kind
        tried.append(r)
    best = min(tried, key=lambda r: (not r["converged"], r["objective"]))
    if start == "best":
        best["starts"] = {r["start"]: {"objective": r["objective"], "status": r["status"]} for r in tried}
    return best


def _shortest_window(phase: str, scenario: Scenario, problem, result: dict, problem_of, solve, meets, log):
    """Bisection on the length of ``phase``'s window (s) for the shortest whose design ``meets`` the bound,
    from the scenario's window (``problem``, ``result``: met) down to a quarter of it, six halvings (1.2 %
    of the window).  ``problem_of(window)`` is the design problem in a window that long (the move is that
    less the drive's rests), ``solve(problem, what)`` its solve.  Returns ``(setup, problem, result,
    history, window)`` of the shortest window met."""
    best = (problem.members[0].setup, problem, result)
    t0, t1 = dict((n, (a, b)) for n, a, b in scenario.windows)[phase]
    lo, hi = 0.25 * (t1 - t0), t1 - t0
    history = [{"window_s": hi, "move_s": problem.members[0].setup.duration,
                "worst_residual_J": max(result["residuals_J"]), "meets_bound": True}]
    for _ in range(6):  # bisection: 1.2 % of the window
        mid = 0.5 * (lo + hi)
        pr = problem_of(mid)
        r = solve(pr, f" window {mid:.3f} s")
        ok = meets(r)
        history.append({"window_s": mid, "move_s": pr.members[0].setup.duration,
                        "worst_residual_J": max(r["residuals_J"]), "meets_bound": ok,
                        "status": r["status"]})
        log(f"  window {mid:.3f} s: worst residual {max(r['residuals_J']):.4g} J "
            f"({'within' if ok else 'above'} the bound) [{r['status']}]")
        if ok:
            hi, best = mid, (pr.members[0].setup, pr, r)
        else:
            lo = mid
    return (*best, history, hi)


def study_phase(phase: str, design, evaluate_on: tuple[str, ...], scenario: Scenario,
                objective: str = "residual", bound: float | None = None,
                max_iter: int = MAX_ITER, log=lambda text: None,
                start: str = "cycloid", uncertain=(), step: float = DESIGN_STEP,
                sensitivity_points: int = 0, progress: bool = False, chains: dict | None = None) -> PhaseStudy:
    """Optimise ``phase``, build the baselines, and run every profile on every model (of the scenario's
    machine).

    ``design``: one load model, or several (a tuple): then ``optimized`` is the design on the first alone and
    ``robust`` the design over all of them (and over the samples of ``uncertain``, ``[(name, δ)]``); one model
    with ``uncertain`` gives ``robust`` too.  ``sensitivity_points`` > 0: the sensitivity curves
    (:func:`sensitivity_curves`) with that many hang-depth points.  ``progress``: a bar (timed lines off a
    terminal) of each step — IPOPT's iterations and objective in each solve, the evaluation runs, the
    sensitivity points — and ``log`` a line as each step begins.

    ``chains`` (``{profile name: {drive: Profile}}``, the earlier phases' profiles of each name; None: every
    move from rest): the phase starts inside the cycle — each design's members and each profile's runs
    start where the earlier phases, run on the profiles of the same name (the scenario's law where a name
    has none), leave the crane (:func:`chain_start`); the sensitivity curves stay rest to rest.
    """
    machine = scenario.machine
    design = (design,) if isinstance(design, str) else tuple(design)
    wall = time.perf_counter()
    designs = {"optimized": ((design[0],), ())}
    if len(design) > 1 or uncertain:
        designs["robust"] = (design, tuple(uncertain))
    solved = {}
    for name, (models, unc) in designs.items():
        solved[name] = optimize_phase(phase, models, scenario, objective, bound, max_iter, log, start=start,
                                      uncertain=unc, step=step, label=name, progress=progress,
                                      chain=None if chains is None else chains.get(name, {}))
    # The baselines move in the scenario's window; the optimised splines in their own, which is the same
    # window unless --objective time shortened it.
    base = phase_setup(design[0], phase, scenario)
    mode = pendulum_mode(base)
    log(f"  pendulum mode of {design[0]} at the start of {phase}: T_d = {mode['period_s']:.4f} s, "
        f"zeta = {mode['zeta']:.2e}")
    profiles = dict(baselines(base, mode))
    for name, (setup, problem, result) in solved.items():
        profiles[name] = problem.members[0].profile(result["coefficients"], label=name)
    evals = _evaluate_profiles(phase, profiles, solved, base, design[0], evaluate_on, scenario, chains, progress,
                               log)
    optimization = _optimization_record(solved, designs)
    optimization["total_s"] = time.perf_counter() - wall
    study = PhaseStudy(phase=phase, design=",".join(design), mode=mode, profiles=profiles, evaluations=evals,
                       optimization=optimization, window_s=solved["optimized"][0].duration,
                       chained=chains is not None)
    if sensitivity_points:
        t = time.perf_counter()
        points = sum(len(f) for f in sensitivity_grid(sensitivity_points).values()) * len(evaluate_on)
        log(f"{phase}: sensitivity curves, {points} points of {len(profiles)} profiles")
        with Progress(points, f"{phase} sensitivity", "point", enabled=progress, final=False,
                      failures=False) as bar:
            study.sensitivity = sensitivity_curves(phase, profiles, evaluate_on, scenario, sensitivity_points,
                                                   step=step, log=bar.around(log), done=bar.update)
        optimization["sensitivity_s"] = time.perf_counter() - t
    return study


def _evaluate_profiles(phase: str, profiles: dict, solved: dict, base, design: str, evaluate_on, scenario,
                       chains: dict | None, progress: bool, log) -> list:
    """Every profile run on every model of ``evaluate_on``: in the scenario's window (``base`` is the setup
    of model ``design``), an optimised spline in its own (shorter under ``--objective time``), from where
    the earlier phases of ``chains`` leave the crane."""
    evals = []
    log(f"{phase}: running {len(profiles)} profiles on {', '.join(evaluate_on)}")
    with Progress(len(profiles) * len(evaluate_on), f"{phase} evaluation", "run", enabled=progress,
                  final=False, failures=False) as bar:
        say = bar.around(log)
        for variant in evaluate_on:
            s_base = base if variant == design else phase_setup(variant, phase, scenario)
            for name, prof in profiles.items():
                s = s_base
                if prof.t_end != s_base.t_end and name in solved:  # a shortened window (--objective time)
                    s = phase_setup(variant, phase, _with_window(scenario, phase, prof.duration))
                earlier = None
                if chains is not None:
                    earlier = chains.get(name, {})
                    s = chain_start(s, earlier)
                ev = evaluate(s, prof, name, earlier=earlier)
                evals.append(ev)
                bar.update()
                say(f"  {name:<10} on {variant:<7}: residual {ev.residual_energy_J:10.4g} J, "
                    f"max position error {ev.max_position_error_m * 1e3:8.3f} mm")
    return evals


def _optimization_record(solved: dict, designs: dict) -> dict:
    """What each design's solve did, JSON-ready: IPOPT's result, the spline's coefficients, the limits, the
    design models and their uncertain parameters, the steps of the design problem."""
    optimization = {}
    for name, (setup, problem, result) in solved.items():
        optimization[name] = {**{k: v for k, v in result.items() if k != "coefficients"},
                              "coefficients": [float(c) for c in result["coefficients"]], "n_free": N_FREE,
                              "limits": {"velocity": setup.limits[0], "acceleration": setup.limits[1]},
                              "design_step_s": setup.step, "design": list(designs[name][0]),
                              "uncertain": {k: d for k, d in designs[name][1]},
                              "steps": int(round((setup.duration + OBSERVE_S) / setup.step))}
    return optimization
