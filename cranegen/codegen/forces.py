"""Generalized forces of force elements, and how they add up (spec section 5).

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


@dataclass
class ForceContribution:
    """Terms of one family of force elements, in model order."""

    Q: list = field(default_factory=list)  # (coordinate name, term) of the generalized forces
    Q_static: list = field(default_factory=list)  # (coordinate name, term) of the statics forces
    potential: list = field(default_factory=list)  # stored-energy terms, J
    dissipation: list = field(default_factory=list)  # dissipated-power terms, W
    tensions: list = field(default_factory=list)  # element forces recorded as outputs, N


@dataclass
class AppliedForces:
    """The running sums ``Q``, ``Q_static`` (n×1), ``V_elastic`` and ``P_dissipated``."""

    Q: sp.Matrix
    Q_static: sp.Matrix
    index: dict  # coordinate name -> row
    potential: sp.Expr = sp.Integer(0)
    dissipation: sp.Expr = sp.Integer(0)
    tensions: list = field(default_factory=list)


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
