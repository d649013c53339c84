"""Ropes and slings: tension-only Kelvin–Voigt elements (spec section 4).

Between points ``p_a(q)`` and ``p_b(q)``, length ``ℓ = |p_a − p_b|`` (m),
unstretched length ``ℓ0``, stiffness ``k = EA/ℓ0`` (N/m), damping ``c``
(N·s/m):

``N = k (ℓ − ℓ0) + c ℓ̇`` while ``ℓ > ℓ0`` and that is ``> 0``, else 0 (N);
``Q_j = −N ∂ℓ/∂q_j``; ``V = ½ k (ℓ − ℓ0)²`` while stretched (J);
``P = (N − k (ℓ − ℓ0)⁺) ℓ̇`` (W): ``c ℓ̇²`` while the rope pulls, and
``−k (ℓ − ℓ0) ℓ̇ > 0`` while the damper would push (the rope goes slack).

The statics forces are two-sided, ``−k (ℓ − ℓ0) ∂ℓ/∂q``, so the residual is
smooth for Newton's method.
"""

from __future__ import annotations

import sympy as sp

from ..spec.model import Model
from .forces import ForceContribution
from .kinematics import FrameKinematics, Symbols, point_jacobian


def rope_forces(model: Model, kin: dict[str, FrameKinematics], sym: Symbols) -> ForceContribution:
    """Generalized forces, stored energy, dissipation and tension of every rope."""
    P = sym.by_name
    qd_by_name = sym.qd_by_name
    out = ForceContribution()
    for rope in model.ropes:
        pa_, pb_ = model.point(rope.point_a), model.point(rope.point_b)
        pa, ja = point_jacobian(kin[pa_.body], [sym.expr(v) for v in pa_.position])
        pb, jb = point_jacobian(kin[pb_.body], [sym.expr(v) for v in pb_.position])
        dvec = pa - pb
        length = sp.sqrt((dvec.T * dvec)[0, 0])
        grad = {}
        for k, col in ja.items():
            grad[k] = grad[k] + col if k in grad else col
        for k, col in jb.items():
            grad[k] = grad[k] - col if k in grad else -col
        grad = {k: (dvec.T * v)[0, 0] / length for k, v in grad.items()}  # ∂ℓ/∂q_k
        ldot = sp.Add(*[g * qd_by_name[k] for k, g in grad.items()])
        l0 = sym.expr(rope.length)
        k_ax = P[rope.axial_stiffness] / l0
        stretch = length - l0
        n_lin = k_ax * stretch + P[rope.damping] * ldot
        N = sp.Piecewise((n_lin, sp.And(stretch > 0, n_lin > 0)), (0, True))
        elastic = sp.Piecewise((k_ax * stretch, stretch > 0), (0, True))
        for k, g in grad.items():
            out.Q.append((k, -N * g))
            out.Q_static.append((k, -(k_ax * stretch) * g))  # two-sided while solving statics
        out.potential.append(sp.Piecewise((k_ax * stretch**2 / 2, stretch > 0), (0, True)))
        out.dissipation.append((N - elastic) * ldot)
        out.tensions.append(N)
    return out
