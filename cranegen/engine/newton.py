"""Newton–Raphson with a backtracking line search, on a scaled residual.

Generic: nothing here knows about cranes.  :mod:`cranegen.engine.statics`
uses it for the static equilibrium.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np


class SingularJacobian(ArithmeticError):
    """The Newton matrix is singular; ``dead`` lists unknowns no equation depends on."""

    def __init__(self, iteration: int, norm: float, dead: list[int]):
        super().__init__(f"singular Jacobian at iteration {iteration}")
        self.iteration, self.norm, self.dead = iteration, norm, dead


@dataclass
class NewtonResult:
    z: np.ndarray
    residual: np.ndarray  # R(z) over the solved rows, unscaled
    converged: bool
    history: list = field(default_factory=list)  # max |R_i| / s_i per iteration

    @property
    def iterations(self) -> int:
        return len(self.history) - 1

    @property
    def norm(self) -> float:
        return self.history[-1]


def newton(residual: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]], z0: np.ndarray, free: np.ndarray,
           scale: np.ndarray, tol: float, max_iter: int) -> NewtonResult:
    """Solve ``R(z)[free] = 0`` for ``z[free]``; the other unknowns stay at ``z0``.

    Parameters
    ----------
    residual : ``z ↦ (R, ∂R/∂z)``, the full residual and its exact Jacobian
    z0 : starting point
    free : indices of the solved unknowns, which are also the solved rows
    scale : per solved row, the size against which ``|R_i|`` is judged
    tol : convergence when ``max |R_i| / scale_i <= tol``
    max_iter : Newton iterations at most

    Each step is ``Δ = −J⁻¹ R`` on the free block, shortened by halving
    (to 1/1024) until the scaled residual decreases — that keeps Newton from
    overshooting, e.g. into a slack rope; if no shorter step helps, the full
    step is taken.

    Raises
    ------
    SingularJacobian
        When the free block of the Jacobian is singular.
    """
    z = np.array(z0, dtype=float)
    history = []
    for it in range(max_iter + 1):
        R, J = residual(z)
        r = R[free]
        norm = float(np.max(np.abs(r) / scale))
        history.append(norm)
        if not np.isfinite(norm) or norm <= tol or it == max_iter:
            break
        try:
            step = np.linalg.solve(J[np.ix_(free, free)], -r)
        except np.linalg.LinAlgError:
            dead = [int(free[i]) for i in range(len(free)) if not np.any(J[free[i], free])]
            raise SingularJacobian(it, norm, dead) from None
        trial = z.copy()
        trial[free] += step
        alpha = 1.0
        while alpha > 1e-3:
            cand = z.copy()
            cand[free] += alpha * step
            Rc, _ = residual(cand)
            if np.all(np.isfinite(Rc)) and np.max(np.abs(Rc[free]) / scale) < norm:
                trial = cand
                break
            alpha *= 0.5
        z = trial
    return NewtonResult(z=z, residual=R[free], converged=bool(np.isfinite(history[-1]) and history[-1] <= tol),
                        history=history)
