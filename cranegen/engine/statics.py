"""Static equilibrium by Newton–Raphson on the generated residual (docs/spec.md §6).

With ``q̇ = q̈ = 0`` the equations of motion reduce to

    R(q, λ) = [ Q(q) − C(q)ᵀ λ ;  Φ(q, 0) ] = 0,

unknowns ``z = [q; λ]`` (the cut-joint reactions λj and the drive forces λd).
Convergence is judged on the *scaled* residual: equilibrium rows divided by
the total weight ``W = g Σ m`` (a force error as a fraction of the weight; a
moment error as a lever arm in m), constraint rows in m or rad as they are.
The raw rows reach a rounding floor near 1e-8 N·m, because moments of
~5e5 N·m cancel in them; scaled, the floor is ~1e-13.
The exact Jacobian ``∂R/∂z`` is generated with the residual.  The ropes are
two-sided in this residual (their tension-only switch has no stiffness when
slack); the solution is checked to have every rope in tension.

The yaw of a load hung from one point is a neutral direction (its row and
column of the Jacobian vanish): it is held at its initial value, i.e. that
unknown and its equation are removed.

Globalisation.  Plain Newton from the model's initial guess is tried first,
so a model that converged before gives the same numbers bit for bit.  Only
when it fails (no convergence, a singular Jacobian, or a slack rope at its
root) the solve starts again from the guess: first the closed loops and the
drives are assembled (the constraints solved alone by minimum-norm
Gauss–Newton steps, :func:`cranegen.engine.newton.assemble`: a changed
length can leave the guess far from closing a loop), the multipliers are
set by least squares, and then pseudo-transient continuation
(:func:`cranegen.engine.newton.pseudo_transient`) runs: the
equilibrium rows get a pseudo-time term, so far from the root each step is
an implicit step of the overdamped motion ``W ż = R`` of the machine and
its load (``W`` the weight, per metre or radian) — which falls into a stable
equilibrium from a guess that is far off, e.g. a load placed under the old
hook after a boom was lengthened — and near it the steps become Newton's.
The result says which method found it (``method``) and the iterations of
each.  A failure of both names the variant, the equation with the largest
residual and both attempts.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import NumericalFailure
from .newton import SingularJacobian, assemble, least_squares_multipliers, newton, pseudo_transient


@dataclass
class StaticsResult:
    q: np.ndarray
    lambdas: np.ndarray
    iterations: int
    residual_norm: float  # max |R_scaled| over the solved equations (-, m, rad)
    residual_abs: float = 0.0  # max |R| unscaled (N, N·m, m)
    history: list = field(default_factory=list)
    tensions: dict = field(default_factory=dict)  # rope name -> N
    base_sag: float = 0.0  # vertical displacement of the base origin (m, negative down)
    method: str = "newton"  # "newton", or "pseudo-transient" after plain Newton failed
    newton_iterations: int = 0  # of the plain Newton attempt (= iterations when it converged)

    def report(self, coordinates) -> dict:
        return {
            "iterations": self.iterations,
            "method": self.method,
            "newton_iterations": self.newton_iterations,
            "residual_norm_scaled": self.residual_norm,
            "residual_max_abs": self.residual_abs,
            "residual_history": self.history,
            "base_sag_m": self.base_sag,
            "rope_tensions_N": self.tensions,
            "q": dict(zip(coordinates, self.q.tolist())),
            "lambda": self.lambdas.tolist(),
        }


#: iterations of the pseudo-transient continuation at most (each costs one residual and Jacobian)
PSEUDO_TRANSIENT_ITERATIONS = 500
#: the assembly (loops and drives alone) has failed if a constraint stays above this (m or rad)
ASSEMBLY_TOLERANCE = 1e-6


def solve_statics(module, p: np.ndarray, q0=None, tol: float = 1e-9, max_iter: int = 50,
                  globalise: bool = True) -> StaticsResult:
    """Solve ``R(z) = 0`` from the initial guess of ``module`` (a generated module).

    Parameters
    ----------
    module : generated variant module (``cranegen.generated.<variant>``)
    p : parameter vector (SI)
    q0 : starting coordinates, default ``module.INITIAL_GUESS``
    tol : convergence threshold on the scaled residual ``max |R_i| / s_i``
    max_iter : plain Newton iterations before the globalised solve takes over
    globalise : False: plain Newton only (a caller whose ``q0`` is next to the equilibrium it wants, e.g.
        a load chart, where a failure means that equilibrium does not exist)

    Raises
    ------
    NumericalFailure
        Neither plain Newton nor the pseudo-transient continuation converged
        (the message names the variant, the worst equation, and both
        attempts), or a rope is slack at the equilibrium found.
    """
    problem = _StaticsProblem(module, p)
    z = np.zeros(problem.n + len(module.CONSTRAINTS))
    z[:problem.n] = module.INITIAL_GUESS if q0 is None else q0
    # 1. plain Newton from the guess: the path every model that converged before still takes
    res, first, newton_iterations = _plain_newton(problem, z, tol, max_iter)
    if res is not None:
        return res
    if not globalise:
        raise NumericalFailure(f"{problem.case}: {first} (plain Newton only)")
    # 2. from the guess: close the loops and the drives (assembly), the multipliers by least squares,
    # then pseudo-transient continuation (module docstring)
    return _globalised(problem, z, tol, max_iter, first, newton_iterations)


class _StaticsProblem:
    """``R(z) = 0`` of one generated module at parameters ``p``: the unknowns ``z = (q, λ)``, those solved
    for (``free``: all but the load's neutral coordinates), the residual's scale (the weight of the masses,
    N, for the force equations; 1 for the constraints) and the result read off a solution."""

    def __init__(self, module, p: np.ndarray):
        self.module, self.p = module, p
        self.coords = list(module.COORDINATES)
        self.n = n = len(self.coords)
        nl = len(module.CONSTRAINTS)
        held = [self.coords.index(c) for c in module.NEUTRAL_COORDINATES]
        self.free = np.array([i for i in range(n + nl) if i not in held])
        names = list(module.PARAMETERS)
        weight = p[names.index("gravity")] * sum(p[i] for i, k in enumerate(names) if k.endswith("_mass"))
        scale = np.ones(n + nl)
        scale[:n] = weight
        self.scale = scale[self.free]
        self.unknowns = [*self.coords, *(f"constraint {c}" for c in module.CONSTRAINTS)]
        self.case = f"{module.VARIANT}: statics"

    def residual(self, z):
        return self.module.statics(z, self.p)

    def finish(self, sol, method: str, newton_iterations: int) -> StaticsResult:
        """The result of solution ``sol``: q, λ, the ropes' tensions (N) and the base's sag (m)."""
        module, n = self.module, self.n
        q = sol.z[:n].copy()
        res = StaticsResult(q=q, lambdas=sol.z[n:].copy(), iterations=sol.iterations, residual_norm=sol.norm,
                            history=sol.history, residual_abs=float(np.max(np.abs(sol.residual))), method=method,
                            newton_iterations=newton_iterations)
        x = np.concatenate([q, np.zeros(n), [0.0, 0.0]])
        y = module.outputs(x, 0.0, self.p)
        start, _stop = module.OUTPUT_SLICES["tensions"]
        res.tensions = {r: float(y[start + k]) for k, r in enumerate(module.ROPES)}
        # a machine on a rigid base (no base_z coordinate) does not sag
        res.base_sag = float(q[self.coords.index("base_z")]) if "base_z" in self.coords else 0.0
        return res

    @staticmethod
    def slack(res: StaticsResult) -> list[str]:
        return [r for r, v in res.tensions.items() if not v > 0]

    def worst(self, sol) -> str:
        """The unknown whose equation has the largest scaled residual at ``sol``."""
        bad = np.abs(sol.residual) / self.scale
        return self.unknowns[self.free[int(np.nanargmax(np.where(np.isfinite(bad), bad, np.inf)))]]


def _plain_newton(problem: _StaticsProblem, z: np.ndarray, tol: float,
                  max_iter: int) -> tuple[StaticsResult | None, str, int]:
    """Plain Newton from ``z``: ``(the result, or None if it failed or left a rope slack; what happened, in
    words for a later message; its iterations)``."""
    try:
        sol = newton(problem.residual, z, problem.free, problem.scale, tol, max_iter)
        first = (f"Newton: max |scaled residual| = {sol.norm:.3e} (largest in the {problem.worst(sol)} equation) "
                 f"after {sol.iterations} iterations")
        if sol.converged:
            res = problem.finish(sol, "newton", sol.iterations)
            if not problem.slack(res):
                return res, first, sol.iterations
            first = f"Newton: converged with rope(s) {', '.join(problem.slack(res))} slack"
        return None, first, sol.iterations
    except SingularJacobian as err:
        hint = f"; no equation depends on {', '.join(problem.unknowns[i] for i in err.dead)}" if err.dead else ""
        first = f"Newton: singular Jacobian at iteration {err.iteration} (max |scaled residual| = {err.norm:.3e}){hint}"
        return None, first, err.iteration


def _globalised(problem: _StaticsProblem, z: np.ndarray, tol: float, max_iter: int, first: str,
                newton_iterations: int) -> StaticsResult:
    """The globalised solve from ``z``: assembly of the loops and drives, least-squares multipliers, then
    pseudo-transient continuation; a NumericalFailure (ending with ``first``, what plain Newton did) if any
    stage fails or a rope is slack at the equilibrium."""
    residual, free, n, case, unknowns = problem.residual, problem.free, problem.n, problem.case, problem.unknowns
    q_free, c_rows = free[free < n], free[free >= n]
    start = assemble(residual, z, q_free, c_rows, 1e-12, max_iter)
    R0, _J0 = residual(start)
    if c_rows.size and np.max(np.abs(R0[c_rows])) > ASSEMBLY_TOLERANCE:
        k = int(np.argmax(np.abs(R0[c_rows])))
        raise NumericalFailure(
            f"{case}: the closed loops and drives cannot be assembled: max |Phi| = {np.max(np.abs(R0[c_rows])):.3e} "
            f"(largest in the {unknowns[c_rows[k]].removeprefix('constraint ')} constraint) after minimum-norm "
            f"Gauss-Newton from the guess: no configuration near it closes them (a link too short or too long "
            f"for that loop or drive stroke?); before it, {first}")
    start = least_squares_multipliers(residual, start, q_free, c_rows)
    try:
        sol = pseudo_transient(residual, start, free, problem.scale, free < n, tol, PSEUDO_TRANSIENT_ITERATIONS)
    except SingularJacobian as err:
        raise NumericalFailure(f"{case}: singular Jacobian in the pseudo-transient continuation at iteration "
                               f"{err.iteration} (max |scaled residual| = {err.norm:.3e}); before it, {first}") from None
    if not sol.converged:
        raise NumericalFailure(
            f"{case} did not converge: max |scaled residual| = {sol.norm:.3e} (largest in the {problem.worst(sol)} "
            f"equation) after {sol.iterations} pseudo-transient iterations (tolerance {tol:g}); residual history "
            f"{', '.join(f'{h:.2e}' for h in sol.history[-5:])}; before it, {first}")
    res = problem.finish(sol, "pseudo-transient", newton_iterations)
    if problem.slack(res):
        raise NumericalFailure(f"{case}: rope(s) {', '.join(problem.slack(res))} are slack at equilibrium; "
                               f"the load cannot hang from them")
    return res
