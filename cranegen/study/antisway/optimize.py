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
SHAPERS = ("zv", "zvd", "ei")
PROFILES = ("cycloidal", *SHAPERS, "optimized", "robust")
EI_TOLERANCE = 0.05  # the EI shaper's vibration tolerance V (residual amplitude at the design frequency)
DESIGN_STEP = 1e-3  # default RK4 step of the design runs, s (the lumped model's; the evaluation uses the scenario's)
EFFORT_WEIGHT = 1e-4  # weight of the drive-effort term of the design objective (see DesignProblem)
SMOOTH_MAX_POWER = 8  # the p of the p-norm that stands for the worst case over the design members
MAX_ITER = 200  # IPOPT iterations, at most
IPOPT_TOL = 1e-7  # IPOPT's (scaled) convergence tolerance
ACCEPTABLE_TOL = 1e-5  # ... and the looser one it may stop at after ACCEPTABLE_ITER acceptable iterations
ACCEPTABLE_ITER = 8
STARTS = ("cycloid", "zvd", "best")  # best: both, keep the lower objective
RESTARTS = 2  # IPOPT restarts from the best iterate after a failed solve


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
                machine: Machine | None = None, parameters: dict | None = None,
                step: float | None = None) -> PhaseSetup:
    """Equilibria before and after the move of ``phase`` for load model ``variant`` of ``machine`` (default:
    the scenario's; without one, the built-in crane).

    ``parameters``: runtime parameters set last (SI; e.g. ``{"hang_depth": 1.2 * nominal}``, a sample of an
    uncertain parameter); ``step``: the RK4 step of the setup's runs (s; default the scenario's for the
    variant; it must divide the recording interval).
    """
    machine = machine_of(machine, scenario)
    scenario = scenario or default_scenario(machine)
    module = machine.module(variant)
    p = run_parameters(module, scenario, parameters)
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
    h = scenario.step(variant) if step is None else scenario.checked_step(step, "--design-step")
    return PhaseSetup(module=module, phase=phase, drive=drive, p=p, step=h,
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


def shaper(kind: str, mode: dict, tolerance: float = EI_TOLERANCE) -> list[tuple[float, float]]:
    """ZV, ZVD or EI impulses ``(t_i, A_i)`` for a mode of damping ``ζ`` and damped period ``T_d``.

    ``K = exp(−ζπ/√(1 − ζ²))``; ZV: ``[1, K]/(1 + K)`` at ``0, T_d/2``;
    ZVD: ``[1, 2K, K²]/(1 + K)²`` at ``0, T_d/2, T_d``;
    EI (extra-insensitive, vibration tolerance ``V``, Singhose's closed form
    for an undamped mode): ``[(1 + V)/4, (1 − V)/2, (1 + V)/4]`` at
    ``0, T_d/2, T_d``.  Its residual amplitude at the design frequency is
    ``V`` (not 0): the design trades that for a wider band where it stays
    below ``V``.  The undamped form is used as it stands, because the modes
    here have ``ζ ≈ 3e-5``: damping changes the exact amplitudes by ``O(ζ)``.
    """
    z, Td = mode["zeta"], mode["period_s"]
    K = math.exp(-z * math.pi / math.sqrt(1 - z * z))
    if kind == "zv":
        return [(0.0, 1 / (1 + K)), (Td / 2, K / (1 + K))]
    if kind == "zvd":
        s = (1 + K) ** 2
        return [(0.0, 1 / s), (Td / 2, 2 * K / s), (Td, K * K / s)]
    if kind == "ei":
        V = tolerance
        return [(0.0, (1 + V) / 4), (Td / 2, (1 - V) / 2), (Td, (1 + V) / 4)]
    raise ValueError(kind)


def baselines(setup: PhaseSetup, mode: dict) -> dict[str, dp.Profile]:
    """The cycloidal law over the window, and that command through the ZV, ZVD and EI shapers."""
    out = {"cycloidal": dp.law_profile(setup.drive, "cycloidal", setup.t_start, setup.t_end, setup.start, setup.end)}
    for kind in SHAPERS:
        out[kind] = dp.Profile(setup.drive, "shaped", setup.t_start, setup.start, setup.end, law="cycloidal",
                               base_duration=setup.duration, impulses=shaper(kind, mode), label=kind)
    return out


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
    u = setup.reference(profile)(stage_times(setup.t_start, setup.step, N))  # (N, 4, nu)
    U = np.ascontiguousarray(u.transpose(2, 0, 1).reshape(stepper.nu, 4 * N))
    X = np.asarray(stepper.steps(N)(setup.x_start, U, setup.step, setup.p))
    if not np.isfinite(X).all():
        return math.nan
    E = np.asarray(stepper.energy.map(len(cols))(X[:, cols], setup.p)[0]).ravel()  # output 0: E_mech
    return float(np.mean(E) - setup.E_eq)


class ResidualProblem:
    """``J(c)``: mean residual energy (J) over :data:`OBSERVE_S` after a spline move with free coefficients ``c``.

    The reference of every RK4 stage is affine in ``c`` (the basis at the
    stage times is numbers), so the graph is ``c → U → N RK4 steps → E_mech``
    and CasADi differentiates it end to end.  Several problems (load models,
    samples of uncertain parameters) can share one symbol ``c``
    (:class:`DesignProblem` combines them).
    """

    def __init__(self, setup: PhaseSetup, n_free: int = N_FREE, observe: float = OBSERVE_S,
                 stepper: DrivenStepper | None = None, c=None):
        import casadi as ca

        self.setup, self.n_free = setup, n_free
        s, h, T = setup, setup.step, setup.duration
        self.knots = dp.clamped_knots(n_free + 6)
        N, cols = _observed_columns(s, T, observe)
        self.stepper = stepper or DrivenStepper(s.module, differentiable=True)
        nd, nu = len(s.drive_names), self.stepper.nu
        k = s.drive_names.index(s.drive)
        tau = ((stage_times(s.t_start, h, N) - s.t_start) / T).ravel()  # column 4j + stage of step j
        delta = s.end - s.start
        G, const = self._affine(tau, delta, T)
        U0 = np.zeros((nu, 4 * N))
        for d, name in enumerate(s.drive_names):
            U0[d] = s.held[name]
        c = ca.MX.sym("c", n_free) if c is None else c
        rows = [ca.MX(1, 4 * N) for _ in range(nu)]
        for j, row in enumerate((k, nd + k, 2 * nd + k)):
            U0[row] = const[j]
            rows[row] = ca.mtimes(ca.DM(G[j]), c).T
        U = ca.DM(U0) + ca.vertcat(*rows)
        X = self.stepper.steps(N)(s.x_start, U, h, s.p)
        self.observed_times = s.t_start + (np.arange(1, N + 1) * h)[cols]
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

    def fit(self, profile: dp.Profile | None = None) -> np.ndarray:
        """Free coefficients of the least-squares fit of ``s(τ)`` of ``profile`` compressed (or stretched)
        in time onto the window (default: the cycloid over the window)."""
        tau = np.linspace(0.0, 1.0, 1001)
        if profile is None:
            s, _, _ = dp.law("cycloidal", tau * (1 - 1e-12))
        else:
            s, _, _ = profile.normalised(profile.t_start + tau * (1 - 1e-12) * profile.duration)
        B = dp.basis(self.knots, dp.DEGREE, tau)
        c, *_ = np.linalg.lstsq(B[:, 3:-3], s - B[:, -3:].sum(axis=1), rcond=None)
        return c

    def initial(self) -> np.ndarray:
        """Free coefficients of the least-squares fit of the cycloid (the default start of the optimisation)."""
        return self.fit()

    def profile(self, c: np.ndarray, label: str = "optimized") -> dp.Profile:
        s = self.setup
        return dp.spline_profile(s.drive, s.t_start, s.t_end, s.start, s.end, c, label=label)

    def solve(self, c0: np.ndarray | None = None, max_iter: int = MAX_ITER, **kw) -> dict:
        """:meth:`DesignProblem.solve` of this problem alone."""
        return DesignProblem([self], **kw).solve(c0, max_iter=max_iter)


def _iteration_recorder(n: int, ng: int):
    """A CasADi callback IPOPT calls after every iteration; it keeps ``(f, x)`` of each."""
    import casadi as ca

    class Recorder(ca.Callback):
        def __init__(self):
            ca.Callback.__init__(self)
            self.iterates = []
            self.construct("antisway_iterates", {})

        def get_n_in(self):
            return ca.nlpsol_n_out()

        def get_n_out(self):
            return 1

        def get_name_in(self, i):
            return ca.nlpsol_out(i)

        def get_name_out(self, i):
            return "ret"

        def get_sparsity_in(self, i):
            name = ca.nlpsol_out(i)
            size = {"f": 1, "x": n, "lam_x": n, "g": ng, "lam_g": ng}.get(name, 0)
            return ca.Sparsity.dense(size, 1)

        def eval(self, arg):
            self.iterates.append((float(arg[1]), np.asarray(arg[0]).ravel().copy()))
            return [0]

    return Recorder()


class DesignProblem:
    """The design objective over one or more members (load models × samples of uncertain parameters).

    With ``r_m(c) = J_m(c) / J_m(c_cyc)`` each member's residual energy as a
    fraction of what the cycloid's spline fit ``c_cyc`` leaves on it,

    ``f(c) = (Σ_m r_m(c)^p)^(1/p) + w · R(c)``,  ``R(c) = ∫ r̈² dt / ∫ r̈_cyc² dt``,

    a smooth maximum (the p-norm, :data:`SMOOTH_MAX_POWER` = 8: between the
    worst ``r_m`` and ``M^(1/p)`` times it for ``M`` members; one member: its
    ``r``) plus a small drive-effort term (``w`` = :data:`EFFORT_WEIGHT`; the
    mean square acceleration relative to the cycloid's).  The effort term
    makes the optimum well posed: without it the zero-swing moves form a flat
    valley (on the lumped model every ``c`` that cancels the pendulum's two
    modal amplitudes), along which IPOPT wandered and the design's outcome on
    the other models changed by 40 % with a 1e-13 change of the dynamics.
    With it, ``f`` near the valley is strictly convex in ``c`` (``R`` is a
    positive-definite quadratic: the acceleration's B-spline basis has full
    rank), so the minimum is an isolated point; it costs at most ``w · R``
    (1e-4 of the cycloid's residual for ``R ≈ 1``) of residual.

    Constraints are linear in ``c``: ``|ṙ| ≤ v_max``, ``|r̈| ≤ a_max`` and the
    stroke at :data:`CONSTRAINT_SAMPLES` points (of the first member; all
    share the window and the drive).
    """

    def __init__(self, members: list[ResidualProblem], weight: float = EFFORT_WEIGHT,
                 power: int = SMOOTH_MAX_POWER, c_ref: np.ndarray | None = None):
        import casadi as ca

        self.members, self.weight, self.power = members, float(weight), int(power)
        first = members[0]
        self.c = c = first.c
        self.c_ref = first.initial() if c_ref is None else np.asarray(c_ref, dtype=float)
        self.references = [float(m.objective(self.c_ref)) for m in members]
        for m, J0 in zip(members, self.references):
            if not J0 > 0:
                raise UserError(f"{m.setup.phase} on {m.setup.variant}: the cycloid leaves no residual "
                                f"({J0:.3g} J); nothing to design against")
        r = ca.vertcat(*[m.J / J0 for m, J0 in zip(members, self.references)])
        worst = r[0] if len(members) == 1 else ca.sum1(r ** self.power) ** (1.0 / self.power)
        Ga, ka = first.limit_rows[2], first.limit_const[2]
        acc = ca.mtimes(ca.DM(Ga), c) + ca.DM(ka)
        acc_ref = Ga @ self.c_ref + ka
        R = ca.sumsqr(acc) / float(acc_ref @ acc_ref)
        self.f = worst + self.weight * R
        self.ratios = ca.Function("residual_ratios", [c], [r])
        self.objective = ca.Function("design_objective", [c], [self.f, worst, R])

    def start(self, kind: str, mode: dict | None = None) -> np.ndarray:
        """The start of the optimisation: ``cycloid`` (the spline fit of the cycloid over the window) or
        ``zvd`` (the fit of the ZVD-shaped cycloid of ``mode`` compressed in time onto the window: the shaped
        move is ``T + T_d`` long, so in the window it is the same shape, faster)."""
        first = self.members[0]
        if kind == "cycloid":
            return first.initial()
        if kind == "zvd":
            s = first.setup
            shaped = dp.Profile(s.drive, "shaped", s.t_start, s.start, s.end, law="cycloidal",
                                base_duration=s.duration, impulses=shaper("zvd", mode))
            return first.fit(shaped)
        raise UserError(f"--start {kind!r}: allowed are {', '.join(STARTS)}")

    def solve(self, c0: np.ndarray | None = None, max_iter: int = MAX_ITER, tol: float = IPOPT_TOL) -> dict:
        """Minimise ``f`` with IPOPT (limited-memory Hessian, exact gradient).

        Returns the best feasible iterate IPOPT visited (usually its last one),
        IPOPT's return status, and the members' residuals there.
        """
        import casadi as ca

        first = self.members[0]
        s = first.setup
        c0 = first.initial() if c0 is None else np.asarray(c0, dtype=float)
        vmax, amax = s.limits
        Gr, Gv, Ga = first.limit_rows
        kr, kv, ka = first.limit_const
        A = np.vstack([Gv, Ga])
        lo = np.concatenate([-vmax - kv, -amax - ka])
        hi = np.concatenate([vmax - kv, amax - ka])
        if s.stroke_limits is not None:
            A = np.vstack([A, Gr])
            lo = np.concatenate([lo, s.stroke_limits[0] - kr])
            hi = np.concatenate([hi, s.stroke_limits[1] - kr])
        nlp = {"x": self.c, "f": self.f, "g": ca.mtimes(ca.DM(A), self.c)}
        # A quasi-Newton model of full memory for a dozen unknowns; adaptive barrier updates keep the line
        # search short (each trial point is a whole simulation per member).  The tolerances are ones IPOPT
        # meets on these problems (f is O(1): the residual relative to the cycloid's): tol on the scaled KKT
        # error, and an acceptable level it may stop at when progress stalls at the floor of the rounding.
        opts = {"ipopt.hessian_approximation": "limited-memory", "ipopt.limited_memory_max_history": 2 * first.n_free,
                "ipopt.mu_strategy": "adaptive", "ipopt.print_level": 0, "print_time": False,
                "ipopt.max_iter": int(max_iter), "ipopt.tol": tol, "ipopt.acceptable_tol": ACCEPTABLE_TOL,
                "ipopt.acceptable_iter": ACCEPTABLE_ITER, "ipopt.sb": "yes"}
        slack = 1e-9 * (1.0 + np.maximum(np.abs(lo), np.abs(hi)))
        feasible = lambda c: bool(np.all(A @ c >= lo - slack) and np.all(A @ c <= hi + slack))
        # IPOPT may end a solve with a failure status (Error_In_Step_Computation: its limited-memory model
        # degenerates near the floor of the rounding); it is then restarted from the best feasible iterate
        # with a fresh model, at most RESTARTS times, and the status reported is the last solve's.
        # ("statuses" lists every solve's.)
        statuses, iterations, wall, cpu, t_f, t_g, n_f, n_g = [], 0, 0.0, 0.0, 0.0, 0.0, 0, 0
        start, candidates = c0, []
        for _attempt in range(1 + RESTARTS):
            recorder = _iteration_recorder(first.n_free, A.shape[0])
            solver = ca.nlpsol("antisway", "ipopt", nlp, {**opts, "iteration_callback": recorder})
            w0, p0 = time.perf_counter(), time.process_time()
            sol = solver(x0=start, lbg=lo, ubg=hi)
            wall, cpu = wall + time.perf_counter() - w0, cpu + time.process_time() - p0
            st = solver.stats()
            t_f += st.get("t_wall_nlp_f", 0.0)
            t_g += st.get("t_wall_nlp_grad_f", 0.0) + st.get("t_wall_nlp_jac_g", 0.0)
            n_f += int(st.get("n_call_nlp_f", 0))
            n_g += int(st.get("n_call_nlp_grad_f", 0))
            iterations += int(st["iter_count"])
            statuses.append(st["return_status"])
            final = np.asarray(sol["x"]).ravel()
            candidates += [(f, c) for f, c in recorder.iterates if feasible(c)]
            if feasible(final):
                candidates.append((float(sol["f"]), final))
            if st["return_status"] in (*CONVERGED, "Maximum_Iterations_Exceeded") or not candidates:
                break  # done, or the iteration budget (--max-iter) spent
            start = min(candidates, key=lambda fc: fc[0])[1]
        c = min(candidates, key=lambda fc: fc[0])[1] if candidates else final
        f, worst, R = (float(v) for v in self.objective(c))
        ratios = np.asarray(self.ratios(c)).ravel()
        return {"coefficients": c, "objective": f, "worst_ratio_smooth": worst, "effort": R,
                "ratios": [float(x) for x in ratios],
                "residuals_J": [float(x * J0) for x, J0 in zip(ratios, self.references)],
                "cycloid_fit_J": list(self.references),
                "members": [m.setup.variant + _sample_label(m) for m in self.members],
                "objective_J": float(ratios[0] * self.references[0]), "initial_J": self.references[0],
                "initial_objective": float(self.objective(c0)[0]),
                "best_is_last": bool(np.array_equal(c, final)), "feasible": bool(candidates),
                "iterations": iterations, "status": statuses[-1], "statuses": statuses,
                "success": statuses[-1] in CONVERGED, "converged": statuses[-1] in CONVERGED, "wall_s": wall,
                "cpu_s": cpu, "objective_s": t_f, "derivative_s": t_g, "effort_weight": self.weight,
                "smooth_max_power": self.power, "evaluations": {"f": n_f, "grad_f": n_g}}


CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


def _sample_label(member: ResidualProblem) -> str:
    return getattr(member, "sample_label", "")


# -- uncertain parameters -------------------------------------------------------------

def parse_uncertain(text: str) -> tuple[str, float]:
    """``NAME=±P%`` (or ``NAME=P%``, ``NAME=±F`` with F a fraction) → ``(NAME, P/100)``; a UserError otherwise."""
    name, sep, value = text.partition("=")
    name, value = name.strip(), value.strip().lstrip("±").lstrip("+-").strip()
    pct = value.endswith("%")
    try:
        x = float(value.rstrip("%")) / (100.0 if pct else 1.0)
    except ValueError:
        x = math.nan
    if not sep or not name or not (0 < x < 1):
        raise UserError(f"--uncertain {text!r}: give NAME=±P% with 0 < P < 100 (e.g. hang_depth=±20%)")
    return name, x


def samples(uncertain: list[tuple[str, float]], nominal: dict) -> list[dict]:
    """Parameter samples of a robust design: the nominal point, then each uncertain parameter at
    ``(1 ± δ)`` of its nominal value with the others nominal (``1 + 2k`` samples for ``k`` parameters; the
    residual grows with the distance from the design point, so the ends of each range bound it, and the
    one-at-a-time set keeps the cost linear in ``k``)."""
    out = [{}]
    for name, d in uncertain:
        out += [{name: nominal[name] * (1 - d)}, {name: nominal[name] * (1 + d)}]
    return out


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


def _with_window(scenario: Scenario, phase: str, duration: float) -> Scenario:
    t0 = dict((n, a) for n, a, _b in scenario.windows)[phase]
    return scenario.with_changes({"cycle": {phase: [t0, t0 + duration]}}, f"--objective time ({phase} window)")


def design_problem(phase: str, design: tuple[str, ...], scenario: Scenario, uncertain=(), step: float = DESIGN_STEP,
                   steppers: dict | None = None) -> DesignProblem:
    """The :class:`DesignProblem` of ``phase`` over the load models ``design`` × the samples of ``uncertain``
    (``[(name, δ)]``), its runs at RK4 step ``step`` (s)."""
    import casadi as ca

    steppers = {} if steppers is None else steppers
    c = ca.MX.sym("c", N_FREE)
    members = []
    for variant in design:
        module = machine_of(None, scenario).module(variant)
        nominal = dict(zip(module.PARAMETERS, run_parameters(module, scenario)))
        for name, _d in uncertain:
            if name not in nominal:
                raise UserError(f"--uncertain {name}: {variant} has no parameter {name!r}")
        for sample in samples(list(uncertain), nominal):
            setup = phase_setup(variant, phase, scenario, parameters=sample, step=step)
            if variant not in steppers:
                steppers[variant] = DrivenStepper(setup.module, differentiable=True)
            m = ResidualProblem(setup, stepper=steppers[variant], c=c)
            m.sample_label = "".join(f" {k}={v:.4g}" for k, v in sample.items())
            members.append(m)
    return DesignProblem(members)


def optimize_phase(phase: str, design="lumped", scenario: Scenario | None = None,
                   objective: str = "residual", bound: float | None = None, max_iter: int = MAX_ITER,
                   log=lambda text: None, machine: Machine | None = None, start: str = "cycloid",
                   uncertain=(), step: float = DESIGN_STEP, label: str = "optimized"):
    """The optimised spline of ``phase`` over the design models ``design`` (one name or a tuple; with
    ``uncertain``, over their samples too): least :class:`DesignProblem` objective in the scenario's
    window, or (``objective="time"``) the shortest window where every design member is left with at most
    ``bound`` J (default: 1 % of the cycloid's residual on that member in the scenario's window), found by
    bisection on the window's length.  Returns ``(setup of the first member, problem, result)``."""
    machine = machine_of(machine, scenario)
    scenario = scenario or default_scenario(machine)
    design = (design,) if isinstance(design, str) else tuple(design)
    steppers: dict = {}
    problem = design_problem(phase, design, scenario, uncertain, step, steppers)
    if start not in STARTS:
        raise UserError(f"--start {start!r}: allowed are {', '.join(STARTS)}")
    mode = pendulum_mode(problem.members[0].setup) if start in ("zvd", "best") else None

    def solve(pr):
        """The solve from ``start``; ``best``: from both starts, the lower objective (where the limits are
        active the problem has more than one local minimum: lifting in 0.65 of a period)."""
        tried = []
        for kind in (("cycloid", "zvd") if start == "best" else (start,)):
            r = pr.solve(pr.start(kind, mode), max_iter=max_iter)
            r["start"] = kind
            tried.append(r)
        best = min(tried, key=lambda r: (not r["converged"], r["objective"]))
        if start == "best":
            best["starts"] = {r["start"]: {"objective": r["objective"], "status": r["status"]} for r in tried}
        return best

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
    best = (problem.members[0].setup, problem, result)
    # bisection on the phase's window (what _with_window sets); the move is that less the drive's rests
    t0, t1 = dict((n, (a, b)) for n, a, b in scenario.windows)[phase]
    lo, hi = 0.25 * (t1 - t0), t1 - t0
    history = [{"window_s": hi, "move_s": problem.members[0].setup.duration,
                "worst_residual_J": max(result["residuals_J"]), "meets_bound": True}]
    for _ in range(6):  # bisection: 1.2 % of the window
        mid = 0.5 * (lo + hi)
        pr = design_problem(phase, design, _with_window(scenario, phase, mid), uncertain, step, steppers)
        r = solve(pr)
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
    s, pr, r = best
    r = {**r, "bounds_J": bounds, "window_search": history, "phase_window_s": hi}
    return s, pr, r


def study_phase(phase: str, design="lumped", evaluate_on: tuple[str, ...] = ("lumped", "sphere", "box"),
                scenario: Scenario | None = None, objective: str = "residual", bound: float | None = None,
                max_iter: int = MAX_ITER, log=lambda text: None, machine: Machine | None = None,
                start: str = "cycloid", uncertain=(), step: float = DESIGN_STEP,
                sensitivity_points: int = 0) -> PhaseStudy:
    """Optimise ``phase``, build the baselines, and run every profile on every model (of ``machine``: the
    scenario's by default; without a scenario, the built-in crane).

    ``design``: one load model, or several (a tuple): then ``optimized`` is the design on the first alone and
    ``robust`` the design over all of them (and over the samples of ``uncertain``, ``[(name, δ)]``); one model
    with ``uncertain`` gives ``robust`` too.  ``sensitivity_points`` > 0: the sensitivity curves
    (:func:`sensitivity_curves`) with that many hang-depth points.
    """
    machine = machine_of(machine, scenario)
    scenario = scenario or default_scenario(machine)
    design = (design,) if isinstance(design, str) else tuple(design)
    wall = time.perf_counter()
    designs = {"optimized": ((design[0],), ())}
    if len(design) > 1 or uncertain:
        designs["robust"] = (design, tuple(uncertain))
    solved = {}
    for name, (models, unc) in designs.items():
        solved[name] = optimize_phase(phase, models, scenario, objective, bound, max_iter, log, start=start,
                                      uncertain=unc, step=step, label=name)
    # The baselines move in the scenario's window; the optimised splines in their own, which is the same
    # window unless --objective time shortened it.
    base = phase_setup(design[0], phase, scenario)
    mode = pendulum_mode(base)
    log(f"  pendulum mode of {design[0]} at the start of {phase}: T_d = {mode['period_s']:.4f} s, "
        f"zeta = {mode['zeta']:.2e}")
    profiles = dict(baselines(base, mode))
    for name, (setup, problem, result) in solved.items():
        profiles[name] = problem.members[0].profile(result["coefficients"], label=name)
    evals = []
    for variant in evaluate_on:
        s_base = base if variant == design[0] else phase_setup(variant, phase, scenario)
        for name, prof in profiles.items():
            s = s_base
            if prof.t_end != s_base.t_end and name in solved:  # a shortened window (--objective time)
                s = phase_setup(variant, phase, _with_window(scenario, phase, prof.duration))
            ev = evaluate(s, prof, name)
            evals.append(ev)
            log(f"  {name:<10} on {variant:<7}: residual {ev.residual_energy_J:10.4g} J, "
                f"max position error {ev.max_position_error_m * 1e3:8.3f} mm")
    optimization = {}
    for name, (setup, problem, result) in solved.items():
        optimization[name] = {**{k: v for k, v in result.items() if k != "coefficients"},
                              "coefficients": [float(c) for c in result["coefficients"]], "n_free": N_FREE,
                              "limits": {"velocity": setup.limits[0], "acceleration": setup.limits[1]},
                              "design_step_s": setup.step, "design": list(designs[name][0]),
                              "uncertain": {k: d for k, d in designs[name][1]},
                              "steps": int(round((setup.duration + OBSERVE_S) / setup.step))}
    optimization["total_s"] = time.perf_counter() - wall
    study = PhaseStudy(phase=phase, design=",".join(design), mode=mode, profiles=profiles, evaluations=evals,
                       optimization=optimization, window_s=solved["optimized"][0].duration)
    if sensitivity_points:
        t = time.perf_counter()
        study.sensitivity = sensitivity_curves(phase, profiles, evaluate_on, scenario, sensitivity_points,
                                               step=step, log=log)
        optimization["sensitivity_s"] = time.perf_counter() - t
    return study


# -- sensitivity curves --------------------------------------------------------------

HANG_RANGE = (0.7, 1.3)  # hang depth, factor of the nominal
MASS_RANGE = (0.5, 2.0)  # load mass, factor of the nominal
WIDTH_LEVEL = 0.05  # the insensitivity width: where the residual stays within this fraction of the cycloid's
# ... measured on the residual energy, and on the amplitude (energy ∝ amplitude²: 5 % of the amplitude is
# 0.25 % of the energy), the measure of the shaping literature
WIDTH_LEVELS = {"energy": WIDTH_LEVEL, "amplitude": WIDTH_LEVEL**2}


def sensitivity_grid(points: int) -> dict[str, np.ndarray]:
    """Factors of the nominal value: hang depth evenly over :data:`HANG_RANGE` (``points``, odd so that the
    nominal is on it), load mass geometrically over :data:`MASS_RANGE` (``points`` too)."""
    n = max(3, int(points) | 1)
    return {"hang_depth": np.linspace(*HANG_RANGE, n),
            "load_mass": np.geomspace(*MASS_RANGE, n) if n > 1 else np.ones(1)}


def sensitivity_curves(phase: str, profiles: dict, models, scenario: Scenario, points: int,
                       step: float = DESIGN_STEP, log=lambda text: None) -> list[dict]:
    """Residual energy of every profile on every model, against hang depth and load mass.

    One parameter at a time is scaled by a factor of the grid
    (:func:`sensitivity_grid`), the others nominal; the machine starts from
    the equilibrium of that parameter vector and each profile runs as
    designed (its design knows the nominal only).  Rows: ``profile, phase,
    model, parameter, factor, residual_energy_J, cycloid_J`` (the cycloid's
    at the same point) and ``ratio_to_cycloidal``.  The runs use RK4 step
    ``step`` (s) and one compiled call each (:func:`residual_energy`).
    """
    out = []
    machine = machine_of(None, scenario)
    for variant in models:
        module = machine.module(variant)
        stepper = DrivenStepper(module)
        nominal = dict(zip(module.PARAMETERS, run_parameters(module, scenario)))
        for parameter, factors in sensitivity_grid(points).items():
            for f in factors:
                setup = phase_setup(variant, phase, scenario, parameters={parameter: nominal[parameter] * f},
                                    step=step)
                res = {name: residual_energy(setup, prof, stepper) for name, prof in profiles.items()}
                for name, J in res.items():
                    out.append({"profile": name, "phase": phase, "model": variant, "parameter": parameter,
                                "factor": float(f), "residual_energy_J": J, "cycloid_J": res["cycloidal"],
                                "ratio_to_cycloidal": J / res["cycloidal"]})
        log(f"  sensitivity of {phase} on {variant}: {sum(len(v) for v in sensitivity_grid(points).values())} "
            f"points x {len(profiles)} profiles")
    return out


def insensitivity_width(factors: np.ndarray, ratios: np.ndarray, level: float = WIDTH_LEVEL) -> dict:
    """The interval of factors around 1 where ``ratio ≤ level``, by linear interpolation of ``log ratio``
    between grid points: ``{"low", "high", "width"}`` (factors; ``width = high − low``), ``low``/``high``
    at the grid's end where the curve stays below there (``censored``), all 0 where the nominal itself is
    above ``level``."""
    x, y = np.asarray(factors, float), np.log(np.maximum(np.asarray(ratios, float), 1e-300))
    i0 = int(np.argmin(np.abs(x - 1.0)))
    L = math.log(level)
    if not y[i0] <= L:
        return {"low": 1.0, "high": 1.0, "width": 0.0, "censored": False}

    def edge(direction):
        i = i0
        while 0 <= i + direction < x.size and y[i + direction] <= L:
            i += direction
        j = i + direction
        if not 0 <= j < x.size:
            return float(x[i]), True
        a = (L - y[i]) / (y[j] - y[i])
        return float(x[i] + a * (x[j] - x[i])), False

    lo, c1 = edge(-1)
    hi, c2 = edge(+1)
    return {"low": lo, "high": hi, "width": hi - lo, "censored": c1 or c2}


def insensitivity_widths(rows: list[dict], levels: dict = WIDTH_LEVELS) -> list[dict]:
    """:func:`insensitivity_width` of every (phase, profile, model, parameter) curve of ``rows`` at every
    level of ``levels`` ({measure: level of the energy ratio}): rows with ``measure`` and ``level``."""
    out = []
    keys = dict.fromkeys((r["phase"], r["profile"], r["model"], r["parameter"]) for r in rows)
    for ph, prof, model, par in keys:
        curve = sorted(((r["factor"], r["ratio_to_cycloidal"]) for r in rows
                        if (r["phase"], r["profile"], r["model"], r["parameter"]) == (ph, prof, model, par)))
        for measure, level in levels.items():
            w = insensitivity_width(np.array([c[0] for c in curve]), np.array([c[1] for c in curve]), level)
            out.append({"phase": ph, "profile": prof, "model": model, "parameter": par, "measure": measure,
                        "level": level, **w})
    return out
