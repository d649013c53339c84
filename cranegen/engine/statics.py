"""Static equilibrium by Newton–Raphson on the generated residual (spec section 6).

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
        No convergence, with the residual and the iteration count.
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
    history = []
    for it in range(max_iter + 1):
        R, J = module.statics(z, p)
        r = R[free]
        norm = float(np.max(np.abs(r) / scale))
        history.append(norm)
        if not np.isfinite(norm) or norm <= tol or it == max_iter:
            break
        try:
            step = np.linalg.solve(J[np.ix_(free, free)], -r)
        except np.linalg.LinAlgError:
            dead = [([*coords, *module.CONSTRAINTS])[free[i]] for i in range(len(free))
                    if not np.any(J[free[i], free])]
            hint = f"; no equation depends on {', '.join(dead)}" if dead else ""
            raise NumericalFailure(f"statics: singular Jacobian at iteration {it} "
                                   f"(max |scaled residual| = {norm:.3e}){hint}") from None
        # Backtracking keeps Newton from overshooting (e.g. into a slack rope);
        # if no shorter step reduces |R| either, take the full Newton step.
        trial = z.copy()
        trial[free] += step
        alpha = 1.0
        while alpha > 1e-3:
            cand = z.copy()
            cand[free] += alpha * step
            Rc, _ = module.statics(cand, p)
            if np.all(np.isfinite(Rc)) and np.max(np.abs(Rc[free]) / scale) < norm:
                trial = cand
                break
            alpha *= 0.5
        z = trial
    norm = history[-1]
    if not (np.isfinite(norm) and norm <= tol):
        names = list(coords) + [f"constraint {c}" for c in module.CONSTRAINTS]
        bad = np.abs(R[free]) / scale
        worst = names[free[int(np.nanargmax(np.where(np.isfinite(bad), bad, np.inf)))]]
        raise NumericalFailure(
            f"statics did not converge: max |scaled residual| = {norm:.3e} (largest in the {worst} equation) "
            f"after {len(history) - 1} Newton iterations (tolerance {tol:g}); residual history "
            f"{', '.join(f'{h:.2e}' for h in history[-5:])}")
    q = z[:n].copy()
    res = StaticsResult(q=q, lambdas=z[n:].copy(), iterations=len(history) - 1, residual_norm=norm,
                        history=history, residual_abs=float(np.max(np.abs(R[free]))))
    x = np.concatenate([q, np.zeros(n), [0.0, 0.0]])
    y = module.outputs(x, 0.0, p)
    names = list(module.OUTPUTS)
    res.tensions = {r: float(y[names.index(f"tension_{r}")]) for r in module.ROPES}
    res.base_sag = float(q[coords.index("base_z")])
    slack = [r for r, v in res.tensions.items() if not v > 0]
    if slack:
        raise NumericalFailure(f"statics: rope(s) {', '.join(slack)} are slack at equilibrium; "
                               f"the load cannot hang from them")
    return res
