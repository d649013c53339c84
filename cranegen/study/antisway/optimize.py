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

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ...engine.driven import DrivenStepper, integrate_driven, stage_times
from ...engine.statics import solve_statics
from ...errors import UserError
from ..cycle import profiles as dp
from ..cycle.machine import Machine, machine_of
from ..cycle.scenario import Scenario, default_scenario
from ..cycle.simulation import run_parameters

OBSERVE_S = 1.0  # the residual energy is averaged over this time after the move, s
HORIZON_S = 5.0  # the load's position error is followed this long after the move, s
N_FREE = 12  # free coefficients of the optimised spline (its acceleration's B-spline)
LIMIT_FACTOR = 2.0  # default velocity and acceleration limits: this times the cycloid's peaks
CONSTRAINT_SAMPLES = 201  # points of the window where the limits are imposed
PROFILES = ("cycloidal", "zv", "zvd", "optimized")


def drive_phases(machine: Machine | None = None) -> tuple[str, ...]:
    """The phases in which a drive of ``machine`` (default: the built-in crane) moves, in cycle order."""
    machine = machine_of(machine)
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


def phase_setup(variant: str, phase: str, scenario: Scenario | None = None,
                machine: Machine | None = None) -> PhaseSetup:
    """Equilibria before and after the move of ``phase`` for load model ``variant`` of ``machine`` (default:
    the scenario's; without one, the built-in crane)."""
    machine = machine_of(machine, scenario)
    scenario = scenario or default_scenario(machine)
    module = machine.module(variant)
    p = run_parameters(module, scenario)
    names = list(module.DRIVE_RECORDS)
    windows = {n: (a, b) for n, a, b in scenario.windows}
    drive = _phase_drive(phase, machine)
    P = list(module.PARAMETERS)
    val = lambda key: float(p[P.index(key)])
    # the move's window: the phase window less the drive's rests ([motion]); the phase window itself where
    # the drive has none
    t0, t1 = val(f"{drive}_t_start"), val(f"{drive}_t_end")
    held = {d: val(f"{d}_end") if windows[module.DRIVE_RECORDS[d]["phase"]][1] <= windows[phase][0] + 1e-12
            else val(f"{d}_start") for d in names}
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
    return PhaseSetup(module=module, phase=phase, drive=drive, p=p, step=scenario.step(variant),
                      record_interval=scenario.record_interval, t_start=t0, t_end=t1, start=start, end=end,
                      held=held, x_start=x_start, x_eq=x_eq, E_eq=E_eq, load_eq=x_eq[load],
                      limits=lim, stroke_limits=module.DRIVE_RECORDS[drive]["limits"], drive_names=names)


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
             observe: float = OBSERVE_S) -> Evaluation:
    """Run ``profile`` on ``setup``'s model from its start equilibrium to ``horizon`` s after the move."""
    module = setup.module
    move_end = profile.t_end
    run = integrate_driven(module, setup.p, setup.reference(profile), setup.step, setup.record_interval,
                           move_end + max(horizon, observe), t0=setup.t_start, x0=setup.x_start)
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


# -- baselines: the law and the input shapers -----------------------------------------

def pendulum_mode(setup: PhaseSetup) -> dict:
    """The lightly damped mode the phase's drive excites most: ``ω_n`` (rad/s), ``ζ``, ``T_d`` (s).

    The driven dynamics ``ẋ = f(x, u)`` linearised at the start equilibrium by
    central differences, ``A = ∂f/∂x``, ``b = ∂f/∂r̈`` of the moving drive;
    among the two oscillatory modes of lowest frequency (the load's swing in
    two directions) the one with the largest ``|w_iᵀ b|`` (left eigenvectors,
    unit length).
    """
    module = setup.module
    rhs = module.compiled.function("rhs_driven")
    nd = len(setup.drive_names)
    u0 = np.concatenate([[setup.held[d] for d in setup.drive_names], np.zeros(2 * nd)])
    x0 = setup.x_start
    f = lambda x, u: np.asarray(rhs(x, u, setup.p)).ravel()
    nx = x0.size
    A = np.zeros((nx, nx))
    for i in range(nx):
        e = np.zeros(nx)
        e[i] = 1e-6 * max(1.0, abs(x0[i]))
        A[:, i] = (f(x0 + e, u0) - f(x0 - e, u0)) / (2 * e[i])
    du = np.zeros(3 * nd)
    du[2 * nd + setup.drive_names.index(setup.drive)] = 1e-3
    b = (f(x0, u0 + du) - f(x0, u0 - du)) / 2e-3
    lam, W = np.linalg.eig(A.T)  # left eigenvectors of A
    cand = [i for i in range(nx) if lam[i].imag > 1e-3 and -lam[i].real < 0.5 * abs(lam[i])]
    cand = sorted(cand, key=lambda i: lam[i].imag)[:2]
    if not cand:
        raise UserError(f"{module.VARIANT}: no lightly damped oscillation at the start of {setup.phase}")
    best = max(cand, key=lambda i: abs(W[:, i] @ b) / np.linalg.norm(W[:, i]))
    wn = abs(lam[best])
    zeta = -lam[best].real / wn
    wd = lam[best].imag
    return {"omega_n_rad_s": float(wn), "zeta": float(zeta), "period_s": float(2 * math.pi / wd),
            "candidates_period_s": [float(2 * math.pi / lam[i].imag) for i in cand]}


def shaper(kind: str, mode: dict) -> list[tuple[float, float]]:
    """ZV or ZVD impulses ``(t_i, A_i)`` for a mode of damping ``ζ`` and damped period ``T_d``.

    ``K = exp(−ζπ/√(1 − ζ²))``; ZV: ``[1, K]/(1 + K)`` at ``0, T_d/2``;
    ZVD: ``[1, 2K, K²]/(1 + K)²`` at ``0, T_d/2, T_d``.
    """
    z, Td = mode["zeta"], mode["period_s"]
    K = math.exp(-z * math.pi / math.sqrt(1 - z * z))
    if kind == "zv":
        return [(0.0, 1 / (1 + K)), (Td / 2, K / (1 + K))]
    if kind == "zvd":
        s = (1 + K) ** 2
        return [(0.0, 1 / s), (Td / 2, 2 * K / s), (Td, K * K / s)]
    raise ValueError(kind)


def baselines(setup: PhaseSetup, mode: dict) -> dict[str, dp.Profile]:
    """The cycloidal law over the window, and that command through ZV and ZVD shapers."""
    out = {"cycloidal": dp.law_profile(setup.drive, "cycloidal", setup.t_start, setup.t_end, setup.start, setup.end)}
    for kind in ("zv", "zvd"):
        out[kind] = dp.Profile(setup.drive, "shaped", setup.t_start, setup.start, setup.end, law="cycloidal",
                               base_duration=setup.duration, impulses=shaper(kind, mode), label=kind)
    return out


# -- the optimisation ----------------------------------------------------------------

class ResidualProblem:
    """``J(c)``: mean residual energy (J) over :data:`OBSERVE_S` after a spline move with free coefficients ``c``.

    The reference of every RK4 stage is affine in ``c`` (the basis at the
    stage times is numbers), so the graph is ``c → U → N RK4 steps → E_mech``
    and CasADi differentiates it end to end.
    """

    def __init__(self, setup: PhaseSetup, n_free: int = N_FREE, observe: float = OBSERVE_S,
                 stepper: DrivenStepper | None = None):
        import casadi as ca

        self.setup, self.n_free = setup, n_free
        s, h, T = setup, setup.step, setup.duration
        self.knots = dp.clamped_knots(n_free + 6)
        rec = int(round(s.record_interval / h)) if s.record_interval >= h else 1
        N = int(math.ceil((T + observe) / h - 1e-9))
        N = int(math.ceil(N / rec) * rec)
        self.stepper = stepper or DrivenStepper(s.module, differentiable=True)
        nd, nu = len(s.drive_names), self.stepper.nu
        k = s.drive_names.index(s.drive)
        tau = ((stage_times(s.t_start, h, N) - s.t_start) / T).ravel()  # column 4j + stage of step j
        delta = s.end - s.start
        G, const = self._affine(tau, delta, T)
        U0 = np.zeros((nu, 4 * N))
        for d, name in enumerate(s.drive_names):
            U0[d] = s.held[name]
        c = ca.MX.sym("c", n_free)
        rows = [ca.MX(1, 4 * N) for _ in range(nu)]
        for j, row in enumerate((k, nd + k, 2 * nd + k)):
            U0[row] = const[j]
            rows[row] = ca.mtimes(ca.DM(G[j]), c).T
        U = ca.DM(U0) + ca.vertcat(*rows)
        X = self.stepper.steps(N)(s.x_start, U, h, s.p)
        # samples on the recording grid from the move's end to OBSERVE_S after it (t_j = t_start + (j+1) h)
        t_after = (np.arange(1, N + 1)) * h
        cols = [j for j in range(rec - 1, N, rec) if t_after[j] >= T - 1e-9 and t_after[j] <= T + observe + 1e-9]
        self.observed_times = s.t_start + t_after[cols]
        E = self.stepper.energy.map(len(cols))(X[:, cols], s.p)[0]
        self.c = c
        self.J = ca.sum2(E) / len(cols) - s.E_eq
        self.objective = ca.Function("residual_energy", [c], [self.J])
        self.gradient = ca.Function("residual_energy_gradient", [c], [self.J, ca.gradient(self.J, c)])
        # limits at CONSTRAINT_SAMPLES points of the window: stroke, velocity, acceleration
        tc = np.linspace(0.0, 1.0, CONSTRAINT_SAMPLES)
        Gc, kc = self._affine(tc * (1 - 1e-12), delta, T)
        self.limit_rows = Gc
        self.limit_const = kc

    def _affine(self, tau: np.ndarray, delta: float, T: float):
        """``r, ṙ, r̈ = G c + const`` at normalised times ``τ`` (held at the end from τ = 1 on)."""
        inside = (tau >= 0.0) & (tau < 1.0)
        x = np.clip(tau, 0.0, 1.0)
        G, const = [], []
        for d, scale in enumerate((delta, delta / T, delta / T**2)):
            B = dp.basis(self.knots, dp.DEGREE, x, d)
            Bf = B[:, 3:-3] * inside[:, None]
            k = B[:, -3:].sum(axis=1) * inside
            G.append(scale * Bf)
            if d == 0:  # r = start + Δ s, and s = 1 from τ = 1 on
                const.append(self.setup.start + scale * np.where(tau >= 1.0, 1.0, k))
            else:
                const.append(scale * k)
        return G, const

    def initial(self) -> np.ndarray:
        """Free coefficients of the least-squares fit of the cycloid (the start of the optimisation)."""
        tau = np.linspace(0.0, 1.0, 1001)
        s, _, _ = dp.law("cycloidal", tau * (1 - 1e-12))
        B = dp.basis(self.knots, dp.DEGREE, tau)
        c, *_ = np.linalg.lstsq(B[:, 3:-3], s - B[:, -3:].sum(axis=1), rcond=None)
        return c

    def profile(self, c: np.ndarray, label: str = "optimized") -> dp.Profile:
        s = self.setup
        return dp.spline_profile(s.drive, s.t_start, s.t_end, s.start, s.end, c, label=label)

    def solve(self, c0: np.ndarray | None = None, max_iter: int = 40, tol: float = 1e-9) -> dict:
        """Minimise ``J`` with IPOPT (limited-memory Hessian, exact gradient); returns coefficients and stats."""
        import casadi as ca

        s = self.setup
        c0 = self.initial() if c0 is None else np.asarray(c0, dtype=float)
        scale = float(self.objective(c0))
        if not scale > 0:
            scale = 1.0
        vmax, amax = s.limits
        Gr, Gv, Ga = self.limit_rows
        kr, kv, ka = self.limit_const
        A = np.vstack([Gv, Ga])
        lo = np.concatenate([-vmax - kv, -amax - ka])
        hi = np.concatenate([vmax - kv, amax - ka])
        if s.stroke_limits is not None:
            A = np.vstack([A, Gr])
            lo = np.concatenate([lo, s.stroke_limits[0] - kr])
            hi = np.concatenate([hi, s.stroke_limits[1] - kr])
        nlp = {"x": self.c, "f": self.J / scale, "g": ca.mtimes(ca.DM(A), self.c)}
        # A full-memory quasi-Newton model for a dozen unknowns; adaptive barrier updates keep the line
        # search short (each trial point is a whole simulation).
        opts = {"ipopt.hessian_approximation": "limited-memory", "ipopt.limited_memory_max_history": 2 * self.n_free,
                "ipopt.mu_strategy": "adaptive", "ipopt.print_level": 0, "print_time": False,
                "ipopt.max_iter": max_iter, "ipopt.tol": tol, "ipopt.sb": "yes"}
        solver = ca.nlpsol("antisway", "ipopt", nlp, opts)
        wall = time.perf_counter()
        sol = solver(x0=c0, lbg=lo, ubg=hi)
        wall = time.perf_counter() - wall
        st = solver.stats()
        t_f = st.get("t_wall_nlp_f", 0.0)
        t_g = st.get("t_wall_nlp_grad_f", 0.0) + st.get("t_wall_nlp_jac_g", 0.0)
        c = np.asarray(sol["x"]).ravel()
        return {"coefficients": c, "objective_J": float(self.objective(c)), "initial_J": scale,
                "iterations": int(st["iter_count"]), "status": st["return_status"], "success": bool(st["success"]),
                "wall_s": wall, "objective_s": t_f, "derivative_s": t_g,
                "evaluations": {"f": int(st.get("n_call_nlp_f", 0)), "grad_f": int(st.get("n_call_nlp_grad_f", 0))}}


# -- a phase's study: design, baselines, evaluation on every model ----------------------

@dataclass
class PhaseStudy:
    """Everything ``cranegen optimize`` reports for one phase."""

    phase: str
    design: str
    mode: dict
    profiles: dict  # name -> Profile
    evaluations: list  # Evaluation, for every profile on every evaluated model
    optimization: dict
    window_s: float


def _with_window(scenario: Scenario, phase: str, duration: float) -> Scenario:
    t0 = dict((n, a) for n, a, _b in scenario.windows)[phase]
    return scenario.with_changes({"cycle": {phase: [t0, t0 + duration]}}, f"--objective time ({phase} window)")


def optimize_phase(phase: str, design: str = "lumped", scenario: Scenario | None = None,
                   objective: str = "residual", bound: float | None = None, max_iter: int = 40,
                   log=lambda text: None, machine: Machine | None = None) -> tuple[PhaseSetup, ResidualProblem, dict]:
    """The optimised spline of ``phase`` on ``design``: minimal residual energy in the scenario's window,
    or (``objective="time"``) the shortest window whose optimum is at most ``bound`` J (default: 1 % of
    the cycloid's residual in the scenario's window), found by bisection on the window's length.  ``machine``:
    the scenario's by default; without a scenario, the built-in crane."""
    machine = machine_of(machine, scenario)
    scenario = scenario or default_scenario(machine)
    setup = phase_setup(design, phase, scenario)
    problem = ResidualProblem(setup)
    result = problem.solve(max_iter=max_iter)
    log(f"{phase} on {design}: residual {result['initial_J']:.4g} J (cycloid) -> {result['objective_J']:.4g} J in "
        f"{result['iterations']} IPOPT iterations, {result['wall_s']:.1f} s ({result['status']})")
    if objective == "residual":
        return setup, problem, result
    if objective != "time":
        raise UserError(f"--objective {objective!r}: allowed are residual, time")
    bound = 0.01 * result["initial_J"] if bound is None else float(bound)
    if result["objective_J"] > bound:
        raise UserError(f"--objective time: even the scenario's {phase} window ({setup.duration:g} s) leaves "
                        f"{result['objective_J']:.3g} J > the bound {bound:.3g} J; lengthen the window or raise --bound")
    best = (setup, problem, result)
    lo, hi = 0.25 * setup.duration, setup.duration
    history = [{"window_s": hi, "residual_J": result["objective_J"]}]
    for _ in range(6):  # bisection: 1.6 % of the window
        mid = 0.5 * (lo + hi)
        s = phase_setup(design, phase, _with_window(scenario, phase, mid))
        pr = ResidualProblem(s, stepper=problem.stepper)
        r = pr.solve(max_iter=max_iter)
        history.append({"window_s": mid, "residual_J": r["objective_J"]})
        log(f"  window {mid:.3f} s: residual {r['objective_J']:.4g} J ({'within' if r['objective_J'] <= bound else 'above'}"
            f" the bound {bound:.3g} J)")
        if r["objective_J"] <= bound:
            hi, best = mid, (s, pr, r)
        else:
            lo = mid
    s, pr, r = best
    r = {**r, "bound_J": bound, "window_search": history}
    return s, pr, r


def study_phase(phase: str, design: str = "lumped", evaluate_on: tuple[str, ...] = ("lumped", "sphere", "box"),
                scenario: Scenario | None = None, objective: str = "residual", bound: float | None = None,
                max_iter: int = 40, log=lambda text: None, machine: Machine | None = None) -> PhaseStudy:
    """Optimise ``phase`` on ``design``, build the baselines there, and run every profile on every model
    (of ``machine``: the scenario's by default; without a scenario, the built-in crane)."""
    machine = machine_of(machine, scenario)
    scenario = scenario or default_scenario(machine)
    wall = time.perf_counter()
    setup, problem, result = optimize_phase(phase, design, scenario, objective, bound, max_iter, log)
    # The baselines move in the scenario's window; the optimised spline in its own, which is the same
    # window unless --objective time shortened it.
    same = objective == "residual"
    base = setup if same else phase_setup(design, phase, scenario)
    mode = pendulum_mode(base)
    log(f"  pendulum mode of {design} at the start of {phase}: T_d = {mode['period_s']:.4f} s, zeta = {mode['zeta']:.2e}")
    profiles = {**baselines(base, mode), "optimized": problem.profile(result["coefficients"])}
    evals = []
    for variant in evaluate_on:
        s_base = base if variant == design else phase_setup(variant, phase, scenario)
        s_opt = s_base if same else setup if variant == design else phase_setup(
            variant, phase, _with_window(scenario, phase, setup.duration))
        for name, prof in profiles.items():
            ev = evaluate(s_opt if name == "optimized" else s_base, prof, name)
            evals.append(ev)
            log(f"  {name:<10} on {variant:<7}: residual {ev.residual_energy_J:10.4g} J, "
                f"max position error {ev.max_position_error_m * 1e3:8.3f} mm")
    result = {**{k: v for k, v in result.items() if k != "coefficients"},
              "coefficients": [float(c) for c in result["coefficients"]], "n_free": problem.n_free,
              "limits": {"velocity": setup.limits[0], "acceleration": setup.limits[1]},
              "steps": int(round((setup.duration + OBSERVE_S) / setup.step)), "total_s": time.perf_counter() - wall}
    return PhaseStudy(phase=phase, design=design, mode=mode, profiles=profiles, evaluations=evals,
                      optimization=result, window_s=setup.duration)
