"""Supports: linear spring-dampers between the base and the ground (docs/spec.md §3).

Each support point ``p(q)`` of the base is tied to its rest point ``p(0)``
along the inertial x, y, z axes:

``F = −K δ − C δ̇``, ``δ = p(q) − p(0)`` (N, m, m/s),
``Q_j = Fᵀ ∂p/∂q_j`` (as a wrench on the base, :func:`~.forces.wrench_forces`), ``V = ½ Σ_a K_a δ_a²`` (J), ``P = Σ_a C_a δ̇_a²`` (W).

The statics forces omit the damper (``δ̇ = 0`` at rest).
"""

from __future__ import annotations

import sympy as sp

from ..model.elements import Model
from ..model.transforms import exact
from .forces import ForceContribution, point_wrench
from .kinematics import FrameKinematics, Symbols, point_position, point_velocity


def support_forces(model: Model, kin: dict[str, FrameKinematics], sym: Symbols) -> ForceContribution:
    """Generalized forces, stored energy and dissipation of every support."""
    P = sym.by_name
    out = ForceContribution()
    for s in model.supports:
        p = point_position(kin[s.body], [exact(v) for v in s.position])
        # the rest point is where the support point is at q = 0 (the body's frame need not be the world's there)
        delta = p - p.subs({q: 0 for q in sym.q})
        vel = point_velocity(kin[s.body], p)
        K = [P[k] for k in s.stiffness]
        Cd = [P[c] for c in s.damping]
        F = sp.Matrix([-K[a] * delta[a] - Cd[a] * vel[a] for a in range(3)])
        Fs = sp.Matrix([-K[a] * delta[a] for a in range(3)])
        out.wrenches.append(point_wrench(s.body, p, F))
        out.wrenches_static.append(point_wrench(s.body, p, Fs))
        out.potential.append(sp.Add(*[K[a] * delta[a] ** 2 for a in range(3)]) / 2)
        out.dissipation.append(sp.Add(*[Cd[a] * vel[a] ** 2 for a in range(3)]))
    return out
