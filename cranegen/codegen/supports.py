"""Supports: linear spring-dampers between the base and the ground (spec section 3).

Each support point ``p(q)`` of the base is tied to its rest point ``p(0)``
along the inertial x, y, z axes:

``F = −K δ − C δ̇``, ``δ = p(q) − p(0)`` (N, m, m/s),
``Q_j = Fᵀ ∂p/∂q_j``, ``V = ½ Σ_a K_a δ_a²`` (J), ``P = Σ_a C_a δ̇_a²`` (W).

The statics forces omit the damper (``δ̇ = 0`` at rest).
"""

from __future__ import annotations

import sympy as sp

from ..spec.model import Model
from ..spec.transforms import exact
from .forces import ForceContribution
from .kinematics import FrameKinematics, Symbols, point_jacobian, point_velocity


def support_forces(model: Model, kin: dict[str, FrameKinematics], sym: Symbols) -> ForceContribution:
    """Generalized forces, stored energy and dissipation of every support."""
    P = sym.by_name
    qd_by_name = sym.qd_by_name
    out = ForceContribution()
    for s in model.supports:
        p, jac = point_jacobian(kin[s.body], [exact(v) for v in s.position])
        delta = p - sp.Matrix([exact(v) for v in s.position])
        vel = point_velocity(jac, qd_by_name)
        K = [P[k] for k in s.stiffness]
        Cd = [P[c] for c in s.damping]
        F = sp.Matrix([-K[a] * delta[a] - Cd[a] * vel[a] for a in range(3)])
        Fs = sp.Matrix([-K[a] * delta[a] for a in range(3)])
        for k, col in jac.items():
            out.Q.append((k, (col.T * F)[0, 0]))
            out.Q_static.append((k, (col.T * Fs)[0, 0]))
        out.potential.append(sp.Add(*[K[a] * delta[a] ** 2 for a in range(3)]) / 2)
        out.dissipation.append(sp.Add(*[Cd[a] * vel[a] ** 2 for a in range(3)]))
    return out
