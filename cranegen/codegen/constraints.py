"""Constraints: cut joints and drives, their Jacobian and acceleration right-hand side (docs/spec.md §5).

Rows of ``Φ(q, t) = 0``: for each cut joint the chosen components of
``r_a − r_b`` (m), both points expressed in the cut joint's frame, then one
row ``q_i − r_i(t)`` (m | rad) per drive.  From them

``C = ∂Φ/∂q``, ``Φ̇ = C q̇ + ∂Φ/∂t``,
``d = −(∂(C q̇)/∂q) q̇ − ∂²Φ/∂t² − 2α Φ̇ − β² Φ`` (m/s² | rad/s²),

so that ``C q̈ = d`` holds the constraints with Baumgarte stabilisation
(``α``, ``β`` in 1/s).  Cut joints do not depend on ``t``.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from ..spec.model import Model
from .kinematics import Symbols, relative_transform


@dataclass
class ConstraintEquations:
    """``Φ``, ``C``, ``Φ̇`` and ``d``: cut-joint rows first, then drive rows."""

    Phi: sp.Matrix
    C: sp.Matrix
    Phi_dot: sp.Matrix
    d: sp.Matrix


def cut_joint_residuals(model: Model, sym: Symbols) -> list:
    """The rows ``(r_a − r_b)_c`` (m) of every cut joint, in the cut joint's frame."""
    rows = []
    for cj in model.cut_joints:
        a, b = model.point(cj.point_a), model.point(cj.point_b)
        Ta = relative_transform(model.bodies, cj.frame, a.body, sym)
        Tb = relative_transform(model.bodies, cj.frame, b.body, sym)
        ra = Ta * sp.Matrix([*(sym.expr(v) for v in a.position), 1])
        rb = Tb * sp.Matrix([*(sym.expr(v) for v in b.position), 1])
        rows += [ra[c] - rb[c] for c in cj.components]
    return rows


def constraint_equations(sym: Symbols, cut_rows: list, drive_index: list, refs: list) -> ConstraintEquations:
    """``Φ``, ``C``, ``Φ̇`` and ``d`` with Baumgarte terms (module docstring).

    Parameters
    ----------
    cut_rows
        Cut-joint residuals (:func:`cut_joint_residuals`).
    drive_index
        Coordinate index of each drive.
    refs
        ``(r, ṙ, r̈)`` of each drive (:func:`cranegen.codegen.drives.drive_reference`).
    """
    P = sym.by_name
    ncut = len(cut_rows)
    phi_rows = cut_rows + [sym.q[i] - r[0] for i, r in zip(drive_index, refs)]
    Phi = sp.Matrix(phi_rows)
    C = Phi.jacobian(sym.q)
    qd = sp.Matrix(sym.qd)
    Cqd = C * qd
    Phi_t = sp.Matrix([0] * ncut + [-r[1] for r in refs])
    Phi_dot = Cqd + Phi_t
    # d = −(∂(Cq̇)/∂q) q̇ − ∂²Φ/∂t² − 2αΦ̇ − β²Φ; a drive row has −∂²Φ/∂t² = r̈
    gamma = -(Cqd.jacobian(sym.q) * qd)
    alpha, beta = P["baumgarte_alpha"], P["baumgarte_beta"]
    d = sp.Matrix([gamma[i] + (refs[i - ncut][2] if i >= ncut else 0) for i in range(len(phi_rows))])
    d = d - 2 * alpha * Phi_dot - beta**2 * Phi
    return ConstraintEquations(Phi, C, Phi_dot, d)
