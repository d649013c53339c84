"""The IPOPT design problems: one model's residual swing energy, and the worst case over members.

The residual swing energy of one model is a CasADi function of the profile's
coefficients; the robust design minimises the smooth worst case over the
design members with the drive-effort term."""

from __future__ import annotations

import math
import os
import signal
import time
from contextlib import contextmanager

import numpy as np

from ...engine.driven import DrivenStepper, stage_times
from ...errors import UserError
from ..cycle import profiles as dp
from .phase import OBSERVE_S, PhaseSetup, _observed_columns
from .shapers import shaper


N_FREE = 12  # free coefficients of the optimised spline (its acceleration's B-spline)
STARTS = ("cycloid", "zvd", "best")  # best: both, keep the lower objective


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
CONSTRAINT_SAMPLES = 201  # points of the window where the limits are imposed
DESIGN_STEP = 1e-3  # default RK4 step of the design runs, s (the lumped model's; the evaluation uses the scenario's)
EFFORT_WEIGHT = 1e-4  # weight of the drive-effort term of the design objective (see DesignProblem)
SMOOTH_MAX_POWER = 8  # the p of the p-norm that stands for the worst case over the design members
MAX_ITER = 200  # IPOPT iterations, at most
IPOPT_TOL = 1e-7  # IPOPT's (scaled) convergence tolerance
ACCEPTABLE_TOL = 1e-5  # ... and the looser one it may stop at after ACCEPTABLE_ITER acceptable iterations
ACCEPTABLE_ITER = 8
RESTARTS = 2  # IPOPT restarts from the best iterate after a failed solve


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
        tau = ((stage_times(s.module, s.t_start, h, N) - s.t_start) / T).ravel()  # column 4j + stage of step j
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


def _iteration_recorder(n: int, ng: int, on_iteration=None, stop=None):
    """A CasADi callback IPOPT calls after every iteration (and once at its start point, iteration 0); it
    keeps ``(f, x)`` of each, tells ``on_iteration(k, f)`` (k = 0, 1, ...: IPOPT's iteration count so far)
    and asks IPOPT to stop (``User_Requested_Stop``) once ``stop`` (a list) is not empty."""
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
            f = float(arg[1])
            self.iterates.append((f, np.asarray(arg[0]).ravel().copy()))
            if on_iteration is not None:
                on_iteration(len(self.iterates) - 1, f)
            return [1 if stop else 0]

    return Recorder()


@contextmanager
def _interrupts_stop_ipopt():
    """Ctrl-C and SIGTERM during an IPOPT solve: IPOPT is stopped at its next iteration, then the interrupt
    goes on as it came (KeyboardInterrupt; the handler that was there for SIGTERM, the CLI's Terminated).

    An exception raised in the iteration callback, where Python's handlers run during a solve, is caught
    by CasADi and the solve went on: a Ctrl-C was lost.  So for the solve the signals are only noted
    (the list yielded), the callback asks IPOPT to stop, and the signal is passed on once the solve is
    over.  Outside the main thread (no signals there) nothing changes.
    """
    received: list = []

    def note(signum, frame):
        received.append((signum, frame))

    previous = {}
    try:
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, note)
    except ValueError:  # not the main thread
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        previous = {}
    try:
        yield received
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        if received:
            signum, frame = received[0]
            handler = previous.get(signum)
            if callable(handler):
                handler(signum, frame)  # raises: KeyboardInterrupt, the CLI's Terminated
            elif handler == signal.SIG_DFL:
                if signum == signal.SIGINT:
                    raise KeyboardInterrupt()
                os.kill(os.getpid(), signum)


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

    def solve(self, c0: np.ndarray | None = None, max_iter: int = MAX_ITER, tol: float = IPOPT_TOL,
              on_iteration=None) -> dict:
        """Minimise ``f`` with IPOPT (limited-memory Hessian, exact gradient).

        Returns the best feasible iterate IPOPT visited (usually its last one),
        IPOPT's return status, and the members' residuals there.  ``on_iteration(f)``, if given, is called
        after every IPOPT iteration with its objective (as many calls as ``iterations`` counts, over the
        restarts too).  Ctrl-C or SIGTERM stops IPOPT at its next iteration and is raised after it.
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
        # iteration 0 is IPOPT's start point: not an iteration of its count
        told = None if on_iteration is None else (lambda k, f: k > 0 and on_iteration(f))
        for _attempt in range(1 + RESTARTS):
            with _interrupts_stop_ipopt() as stop:
                recorder = _iteration_recorder(first.n_free, A.shape[0], told, stop)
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
