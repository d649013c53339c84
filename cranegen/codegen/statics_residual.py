"""Statics: the residual whose root is the initial equilibrium (docs/spec.md §6).

Unknowns ``z = [q; λ]``; at rest (``q̇ = 0``, ``t = 0``)

``R(z) = [Q_static(q) − C(q)ᵀ λ; Φ(q, 0)]`` (N | N·m; m | rad),

with the statics forces ``Q_static`` (gravity, supports without dampers,
two-sided ropes).  The generated code adds its Jacobian ``∂R/∂z`` by
CasADi's algorithmic differentiation.
"""

from __future__ import annotations

import sympy as sp

from .kinematics import Symbols


def statics_residual(sym: Symbols, Q_static: sp.Matrix, C: sp.Matrix, Phi: sp.Matrix) -> tuple[sp.Matrix, list]:
    """``R(q, λ)`` and the multiplier symbols ``λ_1 … λ_m`` (one per constraint row)."""
    lambdas = [sp.Symbol(f"lambda_{i + 1}", real=True) for i in range(Phi.shape[0])]
    lam = sp.Matrix(lambdas)
    at_rest = {**{v: 0 for v in sym.qd}, sym.t: 0}
    Phi0 = Phi.subs(sym.t, 0)
    residual = sp.Matrix.vstack(Q_static - C.T * lam, Phi0).xreplace(at_rest)
    return residual, lambdas
