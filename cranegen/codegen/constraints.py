"""Constraints: cut joints and drives, their Jacobian and acceleration right-hand side (docs/spec.md §5).

Rows of ``Φ(q, t) = 0``: for each cut joint the chosen components of
``r_a − r_b`` (m), both points expressed in the cut joint's frame, then one
row ``q_i − r_i(t)`` (m | rad) per drive.  From them

``C = ∂Φ/∂q``, ``Φ̇ = C q̇ + ∂Φ/∂t``,
``d = γ − ∂²Φ/∂t² − 2α Φ̇ − β² Φ`` (m/s² | rad/s²), ``γ = −(∂(C q̇)/∂q) q̇``,

so that ``C q̈ = d`` holds the constraints with Baumgarte stabilisation
(``α``, ``β`` in 1/s).  Cut joints do not depend on ``t``.

SymPy derives ``Φ``, ``∂Φ/∂t`` and ``−∂²Φ/∂t²`` (:func:`constraint_equations`);
the derivatives in ``q`` are taken after lowering, by CasADi's algorithmic
differentiation of the lowered ``Φ`` (:func:`constraint_terms`): ``C`` by
``casadi.jacobian`` and ``γ`` by one forward sweep over ``C q̇`` along ``q̇``.
They are the same exact derivatives; SymPy's Jacobians walk the expressions as
trees, so their cost grows with the depth of the kinematic chain (the crane
with booms in 8 parts did not finish in 47 min, docs/flexible-booms.md).
:func:`sympy_constraint_terms` takes them in SymPy, for checks on small models.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import sympy as sp

from ..model.elements import Model
from .kinematics import Symbols, relative_transform


@dataclass
class ConstraintEquations:
    """``Φ``, ``∂Φ/∂t`` and ``−∂²Φ/∂t²`` (SymPy): cut-joint rows first, then drive rows."""

    Phi: sp.Matrix
    Phi_t: sp.Matrix  # ∂Φ/∂t: 0 on a cut-joint row, −ṙ on a drive row
    minus_Phi_tt: sp.Matrix  # −∂²Φ/∂t²: 0 on a cut-joint row, r̈ on a drive row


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
    """``Φ``, ``∂Φ/∂t`` and ``−∂²Φ/∂t²`` (module docstring).

    Parameters
    ----------
    cut_rows
        Cut-joint residuals (:func:`cut_joint_residuals`).
    drive_index
        Coordinate index of each drive.
    refs
        ``(r, ṙ, r̈)`` of each drive (:func:`cranegen.codegen.drives.drive_reference`).
    """
    ncut = len(cut_rows)
    Phi = sp.Matrix(cut_rows + [sym.q[i] - r[0] for i, r in zip(drive_index, refs)])
    Phi_t = sp.Matrix([0] * ncut + [-r[1] for r in refs])
    minus_Phi_tt = sp.Matrix([0] * ncut + [r[2] for r in refs])
    return ConstraintEquations(Phi, Phi_t, minus_Phi_tt)


def constraint_terms(Phi: ca.SX, Phi_t: ca.SX, minus_Phi_tt: ca.SX, q: ca.SX, qd: ca.SX, alpha, beta):
    """``C``, ``Φ̇`` and ``d`` of the lowered ``Φ`` by algorithmic differentiation (module docstring).

    ``C = casadi.jacobian(Φ, q)``; ``γ = −(∂(C q̇)/∂q) q̇`` is the directional
    derivative of ``C q̇`` along ``q̇`` (``casadi.jtimes``, one forward sweep; a
    drive row of ``C`` is a constant unit row, so its ``γ`` is 0).  Exact.

    Returns
    -------
    C, Phi_dot, d : casadi.SX
        ``∂Φ/∂q`` (sparse: the entries that depend on nothing are structural
        zeros), ``C q̇ + ∂Φ/∂t`` (m/s | rad/s) and
        ``γ − ∂²Φ/∂t² − 2αΦ̇ − β²Φ`` (m/s² | rad/s²).
    """
    C = ca.jacobian(Phi, q)
    Cqd = ca.mtimes(C, qd)
    Phi_dot = Cqd + Phi_t
    gamma = -ca.jtimes(Cqd, q, qd)
    d = gamma + minus_Phi_tt - 2 * alpha * Phi_dot - beta**2 * Phi
    return C, Phi_dot, d


def sympy_constraint_terms(cons: ConstraintEquations, sym: Symbols) -> tuple[sp.Matrix, sp.Matrix, sp.Matrix]:
    """``C``, ``Φ̇`` and ``d`` by SymPy's Jacobians: the reference :func:`constraint_terms` is checked against.

    Seconds to minutes for the paper's rigid crane, hours with flexible booms:
    for tests and small models only.
    """
    P = sym.by_name
    qd = sp.Matrix(sym.qd)
    C = cons.Phi.jacobian(sym.q)
    Cqd = C * qd
    Phi_dot = Cqd + cons.Phi_t
    gamma = -(Cqd.jacobian(sym.q) * qd)
    alpha, beta = P["baumgarte_alpha"], P["baumgarte_beta"]
    d = gamma + cons.minus_Phi_tt - 2 * alpha * Phi_dot - beta**2 * cons.Phi
    return C, Phi_dot, d
