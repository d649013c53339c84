"""Spring-dampers on joint coordinates: the joints of rigid finite elements, and any other (docs/spec.md §5).

A spring-damper on coordinate ``q`` (a rotation in rad or a slide in m)
acts on that coordinate's row alone, so it needs no kinematics:

``Q = F0 − k (q − q0) − c q̇`` (N | N·m),
``V = ½ k (q − q0)² − F0 (q − q0)`` (J), ``P = c q̇²`` (W),

with stiffness ``k``, damping ``c``, offset ``q0`` (the relaxed coordinate)
and preload ``F0`` (the force at ``q0``).  ``Q = −∂V/∂q − c q̇``, so the
energy balance of the audits holds with ``V`` in the elastic energy and
``P`` in the dissipated power.  The statics forces omit the damper
(``q̇ = 0`` at rest).  A model without joint springs gets no term at all,
so its generated code is the same as before the element existed.
"""

from __future__ import annotations

from ..model.elements import Model
from .forces import ForceContribution
from .kinematics import Symbols


def joint_spring_forces(model: Model, sym: Symbols) -> ForceContribution:
    """Generalized forces, stored energy and dissipation of every joint spring-damper, in model order."""
    P = sym.by_name
    out = ForceContribution()
    for s in model.joint_springs:
        q, qd = P[s.coordinate], P[f"{s.coordinate}_dot"]
        k, c = P[s.stiffness], P[s.damping]
        stretch = q - sym.expr(s.offset)
        preload = sym.expr(s.preload)
        elastic = preload - k * stretch
        out.Q.append((s.coordinate, elastic - c * qd))
        out.Q_static.append((s.coordinate, elastic))
        out.potential.append(k * stretch**2 / 2 - preload * stretch)
        out.dissipation.append(c * qd**2)
    return out
