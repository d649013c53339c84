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


def pseudo_transient(residual: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]], z0: np.ndarray,
                     free: np.ndarray, scale: np.ndarray, relaxed: np.ndarray, tol: float, max_iter: int,
                     dtau0: float = 1e-2) -> NewtonResult:
    """Pseudo-transient continuation: Newton on ``R(z) = 0`` made a damped relaxation far from the root.

    Each step solves ``(J − D/Δτ) Δ = −R`` on the free block, ``D = diag(scale)``
    on the ``relaxed`` rows (the equilibrium rows: an implicit-Euler step of
    the overdamped motion ``D ż = R``, which falls into a stable equilibrium
    from anywhere it can reach), nothing on the others (the constraints are
    met by every step as far as their linearisation allows).  ``Δτ`` starts at
    ``dtau0`` and grows with the residual's decrease (switched evolution
    relaxation, ``Δτ ← Δτ · ‖R_old‖/‖R_new‖``, at most ×10 a step), so the
    last steps are Newton's and converge quadratically; a step that makes
    the residual non-finite or ten times larger is retried with ``Δτ/4``.

    Parameters
    ----------
    residual, z0, free, scale, tol, max_iter : as :func:`newton`
    relaxed : bool per free unknown: whether its row gets the pseudo-time term
    dtau0 : the first pseudo-time step (dimensionless: ``D`` carries the units)

    Raises
    ------
    SingularJacobian
        When the shifted matrix is singular.
    """
    z = np.array(z0, dtype=float)
    R, J = residual(z)
    norm = float(np.max(np.abs(R[free]) / scale))
    history = [norm]
    shift = np.where(relaxed, scale, 0.0)
    dtau = float(dtau0)
    it = 0
    while np.isfinite(norm) and norm > tol and it < max_iter:
        it += 1
        A = J[np.ix_(free, free)] - np.diag(shift / dtau)
        try:
            step = np.linalg.solve(A, -R[free])
        except np.linalg.LinAlgError:
            raise SingularJacobian(len(history) - 1, norm, []) from None
        cand = z.copy()
        cand[free] += step
        Rc, Jc = residual(cand)
        nc = float(np.max(np.abs(Rc[free]) / scale))
        if not np.isfinite(nc) or nc > 10.0 * norm:
            dtau /= 4.0
            continue
        dtau = min(dtau * min(norm / nc if nc > 0 else 10.0, 10.0), 1e15)
        z, R, J, norm = cand, Rc, Jc, nc
        history.append(norm)
    return NewtonResult(z=z, residual=R[free], converged=bool(np.isfinite(norm) and norm <= tol), history=history)


def assemble(residual: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]], z0: np.ndarray, coords: np.ndarray,
             rows: np.ndarray, tol: float, max_iter: int) -> np.ndarray:
    """Close the constraints ``R(z)[rows] = 0`` by moving ``z[coords]`` as little as possible (assembly).

    Gauss–Newton with minimum-norm steps ``Δ = −C⁺ Φ`` (``C`` the Jacobian
    block ``rows × coords``, ``C⁺`` its pseudo-inverse), halved until
    ``max |Φ|`` decreases.  Returns the last iterate (the caller judges it).
    """
    z = np.array(z0, dtype=float)
    R, J = residual(z)
    norm = float(np.max(np.abs(R[rows]))) if rows.size else 0.0
    for _ in range(max_iter):
        if norm <= tol:
            break
        step = -np.linalg.pinv(J[np.ix_(rows, coords)]) @ R[rows]
        alpha = 1.0
        while alpha > 1e-3:
            cand = z.copy()
            cand[coords] += alpha * step
            Rc, Jc = residual(cand)
            nc = float(np.max(np.abs(Rc[rows])))
            if np.isfinite(nc) and nc < norm:
                break
            alpha *= 0.5
        else:
            break  # no shorter step helps: as close as it gets
        z, R, J, norm = cand, Rc, Jc, nc
    return z


def least_squares_multipliers(residual: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]], z0: np.ndarray,
                              rows: np.ndarray, multipliers: np.ndarray) -> np.ndarray:
    """``z0`` with the multipliers that best balance the equilibrium ``rows`` (linear in them): least squares."""
    z = np.array(z0, dtype=float)
    if multipliers.size == 0:
        return z
    z[multipliers] = 0.0
    R, J = residual(z)
    z[multipliers] = np.linalg.lstsq(J[np.ix_(rows, multipliers)], -R[rows], rcond=None)[0]
    return z

