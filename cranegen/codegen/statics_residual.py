"""Statics: the residual whose root is the initial equilibrium (docs/spec.md §6).

Unknowns ``z = [q; λ]``; at rest (``q̇ = 0``, ``t = 0``)

``R(z) = [Q_static(q) − C(q)ᵀ λ; Φ(q, 0)]`` (N | N·m; m | rad),

with the statics forces ``Q_static`` (gravity, supports without dampers,
two-sided ropes).  SymPy gives ``Q_static`` at rest and ``Φ(q, 0)``
(:func:`statics_terms`); the residual is assembled after lowering
(:func:`statics_residual`), with ``C = ∂Φ(q, 0)/∂q`` by CasADi's algorithmic
differentiation, as the generated code's Jacobian ``∂R/∂z`` is.

``q̇ = 0``, ``t = 0`` are put in by :func:`xreplace_shared`: SymPy's own
``xreplace`` gives the same expressions but walks them as trees, visiting a
shared sub-tree once per path to it (half of the flexible crane's derivation).
"""

from __future__ import annotations

import casadi as ca
import sympy as sp

from .kinematics import Symbols


def xreplace_shared(m: sp.Matrix, rule: dict) -> sp.Matrix:
    """``m.xreplace(rule)``, node for node, with every shared sub-tree replaced once.

    The same rebuild as SymPy's ``Basic.xreplace`` (a node in ``rule`` is
    replaced, a node with a changed argument is rebuilt by ``node.func(*args)``,
    any other node is kept), memoized over all entries of ``m`` and without
    recursion (the trees are deep).
    """
    memo: dict = {}  # node -> (replacement, changed)

    def one(root):
        stack = [(root, False)]
        while stack:
            node, ready = stack.pop()
            if node in memo:
                continue
            if node in rule:
                memo[node] = (rule[node], True)
            elif not node.args:
                memo[node] = (node, False)
            elif not ready:
                stack.append((node, True))
                stack.extend((a, False) for a in node.args if a not in memo)
            else:
                new = [memo[a] for a in node.args]
                memo[node] = (node.func(*(a for a, _ in new)), True) if any(c for _, c in new) else (node, False)
        return memo[root][0]

    return m.applyfunc(one)


def statics_terms(sym: Symbols, Q_static: sp.Matrix, Phi: sp.Matrix) -> tuple[sp.Matrix, sp.Matrix, list]:
    """``Q_static`` at rest, ``Φ(q, 0)`` and the multiplier symbols ``λ_1 … λ_m`` (one per constraint row)."""
    lambdas = [sp.Symbol(f"lambda_{i + 1}", real=True) for i in range(Phi.shape[0])]
    at_rest = {**{v: 0 for v in sym.qd}, sym.t: 0}
    return xreplace_shared(Q_static, at_rest), xreplace_shared(Phi, at_rest), lambdas


def statics_residual(Q_static: ca.SX, Phi0: ca.SX, q: ca.SX, lam: ca.SX) -> ca.SX:
    """``R = [Q_static − Cᵀλ; Φ(q, 0)]`` of the lowered terms, ``C = ∂Φ(q, 0)/∂q`` by ``casadi.jacobian``."""
    return ca.vertcat(Q_static - ca.mtimes(ca.jacobian(Phi0, q).T, lam), Phi0)
