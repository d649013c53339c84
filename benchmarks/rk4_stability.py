"""RK4's stability limit of a generated variant at its static equilibrium.

The state ``x = [q; q̇]`` obeys ``ẋ = F(x, t)``, ``F = [q̇; q̈(q, q̇, t)]`` with
``q̈`` the structured solve of the block system (Baumgarte-stabilised
constraints included).  Linearised at the static equilibrium (``q̇ = 0``,
``t = 0``, every drive at rest), ``δẋ = J δx`` with ``J = ∂F/∂x`` by central
differences of the generated ``accelerations``.  One RK4 step of ``h``
multiplies an eigen-component of ``λ`` by

    R(hλ) = 1 + hλ + (hλ)²/2 + (hλ)³/6 + (hλ)⁴/24,

so the step is stable when ``|R(hλ)| ≤ 1`` for every eigenvalue; for an
undamped mode (``λ = ±iω``) that is ``hω ≤ 2√2 ≈ 2.83``.  The limit is the
largest such ``h`` (bisection over the modes with ``|hλ| > 0.05``, see
:func:`stability_limit`).  A run's step must also divide the
recording interval: :func:`largest_dividing_step` is the largest
``interval / k`` within the limit.

``python benchmarks/rk4_stability.py MODEL.toml [VARIANT]`` prints the limit,
the fastest mode and the step.
"""

from __future__ import annotations

import math
import sys

import numpy as np


def jacobian(module, p: np.ndarray, q: np.ndarray, rel: float = 1e-7) -> np.ndarray:
    """``J = ∂[q̇; q̈]/∂[q; q̇]`` (2n × 2n, SI) at ``(q, q̇ = 0, t = 0)`` by central differences."""
    n = q.size
    J = np.zeros((2 * n, 2 * n))
    J[:n, n:] = np.eye(n)
    qd0 = np.zeros(n)
    for j in range(2 * n):
        x = np.concatenate([q, qd0])
        dx = rel * max(1.0, abs(x[j]))
        plus, minus = x.copy(), x.copy()
        plus[j] += dx
        minus[j] -= dx
        a_plus = np.asarray(module.accelerations(plus[:n], plus[n:], 0.0, p)[0]).ravel()
        a_minus = np.asarray(module.accelerations(minus[:n], minus[n:], 0.0, p)[0]).ravel()
        J[n:, j] = (a_plus - a_minus) / (2 * dx)
    return J


def growth(z: np.ndarray) -> np.ndarray:
    """``|R(z)|`` of RK4 at ``z = hλ``."""
    return np.abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24)


def stability_limit(eigenvalues: np.ndarray, h_hi: float = 1.0) -> float:
    """The largest ``h`` (s) with ``|R(hλ)| ≤ 1`` for every ``λ`` (1/s), by bisection to 1e-6 relative.

    Only the modes with ``|hλ| > 0.05`` are tested: near the origin RK4 is
    stable for every ``Re λ ≤ 0``, and there the eigenvalues of slow, lightly
    damped modes (swing, the drives' Baumgarte terms) carry finite-difference
    noise of either sign in their real parts that is no instability of the step.
    """
    lam = np.asarray(eigenvalues)

    def stable(h: float) -> bool:
        z = h * lam
        z = z[np.abs(z) > 0.05]
        return bool(np.all(growth(z) <= 1 + 1e-12))

    # a mechanical system's modes each leave the region once as h grows: the stable steps are [0, h_max]
    lo, hi = 0.0, h_hi
    while (hi - lo) > 1e-6 * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


def damped_mode_limit(omega: float, beta: float) -> float:
    """The RK4 limit (s) of one mode of natural frequency ``omega`` (rad/s) under stiffness-proportional
    damping ``c = β k`` (the elements' ``segment_damping`` β in s): ``ζ = βω/2``,
    ``λ = ω(−ζ ± i√(1 − ζ²))`` (an overdamped mode, ζ ≥ 1: its two real roots)."""
    zeta = beta * omega / 2
    if zeta < 1:
        lam = omega * (-zeta + 1j * math.sqrt(1 - zeta**2))
        return stability_limit(np.array([lam, lam.conjugate()]))
    root = math.sqrt(zeta**2 - 1)
    return stability_limit(np.array([omega * (-zeta + root), omega * (-zeta - root)]))


def largest_dividing_step(h_max: float, interval: float) -> float:
    """The largest ``interval / k`` (k = 1, 2, …) not above ``h_max`` (s)."""
    return interval / math.ceil(interval / h_max * (1 - 1e-12))


def analyse(module, p: np.ndarray, q: np.ndarray) -> dict:
    """The limit (s), the fastest mode |λ| (1/s) and its damping ratio, at equilibrium ``q``."""
    lam = np.linalg.eigvals(jacobian(module, p, q))
    fastest = lam[np.argmax(np.abs(lam))]
    return {"h_max_s": stability_limit(lam), "fastest_abs_lambda": float(abs(fastest)),
            "fastest_damping_ratio": float(-fastest.real / abs(fastest))}


def main(argv: list[str]) -> int:
    import cranegen
    from cranegen.engine.statics import solve_statics
    from cranegen.study.cycle.machine import builtin_machine
    from cranegen.study.cycle.scenario import default_scenario

    model, variant = argv[0], (argv[1] if len(argv) > 1 else "box")
    m = getattr(cranegen.load(model), variant)
    sc = default_scenario(builtin_machine())
    p = m.parameters()  # the model's defaults: its default scenario's parameters
    st = solve_statics(m, p)
    out = analyse(m, p, st.q)
    h = largest_dividing_step(out["h_max_s"], sc.record_interval)
    print(f"{variant}: RK4 stable up to h = {out['h_max_s']:.4g} s (fastest mode |lambda| = "
          f"{out['fastest_abs_lambda']:.4g} 1/s, damping ratio {out['fastest_damping_ratio']:.3f}); "
          f"the largest step dividing {sc.record_interval:g} s: {h:.6g} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
