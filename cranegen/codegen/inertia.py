"""Inertia and gravity: mass matrix, Coriolis terms, kinetic and potential energy (spec section 5).

For every body ``i`` with pseudo-inertia ``H_i`` (kg·m², kg·m, kg) and
transform ``T_i(q)``:

* kinetic energy ``E_k = ½ Σ_i tr(Ṫ_i H_i Ṫ_iᵀ)`` (J);
* mass matrix ``M_jk = Σ_i tr(T_i,j H_i T_i,kᵀ)`` (kg | kg·m | kg·m²);
* Coriolis, gyroscopic and centrifugal terms ``e_j = Σ_i tr(T_i,j H_i Ä_iᵀ)``
  (N | N·m), ``Ä_i = T̈_i`` at ``q̈ = 0``.  This is Lagrange's
  ``d/dt ∂E/∂q̇_j − ∂E/∂q_j`` minus ``(M q̈)_j`` (the ``tr(∂Ṫ/∂q_j H Ṫᵀ)``
  terms cancel), equal to ``Ṁq̇ − ∂E_k/∂q``; the tests check that identity
  by an independent route;
* gravity along −z: ``V_g = g Σ_i e_zᵀ T_i H_i e_4`` (J) and
  ``Q_g,j = −g e_zᵀ T_i,j H_i e_4`` (N | N·m).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import sympy as sp

from ..spec import inertia as spec_inertia
from ..spec.model import Body
from .kinematics import FrameKinematics, Symbols, body_kinematics


@dataclass
class InertialTerms:
    """The inertial and gravity terms of a set of bodies, over all of ``q``."""

    kinematics: dict[str, FrameKinematics]
    M: sp.Matrix  # n×n mass matrix
    e: sp.Matrix  # n×1 Coriolis, gyroscopic, centrifugal terms
    Q_gravity: sp.Matrix  # n×1 generalized gravity forces
    kinetic_energy: sp.Expr
    potential_gravity: sp.Expr


def pseudo_inertia(body: Body, sym: Symbols) -> sp.Matrix:
    """``H = ∫ r̃ r̃ᵀ dm`` of ``body`` in SymPy (:func:`cranegen.spec.inertia.pseudo_inertia`).

    ``H₃ = ½ tr(I_c)·1 − I_c + m c cᵀ``, ``H[:3, 3] = m c``, ``H[3, 3] = m``
    (kg·m², kg·m, kg), with ``I_c`` diagonal in the body axes.
    """
    inertia = body.inertia
    m = sym.expr(inertia.mass)
    c = [sym.expr(v) for v in inertia.com]
    Ic = [sym.expr(v) for v in inertia.principal]
    return sp.Matrix(spec_inertia.pseudo_inertia(m, c, Ic))


def trace_product(A: sp.Matrix, H: sp.Matrix, B: sp.Matrix) -> sp.Expr:
    """``tr(A H Bᵀ)`` for transform derivatives (last rows zero)."""
    AH = A[:3, :] * H
    return sp.Add(*[AH[a, c] * B[a, c] for a in range(3) for c in range(4)])


def inertial_terms(bodies: tuple[Body, ...], sym: Symbols) -> InertialTerms:
    """``M``, ``e``, ``Q_g``, ``E_k`` and ``V_g`` of ``bodies`` (module docstring)."""
    kin = body_kinematics(bodies, sym)
    names = [s.name for s in sym.q]
    index = {n: i for i, n in enumerate(names)}
    n = len(names)
    M = sp.zeros(n, n)
    e = sp.zeros(n, 1)
    Qg = sp.zeros(n, 1)
    Ek = sp.Integer(0)
    Vg = sp.Integer(0)
    g = sp.Symbol("gravity", real=True)
    for b in bodies:
        if b.inertia is None:
            continue
        fk = kin[b.name]
        H = pseudo_inertia(b, sym)
        cols = list(fk.dT.items())
        for a, (ka, A) in enumerate(cols):
            ia = index[ka]
            AH = A[:3, :] * H
            e[ia] += sp.Add(*[AH[r, c] * fk.Tqv[r, c] for r in range(3) for c in range(4)])
            # gravity: Q_g,j = −g · e_zᵀ T_,j H e_4 (the z row of T_,j m c̃)
            Qg[ia] += -g * AH[2, 3]
            for kb, B in cols[a:]:
                ib = index[kb]
                val = sp.Add(*[AH[r, c] * B[r, c] for r in range(3) for c in range(4)])
                M[ia, ib] += val
                if ia != ib:
                    M[ib, ia] += val
        Ek += trace_product(fk.Td, H, fk.Td) / 2
        Vg += g * (fk.T[2, :] * H[:, 3])[0, 0]
    return InertialTerms(kin, M, e, Qg, Ek, Vg)


@functools.lru_cache(maxsize=None)
def crane_inertial_terms(bodies: tuple[Body, ...], coordinates: tuple[str, ...],
                         parameters: tuple[str, ...]) -> InertialTerms:
    """:func:`inertial_terms` of the crane's bodies over the crane's coordinates —
    derived once and shared by every load variant (the cache key is the crane's data)."""
    return inertial_terms(bodies, Symbols(list(coordinates), list(parameters)))
