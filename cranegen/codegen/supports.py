"""Supports: linear spring-dampers between the base and the ground (docs/spec.md §3).

Each support point ``p(q)`` of the base is tied to its rest point ``p(0)``
along the inertial x, y, z axes:

``F = −K δ − C δ̇``, ``δ = p(q) − p(0)`` (N, m, m/s),
``Q_j = Fᵀ ∂p/∂q_j`` (as a wrench on the base, :func:`~.forces.wrench_forces`), ``V = ½ Σ_a K_a δ_a²`` (J), ``P = Σ_a C_a δ̇_a²`` (W).

``F`` itself is recorded (the outputs ``support_<name>_Fx/_Fy/_Fz``, N, the ground's force on the
base; with pads in the stability group, beside the point): the outrigger loads a tool needs (issue
32's FMU), with ``δ̇`` exact from ``q̇`` where a recorded run would difference sampled heights.

The statics forces omit the damper (``δ̇ = 0`` at rest).

A one-sided support (a pad, issue 31) is vertical and friction-free and
only pushes, like the ropes' tension-only law (:mod:`.ropes`) turned over:
with the compression ``c = −δ_z`` (m) and its rate ``ċ = −δ̇_z``,

``N = K_z c + C_z ċ`` while ``c > 0`` and that is ``> 0``, else 0 (N);
``F = (0, 0, N)``; ``V = ½ K_z c²`` while ``c > 0`` (J);
``P = (N − K_z c⁺) ċ`` (W): ``C_z ċ²`` while it pushes, ``−K_z c ċ > 0``
while the damper would pull (the pad is leaving the ground).

So ``Ė_mech = −P`` holds in both regimes, as for a rope.  The statics force
is ``K_z c`` where ``c ≥ 0``, else 0: one-sided too (a lifted pad carries
nothing at equilibrium), with the stiff branch at ``c = 0`` so that Newton's
first iterate, the base at its rest point, sees every pad's stiffness.
"""

from __future__ import annotations

import sympy as sp

from ..model.elements import Model
from ..model.transforms import exact
from .forces import ForceContribution, point_wrench
from .kinematics import FrameKinematics, Symbols, point_position, point_velocity
from .ropes import _both, _positive, _where


def support_forces(model: Model, kin: dict[str, FrameKinematics], sym: Symbols) -> ForceContribution:
    """Generalized forces, stored energy and dissipation of every support."""
    P = sym.by_name
    out = ForceContribution()
    for s in model.supports:
        if s.one_sided:
            _pad(out, s, kin, sym)
            continue
        p = point_position(kin[s.body], [exact(v) for v in s.position])
        # the rest point is where the support point is at q = 0 (the body's frame need not be the world's there)
        delta = p - p.subs({q: 0 for q in sym.q})
        vel = point_velocity(kin[s.body], p)
        K = [P[k] for k in s.stiffness]
        Cd = [P[c] for c in s.damping]
        F = sp.Matrix([-K[a] * delta[a] - Cd[a] * vel[a] for a in range(3)])
        Fs = sp.Matrix([-K[a] * delta[a] for a in range(3)])
        out.wrenches.append(point_wrench(s.body, p, F))
        out.acting.append((f"support_{s.name}", p, F))
        out.wrenches_static.append(point_wrench(s.body, p, Fs))
        out.potential.append(sp.Add(*[K[a] * delta[a] ** 2 for a in range(3)]) / 2)
        out.dissipation.append(sp.Add(*[Cd[a] * vel[a] ** 2 for a in range(3)]))
    return out


def _pad(out: ForceContribution, s, kin: dict[str, FrameKinematics], sym: Symbols) -> None:
    """The terms of one one-sided support (module docstring); its force ``N`` (N) is recorded as ``pad_<name>``."""
    P = sym.by_name
    p = point_position(kin[s.body], [exact(v) for v in s.position])
    delta = p - p.subs({q: 0 for q in sym.q})
    c, c_dot = -delta[2], -point_velocity(kin[s.body], p)[2]
    K, Cd = P[s.stiffness[2]], P[s.damping[2]]
    n_lin = K * c + Cd * c_dot
    touching = _positive(c)
    N = _where(n_lin, _both(touching, _positive(n_lin)))
    elastic = _where(K * c, touching)
    N_static = _where(K * c, sp.GreaterThan(c, 0, evaluate=False))
    out.wrenches.append(point_wrench(s.body, p, sp.Matrix([0, 0, N])))
    out.wrenches_static.append(point_wrench(s.body, p, sp.Matrix([0, 0, N_static])))
    out.potential.append(_where(K * c**2 / 2, touching))
    out.dissipation.append((N - elastic) * c_dot)
    out.pads.append(N)
    out.acting.append((f"support_{s.name}", p, sp.Matrix([0, 0, N])))
