"""Generalized forces of force elements, and how they add up (docs/spec.md §5).

A force element (a support, a rope) acting at points ``p_a(q)`` with force
``F`` contributes ``Q_j = Σ Fᵀ ∂p/∂q_j`` (N | N·m) to the generalized
forces; it may store energy ``V`` (J) and dissipate power ``P ≥ 0`` (W).  The
statics solve uses its own version ``Q_static`` of the forces (no damping;
a rope pulls and pushes, so Newton's iterates see a smooth residual).

Each element family returns one :class:`ForceContribution`, its terms in
model order; :func:`add_contribution` adds them term by term in that order,
so the expressions do not depend on how the families are grouped.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from .lower import hold_entries


@dataclass
class ForceContribution:
    """Terms of one family of force elements, in model order."""

    Q: list = field(default_factory=list)  # (coordinate name, term) of the generalized forces
    Q_static: list = field(default_factory=list)  # (coordinate name, term) of the statics forces
    potential: list = field(default_factory=list)  # stored-energy terms, J
    dissipation: list = field(default_factory=list)  # dissipated-power terms, W
    tensions: list = field(default_factory=list)  # element forces recorded as outputs, N
    pads: list = field(default_factory=list)  # one-sided supports' vertical forces, recorded as outputs, N
    # (name, p, F): where a support or a rope acts on the machine (world, m) and its force there (N), for the
    # stability outputs of a model with one-sided supports (cranegen.study.cycle.stability)
    acting: list = field(default_factory=list)
    wrenches: list = field(default_factory=list)  # (body, F, m): world force F (N) and moment m = p × F (N·m)
    wrenches_static: list = field(default_factory=list)  # the same for the statics forces


@dataclass
class AppliedForces:
    """The running sums ``Q``, ``Q_static`` (n×1), ``V_elastic`` and ``P_dissipated``."""

    Q: sp.Matrix
    Q_static: sp.Matrix
    index: dict  # coordinate name -> row
    potential: sp.Expr = sp.Integer(0)
    dissipation: sp.Expr = sp.Integer(0)
    tensions: list = field(default_factory=list)
    pads: list = field(default_factory=list)
    acting: list = field(default_factory=list)
    wrenches: dict = field(default_factory=dict)  # body -> [F, m] summed
    wrenches_static: dict = field(default_factory=dict)


def add_contribution(acc: AppliedForces, c: ForceContribution) -> None:
    """Add the terms of ``c`` to ``acc``, one after the other."""
    for name, term in c.Q:
        acc.Q[acc.index[name]] += term
    for name, term in c.Q_static:
        acc.Q_static[acc.index[name]] += term
    for term in c.potential:
        acc.potential += term
    for term in c.dissipation:
        acc.dissipation += term
    acc.tensions += c.tensions
    acc.pads += c.pads
    acc.acting += c.acting
    for target, terms in ((acc.wrenches, c.wrenches), (acc.wrenches_static, c.wrenches_static)):
        for body, F, m in terms:
            if body in target:
                target[body] = [target[body][0] + F, target[body][1] + m]
            else:
                target[body] = [F, m]


def point_wrench(body: str, p: sp.Matrix, F: sp.Matrix) -> tuple:
    """A force ``F`` (N) at the world point ``p`` (m) as a wrench about the origin: ``(body, F, p × F)``."""
    return body, F, p.cross(F)


def wrench_forces(bodies, kinematics: dict, wrenches: dict, index: dict, n: int) -> sp.Matrix:
    """Generalized forces of world wrenches: ``Q_j = ω_j · m + v_j · F`` over the subtree of ``j``.

    For a force ``F`` at ``p``, ``Fᵀ ∂p/∂q_j = Fᵀ(ω_j × p + v_j) = ω_j·(p × F) + v_j·F``
    with the joint's world twist ``(ω_j, v_j)``; the wrenches of a subtree are
    summed once (children before parents), so each joint costs one 6-dot.
    Each subtree sum is held (:func:`.lower.hold`): SymPy would flatten a
    child's sum into its parent's and repeat it at every level above.
    """
    total: dict = {}
    for b in reversed(bodies):
        own = wrenches.get(b.name)
        below = total.get(b.name)
        if own is not None and below is not None:
            total[b.name] = [hold_entries(own[0] + below[0]), hold_entries(own[1] + below[1])]
        elif own is not None:
            total[b.name] = [hold_entries(own[0]), hold_entries(own[1])]
        if b.name in total and b.parent != "world":
            up = total.get(b.parent)
            total[b.parent] = (list(total[b.name]) if up is None
                               else [hold_entries(up[0] + total[b.name][0]), hold_entries(up[1] + total[b.name][1])])
    Q = sp.zeros(n, 1)
    for b in bodies:
        if b.name not in total:
            continue
        F, m = total[b.name]
        vectors = kinematics[b.name].twists
        for j in b.joints:
            w, v = vectors[j.coordinate]
            Q[index[j.coordinate]] = (w.T * m)[0, 0] + (v.T * F)[0, 0]
    return Q
