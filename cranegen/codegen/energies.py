"""Inertia and gravity by composite bodies in world twists (docs/spec.md §5).

For every body ``i`` with pseudo-inertia ``H_i`` (kg·m², kg·m, kg), world
transform ``T_i`` and world pseudo-inertia ``Ĥ_i = T_i H_i T_iᵀ``, and the
world twists ``Ω̂_j`` of :mod:`.kinematics` (``∂T_i/∂q_j = Ω̂_j T_i``):

* kinetic energy ``E_k = ½ Σ_i tr(Ṫ_i H_i Ṫ_iᵀ) = ½ Σ_i tr(V_i Ĥ_i V_iᵀ)`` (J);
* mass matrix ``M_jk = Σ_i tr(T_i,j H_i T_i,kᵀ) = tr(Ω̂_j Ĉ_k Ω̂_kᵀ)`` for
  ``j`` on the path of ``k`` (else 0), ``Ĉ_k = Σ_(i below k) Ĥ_i`` the
  composite pseudo-inertia of everything ``k`` moves (kg | kg·m | kg·m²).
  The generated code takes ``M`` from the composite-rigid-body recursion in
  body-local frames of :mod:`.crba` (about a third of the operations);
  :func:`composite_mass_matrix` keeps this route as the reference the tests
  compare it with;
* Coriolis, gyroscopic and centrifugal terms
  ``e_j = Σ_i tr(T_i,j H_i Ä_iᵀ) = tr(Ω̂_j Ŝ_j)``,
  ``Ŝ_j = Σ_(i below j) Ĥ_i (A_i + V_i²)ᵀ`` (N | N·m), ``Ä_i = T̈_i`` at
  ``q̈ = 0``.  This is Lagrange's ``d/dt ∂E/∂q̇_j − ∂E/∂q_j`` minus
  ``(M q̈)_j``, equal to ``Ṁq̇ − ∂E_k/∂q``; the tests check that identity by
  an independent route.  The generated code takes ``e`` from the cheaper
  body-frame recursion of :mod:`.rnea`; :func:`composite_bias_forces`
  keeps this route as the reference the tests compare it with;
* gravity along −z: ``V_g = g Σ_i Ĥ_i[z, 4]`` (J) and
  ``Q_g,j = −g (Ω̂_j Ĝ_j)_z`` with ``Ĝ_j = Σ_(i below j) Ĥ_i e_4``
  (the world first moments ``[m c; m]``) (N | N·m).

The composite sums are formed once per subtree (backward over the bodies),
so ``M`` costs ``O(n)`` congruences and ``O(n·depth)`` sparse traces instead
of ``O(n²)`` products of 4×4 transform derivatives — the composite-rigid-body
idea written in pseudo-inertias.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import sympy as sp

from ..model.elements import Body
from .crba import mass_matrix
from .kinematics import FrameKinematics, Symbols, body_kinematics, twist_matrix
from .lower import hold, hold_entries
from .rnea import bias_forces

_ZERO4 = sp.zeros(4, 4)


@dataclass
class InertialTerms:
    """The inertial and gravity terms of a set of bodies, over all of ``q`` (``M`` by :mod:`.crba`,
    ``e`` by :mod:`.rnea`)."""

    kinematics: dict[str, FrameKinematics]
    M: sp.Matrix  # n×n mass matrix
    e: sp.Matrix  # n×1 Coriolis, gyroscopic, centrifugal terms
    Q_gravity: sp.Matrix  # n×1 generalized gravity forces
    kinetic_energy: sp.Expr
    potential_gravity: sp.Expr


def world_pseudo_inertia(T: sp.Matrix, body: Body, sym: Symbols) -> sp.Matrix:
    """``Ĥ = T H Tᵀ`` of ``body`` at world transform ``T``, by its structure.

    With the world centre of mass ``c_w = R c + p`` and the columns ``r_a`` of
    ``R``: ``Ĥ₃ = Σ_a D_a r_a r_aᵀ + m c_w c_wᵀ``, ``D_a = ½ tr(I_c) − I_c,a``,
    ``Ĥ[:3, 3] = m c_w``, ``Ĥ[3, 3] = m`` — the same matrix as the product
    ``T H Tᵀ`` with ``H`` of :func:`cranegen.model.inertia.pseudo_inertia` (the
    tests compare the two), in about a third of the operations.
    """
    inertia = body.inertia
    m = sym.expr(inertia.mass)
    c = sp.Matrix([sym.expr(v) for v in inertia.com])
    Ic = [sym.expr(v) for v in inertia.principal]
    half = (Ic[0] + Ic[1] + Ic[2]) / 2
    D = [half - Ic[a] for a in range(3)]
    R, p = T[:3, :3], T[:3, 3]
    cw = R * c + p
    # m c_w,a and D_k R_ak are held: SymPy would flatten them into every product
    # m c_w,a c_w,b and D_k R_ak R_bk that uses them
    mcw = [hold(m * x) for x in cw]
    DR = [[hold(D[k] * R[a, k]) for k in range(3)] for a in range(3)]
    # products of inertia: −I_kl (r_k r_lᵀ + r_l r_kᵀ) for k < l, only where the model writes them
    P = ([((k, l), -sym.expr(inertia.tensor_entry(k, l))) for k in range(3) for l in range(k + 1, 3)]
         if inertia.has_products else [])
    H = sp.zeros(4, 4)
    for a in range(3):
        for b in range(a, 3):
            val = sp.Add(*[DR[a][k] * R[b, k] for k in range(3)]) + mcw[a] * cw[b]
            if P:
                val += sp.Add(*[J * (R[a, k] * R[b, l] + R[a, l] * R[b, k]) for (k, l), J in P])
            H[a, b] = H[b, a] = val
        H[a, 3] = H[3, a] = mcw[a]
    H[3, 3] = m
    return H


def trace_product(A: sp.Matrix, H: sp.Matrix, B: sp.Matrix) -> sp.Expr:
    """``tr(A H Bᵀ)`` for matrices whose last rows are zero (twists, transform derivatives)."""
    AH = A[:3, :] * H
    return sp.Add(*[AH[a, c] * B[a, c] for a in range(3) for c in range(4)])


def _twist_trace(twist: tuple, B: sp.Matrix) -> sp.Expr:
    """``tr(Ω̂ B)`` of a twist ``(ω, v)``: ``ω · (B₁₂−B₂₁, B₂₀−B₀₂, B₀₁−B₁₀) + v · B[3, :3]``
    (only the skew part of ``B₃`` meets ``S(ω)``)."""
    w, v = twist
    axial = (B[1, 2] - B[2, 1], B[2, 0] - B[0, 2], B[0, 1] - B[1, 0])
    return sp.Add(*[w[a] * axial[a] + v[a] * B[3, a] for a in range(3)])


def _subtree_sums(bodies: tuple[Body, ...], own: dict) -> dict:
    """``Σ_(i below b) own_i`` for every body ``b`` (children before parents); 4×4 matrices.

    Each partial sum is held (:func:`.lower.hold`), a leaf's own matrix too: SymPy
    would flatten a child's sum into its parent's and repeat it at every level above.
    """
    total: dict = {}
    for b in reversed(bodies):
        total[b.name] = hold_entries(own.get(b.name, _ZERO4) + total.get(b.name, _ZERO4))
        if b.parent != "world":
            total[b.parent] = hold_entries(total.get(b.parent, _ZERO4) + total[b.name])
    return total


def inertial_terms(bodies: tuple[Body, ...], sym: Symbols) -> InertialTerms:
    """``M``, ``e``, ``Q_g``, ``E_k`` and ``V_g`` of ``bodies`` (module docstring; ``M`` by
    :func:`.crba.mass_matrix`, ``e`` by :func:`.rnea.bias_forces`)."""
    kin = body_kinematics(bodies, sym)
    names = [s.name for s in sym.q]
    index = {n: i for i, n in enumerate(names)}
    n = len(names)
    g = sp.Symbol("gravity", real=True)
    Ek = sp.Integer(0)
    Vg = sp.Integer(0)
    own_C = {}
    for b in bodies:
        if b.inertia is None:
            continue
        fk = kin[b.name]
        Hw = world_pseudo_inertia(fk.T, b, sym)
        own_C[b.name] = Hw
        Ek += trace_product(fk.V, Hw, fk.V) / 2
        Vg += g * Hw[2, 3]
    C = _subtree_sums(bodies, own_C)  # C[b]: the composite of b's subtree (its own joints all move that subtree)
    Qg = sp.zeros(n, 1)
    for b in bodies:
        fk = kin[b.name]
        for j in b.joints:
            # only the last column of Ĉ (the world first moments and the mass) meets gravity
            Qg[index[j.coordinate]] = -g * (twist_matrix(*fk.twists[j.coordinate])[2, :] * C[b.name][:, 3])[0, 0]
    return InertialTerms(kin, mass_matrix(bodies, sym), bias_forces(bodies, sym), Qg, Ek, Vg)


def composite_mass_matrix(bodies: tuple[Body, ...], sym: Symbols) -> sp.Matrix:
    """``M_jk = tr(Ω̂_j Ĉ_k Ω̂_kᵀ)`` by the world-frame composite pseudo-inertias (module docstring),
    n×n, kg | kg·m | kg·m².

    The reference route for :func:`.crba.mass_matrix`, which the generated
    code uses; not called by the derivation.
    """
    kin = body_kinematics(bodies, sym)
    index = {s.name: i for i, s in enumerate(sym.q)}
    n = len(sym.q)
    own_C = {b.name: world_pseudo_inertia(kin[b.name].T, b, sym) for b in bodies if b.inertia is not None}
    C = _subtree_sums(bodies, own_C)
    M = sp.zeros(n, n)
    for b in bodies:
        if not b.joints:
            continue
        fk = kin[b.name]
        Cb = C[b.name]
        path = list(fk.twists.items())  # root first; b's own joints last
        own = [j.coordinate for j in b.joints]
        for k in own:
            P = Cb * twist_matrix(*fk.twists[k]).T  # Ĉ_k Ω̂_kᵀ
            ik = index[k]
            for j, Wj in path:
                ij = index[j]
                if j in own and own.index(j) > own.index(k):
                    continue  # deeper in the same body: that pair is the row of j
                val = _twist_trace(Wj, P)
                M[ij, ik] = val
                M[ik, ij] = val
    return M


def composite_bias_forces(bodies: tuple[Body, ...], sym: Symbols) -> sp.Matrix:
    """``e_j = tr(Ω̂_j Ŝ_j)`` by the world-frame composite sums (module docstring), n×1, N | N·m.

    The reference route for :func:`.recursive.bias_forces`, which the
    generated code uses; not called by the derivation.
    """
    kin = body_kinematics(bodies, sym)
    index = {s.name: i for i, s in enumerate(sym.q)}
    own_S = {}
    for b in bodies:
        if b.inertia is not None:
            fk = kin[b.name]
            V = fk.V
            own_S[b.name] = world_pseudo_inertia(fk.T, b, sym) * (fk.A + V * V).T
    S = _subtree_sums(bodies, own_S)
    e = sp.zeros(len(sym.q), 1)
    for b in bodies:
        for j in b.joints:
            e[index[j.coordinate]] = _twist_trace(kin[b.name].twists[j.coordinate], S[b.name])
    return e


@functools.lru_cache(maxsize=None)
def crane_inertial_terms(bodies: tuple[Body, ...], coordinates: tuple[str, ...],
                         parameters: tuple[str, ...]) -> InertialTerms:
    """:func:`inertial_terms` of the crane's bodies over the crane's coordinates —
    derived once and shared by every load variant (the cache key is the crane's data)."""
    return inertial_terms(bodies, Symbols(list(coordinates), list(parameters)))
