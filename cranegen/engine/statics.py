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
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import NumericalFailure
from .newton import SingularJacobian, newton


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

    def report(self, coordinates) -> dict:
        return {
            "iterations": self.iterations,
            "residual_norm_scaled": self.residual_norm,
            "residual_max_abs": self.residual_abs,
            "residual_history": self.history,
            "base_sag_m": self.base_sag,
            "rope_tensions_N": self.tensions,
            "q": dict(zip(coordinates, self.q.tolist())),
            "lambda": self.lambdas.tolist(),
        }


def solve_statics(module, p: np.ndarray, q0=None, tol: float = 1e-9, max_iter: int = 50) -> StaticsResult:
    """Solve ``R(z) = 0`` from the initial guess of ``module`` (a generated module).

    Parameters
    ----------
    module : generated variant module (``cranegen.generated.<variant>``)
    p : parameter vector (SI)
    q0 : starting coordinates, default ``module.INITIAL_GUESS``
    tol : convergence threshold on the scaled residual ``max |R_i| / s_i``
    max_iter : Newton iterations before giving up

    Raises
    ------
    NumericalFailure
        No convergence (with the residual, the worst equation and the
        iteration count), a singular Jacobian, or a rope slack at equilibrium.
    """
    coords = list(module.COORDINATES)
    n = len(coords)
    nl = len(module.CONSTRAINTS)
    z = np.zeros(n + nl)
    z[:n] = module.INITIAL_GUESS if q0 is None else q0
    held = [coords.index(c) for c in module.NEUTRAL_COORDINATES]
    free = np.array([i for i in range(n + nl) if i not in held])
    names = list(module.PARAMETERS)
    weight = p[names.index("gravity")] * sum(p[i] for i, k in enumerate(names) if k.endswith("_mass"))
    scale = np.ones(n + nl)
    scale[:n] = weight
    scale = scale[free]
    unknowns = [*coords, *(f"constraint {c}" for c in module.CONSTRAINTS)]
    try:
        sol = newton(lambda z: module.statics(z, p), z, free, scale, tol, max_iter)
    except SingularJacobian as err:
        hint = f"; no equation depends on {', '.join(unknowns[i] for i in err.dead)}" if err.dead else ""
        raise NumericalFailure(f"statics: singular Jacobian at iteration {err.iteration} "
                               f"(max |scaled residual| = {err.norm:.3e}){hint}") from None
    if not sol.converged:
        bad = np.abs(sol.residual) / scale
        worst = unknowns[free[int(np.nanargmax(np.where(np.isfinite(bad), bad, np.inf)))]]
        raise NumericalFailure(
            f"statics did not converge: max |scaled residual| = {sol.norm:.3e} (largest in the {worst} equation) "
            f"after {sol.iterations} Newton iterations (tolerance {tol:g}); residual history "
            f"{', '.join(f'{h:.2e}' for h in sol.history[-5:])}")
    q = sol.z[:n].copy()
    res = StaticsResult(q=q, lambdas=sol.z[n:].copy(), iterations=sol.iterations, residual_norm=sol.norm,
                        history=sol.history, residual_abs=float(np.max(np.abs(sol.residual))))
    x = np.concatenate([q, np.zeros(n), [0.0, 0.0]])
    y = module.outputs(x, 0.0, p)
    start, _stop = module.OUTPUT_SLICES["tensions"]
    res.tensions = {r: float(y[start + k]) for k, r in enumerate(module.ROPES)}
    # a machine on a rigid base (no base_z coordinate) does not sag
    res.base_sag = float(q[coords.index("base_z")]) if "base_z" in coords else 0.0
    slack = [r for r, v in res.tensions.items() if not v > 0]
    if slack:
        raise NumericalFailure(f"statics: rope(s) {', '.join(slack)} are slack at equilibrium; "
                               f"the load cannot hang from them")
    return res
